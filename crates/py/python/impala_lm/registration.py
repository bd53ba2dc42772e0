"""Gymnasium ids for the shipped tasks, so ``gymnasium.make`` and ``gymnasium.make_vec``
find them; each id has both an ``entry_point`` (the single env) and a
``vector_entry_point`` (our threaded vector env, not Gymnasium's Sync/Async wrappers).

The ids carry no ``max_episode_steps``: the episode's fixed length is the world's own
truncation (``truncated=True`` at the last step), so no ``TimeLimit`` wrapper is needed.
"""

import gymnasium

from impala_lm._lab import Task

#: Gymnasium id → shipped task name (``None``: pass ``task=`` a name or a ``.toml`` path).
ENV_IDS = {f"ImpalaLM/{name.capitalize()}-v0": name for name in Task.names()}
ENV_IDS["ImpalaLM/Custom-v0"] = None


def register_envs():
    """Registers every id of :data:`ENV_IDS` (called on ``import impala_lm``; idempotent)."""
    for env_id, task in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="impala_lm.env:ImpalaLMEnv",
            vector_entry_point="impala_lm.vector:ImpalaLMVectorEnv",
            kwargs={"task": task},
        )
