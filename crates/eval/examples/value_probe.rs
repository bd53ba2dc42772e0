//! How well a trained baseline predicts the return it is trained on, on fresh episodes.
//!
//! `cargo run -p eval --release --example value_probe -- RUN_OR_CKPT [TASK] [WORLDS] [SEED]`
//! runs WORLDS worlds (default 16) of TASK (default stage1) for one whole episode each with the
//! checkpoint's sampled policy and prints, against the discounted return
//! G_t = Σ_k γ^k r_{t+k} (clipped rewards, cut at the episode end): the explained variance
//! 1 − Var(G − V)/Var(G), the correlation, and mean V and G by the steps until the next reward.
//! Then a ridge regression of G on the core LSTM output (the value head's input), fitted on
//! the first half of the worlds and scored on the other half: whether the features carry the
//! return, however well the head reads them. The learner's own `losses/explained_variance` uses V-trace targets over one unroll; this
//! measures the value function alone, on whole episodes. With `VALUE_PROBE_DUMP=FILE.npz` it
//! also writes `features` [worlds, steps, hidden] (core output), `encoder` [worlds, steps,
//! encoder_out], `returns` and `values` [worlds, steps], for
//! offline experiments on the head (tools/value_head_fit.py).

use std::path::PathBuf;

use tch::{Device, Kind, Tensor};

mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let common::Probe {
        task,
        worlds,
        seed,
        agent,
    } = common::probe("value_probe")?;
    let (net, discount) = (agent.network(), agent.config().hyper.discount);
    let acfg = net.config();

    let mut lab = lab::VecLab::new(&task, seed, worlds, 1)?;
    let mut buf = lab.buffers();
    lab.observe(&mut buf)?;
    let steps = task.episode_steps() as usize;
    let (h, w) = (acfg.obs_height, acfg.obs_width);
    let mut state = net.initial_state(worlds as i64, Device::Cpu);
    let mut prev = vec![0i64; worlds];
    let mut first = vec![true; worlds];
    let mut actions = vec![0i64; worlds];
    let (mut values, mut rewards) = (
        vec![vec![0f64; steps]; worlds],
        vec![vec![0f64; steps]; worlds],
    );
    let mut features = Vec::with_capacity(steps); // [steps] of [worlds, core_hidden]
    let dump = std::env::var_os("VALUE_PROBE_DUMP");
    let mut encoded = Vec::new(); // [steps] of [worlds, encoder_out], only for the dump
    for t in 0..steps {
        let obs = Tensor::from_slice(&buf.observations).view([worlds as i64, h, w, 3]);
        let rew = Tensor::from_slice(&buf.rewards);
        let done = Tensor::from_slice(&first);
        let (out, next) =
            tch::no_grad(|| net.step(&obs, &Tensor::from_slice(&prev), &rew, &done, &state))?;
        state = next;
        features.push(state.core_h.to_kind(Kind::Double));
        if dump.is_some() {
            encoded.push(tch::no_grad(|| net.encode(&obs)));
        }
        let v: Vec<f64> = Vec::try_from(out.baseline.to_kind(Kind::Double))?;
        out.action.copy_data(&mut actions, worlds);
        lab.step(&actions, &mut buf)?;
        for j in 0..worlds {
            values[j][t] = v[j];
            rewards[j][t] = f64::from(buf.rewards[j]).clamp(-1.0, 1.0); // r_t of a_t
        }
        prev.copy_from_slice(&actions);
        first.iter_mut().for_each(|f| *f = false);
    }
    let returns = report(&values, &rewards, discount);
    let features = Tensor::stack(&features, 1); // [worlds, steps, hidden]
    probe(&features, &returns);
    if let Some(file) = dump {
        let per_step = |x: Vec<f64>| Tensor::from_slice(&x).view([worlds as i64, steps as i64]);
        let values = per_step(values.concat());
        Tensor::write_npz(
            &[
                ("features", features.to_kind(Kind::Float)),
                ("encoder", Tensor::stack(&encoded, 1)),
                ("returns", per_step(returns)),
                ("values", values),
            ],
            &file,
        )?;
        println!("wrote {}", PathBuf::from(file).display());
    }
    Ok(())
}

