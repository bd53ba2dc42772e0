"""The single env: Gymnasium's own checker on every id, spaces, the fixed episode
length as truncation, ground truth in info, rendering, seeding determinism."""

import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import impala_lm
from conftest import REPO, SHORT

SHIPPED = ["stage1", "stage2", "stage3", "stage4", "test1", "test2", "test3", "smoke"]


def test_every_shipped_task_has_an_id_with_both_entry_points():
    assert impala_lm.tasks() == SHIPPED
    for name in SHIPPED:
        spec = gym.spec(f"ImpalaLM/{name.capitalize()}-v0")
        assert spec.kwargs == {"task": name}
        assert spec.entry_point == "impala_lm.env:ImpalaLMEnv"
        assert spec.vector_entry_point == "impala_lm.vector:ImpalaLMVectorEnv"
        assert spec.max_episode_steps is None  # the world truncates itself
    assert gym.spec("ImpalaLM/Custom-v0").kwargs == {"task": None}


@pytest.mark.parametrize("env_id", sorted(impala_lm.ENV_IDS))
def test_gymnasium_check_env_passes(env_id):
    kwargs = {"task": str(REPO / "crates/lab/tasks/test1.toml")} if env_id.endswith("Custom-v0") else {}
    env = gym.make(env_id, render_mode="rgb_array", render_width=64, render_height=48, **kwargs)
    # Gymnasium's checker, including the render check (rgb_array) through the spec.
    check_env(env.unwrapped)
    env.close()


def test_spaces_follow_the_thesis():
    env = impala_lm.make("stage1")
    assert env.observation_space == gym.spaces.Box(0, 255, (72, 96, 3), np.uint8)
    assert env.action_space == gym.spaces.Discrete(6)
    assert impala_lm.ACTIONS == (
        "forward", "backward", "strafe_left", "strafe_right", "look_left", "look_right"
    )
    assert env.metadata["render_fps"] == 15  # 60 engine frames / action repeat 4


def test_actions_are_in_the_labs_order():
    # The lab's own error message lists its action table; ours must agree with it.
    env = impala_lm.make("smoke", seed=0)
    with pytest.raises(ValueError) as e:
        env.unwrapped._world.step(6)
    lab_table = str(e.value).split("actions are ")[1]
    ours = ", ".join(f"{i} {a.replace('_', ' ')}" for i, a in enumerate(impala_lm.ACTIONS))
    assert lab_table == ours
    # And they move the agent as named: forward goes along the heading (east at spawn).
    env.reset()
    x0 = env.ground_truth()["position"][0]
    for _ in range(5):
        _, _, _, _, info = env.step(impala_lm.ACTIONS.index("forward"))
    assert info["position"][0] > x0
    yaw0 = info["yaw_deg"]
    _, _, _, _, info = env.step(impala_lm.ACTIONS.index("look_left"))
    assert info["yaw_deg"] == pytest.approx(yaw0 + 4 * 2.112, abs=0.05)  # Quake quantises angles


def run_episode(env, actions, seed=None):
    obs, info = env.reset(seed=seed)
    frames, rewards, infos = [obs], [], [info]
    for k in range(10_000):
        obs, reward, terminated, truncated, info = env.step(actions[k % len(actions)])
        assert not terminated
        frames.append(obs)
        rewards.append(reward)
        infos.append(info)
        if truncated:
            return frames, rewards, infos
    raise AssertionError("episode never ended")


def test_episode_length_is_the_truncation_and_the_last_view_is_the_episodes_own():
    env = impala_lm.make("smoke", seed=4, **SHORT)
    assert env.task.episode_steps == 30
    frames, rewards, infos = run_episode(env, [0, 0, 4, 0, 5, 3])
    assert len(rewards) == 30
    last = infos[-1]
    assert last["frames_left"] == 0
    assert last["episode"] == {"return": sum(rewards), "levels_cleared": last["episode"]["levels_cleared"], "frames": 120}
    assert last["episode_return"] == sum(rewards)
    # The next episode starts only at reset(): its first view differs from the last one.
    obs, info = env.reset()
    assert info["frames_left"] == 120 and info["level"] == 0
    assert not np.array_equal(obs, frames[-1])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
        for _ in range(40):
            env.step(0)


