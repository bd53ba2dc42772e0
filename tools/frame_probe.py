"""What one frame tells: train a plain CNN (Adam, supervised) to read the yaw bin from single
first-person frames dumped by `cargo run -p lab --release --example dump_frames`.

If a plain CNN reads the heading from one frame, the cue is in the frames and a head that does
not learn it has an optimisation problem; if it cannot, the cue is not there (or needs memory).

    .venv/bin/python tools/frame_probe.py /tmp/frames [--steps 1500]

Prints the held-out yaw cross-entropy against the marginal (the constant guess), and accuracy.
"""
import argparse
import csv
import math
import os

import numpy as np
import torch
import torch.nn as nn


def load(folder):
    with open(os.path.join(folder, "truth.csv")) as f:
        rows = list(csv.DictReader(f))
    yaw = np.array([int(r["yaw_bin"]) for r in rows])
    world = np.array([int(r["world"]) for r in rows])
    frames = np.fromfile(os.path.join(folder, "frames.u8"), dtype=np.uint8)
    frames = frames.reshape(len(rows), 72, 96, 3)
    return frames, yaw, world


def net():
    return nn.Sequential(
        nn.Conv2d(3, 16, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
        nn.Conv2d(16, 32, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
        nn.Conv2d(32, 32, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
        nn.Flatten(), nn.Linear(32 * 9 * 12, 256), nn.ReLU(), nn.Linear(256, 12),
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("folder")
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    torch.manual_seed(a.seed)
    torch.set_num_threads(1)
    frames, yaw, world = load(a.folder)
    test = world % 4 == 0  # held-out worlds (other mazes), not just other frames
    x = torch.from_numpy(frames).permute(0, 3, 1, 2).float() / 255.0
    y = torch.from_numpy(yaw)
    xtr, ytr, xte, yte = x[~test], y[~test], x[test], y[test]
    p = torch.bincount(ytr, minlength=12).double() / len(ytr)
    marginal = -(p[p > 0] * p[p > 0].log()).sum().item()
    m = net()
    opt = torch.optim.Adam(m.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(a.seed)
    for step in range(1, a.steps + 1):
        idx = torch.randint(len(xtr), (a.batch,), generator=gen)
        loss = nn.functional.cross_entropy(m(xtr[idx]), ytr[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % 250 == 0 or step == a.steps:
            with torch.no_grad():
                logits = torch.cat([m(xte[i:i + 512]) for i in range(0, len(xte), 512)])
                ce = nn.functional.cross_entropy(logits, yte).item()
                acc = (logits.argmax(1) == yte).float().mean().item()
            print(f"step {step:5d}  train CE {loss.item():.3f}  held-out CE {ce:.3f}  "
                  f"acc {acc:.3f}  (marginal {marginal:.3f}, chance acc {1 / 12:.3f})", flush=True)


if __name__ == "__main__":
    main()
