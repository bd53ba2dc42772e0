//! The policy gradient, end to end, on a task that only a policy reading its input can solve:
//! every frame is white or black at random, and the action rewarded is the one that frame
//! names (forward for white, backward for black). The actors act exactly as `actor.rs` does
//! (one batched `Network::step`, the state carried, the answer pushed into a
//! `TrajectoryAssembler`), then `BatchBuilder` → `Learner`. A blind policy gets at most half of
//! the reward; if frames, actions and rewards drift apart by a step anywhere on the way, the
//! learned policy stays blind.

use agent::{AgentConfig, AuxSet, Learner, Weighting};
use impala::batch::{state_to_rows, step_spec, tiny_sizes, BatchBuilder};
use impala::trajectory::{EnvStep, Trajectory, TrajectoryAssembler};
use std::sync::Mutex;

use rand::{Rng, SeedableRng};
use tch::{Device, Kind, Tensor};

const ACTORS: usize = 8;
const UNROLL: usize = 10;

fn config() -> AgentConfig {
    AgentConfig {
        aux: AuxSet::none(),
        weighting: Weighting::Learned,
        learning_rate: 0.003,
        obs_height: 12,
        obs_width: 16,
        sizes: tiny_sizes(),
        // With γ = 0.99 the value must reach ≈ 50 (half a reward per step), far beyond what
        // 300 updates move it, and the untracked common mode of the return drowns the signal
        // (measured: reward rate 0.48 after 1 000 updates, as blind as with the frames
        // shifted). γ = 0.9 keeps a multi-step, bootstrapped return.
        discount: 0.9,
        ..AgentConfig::default()
    }
}

/// The rewarded action for a frame of colour `white`.
fn good(white: bool) -> i64 {
    if white {
        0
    } else {
        1
    }
}

fn env_step<'a>(obs: &'a [u8], reward: f32, map: &'a [f32]) -> EnvStep<'a> {
    EnvStep {
        obs,
        reward,
        done: false,
        position: [0.0; 3],
        yaw_bin: 0,
        local_map: map,
        level: 0,
    }
}

/// π(good action | frame) averaged over the actors, for all-white and all-black frames.
fn accuracy(learner: &Learner, cfg: &AgentConfig, white: bool) -> f64 {
    let n = ACTORS as i64;
    let obs = Tensor::full(
        [n, cfg.obs_height, cfg.obs_width, 3],
        if white { 255 } else { 0 },
        (Kind::Uint8, Device::Cpu),
    );
    let zeros = Tensor::zeros([n], (Kind::Int64, Device::Cpu));
    let net = learner.network();
    let (out, _) = tch::no_grad(|| {
        net.step(
            &obs,
            &zeros,
            &zeros.to_kind(Kind::Float),
            &zeros.ones_like().to_kind(Kind::Bool),
            &net.initial_state(n, Device::Cpu),
        )
    })
    .unwrap();
    let p = out.policy_logits.softmax(-1, Kind::Double);
    p.select(1, good(white))
        .mean(Kind::Double)
        .double_value(&[])
}

