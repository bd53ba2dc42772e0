"""DeepMind Lab's ``explore_object_locations``, re-created in Rust, as Gymnasium environments.

An agent in a random 3-D maze must find every apple, from a 96 × 72 RGB first-person view.
The world (labmaze-identical mazes, Quake III movement physics, a first-person renderer,
apples, levels and fixed-length episodes) runs in Rust at tens of thousands of frames per
second per core; this package is the bridge to Python's RL libraries.

* :func:`make` — one :class:`ImpalaLMEnv` (a ``gymnasium.Env``) for a shipped task
  (``stage1``..``stage4``, ``test1``..``test3``, ``smoke``) or a ``.toml`` task file,
  with task fields overridden by keyword.
* :func:`make_vec` — one :class:`ImpalaLMVectorEnv` (a ``gymnasium.vector.VectorEnv``):
  N worlds stepped in Rust threads with the GIL released, observations written straight
  into one ``[N, 72, 96, 3]`` numpy array, Gymnasium 1.x ``NEXT_STEP`` autoreset.
* Gymnasium ids ``ImpalaLM/Stage1-v0`` … ``ImpalaLM/Test3-v0``, ``ImpalaLM/Smoke-v0`` and
  ``ImpalaLM/Custom-v0`` (``task=`` a ``.toml`` path), registered on import, each with a
  ``vector_entry_point``::

      import gymnasium as gym
      import impala_lm  # registers the ids

      env = gym.make("ImpalaLM/Stage1-v0")
      envs = gym.make_vec("ImpalaLM/Stage1-v0", num_envs=8,
                          vectorization_mode="vector_entry_point")

Importing needs numpy and gymnasium only (no torch). The renderer finds labmaze's texture
assets through ``IMPALA_LM_ASSETS``, which is set here, before any world is built, to
labmaze's ``assets`` folder where labmaze is installed and the variable is not set already.
"""

import os


def _labmaze_assets():
    """The folder of labmaze's packaged assets, or None where labmaze is not installed."""
    try:
        import labmaze.assets
    except ImportError:
        return None
    return os.path.dirname(os.path.abspath(labmaze.assets.__file__))


_assets = _labmaze_assets()
if _assets is not None:
    os.environ.setdefault("IMPALA_LM_ASSETS", _assets)

from impala_lm._lab import NUM_ACTIONS, Task  # noqa: E402
from impala_lm.env import ACTIONS, ImpalaLMEnv, load_task, make, tasks  # noqa: E402
from impala_lm.vector import ImpalaLMVectorEnv, make_vec  # noqa: E402
from impala_lm.registration import ENV_IDS, register_envs  # noqa: E402

register_envs()

__all__ = [
    "ACTIONS",
    "ENV_IDS",
    "ImpalaLMEnv",
    "ImpalaLMVectorEnv",
    "NUM_ACTIONS",
    "Task",
    "load_task",
    "make",
    "make_vec",
    "register_envs",
    "tasks",
]
