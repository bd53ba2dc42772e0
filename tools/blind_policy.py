"""Return of a blind policy: actions drawn from one fixed distribution whatever the agent sees.

A trained policy whose action distribution does not depend on its input (policy_probe:
I(state; action) ≈ 0) is such a policy; this gives its return directly, without the network.

    .venv/bin/python tools/blind_policy.py --task stage1 --episodes 100 \
        --probs 0.004,0.680,0.059,0.008,0.234,0.015
(probabilities in the thesis's action order: forward, backward, strafe left, strafe right,
turn left, turn right; normalised.)
"""
import argparse

import numpy as np

import impala_lm


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="stage1")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--probs", required=True, help="six comma-separated weights")
    a = p.parse_args()
    probs = np.array([float(x) for x in a.probs.split(",")])
    if probs.shape != (6,) or (probs < 0).any() or probs.sum() <= 0:
        p.error("--probs needs six non-negative weights, not all zero")
    probs /= probs.sum()
    rng = np.random.default_rng(a.seed)
    returns = []
    for e in range(a.episodes):
        env = impala_lm.make(a.task, seed=a.seed + e)
        env.reset(seed=a.seed + e)
        total, done = 0.0, False
        while not done:
            _, r, term, trunc, _ = env.step(int(rng.choice(6, p=probs)))
            total += r
            done = term or trunc
        returns.append(total)
    r = np.array(returns)
    print(f"{a.task}, {a.episodes} episodes, probs {np.round(probs, 3).tolist()}: "
          f"mean return {r.mean():.2f} (sd {r.std(ddof=1):.2f}, standard error {r.std(ddof=1) / np.sqrt(len(r)):.2f})")


if __name__ == "__main__":
    main()
