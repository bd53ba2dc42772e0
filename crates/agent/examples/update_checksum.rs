//! Prints the losses and a parameter checksum after each of a few learner updates on a fixed
//! random batch (thesis network, bf16 channels-last, 1 torch thread: deterministic on a CPU).
//! Two processes that differ only in `RETAIN=0|1` (glibc's default vs
//! `agent::retain_freed_memory`) must print the same numbers.
use agent::{AgentConfig, Batch, Learner};
use tch::{Device, Kind, Tensor};

fn main() -> Result<(), agent::AgentError> {
    if std::env::var("RETAIN").map_or(true, |v| v != "0") {
        agent::retain_freed_memory();
    }
    agent::set_torch_threads(1);
    let (t1, b) = (21, 8);
    let cfg = AgentConfig {
        channels_last: true,
        bf16: true,
        ..AgentConfig::default()
    };
    tch::manual_seed(0);
    let mut learner = Learner::new(&cfg, Device::Cpu)?;
    tch::manual_seed(1);
    let f = (Kind::Float, Device::Cpu);
    let u8s = (Kind::Uint8, Device::Cpu);
    let i64s = (Kind::Int64, Device::Cpu);
    let s2 = cfg.map_size * cfg.map_size;
    let batch = Batch {
        obs: Tensor::randint(256, [t1, b, cfg.obs_height, cfg.obs_width, 3], u8s),
        behaviour_logits: Tensor::randn([t1, b, cfg.num_actions], f),
        actions: Tensor::randint(cfg.num_actions, [t1, b], i64s),
        rewards: Tensor::randint(2, [t1, b], f),
        dones: Tensor::rand([t1, b], f).lt(0.05),
        positions: Some(Tensor::rand([t1, b, 3], f) * 1000.0),
        yaw_bins: Some(Tensor::randint(12, [t1, b], i64s)),
        local_maps: Some(Tensor::randint(2, [t1, b, s2], f)),
        level_ids: Some(Tensor::zeros([t1, b], i64s)),
        initial_state: learner.network().initial_state(b, Device::Cpu),
    };
    for i in 0..5 {
        let r = learner.update(&batch, 0.00048)?;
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
