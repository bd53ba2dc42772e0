"""The vector environment: N worlds stepped together in Rust, as a
``gymnasium.vector.VectorEnv``.

Why not ``gymnasium.vector.AsyncVectorEnv`` over the single env: that runs one Python
process per world and pickles every observation through a pipe or copies it through
shared memory, which costs more than the world itself (a 96 × 72 step takes tens of
microseconds). Here one call steps all worlds on a private pool of Rust threads with the
GIL released, and each world renders straight into its slice of one freshly allocated
``[N, H, W, 3]`` uint8 array that numpy owns (the EnvPool idea): no per-world copy, no
staging buffer, and the arrays a step returns are never overwritten by later steps.

Semantics are those of ``SyncVectorEnv`` over N :class:`~impala_lm.ImpalaLMEnv`:

* ``reset(seed=s)`` seeds world i with ``s + i`` (a list gives each world its own seed;
  None continues each world's own sequence of episodes); ``options={"reset_mask": m}``
  resets only the worlds where ``m`` is True.
* Autoreset is Gymnasium 1.x's default ``NEXT_STEP``: the step at which world i's episode
  ends returns that episode's last observation with ``truncations[i] = True``; the next
  ``step`` resets world i instead of stepping it (its action is ignored, its reward is 0,
  its observation is the new episode's first).
* ``info`` holds every ground-truth field of the single env's info as an ``[N, ...]``
  array with a ``_field`` mask (all True), and ``episode`` (masked by ``_episode``) at
  the steps where some episode ended.
"""

import os

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from impala_lm._lab import NUM_ACTIONS, VecWorlds
from impala_lm.env import _ACTION_HELP, check_seed, load_task, random_seed, tasks


def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class ImpalaLMVectorEnv(VectorEnv):
    """``num_envs`` worlds of one task, stepped in Rust threads (module docstring).

    Args:
        num_envs: worlds N, 1..=4096.
        task: a shipped task name, a ``.toml`` task file or a :class:`~impala_lm.Task`.
        seed: world i starts as the world of seed ``seed + i`` until ``reset(seed=...)``;
            None draws random seeds.
        threads: Rust threads stepping the worlds (default: min(N, usable cores)); 1 steps
            them in the calling thread.
        local_map: add ``local_map`` (``[N, S, S]`` float32) to every ``info``.
        render_mode: only None (render single envs for pictures).
        **overrides: task fields to change, as for :func:`impala_lm.make`.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs=1,
        task="stage1",
        seed=None,
        threads=None,
        local_map=False,
        render_mode=None,
        **overrides,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an integer, got {type(num_envs).__name__}")
        num_envs = int(num_envs)
        if not 1 <= num_envs <= 4096:
            raise ValueError(f"num_envs = {num_envs}: must be in 1..=4096")
        if task is None:
            raise ValueError(
                f"ImpalaLM/Custom-v0 needs task=: a path to a task file ending in .toml "
                f"or a shipped task ({', '.join(tasks())})"
            )
        if render_mode is not None:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported by the vector env; "
                "use impala_lm.make(..., render_mode='rgb_array') for pictures"
            )
        self.task = load_task(task, overrides)
        if threads is None:
            threads = min(num_envs, _cores())
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"threads = {threads!r}: must be an integer ≥ 1")
        self.num_envs = num_envs
        self.render_mode = None
        self.local_map = bool(local_map)
        self.metadata = {**type(self).metadata, "render_fps": 60 // self.task.action_repeat}
        self.single_observation_space = spaces.Box(
            0, 255, (self.task.height, self.task.width, 3), np.uint8
        )
        self.single_action_space = spaces.Discrete(NUM_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.world_seeds = self._seeds(seed, random_missing=True)
        self._worlds = VecWorlds(self.task, self.world_seeds, int(threads), self.local_map)
        self.threads = self._worlds.threads
        # Worlds at the first state of their first episode, not yet handed out by reset().
        self._fresh = True
        self._started = False

    def _seeds(self, seed, random_missing=False):
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (list, tuple, np.ndarray)):
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"{len(seeds)} seeds for {n} worlds: give one per world, an int or None")
            seeds = [None if s is None else check_seed(s, f"seed[{i}]") for i, s in enumerate(seeds)]
        else:
            base = check_seed(seed)
            if base + n > 2**64:
                raise ValueError(f"seed = {base}: seed + i must stay below 2**64 for {n} worlds")
            seeds = [base + i for i in range(n)]
        if random_missing:
            seeds = [random_seed() if s is None else s for s in seeds]
        return seeds

    def reset(self, *, seed=None, options=None):
        """Resets every world (or those of ``options["reset_mask"]``): ``(obs, info)``."""
        seeds = self._seeds(seed)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(f"reset options {sorted(options)} are not supported (only reset_mask)")
        if mask is not None:
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_:
                raise TypeError("options['reset_mask'] must be a numpy bool array")
            if mask.shape != (self.num_envs,):
                raise ValueError(
                    f"options['reset_mask'] must have shape ({self.num_envs},), got {mask.shape}"
                )
            if not mask.any():
                raise ValueError("options['reset_mask'] must be True for at least one world")
            mask = mask.tolist()
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) else None)
        if self._fresh:
            # Worlds without a new seed are at their first episodes: hand those out.
            on = mask or [True] * self.num_envs
            mask = [m and s is not None for m, s in zip(on, seeds)]
        self._fresh = False
        self._started = True
        for i, s in enumerate(seeds):
            if s is not None and (mask is None or mask[i]):
                self.world_seeds[i] = s
        return self._worlds.reset(seeds, mask)

    def step(self, actions):
        """One step of every world: ``(obs, rewards, terminations, truncations, info)``."""
        if self._worlds is None:
            raise RuntimeError("this vector env is closed")
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions)
        if a.dtype.kind not in "iu":
            raise TypeError(
                f"actions must be integers ({_ACTION_HELP}), got an array of dtype {a.dtype}"
            )
        if a.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), got {a.shape}")
        if a.dtype.kind == "u" and a.size and a.max() >= NUM_ACTIONS:
            raise ValueError(f"actions {a.tolist()} out of range: actions are {_ACTION_HELP}")
        return self._worlds.step(np.ascontiguousarray(a, dtype=np.int64))

    def close_extras(self, **kwargs):
        self._worlds = None


def make_vec(task="stage1", num_envs=8, seed=None, **kwargs):
    """An :class:`ImpalaLMVectorEnv` of ``num_envs`` worlds of ``task`` (``kwargs``: the
    vector env's options and task overrides, as for :func:`impala_lm.make`)."""
    return ImpalaLMVectorEnv(num_envs=num_envs, task=task, seed=seed, **kwargs)
