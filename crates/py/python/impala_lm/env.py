"""The single environment: one world as a ``gymnasium.Env``.

Observation ``Box(0, 255, (72, 96, 3), uint8)`` (the task's size), action ``Discrete(6)``
in the thesis's order (Table 5-3, :data:`ACTIONS`), each action repeated for the task's
``action_repeat`` engine frames (4 → 15 agent steps per second of game time). Episodes
have a fixed length (``Task.episode_steps``, 1 350 steps for the 90 s stages) and end
only by time: ``terminated`` is always False and ``truncated`` is True at the last step,
whose observation is the episode's own last view (the world defers its reset until
:meth:`ImpalaLMEnv.reset`).

``info`` (reset and step) carries the ground truth: ``position`` ``[x, y, z]`` and
``velocity`` (float32, world units, 100 per maze cell; x east, y north), ``yaw_deg``
(degrees in [−180, 180), 0 east, 90 north), ``yaw_bin`` (⌊(yaw + 180) / 30⌋ in 0..12),
``level`` (index within the episode), ``targets_left`` (apples left in the level),
``frames_left`` (engine frames left) and ``episode_return``; ``local_map``
(``[20, 20]`` float32, 1 wall, 0 free, north up) with ``local_map=True``; and at the
last step ``episode`` = ``{"return", "levels_cleared", "frames"}``.

Seeding: the world seed fixes every maze, spawn, apple and frame. ``reset(seed=s)``
builds the world of seed ``s`` and gives its first episode; ``reset()`` gives the next
episode of the current world (the first one right after construction, so
``make(task, seed=s).reset()`` equals ``reset(seed=s)``).
"""

import json
import operator
import os
import secrets

import gymnasium
import numpy as np
from gymnasium import spaces

from impala_lm._lab import NUM_ACTIONS, Task, World

#: Action names by index (thesis Table 5-3; DMLab's scalable_agent order).
ACTIONS = (
    "forward",
    "backward",
    "strafe_left",
    "strafe_right",
    "look_left",
    "look_right",
)
assert len(ACTIONS) == NUM_ACTIONS

_ACTION_HELP = ", ".join(f"{i} {name}" for i, name in enumerate(ACTIONS))


def tasks():
    """Names of the shipped tasks."""
    return list(Task.names())


def load_task(task, overrides=None):
    """A validated :class:`Task` from a shipped name, a ``.toml`` path or a ``Task``.

    ``overrides`` maps task fields to new values, nested where the TOML nests
    (``{"targets": 4, "maze": {"height": 9}}``), and is checked like a task file.

    Raises ``ValueError`` for an unknown name (the message lists the shipped tasks) or a
    field out of range, ``FileNotFoundError`` for a missing file, ``TypeError`` for a
    ``task`` of another type.
    """
    if isinstance(task, Task):
        if not overrides:
            return task
        spec = None
        base = task
    elif isinstance(task, (str, os.PathLike)):
        spec = os.fspath(task)
        base = None
    else:
        raise TypeError(
            f"task must be a task name ({', '.join(tasks())}), a .toml path or a Task, "
            f"got {type(task).__name__}"
        )
    if spec is not None and not spec.endswith(".toml") and spec not in tasks():
        raise ValueError(
            f"unknown task {spec!r}; known tasks: {', '.join(tasks())} "
            "(or a path to a task file ending in .toml)"
        )
    try:
        patch = json.dumps(overrides) if overrides else None
    except TypeError as e:
        raise TypeError(f"task overrides must be plain numbers, strings, booleans and dicts: {e}") from None
    if base is not None:
        return base.with_overrides(patch)
    return Task.load(spec, patch)


def check_seed(seed, what="seed"):
    """``seed`` as an int in [0, 2**64), or a ``TypeError``/``ValueError`` saying why not."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{what} must be an integer in [0, 2**64) or None, got {type(seed).__name__} {seed!r}")
    seed = int(seed)
    if not 0 <= seed < 2**64:
        raise ValueError(f"{what} = {seed}: must be in [0, 2**64)")
    return seed


def random_seed():
    """A fresh world seed from the operating system's entropy."""
    return secrets.randbits(64)


def action_index(action):
    """``action`` as an index in 0..6, or a ``TypeError``/``ValueError`` naming the actions."""
    if isinstance(action, (bool, np.bool_)):
        raise TypeError(f"action must be an integer ({_ACTION_HELP}), got bool {action!r}")
    try:
        index = operator.index(action)
    except TypeError:
        raise TypeError(
            f"action must be an integer ({_ACTION_HELP}), got {type(action).__name__} {action!r}"
        ) from None
    if not 0 <= index < NUM_ACTIONS:
        raise ValueError(f"action {index} is out of range: actions are {_ACTION_HELP}")
    return index


