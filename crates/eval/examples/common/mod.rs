//! What the probe examples share: `NAME RUN_OR_CKPT [TASK] [WORLDS] [SEED]` and the agent.

use std::path::PathBuf;

use tch::Device;

/// A probe's command line, parsed, with the checkpoint loaded (one torch thread, torch's
/// generator seeded).
pub struct Probe {
    pub task: lab::TaskConfig,
    pub worlds: usize,
    pub seed: u64,
    pub agent: eval::CheckpointAgent,
}

/// Parses `RUN_OR_CKPT [TASK] [WORLDS] [SEED]` (defaults stage1, 16, 12345) for `name`.
pub fn probe(name: &str) -> Result<Probe, Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first().map(PathBuf::from) else {
        return Err(format!("usage: {name} RUN_OR_CKPT [TASK] [WORLDS] [SEED]").into());
    };
    let task_name = args.get(1).map_or("stage1", String::as_str);
    let worlds: usize = args.get(2).map_or(Ok(16), |s| s.parse())?;
    let seed: u64 = args.get(3).map_or(Ok(12345), |s| s.parse())?;
    tch::set_num_threads(1);
    let task = lab::TaskConfig::named(task_name)?;
    let agent = eval::CheckpointAgent::load(&path, &task, Device::Cpu, false)?;
    tch::manual_seed(seed as i64);
    Ok(Probe {
        task,
        worlds,
        seed,
        agent,
    })
}
