"""Reference for the `head_fit` example: how well a plain feed-forward network regresses the
Monte Carlo return, or classifies the yaw bin, the recording policy's action (`action`:
behaviour cloning) or whether an apple is ahead, elsewhere in view or not in view (`apple`),
on the same recorded frames.

    DUMP=F.npz POLICY=frontier:0.2 WORLDS=28 target/release/examples/head_fit adam:0.00025 0
    .venv/bin/python tools/head_fit_ref.py F.npz --net nature|impala
        [--target value|yaw|action|apple] [--steps 800] [--lr 2.5e-4] [--window 20]

`nature` is Stable-Baselines3's `CnnPolicy` feature extractor (Nature CNN, orthogonal
initialisation), the critic that learned in docs/RESULTS.md's PPO run; `impala` is our Appendix-A
encoder (three residual sections, 1/sqrt(fan-in) truncated-normal initialisation) with the value
head straight on it, no LSTM. Minibatches of 160 random frames of the first worlds − 4 worlds (or, with --window T,
160/T runs of T consecutive steps, as the learner's batches),
Adam on the mean squared error (value) or cross-entropy (the classes); every 100 steps the explained
variance (value) or accuracy and cross-entropy (the classes) on 2 training and the 4 held-out
worlds, the held-out accuracy on frames with an apple ahead / elsewhere in view / none (the
classes), and the fraction of the feature units that vary on the held-out frames.
"""

import argparse
import time

import numpy as np
import torch
from torch import nn


def trunc_normal_(w, fan_in):
    nn.init.trunc_normal_(w, std=fan_in**-0.5, a=-2 * fan_in**-0.5, b=2 * fan_in**-0.5)


class Nature(nn.Module):
    def __init__(self, h, w, out=12):
        super().__init__()
        self.cnn = nn.Sequential(
            nn.Conv2d(3, 32, 8, 4), nn.ReLU(), nn.Conv2d(32, 64, 4, 2), nn.ReLU(),
            nn.Conv2d(64, 64, 3, 1), nn.ReLU(), nn.Flatten())
        n = self.cnn(torch.zeros(1, 3, h, w)).shape[1]
        self.linear = nn.Linear(n, 512)
        self.value = nn.Linear(512, out)
        for m in self.modules():
            if isinstance(m, (nn.Conv2d, nn.Linear)):
                nn.init.orthogonal_(m.weight, gain=np.sqrt(2))
                nn.init.zeros_(m.bias)
        nn.init.orthogonal_(self.value.weight, gain=1.0)

    def features(self, x):
        return torch.relu(self.linear(self.cnn(x)))


class Impala(nn.Module):
    def __init__(self, h, w, out=12, channels=(16, 32, 32), blocks=2):
        super().__init__()
        self.sections = nn.ModuleList()
        c_in = 3
        for c in channels:
            convs = nn.ModuleList([nn.Conv2d(c_in, c, 3, padding=1)] +
                                  [nn.Conv2d(c, c, 3, padding=1) for _ in range(2 * blocks)])
            self.sections.append(convs)
            c_in = c
        n = self.trunk(torch.zeros(1, 3, h, w)).shape[1]
        self.linear = nn.Linear(n, 256)
        self.value = nn.Linear(256, out)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                trunc_normal_(m.weight, m.in_channels * 9)
                nn.init.zeros_(m.bias)
            elif isinstance(m, nn.Linear):
                trunc_normal_(m.weight, m.in_features)
                nn.init.zeros_(m.bias)

    def trunk(self, x):
        for convs in self.sections:
            x = nn.functional.max_pool2d(convs[0](x), 3, 2, 1)
            for i in range(1, len(convs), 2):
                x = x + convs[i + 1](torch.relu(convs[i](torch.relu(x))))
        return torch.relu(x).flatten(1)

    def features(self, x):
        return torch.relu(self.linear(self.trunk(x)))


class TfLstm(nn.Module):
    """Our `LstmCell` (TF's LSTMBlockCell): one kernel on [x, h], gate order i, j, f, o,
    forget bias 1, glorot-uniform kernel, zero bias."""

    def __init__(self, n_in, hidden):
        super().__init__()
        self.kernel = nn.Parameter(torch.empty(n_in + hidden, 4 * hidden))
        nn.init.xavier_uniform_(self.kernel.T)  # same limit: sqrt(6 / (fan_in + fan_out))
        self.bias = nn.Parameter(torch.zeros(4 * hidden))
        self.hidden = hidden

    def forward(self, x, state):  # x [T, B, in], state (h, c) [B, H]
        h, c = state
        outs = []
        for xt in x:
            i, j, f, o = (torch.cat([xt, h], -1) @ self.kernel + self.bias).chunk(4, -1)
            c = c * torch.sigmoid(f + 1.0) + torch.sigmoid(i) * torch.tanh(j)
            h = torch.tanh(c) * torch.sigmoid(o)
            outs.append(h)
        return torch.stack(outs), (h, c)