class ImpalaLMEnv(gymnasium.Env):
    """One world of a task as a Gymnasium environment (module docstring: spaces, info, seeding).

    Args:
        task: a shipped task name, a ``.toml`` task file or a :class:`Task`.
        seed: the world seed used until ``reset(seed=...)``; None draws one at random.
        render_mode: None or ``"rgb_array"``: :meth:`render` returns the same view as the
            observation, rendered at ``render_width`` × ``render_height`` (a second copy of
            the world, stepped alongside without rendering, draws it).
        local_map: add the ``[S, S]`` local map to every ``info``.
        render_width, render_height: size of the ``"rgb_array"`` view (default 384 × 288).
        **overrides: task fields to change, e.g. ``targets=4``, ``episode_seconds=30``,
            ``maze={"height": 9, "width": 9}`` (see :func:`load_task`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(
        self,
        task="stage1",
        seed=None,
        render_mode=None,
        local_map=False,
        render_width=384,
        render_height=288,
        **overrides,
    ):
        if task is None:
            raise ValueError(
                f"ImpalaLM/Custom-v0 needs task=: a path to a task file ending in .toml "
                f"or a shipped task ({', '.join(tasks())})"
            )
        self.task = load_task(task, overrides)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r} is not supported; use None or 'rgb_array'")
        self.render_mode = render_mode
        self.local_map = bool(local_map)
        self.metadata = {**type(self).metadata, "render_fps": 60 // self.task.action_repeat}
        self.observation_space = spaces.Box(0, 255, (self.task.height, self.task.width, 3), np.uint8)
        self.action_space = spaces.Discrete(NUM_ACTIONS)
        self._view_task = (
            self.task.with_observation(int(render_width), int(render_height))
            if render_mode == "rgb_array"
            else None
        )
        self._build(random_seed() if seed is None else check_seed(seed))
        # At the first state of the constructed world's first episode, not yet reset.
        self._fresh = True
        self._needs_reset = True

    def _build(self, seed):
        self.world_seed = seed
        self._world = World(self.task, seed)
        self._view = None if self._view_task is None else World(self._view_task, seed)

    def reset(self, *, seed=None, options=None):
        """Starts an episode: of the world of ``seed`` if given, else the world's next one.

        ``options`` must be None or empty (no options are defined).
        """
        if seed is not None:
            seed = check_seed(seed)
        if options:
            raise ValueError(f"reset options {sorted(options)} are not supported (none are defined)")
        super().reset(seed=seed)
        if seed is not None:
            self._build(seed)
        elif not self._fresh:
            self._world.reset()
            if self._view is not None:
                self._view.reset()
        self._fresh = False
        self._needs_reset = False
        return self._world.observe(self.local_map)

    def step(self, action):
        """One agent step: ``(obs, reward, terminated=False, truncated, info)``."""
        index = action_index(action)
        if self._needs_reset:
            raise RuntimeError(
                "call reset() before step(): "
                + ("the episode was truncated" if self._world.episode_over else "no episode started yet")
            )
        obs, reward, done, info = self._world.step_observe(index, self.local_map)
        if self._view is not None:
            self._view.step(index)
        self._needs_reset = done
        return obs, reward, False, done, info

    def render(self):
        """The current first-person view at the render size (``render_mode="rgb_array"``)."""
        if self._view is None:
            gymnasium.logger.warn(
                "render() without render_mode: make the env with render_mode='rgb_array'"
            )
            return None
        return self._view.render()

    def top_down_map(self, pixels_per_cell=16):
        """The current level seen from above, north up: walls, themes, apples (found ones
        grey) and the agent with its heading, ``[rows·p, cols·p, 3]`` uint8."""
        return self._world.top_down_map(int(pixels_per_cell))

    def ground_truth(self):
        """The ground-truth part of ``info`` now (without the local map)."""
        return self._world.ground_truth()

    def local_map_now(self):
        """The local map now, ``[S, S]`` float32."""
        return self._world.local_map()

    def maze_text(self):
        """The current level's maze as text (``*`` wall, ``P`` spawn, ``A`` object cell)."""
        return self._world.maze_text()


def make(task="stage1", seed=None, **kwargs):
    """An :class:`ImpalaLMEnv` for ``task`` (a shipped name or a ``.toml`` path).

    ``kwargs`` are the env's own options (``render_mode``, ``local_map``,
    ``render_width``, ``render_height``) and task overrides (``targets=4``,
    ``maze={"height": 9}``, …). The env is returned as is, without the checking wrappers
    ``gymnasium.make`` adds (use ``gymnasium.make("ImpalaLM/Stage1-v0")`` for those).
    """
    return ImpalaLMEnv(task=task, seed=seed, **kwargs)
