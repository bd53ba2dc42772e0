"""Which parts of the network the optimiser actually moves, read off checkpoints.

    python tools/optim_regime.py CKPT [--against EARLIER_CKPT] [--eps 0.1]

TF-style RMSProp steps by lr · g / sqrt(ms + eps). Where the gradient's mean square `ms`
is far below eps the step is plain SGD with rate lr / sqrt(eps), and a part whose gradients
are small barely moves; where ms is far above eps every weight moves by about lr per update
whatever its gradient's size. Per parameter group (the first two parts of a tensor's name:
`encoder.section0`, `core.lstm`, `heads.policy`, …) this prints the median
sqrt(ms), the share of weights in the normalised regime (ms > eps), the median step in
units of lr (sqrt(ms) / sqrt(ms + eps): 1 = normalised, ≪ 1 = SGD regime), the weights' rms
and, with `--against`, how far they moved since the earlier checkpoint (rms of the
difference over the earlier rms; – where that is 0). eps defaults to the run's `hyper.rmsprop_epsilon`
(config.toml beside `checkpoints/`), else 0.1. bf16 weights are read as float32.
"""
import argparse
import tomllib
from collections import defaultdict
from pathlib import Path

import numpy as np
from safetensors import SafetensorError, safe_open

MS_PREFIX = "optimizer.ms."


def load(path):
    """The checkpoint's tensors as float32 numpy arrays (bf16 widened), by name."""
    out = {}
    try:
        with safe_open(str(path), framework="pt") as f:
            for name in f.keys():
                out[name] = f.get_tensor(name).float().numpy()
    except (OSError, SafetensorError) as e:
        raise SystemExit(f"{path}: not a readable safetensors checkpoint ({e})")
    return out


def group_of(name):
    """`encoder.section0.res1.conv0.weight` → `encoder.section0`; `core.lstm.kernel` → `core.lstm`."""
    return ".".join(name.split(".")[:2])


def run_epsilon(ckpt):
    """`hyper.rmsprop_epsilon` of the run the checkpoint belongs to, if its config is there."""
    config = Path(ckpt).resolve().parent.parent / "config.toml"
    if config.exists():
        return tomllib.loads(config.read_text()).get("hyper", {}).get("rmsprop_epsilon")
    return None


def rows(now, before, eps):
    """One row per parameter group: the figures of the module doc."""
    groups = defaultdict(list)
    for name in now:
        if name.startswith(MS_PREFIX):
            groups[group_of(name[len(MS_PREFIX):])].append(name[len(MS_PREFIX):])
    for group in sorted(groups):
        names = groups[group]
        ms = np.concatenate([now[MS_PREFIX + n].ravel() for n in names])
        w = np.concatenate([now[n].ravel() for n in names])
        row = {
            "group": group,
            "params": w.size,
            "sqrt_ms": float(np.median(np.sqrt(ms))),
            "normalised": float(np.mean(ms > eps)),
            "step_over_lr": float(np.median(np.sqrt(ms / (ms + eps)))),
            "weight_rms": float(np.sqrt(np.mean(w**2))),
        }
        if before is not None:
            w0 = np.concatenate([before[n].ravel() for n in names])
            rms0 = np.sqrt(np.mean(w0**2))
            row["moved"] = float(np.sqrt(np.mean((w - w0) ** 2)) / rms0) if rms0 > 0 else None
        yield row


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ckpt")
    parser.add_argument("--against", help="an earlier checkpoint of the same run (same init)")
    parser.add_argument("--eps", type=float, help="RMSProp epsilon (default: the run's, else 0.1)")
    args = parser.parse_args()
    eps = args.eps if args.eps is not None else (run_epsilon(args.ckpt) or 0.1)
    now = load(args.ckpt)
    if not any(n.startswith(MS_PREFIX) for n in now):
        raise SystemExit(f"{args.ckpt}: no optimizer state (optimizer.ms.*) in this checkpoint")
    before = load(args.against) if args.against else None
    if before is not None:
        weights = [n[len(MS_PREFIX):] for n in now if n.startswith(MS_PREFIX)]
        missing = [MS_PREFIX + n for n in weights if before.get(n, np.empty(0)).shape != now[n].shape]
        if missing:
            raise SystemExit(
                f"{args.against}: lacks {len(missing)} of this checkpoint's weights or their shapes (first: "
                f"{missing[0][len(MS_PREFIX):]}); --against needs a checkpoint of the same network"
            )
    head = "| group | params | median sqrt(ms) | share ms > eps | median step / lr | weight rms |"
    print(f"eps = {eps}")
    print(head + (" moved since --against |" if before is not None else ""))
    print("|---" * (6 + (before is not None)) + "|")
    for r in rows(now, before, eps):
        line = (
            f"| {r['group']} | {r['params']} | {r['sqrt_ms']:.3g} | {r['normalised']:.2f} "
            f"| {r['step_over_lr']:.3f} | {r['weight_rms']:.4f} |"
        )
        if before is not None:
            line += f" {r['moved']:.3f} |" if r["moved"] is not None else " – |"
        print(line)


if __name__ == "__main__":
    main()
