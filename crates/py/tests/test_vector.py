"""The vector env: it is what `make_vec` returns, it equals Gymnasium's SyncVectorEnv
over N single envs with the same seeds (observations, rewards, flags and infos, across
autoresets and masked resets), and it follows Gymnasium 1.x NEXT_STEP autoreset."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import impala_lm
from conftest import SHORT


def assert_same(a, b, path="info"):
    """Recursive exact equality of (nested dicts of) numpy arrays, dtypes included."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), f"{path}: {sorted(a)} != {sorted(b)}"
        for key in a:
            assert_same(a[key], b[key], f"{path}[{key!r}]")
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype, f"{path}: dtype {a.dtype} != {b.dtype}"
        np.testing.assert_array_equal(a, b, err_msg=path)


def test_make_vec_returns_our_vector_env():
    envs = gym.make_vec("ImpalaLM/Stage1-v0", num_envs=8, vectorization_mode="vector_entry_point")
    assert isinstance(envs, impala_lm.ImpalaLMVectorEnv)
    assert envs.num_envs == 8 and envs.task.name == "stage1"
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.single_observation_space == gym.spaces.Box(0, 255, (72, 96, 3), np.uint8)
    assert envs.action_space == gym.spaces.MultiDiscrete([6] * 8)
    obs, info = envs.reset(seed=0)
    assert obs.shape == (8, 72, 96, 3) and obs.dtype == np.uint8 and obs.flags["C_CONTIGUOUS"]
    assert obs in envs.observation_space
    # The default (no vectorization_mode) also picks the vector entry point.
    assert isinstance(gym.make_vec("ImpalaLM/Smoke-v0", num_envs=2), impala_lm.ImpalaLMVectorEnv)
    envs.close()


@pytest.mark.parametrize("threads", [1, 3])
def test_vector_env_equals_sync_vector_env_of_single_envs(threads):
    n = 5
    ours = impala_lm.make_vec("smoke", num_envs=n, threads=threads, local_map=True, **SHORT)
    sync = gym.vector.SyncVectorEnv(
        [lambda: impala_lm.make("smoke", local_map=True, **SHORT) for _ in range(n)]
    )
    rng = np.random.default_rng(0)
    a, b = ours.reset(seed=100), sync.reset(seed=100)
    assert_same(a[0], b[0], "obs")
    assert_same(a[1], b[1])
    ends = 0
    for t in range(100):  # 30-step episodes: three autoresets per world
        if t == 10:  # desynchronise: worlds 1 and 3 restart with new seeds, 2 continues
            mask = np.array([False, True, True, True, False])
            options = {"reset_mask": mask}
            seeds = [None, 7, None, 8, None]
            a = ours.reset(seed=seeds, options=dict(options))
            b = sync.reset(seed=seeds, options=dict(options))
            np.testing.assert_array_equal(a[0][mask], b[0][mask])
        actions = rng.integers(0, 6, size=n)
        a, b = ours.step(actions), sync.step(actions)
        for name, x, y in zip(["obs", "rewards", "terminations", "truncations"], a[:4], b[:4]):
            assert_same(x, y, f"step {t} {name}")
        assert_same(a[4], b[4], f"step {t} info")
        ends += int(a[3].sum())
    # 31 steps per episode with its autoreset step: worlds 0 and 4 end at steps 29, 60
    # and 91; worlds 1-3, restarted at step 10, at 40 and 71.
    assert ends == 2 * 3 + 3 * 2


def test_next_step_autoreset():
    envs = impala_lm.make_vec("smoke", num_envs=2, seed=3, **SHORT)
    single = impala_lm.make("smoke", seed=3, **SHORT)
    obs, _ = envs.reset()
    single_obs, _ = single.reset()
    np.testing.assert_array_equal(obs[0], single_obs)
    for k in range(30):
        obs, rewards, term, trunc, info = envs.step(np.array([0, 4]))
        single_obs, _, _, single_trunc, single_info = single.step(0)
        assert not term.any()
        assert trunc.tolist() == [k == 29, k == 29]
    # The ending step returns the episode's own last view and its summary.
    np.testing.assert_array_equal(obs[0], single_obs)
    assert info["_episode"].tolist() == [True, True]
    assert info["episode"]["return"][0] == single_info["episode"]["return"]
    assert info["frames_left"].tolist() == [0, 0]
    # The next step resets instead: action ignored, reward 0, flags False, first view.
    reset_obs, _ = single.reset()
    for actions in (np.array([0, 0]), np.array([5, 3])):
        other = impala_lm.make_vec("smoke", num_envs=2, seed=3, **SHORT)
        other.reset()
        for _ in range(30):
            other.step(np.array([0, 4]))
        obs, rewards, term, trunc, info = other.step(actions)
        np.testing.assert_array_equal(obs[0], reset_obs)
        assert rewards.tolist() == [0.0, 0.0] and not term.any() and not trunc.any()
        assert "episode" not in info and info["frames_left"].tolist() == [120, 120]
        kept = obs
    obs, *_ = envs.step(np.array([5, 3]))
    np.testing.assert_array_equal(obs, kept)


def test_threads_do_not_change_the_worlds():
    runs = []
    for threads in (1, 2):
        envs = impala_lm.make_vec("stage1", num_envs=4, threads=threads)
        assert envs.threads == threads
        obs, _ = envs.reset(seed=21)
        out = [obs]
        rng = np.random.default_rng(5)
        for _ in range(20):
            out.append(envs.step(rng.integers(0, 6, size=4))[0])
        runs.append(np.stack(out))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_step_results_are_fresh_arrays():
    envs = impala_lm.make_vec("smoke", num_envs=3, seed=1)
    first, _ = envs.reset()
    keep = first.copy()
    second, *_ = envs.step(np.array([4, 4, 4]))
    assert not np.shares_memory(first, second)
    np.testing.assert_array_equal(first, keep)


def test_seeds_follow_sync_vector_env_conventions():
    envs = impala_lm.make_vec("smoke", num_envs=3)
    envs.reset(seed=40)
    assert envs.world_seeds == [40, 41, 42]
    envs.reset(seed=[1, None, 3])
    assert envs.world_seeds == [1, 41, 3]
    # A seed at construction is the one the first reset() uses.
    a, _ = impala_lm.make_vec("smoke", num_envs=3, seed=40).reset()
    b, _ = impala_lm.make_vec("smoke", num_envs=3).reset(seed=40)
    np.testing.assert_array_equal(a, b)
