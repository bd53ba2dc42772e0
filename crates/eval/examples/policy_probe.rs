//! Does a trained policy react to what it sees? On fresh episodes with the checkpoint's
//! sampled policy, every step is labelled by the ground truth — an apple in view straight
//! ahead (within 300 units and 15° of the view axis), apples in view elsewhere with the
//! nearest to the left or to the right, none in view — and the policy's mean action
//! probabilities are printed per label (does it turn towards the apple?), with the
//! mutual information between the agent's state and its action, I = E_t KL(π_t ‖ π̄)
//! (0: one fixed action distribution whatever it sees; ln 6 = 1.79 at most). Linear probes
//! of "an apple ahead" and "an apple in view" on the encoder and core outputs, and on the
//! frame's 8 × 8 pixel means as a control (ridge fitted on the first half of the worlds,
//! held-out ROC AUC), say whether the features carry what the policy should read; the core's
//! gate gain says whether its LSTM still works in its linear range.
//!
//! `cargo run -p eval --release --example policy_probe -- RUN_OR_CKPT [TASK] [WORLDS] [SEED]`
//! (defaults stage1, 16, 12345).

use eval::agents::sensor::{apple_view, nearest_bearing, AppleView};
use tch::{Device, Kind, Tensor};

mod common;

const LABELS: [&str; 4] = [
    "apple ahead (≤ 300, ±15°)",
    "apple in view elsewhere, nearest to the left",
    "apple in view elsewhere, nearest to the right",
    "no apple in view",
];
const ACTIONS: [&str; 6] = ["fwd", "back", "left", "right", "turn L", "turn R"];

