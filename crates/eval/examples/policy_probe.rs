//! Does a trained policy react to what it sees? On fresh episodes with the checkpoint's
//! sampled policy, every step is labelled by the ground truth — an apple in view straight
//! ahead (within 300 units and 15° of the view axis), apples in view elsewhere with the
//! nearest to the left or to the right, none in view — and the policy's mean action
//! probabilities are printed per label (does it turn towards the apple?), with the
//! mutual information between the agent's state and its action, I = E_t KL(π_t ‖ π̄)
//! (0: one fixed action distribution whatever it sees; ln 6 = 1.79 at most).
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
    for _ in 0..task.episode_steps() {
        labels.extend(lab.worlds().iter().map(|wd| label(wd, &mut seen)));
        let obs = Tensor::from_slice(&buf.observations).view([worlds as i64, h, w, 3]);
        let (out, next) = tch::no_grad(|| {
            net.step(
                &obs,
                &Tensor::from_slice(&prev),
                &Tensor::from_slice(&buf.rewards),
                &Tensor::from_slice(&first),
                &state,
            )
        })?;
        state = next;
        encoded.push(tch::no_grad(|| net.encode(&obs)).to_kind(Kind::Double));
        core.push(state.core_h.to_kind(Kind::Double));
        logits.push(out.policy_logits.to_kind(Kind::Double));
        probs.push(out.policy_logits.softmax(-1, Kind::Double));
        out.action.copy_data(&mut actions, worlds);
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
