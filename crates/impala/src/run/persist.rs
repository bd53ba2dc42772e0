//! Checkpoints of a run: the learner's tensors and the run's position in one file, written
//! atomically by [`CheckpointDir`]; on resume the newest usable one, refusing corrupt files and
//! ones of a different experiment.

use std::path::PathBuf;

use super::prepare::Position;
use crate::checkpoint::{Checkpoint, CheckpointDir, CheckpointMeta, FORMAT_VERSION};
use crate::config::ExperimentConfig;
use crate::error::{CheckpointError, TrainError};

/// The checkpoint record of `pos` (with `episodes` finished and `env_frames` generated so far)
/// at `wall_s` seconds of the run.
pub(super) fn meta_at(
    cfg: &ExperimentConfig,
    pos: &Position,
    episodes: u64,
    wall_s: f64,
    env_frames: u64,
) -> CheckpointMeta {
    CheckpointMeta {
        format: FORMAT_VERSION,
        frames: pos.frames,
        steps: pos.steps,
        env_frames,
        episodes,
        wall_s,
        skipped_updates: pos.skipped,
        rng: pos.rng.clone(),
        config: cfg.to_toml(),
    }
}

/// Fields that must agree between a checkpoint and the run resuming from it.
fn mismatch(saved: &ExperimentConfig, now: &ExperimentConfig) -> Option<String> {
    let checks = [
        (
            "task",
            saved.task == now.task,
            format!("{} vs {}", saved.task, now.task),
        ),
        (
            "variant",
            saved.variant == now.variant,
            format!("{:?} vs {:?}", saved.variant, now.variant),
        ),
        (
            "aux",
            saved.active_aux() == now.active_aux(),
            format!("{:?} vs {:?}", saved.active_aux(), now.active_aux()),
        ),
        (
            "weights",
            saved.weights == now.weights,
            format!("{:?} vs {:?}", saved.weights, now.weights),
        ),
        (
            "net.size",
            saved.net.size == now.net.size,
            format!("{:?} vs {:?}", saved.net.size, now.net.size),
        ),
        (
            "hyper.action_repeat",
            saved.hyper.action_repeat == now.hyper.action_repeat,
            format!(
                "{} vs {}",
                saved.hyper.action_repeat, now.hyper.action_repeat
            ),
        ),
    ];
    checks
        .into_iter()
        .find(|(_, same, _)| !same)
        .map(|(field, _, values)| format!("`{field}` differs (checkpoint vs this run: {values})"))
}

/// Writes the learner plus the run position as one checkpoint file (module header).
pub(super) fn save_checkpoint(
    learner: &agent::Learner,
    dir: &CheckpointDir,
    meta: CheckpointMeta,
) -> Result<PathBuf, TrainError> {
    let final_path = dir.path_for(meta.frames);
    let tmp = final_path.with_extension("agent.tmp");
    if let Some(parent) = tmp.parent() {
        std::fs::create_dir_all(parent).map_err(|e| TrainError::io(parent, e))?;
    }
    dir.remove_stale_temps()?;
    let saved = learner.save(&tmp);
    let bytes = saved
        .map_err(|e| TrainError::io(&tmp, std::io::Error::other(e.to_string())))
        .and_then(|()| std::fs::read(&tmp).map_err(|e| TrainError::io(&tmp, e)));
    // Also on failure (full disk): no partial file stays behind (the agent's own temp file
    // included).
    let _ = std::fs::remove_file(&tmp);
    if bytes.is_err() {
        let _ = dir.remove_stale_temps();
    }
    let bytes = bytes?;
    let st = safetensors::SafeTensors::deserialize(&bytes)
        .map_err(|e| TrainError::Agent(format!("the agent wrote an unreadable checkpoint: {e}")))?;
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes)
        .map_err(|e| TrainError::Agent(format!("the agent wrote an unreadable checkpoint: {e}")))?;
    let extra = header
        .metadata()
        .clone()
        .unwrap_or_default()
        .into_iter()
        .collect();
    let tensors = crate::checkpoint::tensor_records(&st);
    Ok(dir.save(&Checkpoint {
        meta,
        tensors,
        extra,
    })?)
}

/// Loads the newest usable checkpoint into `learner`, refusing corrupt or mismatched ones.
pub(super) fn resume_from(
    learner: &mut agent::Learner,
    dir: &CheckpointDir,
    config: &ExperimentConfig,
) -> Result<(CheckpointMeta, PathBuf), TrainError> {
    let got = dir.load_newest(
        |path, ckpt| {
            let saved = ExperimentConfig::from_toml(&ckpt.meta.config).map_err(|e| {
                CheckpointError::Corrupt {
                    path: path.to_owned(),
                    reason: format!("bad config: {e}"),
                }
            })?;
            if let Some(reason) = mismatch(&saved, config) {
                return Err(CheckpointError::Mismatch {
                    path: path.to_owned(),
                    reason,
                });
            }
            learner.load(path).map_err(|e| CheckpointError::Mismatch {
                path: path.to_owned(),
                reason: e.to_string(),
            })?;
            Ok((ckpt.meta, path.to_owned()))
        },
        |refused| tracing::warn!("refusing checkpoint: {refused}; trying the previous one"),
    )?;
    Ok(got)
}
