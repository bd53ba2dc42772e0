"""Means of learner.jsonl metrics over windows of updates, one table row per run and window.

    python tools/window_means.py WINDOW RUN_DIR... [--keys k1,k2,...] [--until N]
"""
import argparse
from pathlib import Path

from screen_table import records

DEFAULT = ("frames,losses/yaw,marginal/yaw,losses/map,marginal/map,losses/position,"
           "marginal/position,charts/entropy,charts/live_encoder_units,charts/live_core_units,"
           "perf/policy_lag")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("window", type=int)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--keys", default=DEFAULT)
    ap.add_argument("--until", type=int, default=None, help="only updates below this")
    a = ap.parse_args()
    keys = a.keys.split(",")
    print("| run | updates | " + " | ".join(keys) + " | return (episodes) |")
    print("|---" * (len(keys) + 3) + "|")
    for run in a.runs:
        lines = records(Path(run) / "metrics" / "learner.jsonl", "frames")
        eps = records(Path(run) / "metrics" / "episodes.jsonl", "frames")
        if a.until is not None:
            lines = lines[: a.until]
        for w0 in range(0, len(lines), a.window):
            chunk = lines[w0: w0 + a.window]
            lo = chunk[0]["frames"] - (chunk[1]["frames"] - chunk[0]["frames"] if len(chunk) > 1 else 0)
            hi = chunk[-1]["frames"]
            cells = []
            for k in keys:
                vals = [l[k] for l in chunk if k in l]
                if k == "frames":
                    cells.append(f"{hi:,}")
                else:
                    cells.append(f"{sum(vals) / len(vals):.3f}" if vals else "–")
            rets = [e["return"] for e in eps if lo < e.get("frames", e.get("frame", 0)) <= hi]
            r = f"{sum(rets) / len(rets):.2f} ({len(rets)})" if rets else "–"
            print(f"| {Path(run).name} | {w0}–{w0 + len(chunk) - 1} | " + " | ".join(cells) + f" | {r} |")


if __name__ == "__main__":
    main()
