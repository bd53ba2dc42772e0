//! Set-up of a run: the task, the device, the output directories, and the learner — fresh,
//! resumed from the newest usable checkpoint, or started from another run's network.

use std::path::Path;

use rand::SeedableRng;
use tch::Device;

use super::persist::resume_from;
use super::TrainOptions;
use crate::batch::agent_config;
use crate::checkpoint::CheckpointDir;
use crate::config::{DeviceKind, ExperimentConfig};
use crate::error::TrainError;
use crate::output::{atomic_write, truncate_jsonl_after, RunDir};

/// What the run is built on, fixed for its whole length.
pub(super) struct Prepared {
    pub task: lab::TaskConfig,
    pub device: Device,
    pub acfg: agent::AgentConfig,
    pub run: RunDir,
    pub ckdir: CheckpointDir,
}

/// Where a run stands besides the learner's tensors: what a checkpoint records.
pub(super) struct Position {
    pub frames: u64,
    pub steps: u64,
    /// Episodes finished up to the checkpoint.
    pub episodes: u64,
    /// Wall seconds of earlier sessions.
    pub wall_offset: f64,
    pub skipped: u64,
    pub rng: rand_pcg::Pcg64,
}

/// Resolves a task name or a task TOML file.
pub fn resolve_task(task: &str) -> Result<lab::TaskConfig, TrainError> {
    let path = Path::new(task);
    let result = if task.ends_with(".toml") || path.is_file() {
        lab::TaskConfig::from_file(path)
    } else {
        lab::TaskConfig::named(task)
    };
    result.map_err(|e| TrainError::Task {
        task: task.into(),
        message: e.to_string(),
    })
}

/// The device of inference and learner.
pub fn device_of(kind: DeviceKind) -> Result<Device, TrainError> {
    match kind {
        DeviceKind::Cpu => Ok(Device::Cpu),
        DeviceKind::Cuda => agent::cuda_device().map_err(TrainError::NoCuda),
    }
}

pub(super) fn agent_error(e: agent::AgentError) -> TrainError {
    TrainError::Agent(e.to_string())
}

/// Parses and checks everything the run is built on; creates the output directory.
pub(super) fn prepare(cfg: &ExperimentConfig, resume: bool) -> Result<Prepared, TrainError> {
    let mut task = resolve_task(&cfg.task)?;
    if task.action_repeat as usize != cfg.hyper.action_repeat {
        tracing::info!(
            "task `{}` has action_repeat {}; the experiment's hyper.action_repeat = {} applies",
            task.name,
            task.action_repeat,
            cfg.hyper.action_repeat
        );
        task.action_repeat = cfg.hyper.action_repeat as u32;
    }
    task.validate().map_err(|e| TrainError::Task {
        task: cfg.task.clone(),
        message: e.to_string(),
    })?;
    let device = device_of(cfg.device)?;
    if cfg.net.bf16 && device == Device::Cpu && !crate::config::native_bf16() {
        tracing::warn!(
            "net.bf16 = true, but this CPU has no native bf16 (AVX512-BF16): the encoder's \
             bf16 convolutions are emulated, many times slower than f32; to train in f32, pass \
             --set net.bf16=false (a resumed run keeps its f32 weights either way)"
        );
    }
    let acfg = agent_config(
        cfg,
        task.observation.height,
        task.observation.width,
        task.local_map.size,
    );
    acfg.validate().map_err(agent_error)?;
    let run = RunDir::new(&cfg.out);
    if run.holds_run() && !resume {
        return Err(TrainError::OutputExists {
            dir: cfg.out.clone(),
        });
    }
    run.create().map_err(|e| TrainError::io(run.root(), e))?;
    let ckdir = CheckpointDir::new(run.checkpoints(), cfg.keep_checkpoints);
    Ok(Prepared {
        task,
        device,
        acfg,
        run,
        ckdir,
    })
}

/// The learner on this thread, seeded: fresh, resumed (metrics written after the checkpoint
/// are dropped: they describe lost work) or initialised from `opts.init_from`. Writes the run's
/// `config.toml`.
pub(super) fn start_learner(
    opts: &TrainOptions,
    prep: &Prepared,
) -> Result<(agent::Learner, Position), TrainError> {
    let cfg = &opts.config;
    let run = &prep.run;
    crate::threads::set_torch_threads(cfg.threads.learner);
    tch::manual_seed(cfg.seed as i64);
    let mut learner = agent::Learner::new(&prep.acfg, prep.device).map_err(agent_error)?;
    let mut pos = Position {
        frames: 0,
        steps: 0,
        episodes: 0,
        wall_offset: 0.0,
        skipped: 0,
        rng: rand_pcg::Pcg64::seed_from_u64(cfg.seed),
    };
    let truncate = |frames| -> Result<(), TrainError> {
        truncate_jsonl_after(&run.learner(), frames)
            .map_err(|e| TrainError::io(run.learner(), e))?;
        truncate_jsonl_after(&run.episodes(), frames)
            .map_err(|e| TrainError::io(run.episodes(), e))?;
        Ok(())
    };
    if opts.resume && !prep.ckdir.list()?.is_empty() {
        let (meta, path) = resume_from(&mut learner, &prep.ckdir, cfg)?;
        tracing::info!(
            "resuming from {} at {} frames, step {}",
            path.display(),
            meta.frames,
            meta.steps
        );
        pos = Position {
            frames: meta.frames,
            steps: meta.steps,
            episodes: meta.episodes,
            wall_offset: meta.wall_s,
            skipped: meta.skipped_updates,
            rng: meta.rng,
        };
        truncate(pos.frames)?;
    } else if opts.resume {
        tracing::info!(
            "--resume: no checkpoint in {} yet, starting fresh",
            run.checkpoints().display()
        );
        // A run killed before its first checkpoint left metrics of lost work: drop them, or
        // the fresh start would repeat their steps.
        truncate(0)?;
    } else if let Some(init) = &opts.init_from {
        learner.load(init).map_err(agent_error)?;
        tracing::info!("starting from the network of {}", init.display());
    }
    atomic_write(&run.config(), cfg.to_toml().as_bytes())
        .map_err(|e| TrainError::io(run.config(), e))?;
    Ok((learner, pos))
}
