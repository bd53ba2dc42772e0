"""The screening table of docs/RESULTS.md for runs cut at one frame count.

    python tools/screen_table.py RUN_DIR... [--cut 2e6] [--bin 5e5]

Per run, from its metrics/learner.jsonl and metrics/episodes.jsonl up to `--cut` frames (by
default the longest run's last logged frame, so nothing is cut unless asked):
the updates and frames reached, the mean return of the episodes ending in each `--bin`-frame
bin, the mean of the last 100 episodes, and the means over the last quarter of the updates
of the entropy, I(state; action) (`charts/policy_information`, runs from session 10 on), the
in-training explained variance (median) and each auxiliary loss beside its marginal. Records that a resumed run logged again (frames going back) replace the older
ones, so a run stopped and resumed is read as one.
"""
import argparse
import json
import statistics
from pathlib import Path


def records(path, key):
    """JSON lines of `path`; where `key` goes back, the later lines replace the earlier."""
    out = []
    for line in open(path):
        rec = json.loads(line)
        while out and out[-1][key] > rec[key]:
            out.pop()
        out.append(rec)
    return out


def bin_starts(cut, width):
    """The first frame of each `width`-frame bin up to `cut` (the last bin may be partial)."""
    return range(0, -(-int(cut) // int(width)) * int(width), int(width))


def last_frames(run):
    """The last frame count a run's learner logged (0 if none)."""
    learner = records(Path(run) / "metrics" / "learner.jsonl", "frames")
    return learner[-1]["frames"] if learner else 0


def row(run, cut, width):
    learner = [r for r in records(Path(run) / "metrics" / "learner.jsonl", "frames") if r["frames"] <= cut]
    episodes = [e for e in records(Path(run) / "metrics" / "episodes.jsonl", "frames") if e["frames"] <= cut]
    if not learner:
        return None
    frames = learner[-1]["frames"]
    bins = []
    for lo in bin_starts(cut, width):
        rets = [e["return"] for e in episodes if lo < e["frames"] <= lo + width]
        bins.append(f"{statistics.mean(rets):.2f}" if rets else "–")
    last = [e["return"] for e in episodes[-100:]]
    tail = learner[len(learner) * 3 // 4:]

    def mean(key):
        vals = [r[key] for r in tail if key in r]
        return statistics.mean(vals) if vals else None

    def pair(name):
        loss, marg = mean(f"losses/{name}"), mean(f"marginal/{name}")
        return f"{loss:.2f} ({marg:.2f})" if loss is not None and marg is not None else "–"

    ev = [r["losses/explained_variance"] for r in tail if "losses/explained_variance" in r]
    cells = [
        Path(run).name,
        f"{frames:,}",
        str(len(learner)),
        " / ".join(bins),
        f"{statistics.mean(last):.2f}" if last else "–",
        f"{mean('charts/entropy'):.3f}" if mean("charts/entropy") is not None else "–",
        f"{mean('charts/policy_information'):.3f}" if mean("charts/policy_information") is not None else "–",
        f"{statistics.median(ev):.3f}" if ev else "–",
        pair("yaw"),
        pair("map"),
        pair("position"),
    ]
    return "| " + " | ".join(cells) + " |"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--cut", type=float, help="frames to cut every run at (default: none)")
    ap.add_argument("--bin", type=float, default=5e5, help="frames per return bin")
    a = ap.parse_args()
    if a.cut is None:
        a.cut = max(last_frames(run) for run in a.runs)
    bins = " / ".join(f"{lo / 1e6:g}–{(lo + a.bin) / 1e6:g}" for lo in bin_starts(a.cut, a.bin))
    print(f"| run | frames | updates | return {bins} M | last 100 | entropy (last 25 %) "
          "| I(state; action) (last 25 %) | EV median (last 25 %) | yaw (marginal) | map (marginal) "
          "| position (marginal) |")
    print("|---" * 11 + "|")
    for run in a.runs:
        line = row(run, a.cut, a.bin)
        print(line if line else f"| {Path(run).name} | no updates logged |")


if __name__ == "__main__":
    main()