/// The step's label: an index into [`LABELS`].
fn label(world: &lab::World, seen: &mut Vec<(f32, f32)>) -> usize {
    match apple_view(world, seen) {
        AppleView::Ahead => 0,
        AppleView::None => 3,
        AppleView::Elsewhere => {
            let t = world.ground_truth();
            match nearest_bearing(t.x, t.y, t.yaw_deg, seen) {
                Some(b) if b > 0.0 => 1,
                _ => 2,
            }
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let common::Probe {
        task,
        worlds,
        seed,
        agent,
    } = common::probe("policy_probe")?;
    let net = agent.network();
    let acfg = net.config();

    let mut lab = lab::VecLab::new(&task, seed, worlds, 1)?;
    let mut buf = lab.buffers();
    lab.observe(&mut buf)?;
    let (h, w) = (acfg.obs_height, acfg.obs_width);
    let mut state = net.initial_state(worlds as i64, Device::Cpu);
    let (mut prev, mut first) = (vec![0i64; worlds], vec![true; worlds]);
    let mut actions = vec![0i64; worlds];
    let mut probs: Vec<Tensor> = Vec::new(); // [steps] of [worlds, 6]
    let mut labels: Vec<usize> = Vec::new(); // step-major, worlds per step
    let (mut taken, mut rewards): (Vec<i64>, Vec<f64>) = (Vec::new(), Vec::new()); // step-major
    let mut seen = Vec::new();
    let mut core: Vec<Tensor> = Vec::new(); // [steps] of [worlds, hidden]
    let mut logits: Vec<Tensor> = Vec::new();
    let mut encoded: Vec<Tensor> = Vec::new(); // [steps] of [worlds, encoder_out]
    let mut gains: Vec<f64> = Vec::new(); // the core's gate gain at each step
    let mut pooled: Vec<Tensor> = Vec::new(); // [steps] of [worlds, 3·H/8·W/8]: the probe's control
    for _ in 0..task.episode_steps() {
        labels.extend(lab.worlds().iter().map(|wd| label(wd, &mut seen)));
        let obs = Tensor::from_slice(&buf.observations).view([worlds as i64, h, w, 3]);
        let dones = Tensor::from_slice(&first).unsqueeze(0); // [1, worlds]
        let out = tch::no_grad(|| {
            net.unroll(
                &obs.unsqueeze(0),
                &Tensor::from_slice(&prev).unsqueeze(0),
                &Tensor::from_slice(&buf.rewards).unsqueeze(0),
                &dones,
                &state,
            )
        })?;
        gains.push(net.core_gate_gain(&out.core_input, &out.core_output, &dones, &state));
        state = out.final_state;
        encoded.push(out.encoded.squeeze_dim(0).to_kind(Kind::Double));
        let step_logits = out.policy_logits.squeeze_dim(0); // [worlds, 6]
        let action = tch::no_grad(|| step_logits.softmax(-1, Kind::Float).multinomial(1, true));
        pooled.push(
            (obs.permute([0, 3, 1, 2]).to_kind(Kind::Double) / 255.0)
                .avg_pool2d([8, 8], [8, 8], [0, 0], false, true, None::<i64>)
                .flatten(1, -1),
        );
        core.push(state.core_h.to_kind(Kind::Double));
        logits.push(step_logits.to_kind(Kind::Double));
        probs.push(step_logits.softmax(-1, Kind::Double));
        action.copy_data(&mut actions, worlds);
        lab.step(&actions, &mut buf)?;
        taken.extend_from_slice(&actions);
        rewards.extend(buf.rewards.iter().map(|&r| f64::from(r).clamp(-1.0, 1.0)));
        prev.copy_from_slice(&actions);
        first.iter_mut().for_each(|f| *f = false);
    }
    let p = Tensor::cat(&probs, 0); // [steps·worlds, 6]
    let all_logits = Tensor::cat(&logits, 0).unsqueeze(0); // [1, steps·worlds, 6]
    println!(
        "{} steps: I(state; action) = {:.3} nats, mean entropy {:.3}",
        labels.len(),
        f64::try_from(agent::losses::policy_state_information(&all_logits))?,
        f64::try_from(agent::losses::mean_entropy(&all_logits))?,
    );
    let sd = |x: &[Tensor]| Tensor::cat(x, 0).std_dim(0, true, false);
    let (core_sd, logit_sd) = (sd(&core), sd(&logits));
    let core_mean = Tensor::cat(&core, 0).mean_dim(0, false, Kind::Double);
    println!(
        "core output: {:.2} of {} units vary (sd > 0.01), mean sd {:.4}, mean |unit mean| {:.4}; \
         policy logits sd per action {:?}",
        f64::try_from(core_sd.gt(0.01).to_kind(Kind::Double).mean(Kind::Double))?,
        core_sd.size()[0],
        f64::try_from(core_sd.mean(Kind::Double))?,
        f64::try_from(core_mean.abs().mean(Kind::Double))?,
        Vec::<f64>::try_from(logit_sd)?
            .iter()
            .map(|x| (x * 1000.0).round() / 1000.0)
            .collect::<Vec<_>>()
    );
    println!(
        "core gate gain (1 = linear, near 0 = saturated): {:.3}",
        gains.iter().sum::<f64>() / gains.len().max(1) as f64
    );
    let enc = Tensor::cat(&encoded, 0); // [steps·worlds, E]
    let enc_sd = enc.std_dim(0, true, false);
    println!(
        "encoder output (the core's input): {:.2} of {} units ever non-zero, {:.2} vary (sd > 0.01), \
         mean unit sd {:.4}, mean |x| {:.4}, mean vector norm {:.3}",
        f64::try_from(enc.gt(0.0).any_dim(0, false).to_kind(Kind::Double).mean(Kind::Double))?,
        enc_sd.size()[0],
        f64::try_from(enc_sd.gt(0.01).to_kind(Kind::Double).mean(Kind::Double))?,
        f64::try_from(enc_sd.mean(Kind::Double))?,
        f64::try_from(enc.abs().mean(Kind::Double))?,
        f64::try_from(enc.norm_scalaropt_dim(2, [1], false).mean(Kind::Double))?,
    );
    let step_labels = Tensor::from_slice(&labels.iter().map(|&l| l as i64).collect::<Vec<_>>());
    for (name, x) in [
        (
            "frame's 8 × 8 pixel means (control)",
            &Tensor::cat(&pooled, 0),
        ),
        ("encoder output", &enc),
        ("core output", &Tensor::cat(&core, 0)),
    ] {
        let [ahead, in_view] = label_probe(x, &step_labels, worlds)?;
        println!(
            "linear probe on the {name}, held-out worlds: ROC AUC {ahead:.3} for an apple \
             ahead, {in_view:.3} for an apple in view"
        );
    }
    println!("label | share of steps | {}", ACTIONS.join(" | "));
    for (k, name) in LABELS.iter().enumerate() {
        let idx: Vec<i64> = (0..labels.len() as i64)
            .filter(|&i| labels[i as usize] == k)
            .collect();
        if idx.is_empty() {
            continue;
        }
        let m: Vec<f64> = Vec::try_from(p.index_select(0, &Tensor::from_slice(&idx)).mean_dim(
            0,
            false,
            Kind::Double,
        ))?;
        let cells: Vec<String> = m.iter().map(|x| format!("{x:.3}")).collect();
        println!(
            "{name} | {:.3} | {}",
            idx.len() as f64 / labels.len() as f64,
            cells.join(" | ")
        );
    }
    action_returns(
        &labels,
        &taken,
        &rewards,
        worlds,
        agent.config().hyper.discount,
    );
    Ok(())
}

/// Ridge regressions of two indicators on `x` [steps·worlds, F] (step-major), fitted on the
/// first half of the worlds: "an apple straight ahead" and "an apple in view". Returns each
/// one's held-out ROC AUC (0.5: the features do not tell; 1: a threshold separates them).
fn label_probe(x: &Tensor, labels: &Tensor, worlds: usize) -> Result<[f64; 2], tch::TchError> {
    const RIDGE: f64 = 1e-2;
    let n = x.size()[0];
    let opts = (Kind::Double, Device::Cpu);
    let world = Tensor::arange(n, (Kind::Int64, Device::Cpu)).remainder(worlds as i64);
    let fit = world.lt((worlds / 2) as i64);
    let (fit, held) = (
        fit.nonzero().squeeze_dim(1),
        fit.logical_not().nonzero().squeeze_dim(1),
    );
    let x1 = Tensor::cat(&[x.to_kind(Kind::Double), Tensor::ones([n, 1], opts)], 1); // [N, F+1]
    let y = Tensor::stack(&[labels.eq(0), labels.ne(3)], 1).to_kind(Kind::Double); // [N, 2]
    let xf = x1.index_select(0, &fit);
    let gram = xf.transpose(0, 1).matmul(&xf)
        + Tensor::eye(xf.size()[1], opts) * (RIDGE * xf.size()[0] as f64);
    let w = Tensor::linalg_solve(
        &gram,
        &xf.transpose(0, 1).matmul(&y.index_select(0, &fit)),
        true,
    );
    let score = x1.index_select(0, &held).matmul(&w); // [held, 2]
    let truth = y.index_select(0, &held);
    let mut out = [0.0; 2];
    for (k, auc) in out.iter_mut().enumerate() {
        // Mann–Whitney: the share of (positive, negative) pairs the score orders correctly.
        let s = score.select(1, k as i64);
        let pos = truth.select(1, k as i64).gt(0.5);
        let ranks = s.argsort(0, false).argsort(0, false).to_kind(Kind::Double) + 1.0;
        let n_pos = f64::try_from(pos.sum(Kind::Double))?;
        let n_neg = held.size()[0] as f64 - n_pos;
        let rank_sum = f64::try_from(ranks.masked_select(&pos).sum(Kind::Double))?;
        *auc = (rank_sum - n_pos * (n_pos + 1.0) / 2.0) / (n_pos * n_neg);
    }
    Ok(out)
}

/// Mean discounted return G_t (Monte Carlo, cut at the episode end) after each action, per
/// label: whether the action taken mattered, as the policy gradient would see it with a
/// perfect critic.
fn action_returns(labels: &[usize], taken: &[i64], rewards: &[f64], worlds: usize, gamma: f64) {
    let steps = labels.len() / worlds;
    let mut g = vec![0f64; labels.len()];
    for j in 0..worlds {
        let mut acc = 0.0;
        for t in (0..steps).rev() {
            acc = rewards[t * worlds + j] + gamma * acc;
            g[t * worlds + j] = acc;
        }
    }
    println!(
        "mean G_t after the action (samples) | {}",
        ACTIONS.join(" | ")
    );
    for (k, name) in LABELS.iter().enumerate() {
        let cells: Vec<String> = (0..ACTIONS.len() as i64)
            .map(|a| {
                let v: Vec<f64> = (0..labels.len())
                    .filter(|&i| labels[i] == k && taken[i] == a)
                    .map(|i| g[i])
                    .collect();
                if v.is_empty() {
                    "–".into()
                } else {
                    format!(
                        "{:.3} ({})",
                        v.iter().sum::<f64>() / v.len() as f64,
                        v.len()
                    )
                }
            })
            .collect();
        println!("{name} | {}", cells.join(" | "));
    }
}
