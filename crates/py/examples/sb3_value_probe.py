"""The `value_probe` protocol for a Stable-Baselines3 PPO model: how well its critic predicts
the return on fresh worlds.

    python crates/py/examples/sb3_value_probe.py runs/sb3-ppo-stage1/model.zip [--task stage1]
        [--worlds 16] [--seed 12345]

Plays one whole episode in each of WORLDS worlds (world seeds SEED, SEED + 1, ...) with the
model's sampled policy and compares its value V(x_t) with the discounted return actually
received, G_t = sum_k gamma^k r_{t+k} (rewards clipped to [-1, 1], cut at the episode end), as
`cargo run -p eval --release --example value_probe` does for our checkpoints. SB3's own
`train/explained_variance` scores V against GAE(lambda) returns of the rollout just collected,
which contain V's own bootstrap and come from mazes the critic has already seen in earlier
rollouts of the same episode; this scores it on whole episodes of new mazes.
"""

import argparse
import json

import numpy as np
import torch
from stable_baselines3 import PPO

import impala_lm


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--task", default="stage1")
    ap.add_argument("--worlds", type=int, default=16)
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--gamma", type=float, default=0.99)
    a = ap.parse_args()
    torch.set_num_threads(1)
    model = PPO.load(a.model, device="cpu")
    values, returns, episode_returns = [], [], []
    for j in range(a.worlds):
        env = impala_lm.make(a.task)
        obs, _ = env.reset(seed=a.seed + j)
        vs, rs, done = [], [], False
        while not done:
            chw, _ = model.policy.obs_to_tensor(obs.transpose(2, 0, 1))  # the model's [3, H, W]
            with torch.no_grad():
                vs.append(float(model.policy.predict_values(chw)[0, 0]))
            action, _ = model.predict(obs, deterministic=False)
            obs, r, terminated, truncated, _ = env.step(int(action))
            rs.append(float(np.clip(r, -1.0, 1.0)))
            done = terminated or truncated
        g, gs = 0.0, np.zeros(len(rs))
        for t in reversed(range(len(rs))):
            g = rs[t] + a.gamma * g
            gs[t] = g
        values.append(np.array(vs))
        returns.append(gs)
        episode_returns.append(sum(rs))
    v, g = np.concatenate(values), np.concatenate(returns)
    print(json.dumps({
        "worlds": a.worlds,
        "steps": int(len(v)),
        "mean_episode_return": float(np.mean(episode_returns)),
        "mean_V": float(v.mean()),
        "mean_G": float(g.mean()),
        "sd_V": float(v.std()),
        "sd_G": float(g.std()),
        "explained_variance": float(1 - np.var(g - v) / np.var(g)),
        "corr_V_G": float(np.corrcoef(v, g)[0, 1]),
    }, indent=1))


if __name__ == "__main__":
    main()
