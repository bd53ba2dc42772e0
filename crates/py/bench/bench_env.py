"""Environment steps per second of the Python package, side by side in one run.

Rows: the Rust-only reference (`impala-lm bench lab`'s loop — lab::VecLab, 8 worlds on one
thread, random actions, rendering and local maps — compiled into this same extension),
the single env (raw and through `gymnasium.make`'s wrappers), our vector env at 1, 2, 8
and 32 worlds, and what a user would do without it: Gymnasium's `AsyncVectorEnv` (one
process per world) and `SyncVectorEnv` over our single env. Every row steps with random
actions drawn beforehand, at the task's 96 × 72, resetting where episodes end.

Each row reports wall-clock steps/s and steps per CPU-second: CPU time is the whole
process (getrusage RUSAGE_SELF: every thread, user + system) plus, for AsyncVectorEnv,
its worker processes (utime + stime from /proc/<pid>/stat, read before they exit). On a
shared, busy machine the per-CPU-second figure is the per-core speed; wall clock says
what a user waits.

    .venv/bin/python crates/py/bench/bench_env.py --seconds 5 --json out.json
"""

import argparse
import datetime
import json
import os
import platform
import resource
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np

import impala_lm
from impala_lm import _lab

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def self_cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def child_cpu(pids):
    total = 0.0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime
        except (OSError, IndexError, ValueError):
            pass
    return total


def measure(step, seconds, steps_per_call, pids=()):
    """Calls `step()` for `seconds` after a short warm-up: (steps/s, steps/CPU-s, CPU share)."""
    warm = time.perf_counter()
    while time.perf_counter() - warm < min(0.5, seconds / 5):
        step()
    calls = 0
    cpu0, child0, t0 = self_cpu(), child_cpu(pids), time.perf_counter()
    while True:
        step()
        calls += 1
        wall = time.perf_counter() - t0
        if wall >= seconds:
            break
    cpu = self_cpu() - cpu0 + child_cpu(pids) - child0
    steps = calls * steps_per_call
    return steps / wall, steps / cpu if cpu > 0 else float("nan"), cpu / wall


def single_row(env, seconds, rng):
    actions = rng.integers(0, 6, size=4096)
    env.reset(seed=0)
    k = [0]

    def step():
        a = int(actions[k[0] & 4095])
        k[0] += 1
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()

    return measure(step, seconds, 1)


def vector_row(envs, seconds, rng, pids=()):
    n = envs.num_envs
    actions = rng.integers(0, 6, size=(256, n))
    envs.reset(seed=0)
    k = [0]

    def step():
        envs.step(actions[k[0] & 255])
        k[0] += 1

    return measure(step, seconds, n, pids)


def rust_row(task, seconds):
    cpu0, t0 = self_cpu(), time.perf_counter()
    steps, wall = _lab.bench_vec_lab(task, 8, 1, seconds)
    cpu = self_cpu() - cpu0
    return steps / wall, steps / cpu, cpu / (time.perf_counter() - t0)


def machine():
    model = platform.processor() or "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {len(os.sched_getaffinity(0))} usable cores, Python {platform.python_version()}"


def loadavg():
    return " ".join(open("/proc/loadavg").read().split()[:3])


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", default="stage1")
    p.add_argument("--seconds", type=float, default=5.0, help="measured seconds per row")
    p.add_argument("--worlds", default="1,2,8,32", help="vector env sizes")
    p.add_argument("--async-worlds", default="2,8", help="AsyncVectorEnv sizes")
    p.add_argument("--json", help="also write the rows here")
    args = p.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    started = {"date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
               "load_before": loadavg(), "machine": machine(),
               "command": " ".join([os.path.basename(sys.executable)] + sys.argv)}
    task = impala_lm.load_task(args.task)

    def add(name, worlds, threads, result):
        rate, per_cpu, share = result
        rows.append({"row": name, "worlds": worlds, "threads": threads, "steps_per_s": rate,
                     "steps_per_cpu_s": per_cpu, "cpu_per_wall": share})
        print(f"{name:44s} {worlds:>3} {threads:>3} {rate:>10.0f} {per_cpu:>10.0f} {share:>5.2f}", flush=True)

    print(f"{'':44s} {'N':>3} {'thr':>3} {'steps/s':>10} {'/CPU-s':>10} {'CPU/wall':>5}")
    add("Rust reference (bench lab loop, local maps)", 8, 1, rust_row(task, args.seconds))
    add("single env impala_lm.make", 1, 1, single_row(impala_lm.make(args.task), args.seconds, rng))
    add("single env impala_lm.make, local_map=True", 1, 1,
        single_row(impala_lm.make(args.task, local_map=True), args.seconds, rng))
    add("single env gymnasium.make (wrappers)", 1, 1,
        single_row(gym.make(f"ImpalaLM/{args.task.capitalize()}-v0"), args.seconds, rng))
    for n in [int(x) for x in args.worlds.split(",")]:
        envs = impala_lm.make_vec(args.task, num_envs=n)
        add("our vector env (Rust threads)", n, envs.threads, vector_row(envs, args.seconds, rng))
        envs.close()
    envs = impala_lm.make_vec(args.task, num_envs=8, threads=1)
    add("our vector env, one thread", 8, 1, vector_row(envs, args.seconds, rng))
    envs.close()
    for n in [int(x) for x in args.async_worlds.split(",")]:
        envs = gym.vector.AsyncVectorEnv([lambda: impala_lm.make(args.task) for _ in range(n)])
        pids = [proc.pid for proc in envs.processes]
        add("gymnasium AsyncVectorEnv over our single env", n, n,
            vector_row(envs, args.seconds, rng, pids))
        envs.close()
    envs = gym.vector.SyncVectorEnv([lambda: impala_lm.make(args.task) for _ in range(8)])
    add("gymnasium SyncVectorEnv over our single env", 8, 1, vector_row(envs, args.seconds, rng))
    envs.close()
    started["load_after"] = loadavg()
    print(json.dumps(started))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({**started, "task": args.task, "seconds": args.seconds, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
