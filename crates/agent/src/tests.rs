//! Crate-level tests of the network and the learner: parameter count, step/unroll agreement,
//! state resets, finite-difference gradient checks (f64, tiny sizes), each loss decreasing when
//! trained alone, checkpoints and error paths.

use std::sync::{Mutex, MutexGuard, PoisonError};

use tch::{nn, Device, Kind, Tensor};

use crate::*;

const T1: i64 = 5; // T+1
const B: i64 = 3;

/// Serialises the tests that draw from torch's global generator: it is shared by all test
/// threads, so a test that seeds it and then builds a "fixed" batch would otherwise draw
/// different numbers whenever another test draws in between. Also one intra-op thread: tiny
/// tensors gain nothing from threads, and under load OpenMP spin-waits make them very slow.
pub(crate) fn exclusive() -> MutexGuard<'static, ()> {
    static TORCH_RNG: Mutex<()> = Mutex::new(());
    let guard = TORCH_RNG.lock().unwrap_or_else(PoisonError::into_inner);
    tch::set_num_threads(1);
    guard
}

fn tiny_cfg(aux: AuxSet, weighting: Weighting) -> AgentConfig {
    AgentConfig {
        aux,
        weighting,
        num_actions: 4,
        obs_height: 12,
        obs_width: 16,
        map_size: 3,
        sizes: NetSizes {
            channels: [2, 3, 3],
            res_blocks: 2,
            encoder_out: 8,
            core_hidden: 6,
            pose_hidden: 5,
            position_hidden: 4,
            reward_hidden: 4,
            map_hidden: 4,
            yaw_bins: 4,
        },
        ..AgentConfig::default()
    }
}

/// A fixed random batch for `cfg` (seeded), with episode ends, level changes, positive rewards.
fn batch(cfg: &AgentConfig, seed: i64, net: &Network) -> Batch {
    tch::manual_seed(seed);
    let opts = (Kind::Float, Device::Cpu);
    let obs = Tensor::randint(
        256,
        [T1, B, cfg.obs_height, cfg.obs_width, 3],
        (Kind::Uint8, Device::Cpu),
    );
    let dones = Tensor::zeros([T1, B], (Kind::Bool, Device::Cpu));
    let _ = dones.get(2).get(1).fill_(1);
    let _ = dones.get(0).fill_(1);
    let rewards = Tensor::randint(3, [T1, B], opts) - 0.5; // {−0.5, 0.5, 1.5}
    let level_ids = Tensor::zeros([T1, B], (Kind::Int64, Device::Cpu));
    let _ = level_ids.narrow(0, 3, 2).select(1, 2).fill_(7);
    let s = &cfg.sizes;
    let mut state = net.initial_state(B, Device::Cpu);
    let rnd = |w: i64| Tensor::randn([B, w], (net.kind(), Device::Cpu)) * 0.3;
    state.core_h = rnd(s.core_hidden);
    state.core_c = rnd(s.core_hidden);
    if state.pose.is_some() {
        state.pose = Some((rnd(s.pose_hidden), rnd(s.pose_hidden)));
    }
    Batch {
        obs,
        behaviour_logits: Tensor::randn([T1, B, cfg.num_actions], opts),
        actions: Tensor::randint(cfg.num_actions, [T1, B], (Kind::Int64, Device::Cpu)),
        rewards,
        dones,
        positions: Some(Tensor::rand([T1, B, 3], opts) * 500.0 + 50.0),
        yaw_bins: Some(Tensor::randint(
            s.yaw_bins,
            [T1, B],
            (Kind::Int64, Device::Cpu),
        )),
        local_maps: Some(Tensor::randint(
            2,
            [T1, B, cfg.map_size * cfg.map_size],
            opts,
        )),
        level_ids: Some(level_ids),
        initial_state: state,
    }
}

fn max_abs_diff(a: &Tensor, b: &Tensor) -> f64 {
    f64::try_from((a - b).abs().max().to_kind(Kind::Double)).unwrap()
}

fn value(t: &Tensor) -> f64 {
    f64::try_from(t.detach().to_kind(Kind::Double)).unwrap()
}

