//! `impala-lm report DIR`: draw the thesis's chapter-5 figures (learning curves, seeds,
//! frames to a return, curriculum, evaluation boxes, trajectories) from an experiment
//! directory and print the tables behind them.

use std::path::PathBuf;

use anyhow::Context;
use report::{Band, ReportOptions};

/// Inputs are described in the `report` crate docs (experiment.json, runs' metrics/, eval/, human.jsonl).
#[derive(clap::Args)]
pub struct Args {
    /// Experiment directory.
    dir: PathBuf,
    /// Output folder for the PNG and SVG files [default: DIR/figures].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Return the frames-to-threshold figure measures (8 = apples per level, thesis §5-4).
    #[arg(long, default_value_t = 8.0)]
    threshold: f64,
    /// Smoothing window in frames [default: max(1/50 of the frames shown, 5 mean episode gaps, 2 × the widest gap); per stage for the curriculum].
    #[arg(long)]
    window: Option<f64>,
    /// Points per smoothed curve.
    #[arg(long, default_value_t = 200)]
    points: usize,
    /// Band around mean curves: `minmax` (over seeds) or `std` (±1 sample std).
    #[arg(long, default_value = "minmax")]
    band: Band,
    /// Label savings are measured against [default: "IMPALA" if present, else the first label].
    #[arg(long)]
    reference: Option<String>,
    /// Trajectory plots per (test, agent), highest returns first.
    #[arg(long, default_value_t = 1)]
    trajectories: usize,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let options = ReportOptions {
        dir: args.dir,
        out: args.out,
        threshold: args.threshold,
        window: args.window,
        points: args.points,
        band: args.band,
        reference: args.reference,
        trajectories: args.trajectories,
    };
    let report = report::build_report(&options)
        .with_context(|| format!("making the report of {}", options.dir.display()))?;
    for note in &report.notes {
        println!("note: {note}");
    }
    print!("{}", report.tables);
    println!("wrote {} files", report.files.len());
    Ok(())
}
