//! Learner-step and inference timings of the full IMPALA-LM network (Appendix A sizes) for the
//! three layouts: fp32 NCHW (reference), channels-last, channels-last + bf16 encoder.
//! `cargo bench -p agent --bench learner` (env `AGENT_BENCH_THREADS`, default 2;
//! `AGENT_BENCH_DEVICE=cuda` to time on a GPU; `AGENT_BENCH_UPDATES`, default 3;
//! `AGENT_BENCH_LAYOUTS=bf16` to time only matching layouts; `AGENT_BENCH_BREAKDOWN=1` for the
//! encoder / unroll / backward split; `AGENT_BENCH_RETAIN_MEMORY=0` for glibc's default of
//! unmapping freed blocks, the behaviour before `agent::retain_freed_memory`;
//! `AGENT_BENCH_CHECKSUM=1` prints each update's losses and a parameter checksum instead of
//! timings: with 1 thread they must not depend on `AGENT_BENCH_RETAIN_MEMORY`).

use std::time::Instant;

use agent::{set_torch_threads, AgentConfig, Batch, Learner};
use tch::{Device, Kind, Tensor};

const T1: i64 = 101;
const B: i64 = 16;

fn batch(cfg: &AgentConfig, learner: &Learner, device: Device) -> Batch {
    tch::manual_seed(1);
    let f = (Kind::Float, device);
    let s2 = cfg.map_size * cfg.map_size;
    Batch {
        obs: Tensor::randint(
            256,
            [T1, B, cfg.obs_height, cfg.obs_width, 3],
            (Kind::Uint8, device),
        ),
        behaviour_logits: Tensor::randn([T1, B, cfg.num_actions], f),
        actions: Tensor::randint(cfg.num_actions, [T1, B], (Kind::Int64, device)),
        rewards: Tensor::randint(2, [T1, B], f),
        dones: Tensor::rand([T1, B], f).lt(0.01),
        positions: Some(Tensor::rand([T1, B, 3], f) * 1000.0),
        yaw_bins: Some(Tensor::randint(12, [T1, B], (Kind::Int64, device))),
        local_maps: Some(Tensor::randint(2, [T1, B, s2], f)),
        level_ids: Some(Tensor::zeros([T1, B], (Kind::Int64, device))),
        initial_state: learner.network().initial_state(B, device),
    }
}

/// The layouts to time: all three, or those whose name contains `AGENT_BENCH_LAYOUTS`.
fn layouts() -> Vec<(&'static str, bool, bool)> {
    let filter = std::env::var("AGENT_BENCH_LAYOUTS").unwrap_or_default();
    [
        ("fp32 NCHW", false, false),
        ("fp32 channels-last", true, false),
        ("bf16 channels-last", true, true),
    ]
    .into_iter()
    .filter(|(n, _, _)| n.contains(filter.as_str()))
    .collect()
}

/// CPU seconds used by the whole process so far (utime + stime of `/proc/self/stat`, clock
/// ticks of 1/100 s): on a shared machine this, not wall time, says what the work costs.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // fields after the ")" that closes the command name: state is field 3, utime 14, stime 15
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|x| x.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

/// The thesis network in one layout, seeded, with a fixed random batch.
fn seeded_learner(
    channels_last: bool,
    bf16: bool,
    device: Device,
) -> Result<(Learner, Batch), agent::AgentError> {
    let cfg = AgentConfig {
        channels_last,
        bf16,
        ..AgentConfig::default()
    };
    tch::manual_seed(0);
    let learner = Learner::new(&cfg, device)?;
    let b = batch(&cfg, &learner, device);
    Ok((learner, b))
}

/// Losses, gradient norm and Σ|parameters| after each of `updates` bf16 channels-last updates
/// on the bench's fixed batch (AGENT_BENCH_CHECKSUM=1): equal output = equal arithmetic.
fn checksum(device: Device, updates: usize) -> Result<(), agent::AgentError> {
    let (mut learner, b) = seeded_learner(true, true, device)?;
    for i in 0..updates {
        let r = learner.update(&b, 0.00048)?;
        let sum: f64 = learner
            .network()
            .parameters()
            .iter()
            .map(|(_, p)| f64::try_from(p.abs().sum(Kind::Double)).unwrap_or(f64::NAN))
            .sum();
        println!(
            "update {i}: total {:.9} policy {:.9} grad_norm {:.9} |params| {sum:.9}",
            r.total_loss, r.policy_loss, r.grad_norm
        );
    }
    Ok(())
}