/// Trains a fresh learner with `cfg` for `updates` updates; returns (π(good | white),
/// π(good | black)) before and after, and the reward rate of the last 20 updates.
fn train(cfg: &AgentConfig, updates: usize) -> ((f64, f64), (f64, f64), f64) {
    // torch's generator is global: one training at a time, so each is reproducible.
    static TORCH: Mutex<()> = Mutex::new(());
    let _one = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    tch::manual_seed(5);
    let cfg = cfg.clone();
    let spec = step_spec(&cfg);
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let mut builder = BatchBuilder::new(&cfg);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let map = vec![0.0f32; spec.map_len];
    let mut white: Vec<bool> = (0..ACTORS).map(|_| rng.gen_bool(0.5)).collect();
    let frame = |w: bool| vec![if w { 255u8 } else { 0 }; spec.obs_len];
    let mut assemblers: Vec<TrajectoryAssembler> = (0..ACTORS)
        .map(|j| TrajectoryAssembler::new(spec, UNROLL, j))
        .collect();
    let zero_state = vec![0.0f32; spec.state_len];
    for (asm, &w) in assemblers.iter_mut().zip(&white) {
        asm.start(&env_step(&frame(w), 0.0, &map), &zero_state);
    }
    let n = ACTORS as i64;
    let mut state = learner.network().initial_state(n, Device::Cpu);
    let (mut prev, mut rewards, mut dones) =
        (vec![0i64; ACTORS], vec![0f32; ACTORS], vec![true; ACTORS]);
    let mut actions = vec![0i64; ACTORS];
    let mut logits = vec![0f32; ACTORS * spec.num_actions];
    let mut rows = vec![0f32; ACTORS * spec.state_len];
    let before = (
        accuracy(&learner, &cfg, true),
        accuracy(&learner, &cfg, false),
    );
    let (mut late_reward, mut late_steps) = (0.0f64, 0usize);
    for update in 0..updates {
        let mut batch: Vec<Trajectory> = Vec::new();
        while batch.len() < ACTORS {
            let obs: Vec<u8> = white.iter().flat_map(|&w| frame(w)).collect();
            let obs = Tensor::from_slice(&obs).view([n, cfg.obs_height, cfg.obs_width, 3]);
            let (out, next) = tch::no_grad(|| {
                learner.network().step(
                    &obs,
                    &Tensor::from_slice(&prev),
                    &Tensor::from_slice(&rewards),
                    &Tensor::from_slice(&dones),
                    &state,
                )
            })
            .unwrap();
            state = next;
            out.action.copy_data(&mut actions, ACTORS);
            out.policy_logits
                .to_kind(Kind::Float)
                .contiguous()
                .copy_data(&mut logits, ACTORS * spec.num_actions);
            if assemblers[0].completes_next() {
                state_to_rows(&state, &mut rows);
            }
            for j in 0..ACTORS {
                // The world: reward for the action the shown frame asked for, then a new frame.
                rewards[j] = f32::from(u8::from(actions[j] == good(white[j])));
                white[j] = rng.gen_bool(0.5);
                let a = spec.num_actions;
                if update + 20 >= updates {
                    late_reward += f64::from(rewards[j]);
                    late_steps += 1;
                }
                let next_frame = frame(white[j]);
                let step = env_step(&next_frame, rewards[j], &map);
                let row = &rows[j * spec.state_len..(j + 1) * spec.state_len];
                if let Some(t) = assemblers[j].push(
                    actions[j],
                    &logits[j * a..(j + 1) * a],
                    &step,
                    0,
                    row,
                    || None,
                ) {
                    batch.push(t);
                }
            }
            prev.copy_from_slice(&actions);
            dones.fill(false);
        }
        learner
            .update(&builder.build(&batch, Device::Cpu), cfg.learning_rate)
            .unwrap();
    }
    let after = (
        accuracy(&learner, &cfg, true),
        accuracy(&learner, &cfg, false),
    );
    (before, after, late_reward / late_steps as f64)
}

#[test]
fn a_policy_that_must_read_its_frame_learns_to_through_the_whole_pipeline() {
    let (before, after, rate) = train(&config(), 300);
    // A blind policy cannot have both above one half. Measured: (0.16, 0.16) → both > 0.7 at
    // 300 updates; with the reward computed from the next frame instead of the one shown (a
    // one-step misalignment) it stays blind: (0.03, 0.61), reward rate 0.50.
    assert!(
        after.0 > 0.7 && after.1 > 0.7,
        "π(good | white), π(good | black): {before:?} → {after:?}; reward rate of the last 20 updates {rate}"
    );
}

#[test]
fn at_gamma_099_the_value_loss_through_the_shared_torso_keeps_the_policy_blind() {
    // γ = 0.99: the value must climb to ≈ 50, and its gradient through the shared encoder and
    // core — not the advantage's size, not the head's learning rate — is what keeps the policy
    // from reading the frame (measured, 300 updates: λ_V = 0.5 reward rate 0.48; λ_V = 0 or
    // 0.05 learns; λ_V = 0.5 with the value head's learning rate ×0.1 stays blind).
    let thesis = AgentConfig {
        discount: 0.99,
        ..config()
    };
    let (_, blind, rate) = train(&thesis, 300);
    assert!(
        blind.0 < 0.7 || blind.1 < 0.7,
        "λ_V = 0.5: {blind:?}, rate {rate}"
    );
    let light = AgentConfig {
        baseline_cost: 0.05,
        ..thesis
    };
    let (before, after, rate) = train(&light, 300);
    assert!(
        after.0 > 0.7 && after.1 > 0.7,
        "λ_V = 0.05: {before:?} → {after:?}; reward rate {rate}"
    );
}
