"""Stable-Baselines3 PPO (CnnPolicy) on the smoke task, against a random policy.

Trains for a wall-clock budget (default 25 minutes, so that training plus evaluation
stays within half an hour on a small CPU machine), then plays the same evaluation
episodes (same world seeds) with the trained policy and with uniformly random actions,
and prints one JSON object with both mean returns.

    .venv-examples/bin/python crates/py/examples/sb3_ppo.py --minutes 25 --out runs/sb3

SB3 steps its own `DummyVecEnv` of single `impala_lm` envs (its VecEnv API is not
Gymnasium's VectorEnv); `VecTransposeImage` turns the 72 × 96 × 3 uint8 views into
channel-first images for the Nature CNN.
"""

import argparse
import json
import os
import time

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import impala_lm


class WallClock(BaseCallback):
    """Stops training after `seconds` of wall time; logs the episodes SB3's Monitor saw."""

    def __init__(self, seconds):
        super().__init__()
        self.seconds, self.start, self.returns = seconds, None, []

    def _on_training_start(self):
        self.start = time.time()

    def _on_step(self):
        for info in self.locals.get("infos", []):
            if "episode" in info and "r" in info["episode"]:
                self.returns.append(float(info["episode"]["r"]))
        return time.time() - self.start < self.seconds


def evaluate(policy, seeds, task):
    """Mean return over one episode per world seed; `policy(obs) -> action`."""
    returns = []
    for seed in seeds:
        env = impala_lm.make(task)
        obs, _ = env.reset(seed=int(seed))
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
    return returns


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", default="smoke")
    p.add_argument("--minutes", type=float, default=25.0, help="training wall-clock budget")
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--eval-episodes", type=int, default=30)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2, help="torch threads")
    p.add_argument("--out", default="runs/sb3-ppo-smoke")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    os.makedirs(args.out, exist_ok=True)

    # One world seed per env, so the run is reproducible; Monitor (added by
    # make_vec_env) records episode returns.
    venv = make_vec_env(lambda: impala_lm.make(args.task), n_envs=args.envs, seed=args.seed)
    model = PPO(
        "CnnPolicy",
        venv,
        n_steps=128,
        batch_size=256,
        n_epochs=4,
        learning_rate=2.5e-4,
        gamma=0.99,
        gae_lambda=0.95,
        clip_range=0.1,
        ent_coef=0.01,
        vf_coef=0.5,
        seed=args.seed,
        verbose=1,
        device="cpu",
    )
    clock = WallClock(args.minutes * 60)
    t0 = time.time()
    model.learn(total_timesteps=10**9, callback=clock)
    train_seconds = time.time() - t0
    model.save(os.path.join(args.out, "model"))

    # The same evaluation episodes for both policies: world seeds 10 000, 10 001, ...
    seeds = 10_000 + np.arange(args.eval_episodes)
    rng = np.random.default_rng(args.seed)
    t1 = time.time()
    trained = evaluate(lambda o: int(model.predict(o, deterministic=False)[0]), seeds, args.task)
    random = evaluate(lambda o: int(rng.integers(0, 6)), seeds, args.task)
    result = {
        "task": args.task,
        "algorithm": "stable-baselines3 PPO CnnPolicy",
        "envs": args.envs,
        "train_minutes": round(train_seconds / 60, 2),
        "timesteps": int(model.num_timesteps),
        "train_steps_per_s": round(model.num_timesteps / train_seconds, 1),
        "train_episodes": len(clock.returns),
        "last_100_train_episodes_mean_return": float(np.mean(clock.returns[-100:])) if clock.returns else None,
        "eval_episodes": args.eval_episodes,
        "eval_seeds": [int(seeds[0]), int(seeds[-1])],
        "trained_mean_return": float(np.mean(trained)),
        "trained_std_return": float(np.std(trained)),
        "random_mean_return": float(np.mean(random)),
        "random_std_return": float(np.std(random)),
        "eval_seconds": round(time.time() - t1, 1),
    }
    with open(os.path.join(args.out, "result.json"), "w") as f:
        json.dump(result, f, indent=1)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