def test_same_seed_same_episode_and_different_seed_different_episode():
    actions = [0, 0, 4, 0, 0, 5, 2, 0, 3, 1]
    a = run_episode(impala_lm.make("smoke", **SHORT), actions, seed=11)
    b = run_episode(impala_lm.make("smoke", **SHORT), actions, seed=11)
    c = run_episode(impala_lm.make("smoke", **SHORT), actions, seed=12)
    for fa, fb in zip(a[0], b[0]):
        np.testing.assert_array_equal(fa, fb)
    assert a[1] == b[1]
    assert not all(np.array_equal(fa, fc) for fa, fc in zip(a[0], c[0]))
    # A seed given at construction is the one the first reset() uses.
    d = run_episode(impala_lm.make("smoke", seed=11, **SHORT), actions)
    for fa, fd in zip(a[0], d[0]):
        np.testing.assert_array_equal(fa, fd)


def test_reset_without_seed_continues_the_worlds_episodes():
    env = impala_lm.make("smoke", seed=5)
    first, _ = env.reset()
    second, _ = env.reset()
    third, _ = env.reset(seed=5)
    assert not np.array_equal(first, second)
    np.testing.assert_array_equal(first, third)
    again, _ = env.reset()
    np.testing.assert_array_equal(second, again)


def test_info_carries_ground_truth_and_the_local_map_on_request():
    env = impala_lm.make("stage1", seed=2)
    _, info = env.reset()
    assert "local_map" not in info
    assert info["position"].dtype == np.float32 and info["position"].shape == (3,)
    assert info["targets_left"] == 8 and info["level"] == 0 and info["yaw_bin"] == 6
    assert info["frames_left"] == 5400

    env = impala_lm.make("stage1", seed=2, local_map=True)
    _, info = env.reset()
    m = info["local_map"]
    assert m.shape == (20, 20) and m.dtype == np.float32
    assert set(np.unique(m)) <= {0.0, 1.0} and 0 < m.sum() < 400
    # The agent stands on a free cell at the map's centre.
    assert m[9:11, 9:11].max() == 0.0
    _, _, _, _, info = env.step(4)
    assert info["local_map"].shape == (20, 20)


def test_rgb_array_render_is_the_same_world_larger_and_the_top_down_map():
    env = impala_lm.make("stage1", seed=9, render_mode="rgb_array")
    env.reset()
    for a in [0, 0, 4, 4, 0, 0]:
        env.step(a)
    frame = env.render()
    assert frame.shape == (288, 384, 3) and frame.dtype == np.uint8
    # The view world is stepped alongside: a world rendered at 384 × 288 from the
    # start with the same actions gives the same picture.
    big = impala_lm.make("stage1", seed=9, observation={"width": 384, "height": 288})
    big.reset()
    for a in [0, 0, 4, 4, 0, 0]:
        obs, *_ = big.step(a)
    np.testing.assert_array_equal(frame, obs)
    top = env.top_down_map(8)
    assert top.shape == (11 * 8, 11 * 8, 3) and top.dtype == np.uint8
    with pytest.warns(UserWarning, match="render_mode"):
        assert impala_lm.make("smoke").render() is None


def test_task_files_and_overrides():
    path = REPO / "crates/lab/tasks/smoke.toml"
    env = impala_lm.make(str(path), targets=3, maze={"height": 9, "width": 9})
    assert env.task.name == "smoke" and env.task.targets == 3
    _, info = env.reset(seed=0)
    assert info["targets_left"] == 3
    assert len(env.maze_text().splitlines()) == 9
    env = gym.make("ImpalaLM/Custom-v0", task=path)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (72, 96, 3)
    assert impala_lm.load_task("smoke").to_toml() == impala_lm.load_task(str(path)).to_toml()


def test_returned_observations_are_not_reused():
    env = impala_lm.make("smoke", seed=1)
    a, _ = env.reset()
    keep = a.copy()
    for _ in range(5):
        env.step(4)
    np.testing.assert_array_equal(a, keep)



def python_out(code, env):
    """stdout of `code` run by this interpreter in a fresh process with environment `env`."""
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env)
    return out.stdout.split()


def test_import_needs_no_torch_and_points_the_renderer_at_labmazes_assets():
    import labmaze.assets

    code = "import sys, os, impala_lm; print('torch' in sys.modules, os.environ['IMPALA_LM_ASSETS'])"
    env = {k: v for k, v in os.environ.items() if k != "IMPALA_LM_ASSETS"}
    out = python_out(code, env)
    assert out == ["False", os.path.dirname(os.path.abspath(labmaze.assets.__file__))]
    assert os.path.isdir(os.path.join(out[1], "sky_01"))
    # A directory the user set is kept.
    assert python_out(code, {**env, "IMPALA_LM_ASSETS": "/mine"}) == ["False", "/mine"]
