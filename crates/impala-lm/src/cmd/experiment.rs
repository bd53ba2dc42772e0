//! `impala-lm experiment NAME`: a named set of training runs of thesis chapter 5 (`weights`,
//! `ablation`, `curriculum`, and the supervised `aux-check`) into one directory that `impala-lm report` reads. Running the same
//! command again skips finished runs and resumes unfinished ones.

use std::path::PathBuf;

use anyhow::{bail, Context};
use eval::experiment::{plan, run_plan, train_run, ExperimentName, ExperimentOptions, RunStatus};
use impala::signal::StopFlag;
use impala::ExperimentConfig;

/// Flags of `impala-lm experiment`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// weights (§5-3: learned vs fixed λ = 1), ablation (§5-4: IMPALA vs four loss sets),
    /// curriculum (§5-5: stages 1–4), aux-check (RL off: do the auxiliary heads learn, with
    /// means and with sums?).
    name: String,
    /// Seeds per configuration (thesis: 4).
    #[arg(long, default_value_t = 4)]
    seeds: u32,
    /// Frames per run, e.g. 2e5 for a laptop or 1e7 (thesis); for the curriculum, stage 1's
    /// budget (the other stages scale alike). Default: the thesis budgets.
    #[arg(long, value_parser = parse_frames)]
    frames: Option<u64>,
    /// Training task of weights / ablation (default stage1), e.g. smoke for a quick check.
    #[arg(long)]
    task: Option<String>,
    /// Experiment directory; default experiments/<NAME>.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Runs trained at the same time.
    #[arg(long, default_value_t = 1)]
    parallel: usize,
    /// Experiment TOML file with settings shared by every run (device, actors, threads, ...).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Any shared field as KEY=VALUE, e.g. `--set device=cuda --set actors=8`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// No progress bars.
    #[arg(long)]
    no_progress: bool,
}

/// Accepts `200000`, `2e5`, `1.5e6`.
fn parse_frames(s: &str) -> Result<u64, String> {
    s.parse::<u64>()
        .ok()
        .or_else(|| {
            s.parse::<f64>()
                .ok()
                .filter(|f| f.is_finite() && *f >= 1.0 && f.fract() == 0.0)
                .map(|f| f as u64)
        })
        .ok_or_else(|| {
            format!("`{s}` is not a frame count; give a positive integer such as 200000 or 2e5")
        })
}

/// Runs `impala-lm experiment`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let name: ExperimentName = args.name.parse()?;
    let mut overrides = Vec::new();
    for kv in &args.set {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set {kv:?}: expected KEY=VALUE, e.g. --set device=cuda"))?;
        let k = k.trim();
        if [
            "variant",
            "aux",
            "weights",
            "seed",
            "task",
            "total_frames",
            "out",
        ]
        .contains(&k)
        {
            bail!("--set {k}=…: `{k}` is set by the experiment per run; use --task / --frames / --seeds / --out");
        }
        overrides.push((k.to_string(), v.trim().to_string()));
    }
    let base = ExperimentConfig::load(args.config.as_deref(), &overrides)
        .context("invalid shared configuration")?;
    let opts = ExperimentOptions {
        name,
        seeds: args.seeds,
        frames: args.frames,
        task: args.task.clone(),
        parallel: args.parallel,
        base,
    };
    let plan = plan(&opts)?;
    let root = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("experiments").join(name.name()));
    let stop = StopFlag::with_signals().context("installing the SIGINT/SIGTERM handler")?;
    // One progress bar at a time; parallel runs log instead.
    let progress = !args.no_progress && args.parallel == 1;
    tracing::info!(
        "experiment `{}`: {} runs into {}",
        name.name(),
        plan.runs.len(),
        root.display()
    );
    let trainer =
        |run: &eval::experiment::PlannedRun, run_root: &std::path::Path, status: RunStatus| {
            if stop.is_set() {
                return Err("not started: stop requested".to_string());
            }
            tracing::info!(
                "{} seed {}: {:?} → training into {}",
                run.label,
                run.seed,
                status,
                run_root.display()
            );
            train_run(&plan, run, run_root, status, progress, &stop)
        };
    let reports = run_plan(&plan, &root, args.parallel, &trainer)?;
    let mut failed = 0;
    for r in &reports {
        let what = match (&r.error, r.before) {
            (Some(e), _) => {
                failed += 1;
                format!("FAILED: {e}")
            }
            (None, RunStatus::Finished) => "already finished, skipped".to_string(),
            (None, RunStatus::Started) => "resumed and finished".to_string(),
            (None, RunStatus::New) => "trained".to_string(),
        };
        eprintln!("{} seed {}: {what}", r.label, r.seed);
    }
    if failed > 0 {
        bail!(
            "{failed} of {} runs did not finish; run the same command again to resume them",
            reports.len()
        );
    }
    eprintln!(
        "all {} runs finished; `impala-lm report {}` draws the figures",
        reports.len(),
        root.display()
    );
    Ok(())
}
