//! The curriculum of thesis 5-5: stages 1 → 4 with the Table 5-1 budgets, each stage starting
//! from the previous stage's final network (learner state: network, optimiser, learned weights;
//! the frame counter and learning-rate schedule restart per stage). Every stage is an ordinary
//! run directory under the curriculum root, so the whole curriculum resumes at any point: a
//! finished stage is skipped, a started one resumed, the next one initialised.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::checkpoint::CheckpointDir;
use crate::config::ExperimentConfig;
use crate::error::{ConfigError, TrainError};
use crate::output::{atomic_write, RunDir, Summary};
use crate::run::{train, TrainOptions, TrainOutcome};
use crate::signal::StopFlag;

/// Table 5-1: (task, training frames). The thesis prints "20^7" for stages 3 and 4, read as
/// 2·10^7 (twice the budget of stages 1 and 2).
pub const STAGES: [(&str, u64); 4] = [
    ("stage1", 10_000_000),
    ("stage2", 10_000_000),
    ("stage3", 20_000_000),
    ("stage4", 20_000_000),
];

/// How to run the curriculum.
pub struct CurriculumOptions {
    /// Settings shared by every stage (its `task`, `total_frames` and `out` are replaced).
    pub base: ExperimentConfig,
    /// Root directory; stage k trains into `root/stage{k}`.
    pub root: PathBuf,
    /// Multiplies every stage budget (e.g. 0.001 for a short run); each stage gets at least one
    /// learner update.
    pub frames_scale: f64,
    /// Draw progress bars.
    pub progress: bool,
    /// External stop request.
    pub stop: StopFlag,
}

/// What happened to one stage.
#[derive(Clone, Debug)]
pub enum StageResult {
    /// Already finished before this invocation.
    Skipped(Summary),
    /// Trained (possibly resumed) in this invocation.
    Trained(Box<TrainOutcome>),
}

#[derive(Serialize)]
struct ExperimentRun<'a> {
    dir: String,
    label: &'a str,
    variant: &'a str,
    seed: u64,
    stage: u32,
}

#[derive(Serialize)]
struct ExperimentFile<'a> {
    name: &'a str,
    runs: Vec<ExperimentRun<'a>>,
}

/// The frame budget of each stage after scaling.
pub fn stage_frames(base: &ExperimentConfig, scale: f64) -> Result<Vec<u64>, ConfigError> {
    if !(scale.is_finite() && scale > 0.0 && scale <= 1000.0) {
        return Err(ConfigError::Invalid {
            field: "frames_scale".into(),
            value: scale.to_string(),
            allowed: "0 < x <= 1000".into(),
        });
    }
    let min = base.frames_per_update();
    Ok(STAGES
        .iter()
        .map(|(_, f)| ((*f as f64 * scale).round() as u64).max(min))
        .collect())
}

fn finished_summary(dir: &Path) -> Option<Summary> {
    let text = std::fs::read_to_string(RunDir::new(dir).summary()).ok()?;
    let s: Summary = serde_json::from_str(&text).ok()?;
    s.finished.then_some(s)
}

/// Runs (or continues) the curriculum. Stops early, returning the stages so far, when a stage
/// was interrupted.
pub fn run_curriculum(opts: CurriculumOptions) -> Result<Vec<StageResult>, TrainError> {
    let budgets = stage_frames(&opts.base, opts.frames_scale)?;
    std::fs::create_dir_all(&opts.root).map_err(|e| TrainError::io(&opts.root, e))?;
    let variant = match opts.base.variant {
        crate::config::Variant::Impala => "impala",
        crate::config::Variant::ImpalaLm => "impala-lm",
    };
    let file = ExperimentFile {
        name: "curriculum",
        runs: (1..=STAGES.len() as u32)
            .map(|k| ExperimentRun {
                dir: format!("stage{k}"),
                label: variant,
                variant,
                seed: opts.base.seed,
                stage: k,
            })
            .collect(),
    };
    let exp_path = opts.root.join("experiment.json");
    let text = serde_json::to_string_pretty(&file).expect("the experiment file serializes");
    atomic_write(&exp_path, text.as_bytes()).map_err(|e| TrainError::io(&exp_path, e))?;

    let mut results = Vec::new();
    let mut previous: Option<PathBuf> = None;
    for (k, ((task, _), frames)) in STAGES.iter().zip(budgets).enumerate() {
        let dir = opts.root.join(format!("stage{}", k + 1));
        let mut cfg = opts.base.clone();
        cfg.task = (*task).into();
        cfg.total_frames = frames;
        cfg.out = dir.clone();
        cfg.validate()?;
        if let Some(summary) = finished_summary(&dir) {
            tracing::info!(
                "stage {} already finished ({} frames); skipped",
                k + 1,
                summary.frames
            );
            results.push(StageResult::Skipped(summary));
        } else {
            let started = RunDir::new(&dir).holds_run();
            let mut run = TrainOptions::new(cfg.clone());
            run.progress = opts.progress;
            run.stop = opts.stop.clone();
            run.resume = started;
            if !started {
                run.init_from = previous.clone();
            }
            tracing::info!(
                "curriculum stage {} ({task}, {frames} frames) into {}",
                k + 1,
                dir.display()
            );
            let outcome = train(run)?;
            let interrupted = outcome.interrupted;
            results.push(StageResult::Trained(Box::new(outcome)));
            if interrupted {
                return Ok(results);
            }
        }
        let ckpts =
            CheckpointDir::new(RunDir::new(&dir).checkpoints(), cfg.keep_checkpoints).list()?;
        previous = ckpts.last().map(|(_, p)| p.clone());
        if previous.is_none() {
            return Err(TrainError::Checkpoint(
                crate::error::CheckpointError::NoneUsable {
                    dir: RunDir::new(&dir).checkpoints(),
                    tried: vec![format!("stage {} finished without a checkpoint", k + 1)],
                },
            ));
        }
    }
    Ok(results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budgets_follow_table_5_1_and_scale() {
        let base = ExperimentConfig::default();
        assert_eq!(
            stage_frames(&base, 1.0).unwrap(),
            vec![10_000_000, 10_000_000, 20_000_000, 20_000_000]
        );
        assert_eq!(
            stage_frames(&base, 0.01).unwrap(),
            vec![100_000, 100_000, 200_000, 200_000]
        );
        // Never below one learner update (16 × 100 × 4 frames).
        assert_eq!(stage_frames(&base, 1e-6).unwrap(), vec![6400; 4]);
        let err = stage_frames(&base, 0.0).unwrap_err().to_string();
        assert!(err.contains("frames_scale"), "{err}");
    }
}
