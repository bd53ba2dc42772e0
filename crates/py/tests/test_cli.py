"""The package shows the same world as the command line: observations equal the PNG
files `impala-lm lab render` writes for the same task, seed and actions (at the
agent's 96 × 72 and at the 384 × 288 of `render_mode="rgb_array"`), and the ground
truth equals what `impala-lm lab replay` prints, step by step and across an episode end."""

import json
import struct
import subprocess
import zlib

import numpy as np
import pytest

import impala_lm


def read_png(path):
    """An 8-bit RGB, non-interlaced PNG (what `lab render` writes) as `[H, W, 3]` uint8."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
    width, height, depth, colour, _, _, interlace = header
    assert (depth, colour, interlace) == (8, 2, 0), "expected 8-bit RGB, not interlaced"
    raw = zlib.decompress(idat)
    stride, bpp = width * 3, 3
    out = np.zeros((height, stride), dtype=np.int32)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(height):
        line = raw[y * (stride + 1) : (y + 1) * (stride + 1)]
        kind, row = line[0], np.frombuffer(line[1:], dtype=np.uint8).astype(np.int32)
        cur = np.zeros(stride, dtype=np.int32)
        for x in range(stride):
            a = cur[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if kind == 0:
                pred = 0
            elif kind == 1:
                pred = a
            elif kind == 2:
                pred = b
            elif kind == 3:
                pred = (a + b) // 2
            else:  # Paeth
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[x] = (row[x] + pred) & 0xFF
        out[y], prev = cur, cur
    return out.astype(np.uint8).reshape(height, width, 3)


CASES = [
    ("stage1", 3, [0, 0, 4, 0, 0, 5, 0, 0, 0, 2, 0, 0]),
    ("test3", 8, [4] * 6 + [0] * 14),
    ("stage4", 2, [5, 5, 0, 0, 0, 3, 1]),
    ("smoke", 1, []),
]


@pytest.mark.parametrize("task,seed,actions", CASES)
def test_observations_equal_lab_render(cli, tmp_path, task, seed, actions):
    env = impala_lm.make(task, render_mode="rgb_array")
    obs, _ = env.reset(seed=seed)
    for a in actions:
        obs, *_ = env.step(a)
    for (width, height), ours in [((96, 72), obs), ((384, 288), env.render())]:
        out = tmp_path / f"{width}"
        command = [cli, "lab", "render", "--task", task, "--seed", str(seed),
                   "--width", str(width), "--height", str(height), "--out", str(out)]
        if actions:
            command += ["--actions", ",".join(map(str, actions))]
        subprocess.run(command, check=True, capture_output=True)
        theirs = read_png(out / f"{task}_view.png")
        assert theirs.shape == ours.shape
        np.testing.assert_array_equal(ours, theirs, err_msg=f"{task} seed {seed} at {width}×{height}")


def test_ground_truth_equals_lab_replay_across_an_episode_end(cli):
    rng = np.random.default_rng(3)
    actions = rng.integers(0, 6, size=340).tolist()  # smoke: 300 steps per episode
    out = subprocess.run(
        [cli, "lab", "replay", "--task", "smoke", "--seed", "6",
         "--actions", ",".join(map(str, actions))],
        check=True, capture_output=True, text=True,
    ).stdout
    lines = [json.loads(line) for line in out.splitlines()]
    assert len(lines) == len(actions)
    env = impala_lm.make("smoke")
    env.reset(seed=6)
    dones = 0
    for k, (a, line) in enumerate(zip(actions, lines)):
        _, reward, _, truncated, info = env.step(a)
        assert (reward, truncated) == (line["reward"], line["done"]), f"step {k + 1}"
        if truncated:
            # The command line's world resets inside the step (IMPALA convention); ours
            # at reset(), to the same next episode.
            dones += 1
            _, info = env.reset()
        x, y, z = info["position"].tolist()
        theirs = (line["x"], line["y"], line["z"], line["yaw"], line["targets_left"], line["level"])
        assert (x, y, z, info["yaw_deg"], info["targets_left"], info["level"]) == pytest.approx(theirs), f"step {k + 1}"
    assert dones == 1
