//! `impala-lm curriculum`: the four stages of thesis Table 5-1 (10^7, 10^7, 2·10^7, 2·10^7
//! frames, scalable with `--frames-scale`), each starting from the previous stage's network,
//! into `<out>/stage1` … `<out>/stage4` plus `<out>/experiment.json` for `impala-lm report`.
//! Running the same command again continues where it stopped.

use std::path::PathBuf;

use anyhow::Context;
use impala::curriculum::{run_curriculum, CurriculumOptions, StageResult};
use impala::signal::StopFlag;
use impala::ExperimentConfig;

use super::train::ExperimentArgs;

/// Flags of `impala-lm curriculum`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub exp: ExperimentArgs,
    /// Root directory of the stages.
    #[arg(long, default_value = "runs/curriculum")]
    pub out: PathBuf,
    /// Multiplies every stage's frame budget (e.g. 0.01 for a short curriculum).
    #[arg(long, default_value_t = 1.0)]
    pub frames_scale: f64,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

/// Runs `impala-lm curriculum`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let base = ExperimentConfig::load(args.exp.config.as_deref(), &args.exp.overrides()?)
        .context("invalid experiment configuration")?;
    let stop = StopFlag::with_signals().context("installing the SIGINT/SIGTERM handler")?;
    let results = run_curriculum(CurriculumOptions {
        base,
        root: args.out.clone(),
        frames_scale: args.frames_scale,
        progress: !args.no_progress,
        stop,
    })
    .with_context(|| format!("curriculum in {}", args.out.display()))?;
    for (k, r) in results.iter().enumerate() {
        let (summary, note) = match r {
            StageResult::Skipped(s) => (s, "already finished"),
            StageResult::Trained(o) if o.interrupted => (&o.summary, "interrupted"),
            StageResult::Trained(o) => (&o.summary, "trained"),
        };
        let ret = summary
            .mean_return_last_100
            .map_or("-".into(), |r| format!("{r:.3}"));
        eprintln!(
            "stage {}: {note}, {} frames, mean return (last 100) {ret}",
            k + 1,
            summary.frames
        );
    }
    if results.len() < impala::curriculum::STAGES.len() {
        eprintln!("stopped; run the same command again to continue");
    }
    Ok(())
}