/// Ridge regression (λ = 1e-3 · N) of G on [h, 1]: worlds 0..n/2 fit, the rest score.
fn probe(features: &Tensor, returns: &[f64]) {
    let (n, steps) = (features.size()[0], features.size()[1]);
    let g = Tensor::from_slice(returns).view([n, steps, 1]);
    let x = Tensor::cat(
        &[
            features.shallow_clone(),
            features.ones_like().narrow(2, 0, 1),
        ],
        2,
    );
    let half = n / 2;
    let flat = |t: &Tensor, a: i64, len: i64| t.narrow(0, a, len).reshape([len * steps, -1]);
    let (xf, gf) = (flat(&x, 0, half), flat(&g, 0, half));
    let d = xf.size()[1];
    let gram = xf.transpose(0, 1).mm(&xf)
        + Tensor::eye(d, (Kind::Double, tch::Device::Cpu)) * (1e-3 * (half * steps) as f64);
    let w = Tensor::linalg_solve(&gram, &xf.transpose(0, 1).mm(&gf), true);
    let (xt, gt) = (flat(&x, half, n - half), flat(&g, half, n - half));
    let res = &gt - xt.mm(&w);
    let ev = 1.0 - f64::try_from(res.var(false)).unwrap() / f64::try_from(gt.var(false)).unwrap();
    println!("linear probe of G on the core output, held-out worlds: explained variance {ev:.3}");
}

/// Prints explained variance, correlation and V, G by steps to the next reward; returns G
/// world-major.
fn report(values: &[Vec<f64>], rewards: &[Vec<f64>], discount: f64) -> Vec<f64> {
    let (mut vs, mut gs, mut gaps) = (Vec::new(), Vec::new(), Vec::new());
    for (v, r) in values.iter().zip(rewards) {
        let n = r.len();
        let (mut g, mut gap) = (vec![0f64; n], vec![usize::MAX; n]);
        let (mut acc, mut next) = (0.0, usize::MAX);
        for t in (0..n).rev() {
            acc = r[t] + discount * acc;
            if r[t] > 0.0 {
                next = 0;
            } else if next != usize::MAX {
                next += 1;
            }
            g[t] = acc;
            gap[t] = next;
        }
        vs.extend_from_slice(v);
        gs.extend(g);
        gaps.extend(gap);
    }
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let var = |x: &[f64]| {
        let m = mean(x);
        x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / x.len() as f64
    };
    let res: Vec<f64> = gs.iter().zip(&vs).map(|(g, v)| g - v).collect();
    let (mv, mg) = (mean(&vs), mean(&gs));
    let cov = vs
        .iter()
        .zip(&gs)
        .map(|(v, g)| (v - mv) * (g - mg))
        .sum::<f64>()
        / vs.len() as f64;
    println!(
        "{} steps: mean V {mv:.3}, mean G {mg:.3}, sd V {:.3}, sd G {:.3}, explained variance {:.3}, correlation {:.3}",
        vs.len(),
        var(&vs).sqrt(),
        var(&gs).sqrt(),
        1.0 - var(&res) / var(&gs),
        cov / (var(&vs) * var(&gs)).sqrt()
    );
    println!("steps to the next reward | samples | mean V | mean G");
    for (lo, hi) in [
        (0, 4),
        (5, 19),
        (20, 49),
        (50, 99),
        (100, 299),
        (300, usize::MAX),
    ] {
        let idx: Vec<usize> = (0..gaps.len())
            .filter(|&i| gaps[i] >= lo && gaps[i] <= hi)
            .collect();
        if idx.is_empty() {
            continue;
        }
        let pick = |x: &[f64]| mean(&idx.iter().map(|&i| x[i]).collect::<Vec<_>>());
        let label = if hi == usize::MAX {
            format!("{lo}+ or none")
        } else {
            format!("{lo}-{hi}")
        };
        println!(
            "{label} | {} | {:.3} | {:.3}",
            idx.len(),
            pick(&vs),
            pick(&gs)
        );
    }
    gs
}