#[test]
fn full_parameter_count() {
    let _rng = exclusive();
    // Appendix A with single-bias LSTMs:
    //   encoder convs 9,728 + 41,632 + 46,240 = 97,600; encoder linear 3456·256 + 256 = 884,992
    //   pose LSTM (256+128)·512 + 512 = 197,120; position 16,512 + 387; yaw 1,548;
    //   reward 8,256 + 130; map 65,792 + 69,632 + 102,800 = 238,224;
    //   core LSTM (406+256)·1024 + 1024 = 678,912 (406 = 256 + 6 + 1 + 128 + 15);
    //   policy 1,542; baseline 257                                   total 2,125,480.
    // torch's two-bias LSTMs would add 512 + 1024 = 1,536 more.
    let vs = nn::VarStore::new(Device::Cpu);
    let net = Network::new(&vs.root(), &AgentConfig::default()).unwrap();
    assert_eq!(net.parameter_count(), 2_125_480);
    assert_eq!(parameter_count(&vs), 2_125_480);
    // Plain IMPALA: encoder 982,592 + core (263+256)·1024 + 1024 + heads 1,799.
    let vs = nn::VarStore::new(Device::Cpu);
    let plain = Network::new(
        &vs.root(),
        &AgentConfig {
            aux: AuxSet::none(),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(plain.parameter_count(), 1_516_871);
    // Stable names.
    let names: Vec<String> = vs.variables().into_keys().collect();
    for n in [
        "encoder.section0.conv.weight",
        "encoder.section2.res1.conv1.bias",
        "encoder.linear.weight",
        "core.lstm.kernel",
        "heads.policy.weight",
        "heads.baseline.bias",
    ] {
        assert!(names.iter().any(|x| x == n), "{n} missing in {names:?}");
    }
    // One full-size forward: shapes of every head.
    let vs = nn::VarStore::new(Device::Cpu);
    let cfg = AgentConfig::default();
    let net = Network::new(&vs.root(), &cfg).unwrap();
    let obs = Tensor::randint(256, [2, 72, 96, 3], (Kind::Uint8, Device::Cpu));
    let z = Tensor::zeros([2], (Kind::Int64, Device::Cpu));
    let (out, state) = tch::no_grad(|| {
        net.step(
            &obs,
            &z,
            &z.to_kind(Kind::Float),
            &z.ones_like().to_kind(Kind::Bool),
            &net.initial_state(2, Device::Cpu),
        )
    })
    .unwrap();
    assert_eq!(out.policy_logits.size(), [2, 6]);
    assert_eq!(out.baseline.size(), [2]);
    assert_eq!(out.action.size(), [2]);
    assert_eq!(out.position.unwrap().size(), [2, 3]);
    assert_eq!(out.yaw_logits.unwrap().size(), [2, 12]);
    assert_eq!(out.local_map.unwrap().size(), [2, 400]);
    assert_eq!(out.reward_logits.unwrap().size(), [2, 2]);
    assert_eq!(state.core_h.size(), [2, 256]);
    assert_eq!(state.pose.unwrap().0.size(), [2, 128]);
}

fn tiny_learner(cfg: &AgentConfig, seed: i64) -> Learner {
    tch::manual_seed(seed);
    Learner::with_kind(cfg, Device::Cpu, Kind::Double).unwrap()
}

#[test]
fn step_by_step_equals_unroll_and_done_resets_state() {
    let _rng = exclusive();
    let cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    let learner = tiny_learner(&cfg, 3);
    let net = learner.network();
    let b = batch(&cfg, 11, net);
    let out = net
        .unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
        .unwrap();
    let mut state = b.initial_state.shallow_clone();
    for t in 0..T1 {
        let (o, s) = net
            .step(
                &b.obs.get(t),
                &b.actions.get(t),
                &b.rewards.get(t),
                &b.dones.get(t),
                &state,
            )
            .unwrap();
        assert!(max_abs_diff(&o.policy_logits, &out.policy_logits.get(t)) < 1e-12);
        assert!(max_abs_diff(&o.baseline, &out.baseline.get(t)) < 1e-12);
        assert!(
            max_abs_diff(
                o.local_map.as_ref().unwrap(),
                &out.local_map.as_ref().unwrap().get(t)
            ) < 1e-12
        );
        assert!(
            max_abs_diff(
                o.position.as_ref().unwrap(),
                &out.position.as_ref().unwrap().get(t)
            ) < 1e-12
        );
        state = s;
    }
    assert!(max_abs_diff(&state.core_h, &out.final_state.core_h) < 1e-12);
    // dones[0] is all true: the initial state must not matter at all.
    let zero = net.initial_state(B, Device::Cpu);
    let out0 = net
        .unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &zero)
        .unwrap();
    assert!(max_abs_diff(&out0.policy_logits, &out.policy_logits) < 1e-12);
    // Without the resets at step 0, the random initial state changes the outputs.
    let not_done = b.dones.zeros_like();
    let out1 = net
        .unroll(&b.obs, &b.actions, &b.rewards, &not_done, &b.initial_state)
        .unwrap();
    assert!(max_abs_diff(&out1.policy_logits.get(0), &out.policy_logits.get(0)) > 1e-6);
    // Row 1 is reset at step 2: from there on it equals a fresh unroll of steps 2.. from zeros.
    let tail = |x: &Tensor| x.narrow(0, 2, T1 - 2).narrow(1, 1, 1);
    let fresh = net
        .unroll(
            &tail(&b.obs),
            &tail(&b.actions),
            &tail(&b.rewards),
            &tail(&b.dones),
            &net.initial_state(1, Device::Cpu),
        )
        .unwrap();
    assert!(max_abs_diff(&fresh.policy_logits, &tail(&out.policy_logits)) < 1e-12);
    assert!(
        max_abs_diff(
            fresh.position.as_ref().unwrap(),
            &tail(out.position.as_ref().unwrap())
        ) < 1e-12
    );
}

#[test]
fn layouts_agree_with_the_fp32_reference() {
    let _rng = exclusive();
    let cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    let build = |c: &AgentConfig| {
        tch::manual_seed(5);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = Network::new(&vs.root(), c).unwrap();
        (vs, net)
    };
    let (_v0, reference) = build(&cfg);
    let (_v1, cl) = build(&AgentConfig {
        channels_last: true,
        ..cfg.clone()
    });
    let (_v2, bf) = build(&AgentConfig {
        channels_last: true,
        bf16: true,
        ..cfg.clone()
    });
    let b = batch(&cfg, 2, &reference);
    let run = |n: &Network| {
        tch::no_grad(|| {
            n.unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
                .unwrap()
        })
    };
    let (r, c, f) = (run(&reference), run(&cl), run(&bf));
    assert!(max_abs_diff(&r.policy_logits, &c.policy_logits) < 1e-5);
    assert!(max_abs_diff(&r.baseline, &c.baseline) < 1e-5);
    let scale = f64::try_from(r.policy_logits.abs().max().to_kind(Kind::Double))
        .unwrap()
        .max(1e-3);
    let d = max_abs_diff(&r.policy_logits, &f.policy_logits);
    assert!(d < 0.05 * scale, "bf16 deviates by {d} (scale {scale})");
    assert_eq!(f.policy_logits.kind(), Kind::Float);
}

/// Directional finite difference of `loss(θ)` along a random direction over `params`:
/// returns (autograd Σ g·d, numeric (L(θ+εd) − L(θ−εd)) / 2ε).
fn directional_check(params: &[Tensor], loss: &dyn Fn() -> Tensor) -> (f64, f64) {
    let dirs: Vec<Tensor> = params.iter().map(Tensor::randn_like).collect();
    for p in params {
        p.shallow_clone().zero_grad();
    }
    loss().backward();
    let mut analytic = 0.0;
    for (p, d) in params.iter().zip(&dirs) {
        let g = p.grad();
        if g.defined() {
            analytic += value(&(&g * d).sum(Kind::Double));
        }
    }
    let eps = 1e-6;
    let shift = |s: f64| {
        tch::no_grad(|| {
            for (p, d) in params.iter().zip(&dirs) {
                let _ = p.shallow_clone().g_add_(&(d * s));
            }
        })
    };
    shift(eps);
    let plus = tch::no_grad(|| value(&loss()));
    shift(-2.0 * eps);
    let minus = tch::no_grad(|| value(&loss()));
    shift(eps);
    (analytic, (plus - minus) / (2.0 * eps))
}

fn assert_close(name: &str, (a, n): (f64, f64)) {
    assert!(
        a.abs() > 1e-8,
        "{name}: zero gradient, the check would be vacuous"
    );
    let rel = (a - n).abs() / a.abs().max(n.abs());
    assert!(
        rel < 1e-5,
        "{name}: autograd {a} vs finite difference {n} (rel {rel})"
    );
}

#[test]
fn gradient_checks_for_every_loss() {
    let _rng = exclusive();
    let cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    let learner = tiny_learner(&cfg, 7);
    let b = batch(&cfg, 8, learner.network());
    let net_params: Vec<Tensor> = learner
        .network()
        .parameters()
        .iter()
        .map(|(_, t)| t.shallow_clone())
        .collect();
    tch::manual_seed(99);
    // IMPALA terms: V-trace targets are constants (no gradient), so hold them fixed here.
    let fixed = learner.losses(&b).unwrap().vtrace;
    let t = T1 - 1;
    let net = learner.network();
    let out = || {
        net.unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
            .unwrap()
    };
    let actions = b.actions.narrow(0, 1, t);
    assert_close(
        "policy",
        directional_check(&net_params, &|| {
            losses::policy_gradient_loss(
                &out().policy_logits.narrow(0, 0, t),
                &actions,
                &fixed.pg_advantages,
                true,
            )
        }),
    );
    assert_close(
        "baseline",
        directional_check(&net_params, &|| {
            losses::baseline_loss(&fixed.vs, &out().baseline.narrow(0, 0, t), true)
        }),
    );
    assert_close(
        "entropy",
        directional_check(&net_params, &|| {
            losses::entropy_loss(&out().policy_logits, true)
        }),
    );
    // Auxiliary terms through the learner's own loss assembly.
    for term in AuxTerm::ALL {
        let l = || {
            learner
                .losses(&b)
                .unwrap()
                .aux
                .into_iter()
                .find(|(x, _)| *x == term)
                .unwrap()
                .1
        };
        assert_close(term.name(), directional_check(&net_params, &l));
    }
    // Learned weights α, β_i of (4-9) on the total loss.
    let weights: Vec<Tensor> = learner
        .var_store()
        .variables()
        .into_iter()
        .filter(|(n, _)| n.starts_with("loss_weights."))
        .map(|(_, t)| t)
        .collect();
    assert_eq!(weights.len(), 6);
    assert_close(
        "alpha/beta",
        directional_check(&weights, &|| learner.losses(&b).unwrap().total),
    );
}

/// Trains one term alone (every other weight 0) and returns (first, last) value of that term.
fn train_alone(term: &str) -> (f64, f64) {
    const LR: f64 = 0.003;
    let zero = AuxLambdas {
        position: 0.0,
        yaw: 0.0,
        consistency: 0.0,
        map: 0.0,
        reward: 0.0,
    };
    let mut cfg = tiny_cfg(AuxSet::all(), Weighting::Fixed);
    cfg.lambdas = zero;
    cfg.policy_cost = 0.0;
    cfg.baseline_cost = 0.0;
    cfg.entropy_cost = 0.0;
    match term {
        "policy" => cfg.policy_cost = 1.0,
        "baseline" => {
            // γ = 0: the V-trace targets then do not bootstrap from the network itself. With
            // γ = 0.99 the re-computed targets move with V (semi-gradient TD) and the measured
            // loss on one fixed batch need not fall; the gradient itself is checked above.
            cfg.baseline_cost = 1.0;
            cfg.discount = 0.0;
        }
        "entropy" => cfg.entropy_cost = 1.0,
        "position" => {
            cfg.lambdas = AuxLambdas {
                position: 1.0,
                ..zero
            }
        }
        "yaw" => cfg.lambdas = AuxLambdas { yaw: 1.0, ..zero },
        "consistency" => {
            cfg.lambdas = AuxLambdas {
                consistency: 1.0,
                ..zero
            }
        }
        "map" => cfg.lambdas = AuxLambdas { map: 1.0, ..zero },
        "reward" => {
            cfg.lambdas = AuxLambdas {
                reward: 1.0,
                ..zero
            }
        }
        other => panic!("unknown term {other}"),
    }
    tch::manual_seed(21);
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let b = batch(&cfg, 22, learner.network());
    let pick = |r: &UpdateReport| -> f64 {
        r.metrics()
            .into_iter()
            .find(|(k, _)| k == &format!("losses/{term}"))
            .unwrap()
            .1
    };
    let first = pick(&learner.update(&b, LR).unwrap());
    let mut last = first;
    for _ in 0..30 {
        last = pick(&learner.update(&b, LR).unwrap());
    }
    (first, last)
}

/// Every loss term, in the learner's order.
const EVERY_TERM: [&str; 8] = [
    "policy",
    "baseline",
    "entropy",
    "position",
    "yaw",
    "consistency",
    "map",
    "reward",
];

#[test]
fn each_loss_decreases_when_trained_alone() {
    let _rng = exclusive();
    for term in EVERY_TERM {
        let (first, last) = train_alone(term);
        assert!(last < first, "{term}: {first} → {last}");
    }
}

#[test]
fn learned_weights_are_trained() {
    let _rng = exclusive();
    let cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    tch::manual_seed(4);
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let b = batch(&cfg, 5, learner.network());
    learner.update(&b, 0.01).unwrap();
    let r = learner.update(&b, 0.01).unwrap();
    let a = r.alpha.unwrap();
    assert!(a != 0.0);
    assert_eq!(r.betas.len(), 5);
    assert!((r.weight_impala - (-a).exp()).abs() < 1e-12);
    for ((t, beta), (t2, w)) in r.betas.iter().zip(&r.weights) {
        assert_eq!(t, t2);
        assert!((w - (-beta).exp()).abs() < 1e-12);
    }
}

#[test]
fn checkpoint_round_trip_is_bit_exact_and_corruption_is_an_error() {
    let _rng = exclusive();
    let cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    tch::manual_seed(1);
    let mut a = Learner::new(&cfg, Device::Cpu).unwrap();
    let b = batch(&cfg, 2, a.network());
    a.update(&b, 0.01).unwrap();
    a.update(&b, 0.01).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ckpt.safetensors");
    a.save(&path).unwrap();
    tch::manual_seed(77);
    let mut c = Learner::new(&cfg, Device::Cpu).unwrap();
    c.load(&path).unwrap();
    assert_eq!(c.updates(), 2);
    let run = |l: &Learner| {
        tch::no_grad(|| {
            l.network()
                .unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
                .unwrap()
        })
    };
    let (oa, oc) = (run(&a), run(&c));
    assert!(oa.policy_logits.equal(&oc.policy_logits));
    assert!(oa.local_map.unwrap().equal(&oc.local_map.unwrap()));
    // The optimiser state came back too: the next update is identical.
    let timeless = |r: UpdateReport| UpdateReport {
        timings: Default::default(),
        ..r
    };
    let ra = timeless(a.update(&b, 0.01).unwrap());
    let rc = timeless(c.update(&b, 0.01).unwrap());
    assert_eq!(ra, rc);
    assert!(run(&a).policy_logits.equal(&run(&c).policy_logits));

    // Inference copy: load_network and publish give the same outputs.
    a.save(&path).unwrap();
    let mut vs = nn::VarStore::new(Device::Cpu);
    let inference = Network::new(&vs.root(), &cfg).unwrap();
    load_network(&mut vs, &path).unwrap();
    let o = tch::no_grad(|| {
        inference
            .unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
            .unwrap()
    });
    assert!(o.policy_logits.equal(&run(&a).policy_logits));
    let mut vs2 = nn::VarStore::new(Device::Cpu);
    let inference2 = Network::new(&vs2.root(), &cfg).unwrap();
    a.publish(&mut vs2).unwrap();
    let o2 = tch::no_grad(|| {
        inference2
            .unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
            .unwrap()
    });
    assert!(o2.policy_logits.equal(&o.policy_logits));

    // Corruption: a flipped byte near the end (tensor data), a truncation, garbage.
    let bytes = std::fs::read(&path).unwrap();
    let bad = dir.path().join("bad.safetensors");
    let mut flipped = bytes.clone();
    let n = flipped.len();
    flipped[n - 5] ^= 0x40;
    std::fs::write(&bad, &flipped).unwrap();
    let before = run(&c).policy_logits;
    let e = c.load(&bad).unwrap_err();
    assert!(e.to_string().contains("checksum"), "{e}");
    assert!(
        run(&c).policy_logits.equal(&before),
        "a failed load must not change the learner"
    );
    std::fs::write(&bad, &bytes[..n / 2]).unwrap();
    assert!(matches!(c.load(&bad), Err(AgentError::Checkpoint { .. })));
    std::fs::write(&bad, b"not a checkpoint at all").unwrap();
    assert!(matches!(c.load(&bad), Err(AgentError::Checkpoint { .. })));
    assert!(matches!(
        c.load(dir.path().join("missing.safetensors")),
        Err(AgentError::Checkpoint { .. })
    ));
    // Another configuration: missing tensors.
    let mut plain =
        Learner::new(&tiny_cfg(AuxSet::none(), Weighting::Learned), Device::Cpu).unwrap();
    let e = plain.load(&path).unwrap_err();
    assert!(e.to_string().contains("different configuration"), "{e}");
}

/// A learner on the tiny network with every auxiliary term, and a batch for it.
fn tiny_learner_all_aux() -> (Learner, Batch) {
    let cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    tch::manual_seed(1);
    let l = Learner::new(&cfg, Device::Cpu).unwrap();
    let b = batch(&cfg, 2, l.network());
    (l, b)
}

/// Runs an update that must be refused; checks that no parameter moved and returns the error.
fn refused_update(l: &mut Learner, b: &Batch) -> AgentError {
    let before: Vec<Tensor> = l
        .network()
        .parameters()
        .iter()
        .map(|(_, t)| t.detach().copy())
        .collect();
    let e = l.update(b, 0.01).unwrap_err();
    assert_eq!(l.updates(), 0);
    for ((_, p), q) in l.network().parameters().iter().zip(&before) {
        assert!(p.equal(q));
    }
    e
}

#[test]
fn non_finite_gradient_with_a_finite_loss_skips_the_update() {
    let _rng = exclusive();
    let (mut l, b) = tiny_learner_all_aux();
    l.set_gradient_fault(true);
    let e = refused_update(&mut l, &b);
    assert!(
        matches!(&e, AgentError::NonFinite { what, .. } if what == "gradient norm"),
        "{e}"
    );
    // Without the fault the same batch updates normally.
    l.set_gradient_fault(false);
    assert_eq!(l.update(&b, 0.01).unwrap().updates, 1);
}

#[test]
fn non_finite_loss_skips_the_update() {
    let _rng = exclusive();
    let (mut l, mut b) = tiny_learner_all_aux();
    let _ = b.positions.as_mut().unwrap().get(1).get(1).fill_(f64::NAN);
    let e = refused_update(&mut l, &b);
    assert!(
        matches!(&e, AgentError::NonFinite { what, .. } if what == "total loss"),
        "{e}"
    );
}

#[test]
fn bad_inputs_are_errors_naming_the_input() {
    let _rng = exclusive();
    let cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    tch::manual_seed(1);
    let mut l = Learner::new(&cfg, Device::Cpu).unwrap();
    let net = l.network();
    let s = net.initial_state(2, Device::Cpu);
    let z = Tensor::zeros([2], (Kind::Int64, Device::Cpu));
    let obs = Tensor::zeros([2, 12, 15, 3], (Kind::Uint8, Device::Cpu));
    let e = net
        .step(
            &obs,
            &z,
            &z.to_kind(Kind::Float),
            &z.to_kind(Kind::Bool),
            &s,
        )
        .unwrap_err();
    assert!(e.to_string().starts_with("obs"), "{e}");
    let obs = Tensor::zeros([2, 12, 16, 3], (Kind::Uint8, Device::Cpu));
    let e = net
        .step(
            &obs,
            &(z.ones_like() * 9),
            &z.to_kind(Kind::Float),
            &z.to_kind(Kind::Bool),
            &s,
        )
        .unwrap_err();
    assert!(e.to_string().contains("prev_actions"), "{e}");
    let e = net
        .step(
            &obs,
            &z,
            &z.to_kind(Kind::Float),
            &z.to_kind(Kind::Bool),
            &net.initial_state(3, Device::Cpu),
        )
        .unwrap_err();
    assert!(e.to_string().contains("initial core state"), "{e}");
    let mut b = batch(&cfg, 1, l.network());
    b.local_maps = None;
    let e = l.update(&b, 0.01).unwrap_err();
    assert!(e.to_string().contains("local_maps"), "{e}");
    let bad_cfg = AgentConfig {
        discount: -0.1,
        ..cfg
    };
    assert!(matches!(
        Learner::new(&bad_cfg, Device::Cpu),
        Err(AgentError::InvalidConfig {
            field: "discount",
            ..
        })
    ));
}

#[test]
fn learning_rate_anneals_linearly() {
    let _rng = exclusive();
    assert_eq!(lr_at(0, 100, 0.5), 0.5);
    assert!((lr_at(25, 100, 0.5) - 0.375).abs() < 1e-15);
    assert_eq!(lr_at(100, 100, 0.5), 0.0);
    assert_eq!(lr_at(250, 100, 0.5), 0.0);
}

#[test]
fn global_norm_clipping_scales_the_rmsprop_step() {
    let _rng = exclusive();
    // Hand computation of one clipped TF-RMSProp step over the whole network:
    // g_c = g·c/‖g‖, ms = 0.99 + 0.01·g_c², θ ← θ − lr·g_c/√(ms + 0.1).
    let clip = 1e-3;
    let cfg = AgentConfig {
        grad_clip_norm: Some(clip),
        ..tiny_cfg(AuxSet::all(), Weighting::Learned)
    };
    let mut l = tiny_learner(&cfg, 9);
    let b = batch(&cfg, 10, l.network());
    let mut params: Vec<(String, Tensor)> = l.var_store().variables().into_iter().collect();
    params.sort_by(|x, y| x.0.cmp(&y.0));
    for (_, p) in params.iter_mut() {
        p.zero_grad();
    }
    l.losses(&b).unwrap().total.backward();
    let grads: Vec<Tensor> = params.iter().map(|(_, p)| p.grad().copy()).collect();
    let norm: f64 = grads
        .iter()
        .map(|g| value(&g.square().sum(Kind::Double)))
        .sum::<f64>()
        .sqrt();
    assert!(norm > clip * 10.0);
    let before: Vec<Tensor> = params.iter().map(|(_, p)| p.detach().copy()).collect();
    let lr = 0.05;
    let report = l.update(&b, lr).unwrap();
    assert!((report.grad_norm - norm).abs() < 1e-9 * norm);
    for (((name, p), g), p0) in params.iter().zip(&grads).zip(&before) {
        let gc = g * (clip / norm);
        let ms = gc.square() * 0.01 + 0.99;
        let want = p0 - gc * lr / (ms + 0.1).sqrt();
        assert!(max_abs_diff(&p.detach(), &want) < 1e-15, "{name}");
    }
}

#[test]
fn every_auxiliary_combination_builds_and_trains() {
    let _rng = exclusive();
    for bits in 0..16u32 {
        let aux = AuxSet {
            pose: bits & 1 != 0,
            consistency: bits & 2 != 0,
            map: bits & 4 != 0,
            reward: bits & 8 != 0,
        };
        for weighting in [Weighting::Learned, Weighting::Fixed] {
            let cfg = tiny_cfg(aux, weighting);
            tch::manual_seed(bits as i64);
            let mut l = Learner::new(&cfg, Device::Cpu).unwrap();
            let net = l.network();
            assert_eq!(
                net.initial_state(1, Device::Cpu).pose.is_some(),
                aux.has_pose_module()
            );
            let b = batch(&cfg, 3, net);
            let r = l.update(&b, 0.001).unwrap();
            let terms = AuxTerm::enabled(&cfg);
            assert_eq!(r.weights.len(), terms.len(), "{aux:?}");
            assert_eq!(r.map_loss.is_some(), aux.map);
            assert_eq!(r.consistency_loss.is_some(), aux.consistency);
            // α only where there is something to weight: plain IMPALA is eq. (4-5).
            let learned = matches!(weighting, Weighting::Learned);
            assert_eq!(r.alpha.is_some(), learned && aux.any(), "{aux:?}");
            assert!(r.total_loss.is_finite());
        }
    }
}

#[test]
fn actor_learner_loop_learns_a_bandit() {
    // End-to-end sign check: actors act with `step`, trajectories follow the scalable_agent
    // layout, and V-trace + the policy loss must raise the probability of the rewarded action.
    let _rng = exclusive();
    let cfg = AgentConfig {
        learning_rate: 0.01,
        ..tiny_cfg(AuxSet::none(), Weighting::Learned)
    };
    tch::manual_seed(12);
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let (h, w, a_n, t_len, b) = (cfg.obs_height, cfg.obs_width, cfg.num_actions, 4, 8);
    let good = 2i64;
    let obs = Tensor::zeros([b, h, w, 3], (Kind::Uint8, Device::Cpu));
    // Persistent actor state: last agent output, last env output, core state.
    let mut action = Tensor::zeros([b], (Kind::Int64, Device::Cpu));
    let mut logits = Tensor::zeros([b, a_n], (Kind::Float, Device::Cpu));
    let mut reward = Tensor::zeros([b], (Kind::Float, Device::Cpu));
    let mut done = Tensor::ones([b], (Kind::Bool, Device::Cpu));
    let mut state = learner.network().initial_state(b, Device::Cpu);
    let prob_good = |l: &Learner, s: &CoreState| {
        let z = Tensor::zeros([b], (Kind::Int64, Device::Cpu));
        let (o, _) = tch::no_grad(|| {
            l.network().step(
                &obs,
                &z,
                &z.to_kind(Kind::Float),
                &z.ones_like().to_kind(Kind::Bool),
                s,
            )
        })
        .unwrap();
        value(
            &o.policy_logits
                .softmax(-1, Kind::Float)
                .select(1, good)
                .mean(Kind::Float),
        )
    };
    let p0 = prob_good(&learner, &state);
    for _ in 0..80 {
        let initial_state = state.detach();
        let (mut acts, mut logs, mut rews, mut dns) = (
            vec![action.copy()],
            vec![logits.copy()],
            vec![reward.copy()],
            vec![done.copy()],
        );
        for _ in 0..t_len {
            let (out, next) = tch::no_grad(|| {
                learner
                    .network()
                    .step(&obs, &action, &reward, &done, &state)
            })
            .unwrap();
            state = next;
            action = out.action;
            logits = out.policy_logits;
            reward = action.eq(good).to_kind(Kind::Float); // env: reward of this action
            done = Tensor::zeros([b], (Kind::Bool, Device::Cpu));
            acts.push(action.copy());
            logs.push(logits.copy());
            rews.push(reward.copy());
            dns.push(done.copy());
        }
        let batch = Batch {
            obs: obs.unsqueeze(0).repeat([t_len + 1, 1, 1, 1, 1]),
            behaviour_logits: Tensor::stack(&logs, 0),
            actions: Tensor::stack(&acts, 0),
            rewards: Tensor::stack(&rews, 0),
            dones: Tensor::stack(&dns, 0),
            positions: None,
            yaw_bins: None,
            local_maps: None,
            level_ids: None,
            initial_state,
        };
        learner.update(&batch, cfg.learning_rate).unwrap();
    }
    let p1 = prob_good(&learner, &state);
    // Measured: 0.23 → 0.70; with the policy-loss sign flipped it fell to 0.08 (40 updates).
    assert!(p1 > 0.5 && p1 > p0 + 0.3, "π(good action): {p0} → {p1}");
}

#[test]
fn plain_impala_has_no_alpha_and_optimises_eq_4_5() {
    let _rng = exclusive();
    let cfg = tiny_cfg(AuxSet::none(), Weighting::Learned);
    let learner = tiny_learner(&cfg, 11);
    let names: Vec<String> = learner.var_store().variables().into_keys().collect();
    assert!(
        !names.iter().any(|n| n.starts_with("loss_weights")),
        "IMPALA builds no loss weight: {names:?}"
    );
    let b = batch(&cfg, 12, learner.network());
    let terms = learner.losses(&b).unwrap();
    // (4-5): λ_π L_π + λ_V L_V + λ_H L_H, nothing else.
    let eq_4_5 = &terms.policy * cfg.policy_cost
        + &terms.baseline * cfg.baseline_cost
        + &terms.entropy * cfg.entropy_cost;
    assert!((value(&terms.total) - value(&eq_4_5)).abs() < 1e-12);
    let mut learner = learner;
    let r = learner.update(&b, 0.01).unwrap();
    assert_eq!((r.alpha, r.betas.len(), r.weight_impala), (None, 0, 1.0));
}

#[test]
fn alpha_gradient_is_positive_for_a_negative_base_loss() {
    // ∂/∂α (L e^{−α} + α) = 1 − L e^{−α} > 0 for every α when L < 0: α has no lower bound in
    // eq. (4-9) as written once the RL loss is negative (the thesis-mode hazard).
    let base = Tensor::from_slice(&[-3.0f64]).squeeze();
    for a in [-5.0f64, 0.0, 5.0] {
        let alpha = Tensor::from_slice(&[a]).squeeze().set_requires_grad(true);
        losses::learned_weighting(&base, &alpha, &[]).backward();
        let g = value(&alpha.grad());
        assert!(
            (g - (1.0 + 3.0 * (-a).exp())).abs() < 1e-9 && g > 0.0,
            "α = {a}: {g}"
        );
    }
}

#[test]
fn learned_weights_without_alpha_keep_the_rl_loss_at_weight_one() {
    let _rng = exclusive();
    let mut cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    cfg.learn_alpha = false;
    let learner = tiny_learner(&cfg, 13);
    let b = batch(&cfg, 14, learner.network());
    let terms = learner.losses(&b).unwrap();
    // β_i = 0 at the start: total = L_IMPALA + Σ L_i.
    let aux: f64 = terms.aux.iter().map(|(_, l)| value(l)).sum();
    assert!((value(&terms.total) - value(&terms.impala) - aux).abs() < 1e-9);
    assert!(!learner
        .var_store()
        .variables()
        .contains_key("loss_weights.alpha"));
}

#[test]
fn thesis_aux_scale_keeps_the_per_sample_weight_at_any_batch_shape() {
    // Per sample, an auxiliary mean times the factor weighs factor / (T·B) against a summed
    // RL term's 1: the same at 8 × 20 as at the thesis's 16 × 100.
    let per_sample = |scale: AuxScale, t: i64, b: i64| scale.factor(t * b) / (t * b) as f64;
    let thesis = per_sample(AuxScale::Thesis, 100, 16);
    assert!((thesis - 1.0 / 1600.0).abs() < 1e-15);
    assert!((per_sample(AuxScale::Thesis, 20, 8) - thesis).abs() < 1e-15);
    assert_eq!(AuxScale::Thesis.factor(1600), AuxScale::Mean.factor(1600));
    // As written (means), the balance moves with the batch: 10× more aux weight at 8 × 20.
    assert!(
        (per_sample(AuxScale::Mean, 20, 8) / per_sample(AuxScale::Mean, 100, 16) - 10.0).abs()
            < 1e-9
    );
    assert_eq!(per_sample(AuxScale::Sum, 20, 8), 1.0);
}

#[test]
fn aux_scale_multiplies_the_auxiliary_terms_in_the_total() {
    let _rng = exclusive();
    let fixed = Weighting::Fixed;
    let mut cfg = tiny_cfg(AuxSet::all(), fixed);
    let mean = tiny_learner(&cfg, 15);
    let b = batch(&cfg, 16, mean.network());
    let t_mean = mean.losses(&b).unwrap();
    cfg.aux_scale = AuxScale::Sum;
    let sum = tiny_learner(&cfg, 15);
    let t_sum = sum.losses(&b).unwrap();
    let n = ((T1 - 1) * B) as f64;
    let aux: f64 = t_mean.aux.iter().map(|(_, l)| value(l)).sum();
    assert!((value(&t_mean.total) - value(&t_mean.impala) - aux).abs() < 1e-9);
    assert!((value(&t_sum.total) - value(&t_sum.impala) - n * aux).abs() < 1e-8);
}

#[test]
fn encoder_layer_norm_gives_every_frame_mean_0_and_variance_1() {
    let _rng = exclusive();
    let mut cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    let obs = |cfg: &AgentConfig| {
        Tensor::randint(
            256,
            [5, cfg.obs_height, cfg.obs_width, 3],
            (Kind::Uint8, Device::Cpu),
        )
    };
    let plain = tiny_learner(&cfg, 31);
    let x = obs(&cfg);
    let raw = plain.network().encode(&x); // [5, E]
    cfg.encoder_layer_norm = true;
    let normed = tiny_learner(&cfg, 31).network().encode(&x);
    let (mean, var) = (
        normed.mean_dim(1, false, Kind::Double),
        normed.var_dim(1, false, false),
    );
    assert!(f64::try_from(mean.abs().max()).unwrap() < 1e-6);
    assert!(f64::try_from((var - 1.0).abs().max()).unwrap() < 1e-3);
    // Same weights: the normalised output is the plain one standardised per frame.
    let mu = raw.mean_dim(1, true, Kind::Double);
    let sd = (raw.var_dim(1, false, true) + 1e-5).sqrt();
    let expected = (&raw - mu) / sd;
    assert!(f64::try_from((expected - &normed).abs().max()).unwrap() < 1e-6);
    assert!(f64::try_from(raw.mean_dim(1, false, Kind::Double).abs().max()).unwrap() > 1e-3);
}

#[test]
fn lambdas_multiply_their_own_term_under_fixed_and_learned_weights() {
    let _rng = exclusive();
    for weighting in [Weighting::Fixed, Weighting::Learned] {
        let mut cfg = tiny_cfg(AuxSet::all(), weighting);
        let one = tiny_learner(&cfg, 15);
        let b = batch(&cfg, 16, one.network());
        let t_one = one.losses(&b).unwrap();
        cfg.lambdas.map = 0.25;
        let t_quarter = tiny_learner(&cfg, 15).losses(&b).unwrap();
        let map = t_one.aux.iter().find(|(t, _)| *t == AuxTerm::Map).unwrap();
        // α = β = 0 at the start, so e^{−β} = 1 and the totals differ by (0.25 − 1)·L_map.
        let diff = value(&t_quarter.total) - value(&t_one.total);
        assert!(
            (diff + 0.75 * value(&map.1)).abs() < 1e-9,
            "{weighting:?}: {diff} vs {}",
            -0.75 * value(&map.1)
        );
    }
}

#[test]
fn reward_balance_switches_the_learners_reward_term_to_the_balanced_loss() {
    let _rng = exclusive();
    let aux = AuxSet {
        reward: true,
        ..AuxSet::none()
    };
    let mut cfg = tiny_cfg(aux, Weighting::Learned);
    let reward_term = |cfg: &AgentConfig, rewards: Option<f64>| {
        let learner = tiny_learner(cfg, 21);
        let mut b = batch(cfg, 22, learner.network());
        if let Some(r) = rewards {
            b.rewards = b.rewards.full_like(r);
        }
        let terms = learner.losses(&b).unwrap();
        let (_, l) = terms
            .aux
            .iter()
            .find(|(t, _)| *t == AuxTerm::Reward)
            .unwrap();
        value(l)
    };
    let plain = reward_term(&cfg, None);
    cfg.reward_balance = true;
    let balanced = reward_term(&cfg, None);
    // The batch has both classes ({−0.5, 0.5, 1.5}): the weighting changes the term …
    assert!((plain - balanced).abs() > 1e-4, "{plain} vs {balanced}");
    // … and with one class only it is the plain mean.
    let one_class = reward_term(&cfg, Some(-0.5));
    cfg.reward_balance = false;
    assert!((one_class - reward_term(&cfg, Some(-0.5))).abs() < 1e-12);
}

#[test]
fn diagnosed_update_reports_each_terms_encoder_and_core_gradient_and_the_gate_gain() {
    let _rng = exclusive();
    let cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    let mut learner = tiny_learner(&cfg, 17);
    let b = batch(&cfg, 18, learner.network());
    let plain = learner.update(&b, 0.0).unwrap();
    assert!(plain.encoder_grad_norms.is_empty());
    let r = learner.update_diagnosed(&b, 0.0, true).unwrap();
    let names: Vec<&str> = r
        .encoder_grad_norms
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    assert_eq!(names, EVERY_TERM);
    assert!(r
        .encoder_grad_norms
        .iter()
        .all(|(_, g)| g.is_finite() && *g > 0.0));
    // The core gets the same terms; only the map decoder's loss does not pass through it.
    let core: Vec<&str> = r.core_grad_norms.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(core, EVERY_TERM);
    for (name, g) in &r.core_grad_norms {
        let through_core = !matches!(
            name.as_str(),
            "map" | "position" | "yaw" | "consistency" | "reward"
        );
        assert!(g.is_finite() && (*g > 0.0) == through_core, "{name}: {g}");
    }
    let gain = r
        .core_gate_gain
        .expect("a diagnosed update reports the gate gain");
    assert!(gain > 0.0 && gain <= 1.0, "{gain}");
    assert!(plain.core_grad_norms.is_empty() && plain.core_gate_gain.is_none());
    let tags: Vec<String> = r.metrics().into_iter().map(|(t, _)| t).collect();
    assert!(tags.contains(&"grad_core/policy".to_string()));
    assert!(tags.contains(&"charts/core_gate_gain".to_string()));
    // The diagnosis does not change the update: same loss at lr 0 twice.
    assert!((r.total_loss - plain.total_loss).abs() < 1e-9);
    assert!(r.explained_variance.is_finite() && r.mean_abs_advantage > 0.0);
}

/// Appendix A sizes on small frames, float, built from torch seed `seed`.
fn position_outputs(position_bias: f64, seed: i64) -> Tensor {
    let cfg = AgentConfig {
        position_bias,
        obs_height: 12,
        obs_width: 16,
        ..AgentConfig::default()
    };
    tch::manual_seed(seed);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = Network::new(&vs.root(), &cfg).unwrap();
    let b = batch(&cfg, seed + 100, &net);
    let out = net
        .unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
        .unwrap();
    out.position.unwrap().reshape([-1, 3]) // [T1·B, 3]
}

/// Outputs (of 3) that are 0 for every sample: a ReLU that gets no gradient.
fn dead_position_outputs(position: &Tensor) -> i64 {
    i64::try_from(position.amax([0], false).le(0.0).sum(Kind::Int64)).unwrap()
}

#[test]
fn position_head_outputs_start_alive() {
    let _rng = exclusive();
    let dead_with_zero_bias: i64 = (0..8)
        .map(|seed| dead_position_outputs(&position_outputs(0.0, seed)))
        .sum();
    // The failure the positive bias prevents (seen in a 10^7-frame run: the y output dead).
    assert!(
        dead_with_zero_bias > 0,
        "zero-bias init never started a dead output"
    );
    for seed in 0..8 {
        let p = position_outputs(AgentConfig::default().position_bias, seed);
        assert_eq!(dead_position_outputs(&p), 0, "seed {seed}");
        assert!(value(&p.min()) > 0.5, "seed {seed}: {}", value(&p.min()));
    }
}

/// Each parameter's change in one update of `learner` on `b`, by name.
fn one_update_steps(learner: &mut Learner, b: &Batch) -> Vec<(String, Tensor)> {
    let before: Vec<(String, Tensor)> = learner
        .network()
        .parameters()
        .iter()
        .map(|(n, p)| (n.clone(), p.detach().copy()))
        .collect();
    learner.update(b, 0.01).unwrap();
    let after = learner.network().parameters();
    before
        .into_iter()
        .zip(after)
        .map(|((n, p0), (_, p1))| (n, p1.detach() - p0))
        .collect()
}

/// A 10× rate in `fast` moves the parameters under `prefix` 10× as far in one update and
/// every other parameter exactly as far; returns how many parameters `prefix` has.
fn check_lr_scale(fast: AgentConfig, prefix: &str) -> usize {
    let base = tiny_cfg(AuxSet::all(), Weighting::Learned);
    let mut plain = tiny_learner(&base, 6);
    let mut fast = tiny_learner(&fast, 6);
    // The same weights and batch for both, whatever else drew from torch's generator.
    tch::no_grad(|| {
        for ((_, p), (_, q)) in plain
            .network()
            .parameters()
            .iter()
            .zip(fast.network().parameters())
        {
            q.shallow_clone().copy_(p);
        }
    });
    let b = batch(&base, 7, plain.network());
    let (plain, fast) = (
        one_update_steps(&mut plain, &b),
        one_update_steps(&mut fast, &b),
    );
    let mut scaled = 0;
    for ((name, d1), (_, d10)) in plain.iter().zip(&fast) {
        if name.starts_with(prefix) {
            scaled += 1;
            assert!(value(&d1.abs().max()) > 0.0, "{name} did not move");
            assert!(max_abs_diff(&(d1 * 10.0), d10) < 1e-12, "{name}");
        } else {
            let diff = max_abs_diff(d1, d10);
            assert!(
                diff < 1e-15,
                "{name} changed with the rate of {prefix}* (by {diff:e})"
            );
        }
    }
    scaled
}

#[test]
fn lr_scales_multiply_only_the_steps_of_their_own_part() {
    let _rng = exclusive();
    let base = || tiny_cfg(AuxSet::all(), Weighting::Learned);
    let value_head = AgentConfig {
        baseline_lr_scale: 10.0,
        ..base()
    };
    assert_eq!(
        check_lr_scale(value_head, "heads.baseline."),
        2,
        "weight, bias"
    );
    let core = AgentConfig {
        core_lr_scale: 10.0,
        ..base()
    };
    assert_eq!(check_lr_scale(core, "core."), 2, "the LSTM's kernel, bias");
}

#[test]
fn live_fraction_counts_units_that_vary_over_the_batch() {
    // [T+1 = 3, B = 2, U = 4]; the last step (index 2) is not a learner step.
    // unit 0 varies; unit 1 is constant; unit 2 varies only at step 2; unit 3 by 1e-4.
    let mut v = Vec::new();
    for t in 0..3 {
        for b in 0..2 {
            let k = (2 * t + b) as f64;
            v.extend([k, 0.7, if t == 2 { 5.0 } else { 0.0 }, 1e-4 * k]);
        }
    }
    let x = Tensor::from_slice(&v).view([3, 2, 4]);
    assert_eq!(crate::learner::live_fraction(&x), 0.25);
    let (mut learner, b) = tiny_learner_all_aux();
    let r = learner.update(&b, 0.001).unwrap();
    let tags: Vec<String> = r.metrics().into_iter().map(|(k, _)| k).collect();
    assert!(
        tags.contains(&"charts/live_core_units".to_string()),
        "{tags:?}"
    );
    assert!(
        r.live_core_units > 0.5 && r.live_encoder_units > 0.0,
        "{r:?}"
    );
}

#[test]
fn head_skip_heads_read_the_core_and_the_encoder() {
    let _rng = exclusive();
    let mut cfg = tiny_cfg(AuxSet::all(), Weighting::Learned);
    cfg.head_skip = true;
    let learner = tiny_learner(&cfg, 41);
    let net = learner.network();
    let b = batch(&cfg, 43, net);
    let out = net
        .unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
        .unwrap();
    let param = |name: &str| {
        let (_, t) = net.parameters().iter().find(|(n, _)| n == name).unwrap();
        t.shallow_clone()
    };
    let (h, e) = (cfg.sizes.core_hidden, cfg.sizes.encoder_out);
    for (head, got) in [
        ("policy", out.policy_logits.shallow_clone()),
        ("baseline", out.baseline.unsqueeze(-1)),
    ] {
        let w = param(&format!("heads.{head}.weight")); // [out, H + E]
        assert_eq!(w.size()[1], h + e);
        let bias = param(&format!("heads.{head}.bias"));
        let core_only = out.core_output.matmul(&w.narrow(1, 0, h).tr()) + bias;
        let want = &core_only + out.encoded.matmul(&w.narrow(1, h, e).tr());
        assert!(f64::try_from((&want - &got).abs().max()).unwrap() < 1e-9);
        // The encoder's share is not zero: dropping it changes the output.
        assert!(f64::try_from((&core_only - &got).abs().max()).unwrap() > 1e-6);
    }
}
