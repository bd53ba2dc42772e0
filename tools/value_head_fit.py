"""Can the value head, as trained, fit the return from fixed core features?

Reads the dump of `VALUE_PROBE_DUMP=FILE.npz value_probe ...` (features [W, S, H] of the core
LSTM output, discounted returns G [W, S]) and replays the learner's regression offline on the
features held fixed: the baseline term ½·λ_V·Σ(G − V)² over batches of B windows of T steps,
TF-style RMSProp (ms starts at 1, ε inside the root), the learning rate annealed to 0 over the
updates. Worlds 0..W/2 give the batches, the rest score it (explained variance of G).

If the head reaches the ridge regression's explained variance here, the features are fine and
what holds the online head back is that they move (non-stationarity); if not, it is the
regression itself (conditioning, step size, batch correlation).

usage: python tools/value_head_fit.py FILE.npz [UPDATES]
"""

import sys

import numpy as np


def explained_variance(g, v):
    return 1.0 - np.var(g - v) / np.var(g)


def ridge(x, g, x_test, g_test, lam=1e-3):
    x1 = np.hstack([x, np.ones((len(x), 1))])
    gram = x1.T @ x1 + lam * len(x) * np.eye(x1.shape[1])
    w = np.linalg.solve(gram, x1.T @ g)
    return explained_variance(g_test, np.hstack([x_test, np.ones((len(x_test), 1))]) @ w)


class RmsProp:
    """TF 1.x RMSPropOptimizer, momentum 0 (crates/agent/src/rmsprop.rs)."""

    def __init__(self, shapes, decay=0.99, eps=0.1):
        self.ms = [np.ones(s) for s in shapes]
        self.decay, self.eps = decay, eps

    def step(self, params, grads, lr):
        for p, g, ms in zip(params, grads, self.ms):
            ms *= self.decay
            ms += (1 - self.decay) * g * g
            p -= lr * g / np.sqrt(ms + self.eps)


class Adam:
    def __init__(self, shapes, b1=0.9, b2=0.999, eps=1e-8):
        self.m = [np.zeros(s) for s in shapes]
        self.v = [np.zeros(s) for s in shapes]
        self.b1, self.b2, self.eps, self.t = b1, b2, eps, 0

    def step(self, params, grads, lr):
        self.t += 1
        for p, g, m, v in zip(params, grads, self.m, self.v):
            m[:] = self.b1 * m + (1 - self.b1) * g
            v[:] = self.b2 * v + (1 - self.b2) * g * g
            mh, vh = m / (1 - self.b1**self.t), v / (1 - self.b2**self.t)
            p -= lr * mh / (np.sqrt(vh) + self.eps)


def fit(feats, g, test_feats, test_g, updates, rng, lr=0.00048, opt="rmsprop", lockstep=False,
        batch=16, unroll=100, baseline_cost=0.5, mean_loss=False):
    worlds, steps, hidden = feats.shape
    w = np.clip(rng.normal(0, 1 / np.sqrt(hidden), hidden), -2 / np.sqrt(hidden), 2 / np.sqrt(hidden))
    b = np.zeros(1)
    o = RmsProp([w.shape, b.shape]) if opt == "rmsprop" else Adam([w.shape, b.shape])
    curve = []
    for u in range(updates):
        js = rng.integers(0, worlds, batch)
        ts = np.full(batch, rng.integers(0, steps - unroll)) if lockstep else rng.integers(0, steps - unroll, batch)
        x = np.concatenate([feats[j, t:t + unroll] for j, t in zip(js, ts)])  # [B·T, H]
        y = np.concatenate([g[j, t:t + unroll] for j, t in zip(js, ts)])
        resid = x @ w + b - y  # ∂/∂V of ½ Σ (y − V)²
        scale = baseline_cost / (len(y) if mean_loss else 1)
        grads = [scale * x.T @ resid, scale * np.array([resid.sum()])]
        o.step([w, b], grads, lr * (1 - u / updates))
        if (u + 1) % max(1, updates // 8) == 0:
            curve.append((u + 1, explained_variance(test_g, test_feats @ w + b)))
    return curve


def main():
    data = np.load(sys.argv[1])
    updates = int(sys.argv[2]) if len(sys.argv) > 2 else 1563
    f, g = data["features"].astype(np.float64), data["returns"].astype(np.float64)
    worlds, steps, hidden = f.shape
    half = worlds // 2
    tr_f, te_f = f[:half], f[half:].reshape(-1, hidden)
    tr_g, te_g = g[:half], g[half:].reshape(-1)
    flat = tr_f.reshape(-1, hidden)
    sd = flat.std(0)
    eig = np.linalg.eigvalsh(np.cov(flat.T))
    print(f"{worlds} worlds × {steps} steps, {hidden} features; sd G {g.std():.3f}")
    print(f"feature sd: median {np.median(sd):.4f}, max {sd.max():.4f}; |mean| median "
          f"{np.median(np.abs(flat.mean(0))):.4f}; covariance eigenvalues max {eig[-1]:.2e}, "
          f"10th largest {eig[-10]:.2e}, median {np.median(eig):.2e}")
    print(f"core units with sd > 0.01: {(sd > 0.01).sum()} of {hidden}, sd > 0.001: {(sd > 0.001).sum()}")
    if "encoder" in data:
        enc = data["encoder"].reshape(-1, data["encoder"].shape[-1])
        on = (enc > 0).mean(0)
        print(f"encoder ReLU units ever active: {(on > 0).sum()} of {enc.shape[1]}, active on > 1 % of "
              f"frames: {(on > 0.01).sum()}, with sd > 0.01: {(enc.std(0) > 0.01).sum()}")
    print(f"the value head in the checkpoint: EV {explained_variance(te_g, data['values'][half:].reshape(-1)):.3f}")
    print(f"ridge on the features (held-out worlds): EV {ridge(flat, tr_g.reshape(-1), te_f, te_g):.3f}")
    mu = flat.mean(0)
    z = lambda x: (x - mu) / (sd + 1e-6)  # noqa: E731
    ln = lambda x: (x - x.mean(-1, keepdims=True)) / (x.std(-1, keepdims=True) + 1e-5)  # noqa: E731
    variants = [
        ("as trained (RMSProp lr 4.8e-4, sum, random windows)", {}, None),
        ("  same, every window at one episode time (lock-step)", {"lockstep": True}, None),
        ("  lr x10", {"lr": 0.0048}, None),
        ("  lr x100", {"lr": 0.048}, None),
        ("  features standardised per feature", {}, z),
        ("  features layer-normalised per sample", {}, ln),
        ("  Adam lr 4.8e-4, mean loss", {"opt": "adam", "mean_loss": True}, None),
    ]
    for name, kw, tf in variants:
        rng = np.random.default_rng(1)
        a, b = (tr_f, te_f) if tf is None else (tf(tr_f), tf(te_f))
        curve = fit(a, tr_g, b, te_g, updates, rng, **kw)
        print(f"{name}: " + ", ".join(f"{u}: {ev:.3f}" for u, ev in curve))


if __name__ == "__main__":
    main()