class Recurrent(nn.Module):
    """Our encoder, then an LSTM of `hidden` units, then the head (the pose/core path)."""

    def __init__(self, h, w, hidden, out=12):
        super().__init__()
        self.encoder = Impala(h, w)
        self.lstm = TfLstm(256, hidden)
        self.value = nn.Linear(hidden, out)
        trunc_normal_(self.value.weight, hidden)
        nn.init.zeros_(self.value.bias)

    def features(self, x, runs=1, state=None):  # x [T·runs, 3, H, W], time-major
        e = self.encoder.features(x).view(-1, runs, 256)
        if state is None:
            state = (e.new_zeros(runs, self.lstm.hidden),) * 2
        out, self.last_state = self.lstm(e, state)
        return out.reshape(-1, self.lstm.hidden)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("npz")
    ap.add_argument("--net", choices=["nature", "impala", "impala-lstm"], default="nature")
    ap.add_argument("--hidden", type=int, default=128, help="LSTM units of impala-lstm")
    ap.add_argument("--target", choices=["value", "yaw", "action", "apple"], default="value")
    ap.add_argument("--steps", type=int, default=800)
    ap.add_argument("--lr", type=float, default=2.5e-4)
    ap.add_argument("--batch", type=int, default=160)
    ap.add_argument("--every", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--window", type=int, default=1,
                    help="frames per minibatch come as batch/window runs of window consecutive "
                         "steps of one world (the learner's B x T), not independent frames")
    a = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    data = np.load(a.npz)
    obs, returns = data["obs"], data["returns"]  # [S, W, H, W, 3] u8, [S, W]
    key, classes = {"yaw": ("yaw_bins", 12), "action": ("expert", 6),
                    "apple": ("view_class", 3)}.get(a.target, (None, 1))
    if key is not None and key not in data:
        raise SystemExit(f"{a.npz} has no {key!r}: dump it again with this head_fit build")
    bins = data[key] if key else None  # [S, W] i64
    view = data["view_class"] if "view_class" in data else None  # [S, W]: 0 ahead, 1 else, 2 none
    steps, worlds, h, w, _ = obs.shape
    recurrent = a.net == "impala-lstm"
    net = (Recurrent(h, w, a.hidden, classes) if recurrent
           else (Nature if a.net == "nature" else Impala)(h, w, classes))
    opt = torch.optim.Adam(net.parameters(), lr=a.lr)

    def frames(t, j):
        x = torch.from_numpy(obs[t, j]).float() / 255.0  # [N, H, W, 3]
        return x.permute(0, 3, 1, 2)

    def evaluate(ids):
        vs, feats = [], []
        with torch.no_grad():
            for j in ids:
                state = None
                for t0 in range(0, steps, 270):
                    t = np.arange(t0, min(t0 + 270, steps))
                    if recurrent:
                        f = net.features(frames(t, np.full_like(t, j)), 1, state)
                        state = net.last_state
                    else:
                        f = net.features(frames(t, np.full_like(t, j)))
                    vs.append(net.value(f))
                    feats.append(f)
        out = torch.cat(vs)
        f = torch.cat(feats)
        live = (f.std(0) > 0.01).float().mean().item()
        if bins is not None:
            y = torch.from_numpy(bins[:, ids].T.reshape(-1))
            ce = nn.functional.cross_entropy(out, y).item()
            hit = (out.argmax(-1) == y).float()
            by_view = ([hit[torch.from_numpy(view[:, ids].T.reshape(-1) == c)].mean().item()
                        for c in range(3)] if view is not None else [])
            return hit.mean().item(), ce, live, by_view
        v, g = out[:, 0].numpy(), returns[:, ids].T.reshape(-1)
        return 1 - np.var(g - v) / np.var(g), v.std(), live, []

    train_worlds = worlds - 4
    if bins is not None:  # what the most frequent training class scores on held-out frames
        guess = np.bincount(bins[:, :train_worlds].ravel(), minlength=classes).argmax()
        held = bins[:, train_worlds:]
        line = f"constant guess (class {guess}): held-out {np.mean(held == guess):.3f}"
        if view is not None:
            v = view[:, train_worlds:]
            line += "  ahead / elsewhere / none " + " / ".join(
                f"{np.mean(held[v == c] == guess):.3f}" for c in range(3))
            line += "  (share of frames " + " / ".join(
                f"{np.mean(v == c):.3f}" for c in range(3)) + ")"
        print(line, flush=True)
    clock = time.time()
    for step in range(a.steps + 1):
        if step % a.every == 0:
            ev_tr, sd_tr, _, _ = evaluate(list(range(2)))
            ev_te, sd_te, live, by_view = evaluate(list(range(train_worlds, worlds)))
            fit, spread = ("accuracy", "CE") if bins is not None else ("EV", "sd V")
            split = ("  ahead / elsewhere / none " + " / ".join(f"{x:.3f}" for x in by_view)
                     if by_view else "")
            print(f"step {step:5}  {fit} train {ev_tr:6.3f} ({spread} {sd_tr:.3f})  held-out "
                  f"{ev_te:6.3f} ({spread} {sd_te:.3f}){split}  live features {live:.2f}  "
                  f"{time.time() - clock:.0f} s", flush=True)
        if step == a.steps:
            break
        runs = a.batch // a.window
        if recurrent:  # time-major windows from a zero state
            t = (rng.integers(0, steps - a.window + 1, runs)[None, :]
                 + np.arange(a.window)[:, None]).ravel()
            j = np.tile(rng.integers(0, train_worlds, runs), a.window)
            out = net.value(net.features(frames(t, j), runs))
        else:
            t = (rng.integers(0, steps - a.window + 1, runs)[:, None]
                 + np.arange(a.window)).ravel()
            j = np.repeat(rng.integers(0, train_worlds, runs), a.window)
            out = net.value(net.features(frames(t, j)))
        if bins is not None:
            loss = nn.functional.cross_entropy(out, torch.from_numpy(bins[t, j]))
        else:
            loss = 0.5 * ((torch.from_numpy(returns[t, j]) - out[:, 0]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()


if __name__ == "__main__":
    main()
