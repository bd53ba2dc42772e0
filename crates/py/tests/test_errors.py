"""Every bad input raises the documented Python exception with a message that says
what was wrong; none crashes the interpreter."""

import gymnasium as gym
import numpy as np
import pytest

import impala_lm
from conftest import REPO


def test_unknown_task_lists_the_tasks():
    for make in (impala_lm.make, impala_lm.make_vec):
        with pytest.raises(ValueError) as e:
            make("stage9")
        message = str(e.value)
        assert "stage9" in message
        for name in impala_lm.tasks():
            assert name in message
    with pytest.raises(ValueError, match="known tasks"):
        gym.make("ImpalaLM/Stage1-v0", task="stage9")


def test_task_files_and_types():
    with pytest.raises(FileNotFoundError, match="missing.toml"):
        impala_lm.make("/nonexistent/missing.toml")
    with pytest.raises(ValueError, match="TOML"):
        impala_lm.make(str(REPO / "Cargo.toml"))
    with pytest.raises(TypeError, match="task must be"):
        impala_lm.make(42)
    with pytest.raises(ValueError, match="needs task="):
        gym.make("ImpalaLM/Custom-v0")


def test_bad_overrides():
    with pytest.raises(ValueError, match=r"targets = 0: must be in 1..=64"):
        impala_lm.make("smoke", targets=0)
    with pytest.raises(ValueError, match=r"maze.height = 8: must be in 5..=101 and odd"):
        impala_lm.make("smoke", maze={"height": 8})
    with pytest.raises(ValueError, match="unknown field `bogus`"):
        impala_lm.make("smoke", bogus=1)
    with pytest.raises(ValueError, match="invalid type"):
        impala_lm.make("smoke", targets="many")
    with pytest.raises(TypeError, match="plain numbers"):
        impala_lm.make("smoke", targets=object())
    with pytest.raises(ValueError, match="observation.width"):
        impala_lm.make("smoke", render_mode="rgb_array", render_width=4)
    with pytest.raises(ValueError, match="render_mode"):
        impala_lm.make("smoke", render_mode="human")


@pytest.mark.parametrize("action", [-1, 6, 2**40, np.int64(7)])
def test_action_out_of_range_is_a_value_error(action):
    env = impala_lm.make("smoke", seed=0)
    env.reset()
    with pytest.raises(ValueError, match="out of range: actions are 0 forward, 1 backward"):
        env.step(action)


@pytest.mark.parametrize("action", [1.0, "0", None, True, np.array([1, 2]), np.float32(1)])
def test_action_of_the_wrong_type_is_a_type_error(action):
    env = impala_lm.make("smoke", seed=0)
    env.reset()
    with pytest.raises(TypeError, match="action must be an integer"):
        env.step(action)


def test_integer_scalars_of_any_kind_are_accepted():
    env = impala_lm.make("smoke", seed=0)
    env.reset()
    for a in (0, np.int8(1), np.uint64(2), np.array(3), env.action_space.sample()):
        env.step(a)


def test_step_out_of_order():
    env = impala_lm.make("smoke", seed=0, episode_seconds=1)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset()
    for _ in range(15):
        env.step(0)
    with pytest.raises(RuntimeError, match="truncated"):
        env.step(0)


@pytest.mark.parametrize("seed", [-1, 2**64])
def test_seed_out_of_range(seed):
    env = impala_lm.make("smoke")
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=seed)
    with pytest.raises(ValueError, match="seed"):
        impala_lm.make_vec("smoke", num_envs=2).reset(seed=seed)


def test_seed_of_the_wrong_type():
    with pytest.raises(TypeError, match="seed must be an integer"):
        impala_lm.make("smoke", seed=1.5)
    with pytest.raises(TypeError, match="seed must be an integer"):
        impala_lm.make("smoke").reset(seed="1")
    with pytest.raises(ValueError, match="reset options"):
        impala_lm.make("smoke").reset(options={"level": 3})


def test_vector_actions_wrong_shape_dtype_or_range():
    envs = impala_lm.make_vec("smoke", num_envs=3, seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        envs.step(np.zeros(3, dtype=np.int64))
    envs.reset()
    with pytest.raises(ValueError, match=r"shape \(3,\), got \(2,\)"):
        envs.step(np.zeros(2, dtype=np.int64))
    with pytest.raises(ValueError, match=r"shape \(3,\), got \(3, 1\)"):
        envs.step(np.zeros((3, 1), dtype=np.int64))
    with pytest.raises(TypeError, match="dtype float64"):
        envs.step(np.zeros(3))
    with pytest.raises(TypeError, match="dtype"):
        envs.step(["a", "b", "c"])
    with pytest.raises(ValueError, match=r"actions\[1\]: action 6 does not exist"):
        envs.step(np.array([0, 6, 0]))
    with pytest.raises(ValueError, match=r"actions\[2\]: action -1 does not exist"):
        envs.step([0, 0, -1])
    with pytest.raises(ValueError, match="out of range"):
        envs.step(np.array([0, 0, 2**63], dtype=np.uint64))
    # No world moved on a rejected step: the env still matches a fresh copy.
    fresh = impala_lm.make_vec("smoke", num_envs=3, seed=0)
    fresh.reset()
    np.testing.assert_array_equal(envs.step([1, 2, 3])[0], fresh.step([1, 2, 3])[0])
    envs.close()
    with pytest.raises(RuntimeError, match="closed"):
        envs.step([0, 0, 0])


def test_vector_construction_and_reset_errors():
    with pytest.raises(ValueError, match="num_envs = 0"):
        impala_lm.make_vec("smoke", num_envs=0)
    with pytest.raises(TypeError, match="num_envs"):
        impala_lm.make_vec("smoke", num_envs=2.0)
    with pytest.raises(ValueError, match="threads"):
        impala_lm.make_vec("smoke", num_envs=2, threads=0)
    with pytest.raises(ValueError, match="render_mode"):
        impala_lm.make_vec("smoke", num_envs=2, render_mode="rgb_array")
    envs = impala_lm.make_vec("smoke", num_envs=2)
    with pytest.raises(ValueError, match="3 seeds for 2 worlds"):
        envs.reset(seed=[1, 2, 3])
    with pytest.raises(TypeError, match="numpy bool array"):
        envs.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ValueError, match="at least one"):
        envs.reset(options={"reset_mask": np.array([False, False])})
    with pytest.raises(ValueError, match="shape"):
        envs.reset(options={"reset_mask": np.array([True])})
    with pytest.raises(ValueError, match="pixels_per_cell"):
        impala_lm.make("smoke").top_down_map(1)


def test_a_task_too_tight_for_its_apples_is_a_value_error():
    with pytest.raises(ValueError, match="fewer than 30 `A` cells"):
        impala_lm.make("smoke", targets=30, maze_retries=3)