/// Where a learner step's time goes, per layout (AGENT_BENCH_BREAKDOWN=1): encoder forward,
/// encoder forward + backward, whole-network unroll forward, losses + backward.
fn breakdown(device: Device, reps: usize) -> Result<(), agent::AgentError> {
    println!("| layout | encoder fwd | encoder fwd+bwd | unroll fwd | losses+bwd | (wall s / process CPU s, mean of {reps}) |");
    println!("|---|---|---|---|---|---|");
    for (name, channels_last, bf16) in layouts() {
        let (learner, b) = seeded_learner(channels_last, bf16, device)?;
        let cfg = learner.config().clone();
        let net = learner.network();
        let obs = b.obs.reshape([T1 * B, cfg.obs_height, cfg.obs_width, 3]);
        let time = |f: &dyn Fn()| {
            f(); // warm-up
            let (w0, c0) = (Instant::now(), cpu_seconds());
            for _ in 0..reps {
                f();
            }
            (
                w0.elapsed().as_secs_f64() / reps as f64,
                (cpu_seconds() - c0) / reps as f64,
            )
        };
        let enc_fwd = time(&|| {
            let _ = tch::no_grad(|| net.encode(&obs))
                .sum(Kind::Float)
                .double_value(&[]);
        });
        let enc_bwd = time(&|| net.encode(&obs).sum(Kind::Float).backward());
        let unroll = time(&|| {
            let out = tch::no_grad(|| {
                net.unroll(&b.obs, &b.actions, &b.rewards, &b.dones, &b.initial_state)
            })
            .unwrap();
            let _ = out.baseline.sum(Kind::Float).double_value(&[]);
        });
        let loss_bwd = time(&|| learner.losses(&b).unwrap().total.backward());
        let f = |(w, c): (f64, f64)| format!("{w:.2} / {c:.2}");
        println!(
            "| {name} | {} | {} | {} | {} | |",
            f(enc_fwd),
            f(enc_bwd),
            f(unroll),
            f(loss_bwd)
        );
    }
    Ok(())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() -> Result<(), agent::AgentError> {
    let retain = std::env::var("AGENT_BENCH_RETAIN_MEMORY").map_or(true, |v| v != "0");
    if retain {
        agent::retain_freed_memory();
    }
    let threads: usize = std::env::var("AGENT_BENCH_THREADS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let updates: usize = std::env::var("AGENT_BENCH_UPDATES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let device = match std::env::var("AGENT_BENCH_DEVICE").as_deref() {
        Ok("cuda") => agent::cuda_device().unwrap_or_else(|why| {
            eprintln!("AGENT_BENCH_DEVICE=cuda: {why}");
            std::process::exit(2)
        }),
        _ => Device::Cpu,
    };
    set_torch_threads(threads);
    if std::env::var("AGENT_BENCH_BREAKDOWN").is_ok() {
        return breakdown(device, updates);
    }
    if std::env::var("AGENT_BENCH_CHECKSUM").is_ok() {
        return checksum(device, updates);
    }
    println!("agent learner bench: device {device:?}, {threads} torch threads, batch {B}×{T1}, {updates} timed updates, freed memory retained: {retain}");
    let vs = tch::nn::VarStore::new(Device::Cpu);
    let params = agent::Network::new(&vs.root(), &AgentConfig::default())?.parameter_count();
    println!("network parameters: {params}");
    println!("| layout | learner step, wall s (median) | learner step, process CPU s (mean) | inference B=1, wall ms | inference B=20, wall ms |");
    println!("|---|---|---|---|---|");
    for (name, channels_last, bf16) in layouts() {
        let (mut learner, b) = seeded_learner(channels_last, bf16, device)?;
        let cfg = learner.config().clone();
        learner.update(&b, 1e-4)?; // warm-up (oneDNN primitive creation)
        let mut times = Vec::new();
        let cpu0 = cpu_seconds();
        for _ in 0..updates {
            let t = Instant::now();
            let r = learner.update(&b, 1e-4)?;
            if device.is_cuda() {
                tch::Cuda::synchronize(0);
            }
            times.push(t.elapsed().as_secs_f64());
            assert!(r.total_loss.is_finite());
        }
        let cpu_per_update = (cpu_seconds() - cpu0) / updates as f64;
        let net = learner.network();
        let infer = |batch: i64, iters: usize| -> Result<f64, agent::AgentError> {
            let obs = Tensor::randint(
                256,
                [batch, cfg.obs_height, cfg.obs_width, 3],
                (Kind::Uint8, device),
            );
            let a = Tensor::zeros([batch], (Kind::Int64, device));
            let r = Tensor::zeros([batch], (Kind::Float, device));
            let d = Tensor::zeros([batch], (Kind::Bool, device));
            let mut state = net.initial_state(batch, device);
            let mut ts = Vec::new();
            for i in 0..iters + 3 {
                let t = Instant::now();
                let (out, s) = tch::no_grad(|| net.step(&obs, &a, &r, &d, &state))?;
                let _ = i64::try_from(out.action.get(0))?; // forces completion
                if i >= 3 {
                    ts.push(t.elapsed().as_secs_f64() * 1e3);
                }
                state = s;
            }
            Ok(median(ts))
        };
        let i1 = infer(1, 50)?;
        let i20 = infer(20, 20)?;
        println!(
            "| {name} | {:.2} | {cpu_per_update:.2} | {i1:.2} | {i20:.2} |",
            median(times)
        );
    }
    Ok(())
}
