//! `impala-lm train` and `impala-lm bench train`: flags → validated [`impala::ExperimentConfig`]
//! (file, then flags, then `--set key=value`) → one call into the `impala` crate.
//!
//! With no arguments, `train` runs the thesis's Stage 1 setting (IMPALA-LM with the pose and
//! local-map losses and learned weights, as in thesis 5-5, Table 5-4 hyperparameters, 10^7
//! frames) into `runs/stage1`; with `--task NAME` the default output is `runs/NAME`.

use std::path::PathBuf;

use anyhow::Context;
use impala::run::{train, TrainOptions};
use impala::signal::StopFlag;
use impala::ExperimentConfig;

/// Experiment flags shared by `train`, `curriculum` and `bench train`. Each one is an override
/// of the config field named in its help; `--set` reaches every other field.
#[derive(clap::Args, Debug, Default)]
pub struct ExperimentArgs {
    /// Experiment TOML file (any subset of the fields; the rest take defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Agent variant [field `variant`]: impala | impala-lm.
    #[arg(long)]
    pub variant: Option<String>,
    /// Auxiliary losses of impala-lm [field `aux`]: comma-separated pose, map, consistency, reward.
    #[arg(long)]
    pub aux: Option<String>,
    /// Auxiliary weighting [field `weights`]: learned | fixed.
    #[arg(long)]
    pub weights: Option<String>,
    /// Seed [field `seed`].
    #[arg(long)]
    pub seed: Option<String>,
    /// Number of actors [field `actors`].
    #[arg(long)]
    pub actors: Option<String>,
    /// Device of inference and learner [field `device`]: cpu | cuda (actors always run on the CPU).
    #[arg(long)]
    pub device: Option<String>,
    /// Lab threads per actor group [field `threads.env`].
    #[arg(long)]
    pub env_threads: Option<String>,
    /// libtorch threads of inference [field `threads.inference`].
    #[arg(long)]
    pub inference_threads: Option<String>,
    /// libtorch threads of the learner [field `threads.learner`].
    #[arg(long)]
    pub learner_threads: Option<String>,
    /// Actor groups (concurrent inference loops) [field `threads.actor_groups`].
    #[arg(long)]
    pub actor_groups: Option<String>,
    /// Minutes between checkpoints [field `checkpoint_minutes`].
    #[arg(long)]
    pub checkpoint_minutes: Option<String>,
    /// Checkpoints kept [field `keep_checkpoints`].
    #[arg(long)]
    pub keep_checkpoints: Option<String>,
    /// Any field as KEY=VALUE, e.g. `--set hyper.learning_rate=0.0006 --set net.bf16=true`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ExperimentArgs {
    /// The overrides in the order they apply (named flags, then `--set`).
    pub fn overrides(&self) -> anyhow::Result<Vec<(String, String)>> {
        let mut out = Vec::new();
        let named = [
            ("variant", &self.variant),
            ("aux", &self.aux),
            ("weights", &self.weights),
            ("seed", &self.seed),
            ("actors", &self.actors),
            ("device", &self.device),
            ("threads.env", &self.env_threads),
            ("threads.inference", &self.inference_threads),
            ("threads.learner", &self.learner_threads),
            ("threads.actor_groups", &self.actor_groups),
            ("checkpoint_minutes", &self.checkpoint_minutes),
            ("keep_checkpoints", &self.keep_checkpoints),
        ];
        for (key, value) in named {
            if let Some(v) = value {
                out.push((key.to_string(), v.clone()));
            }
        }
        for kv in &self.set {
            let (k, v) = kv.split_once('=').with_context(|| {
                format!("--set {kv:?}: expected KEY=VALUE, e.g. --set hyper.discount=0.99")
            })?;
            out.push((k.trim().to_string(), v.trim().to_string()));
        }
        Ok(out)
    }
}

/// Flags of `impala-lm train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    #[command(flatten)]
    pub exp: ExperimentArgs,
    /// Task: stage1..stage4, test1..test3, smoke, or a task TOML file [field `task`].
    #[arg(long)]
    pub task: Option<String>,
    /// Total environment frames, e.g. 1e7 [field `total_frames`].
    #[arg(long)]
    pub frames: Option<String>,
    /// Output directory [field `out`]; default runs/<task>.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in --out from its newest usable checkpoint (its config.toml is the base
    /// config unless --config is given; flags still override).
    #[arg(long)]
    pub resume: bool,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Fault injection for the reliability tests: after N good updates every batch gets NaN
    /// rewards, so each update's loss is non-finite (see docs/RELIABILITY.md).
    #[arg(long, hide = true, value_name = "N")]
    pub fault_nan_after: Option<u64>,
    /// Fault injection: after N good updates every update's gradient gets a NaN while its loss
    /// stays finite.
    #[arg(long, hide = true, value_name = "N")]
    pub fault_nan_grad_after: Option<u64>,
}

/// Builds the experiment config of `train`.
pub fn train_config(args: &TrainArgs) -> anyhow::Result<ExperimentConfig> {
    let mut overrides = Vec::new();
    if let Some(t) = &args.task {
        overrides.push(("task".to_string(), t.clone()));
    }
    if let Some(f) = &args.frames {
        overrides.push(("total_frames".to_string(), f.clone()));
    }
    if let Some(o) = &args.out {
        overrides.push(("out".to_string(), o.display().to_string()));
    }
    overrides.extend(args.exp.overrides()?);
    let mut file = args.exp.config.clone();
    if args.resume && file.is_none() {
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| default_out(args.task.as_deref().unwrap_or("stage1")));
        let stored = impala::output::RunDir::new(&out).config();
        if stored.is_file() {
            file = Some(stored);
        }
    }
    let mut config = ExperimentConfig::load(file.as_deref(), &overrides)
        .context("invalid experiment configuration")?;
    if args.out.is_none() && file.is_none() && config.out == ExperimentConfig::default().out {
        config.out = default_out(&config.task);
    }
    Ok(config)
}

/// `runs/<task name or file stem>`.
fn default_out(task: &str) -> PathBuf {
    let stem = std::path::Path::new(task)
        .file_stem()
        .map_or(task.to_string(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("runs").join(stem)
}

/// Runs `impala-lm train`.
pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let config = train_config(&args)?;
    let stop = StopFlag::with_signals().context("installing the SIGINT/SIGTERM handler")?;
    let out = config.out.clone();
    let mut opts = TrainOptions::new(config);
    opts.resume = args.resume;
    opts.progress = !args.no_progress;
    opts.stop = stop;
    opts.poison_after = args.fault_nan_after;
    opts.poison_gradients_after = args.fault_nan_grad_after;
    let outcome = train(opts).with_context(|| format!("training into {}", out.display()))?;
    let s = &outcome.summary;
    let ret = s
        .mean_return_last_100
        .map_or("-".into(), |r| format!("{r:.3}"));
    eprintln!(
        "{} frames, {} updates, {} episodes, mean return (last 100) {ret}, {:.0} frames/s over {:.0} s",
        s.frames, s.steps, s.episodes, s.fps, s.wall_s
    );
    if let Some(c) = &outcome.checkpoint {
        eprintln!("checkpoint: {}", c.display());
    }
    if outcome.interrupted {
        eprintln!(
            "interrupted; continue with: impala-lm train --resume --out {}",
            out.display()
        );
    }
    Ok(())
}

/// Flags of `impala-lm bench train`.
#[derive(clap::Args, Debug)]
pub struct BenchTrainArgs {
    #[command(flatten)]
    pub exp: ExperimentArgs,
    /// Task measured.
    #[arg(long, default_value = "stage1")]
    pub task: String,
    /// Wall seconds per configuration.
    #[arg(long, default_value_t = 60.0)]
    pub seconds: f64,
    /// libtorch threads of both inference and learner (--inference-threads and
    /// --learner-threads take precedence). Comma-separated lists of --torch-threads,
    /// --env-threads and --actor-groups are measured one combination after another.
    #[arg(long, value_delimiter = ',')]
    pub torch_threads: Vec<usize>,
    /// Print JSON lines instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Instead of training: play this many episodes with a uniformly random policy on --task
    /// and print their mean return (the baseline of docs/RESULTS.md).
    #[arg(long)]
    pub random_episodes: Option<usize>,
}

/// Runs `impala-lm bench train`.
pub fn bench(args: BenchTrainArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= 86_400.0,
        "--seconds {}: allowed 0 < seconds <= 86400",
        args.seconds
    );
    if let Some(episodes) = args.random_episodes {
        anyhow::ensure!(
            (1..=1_000_000).contains(&episodes),
            "--random-episodes {episodes}: allowed 1 ..= 1000000"
        );
        let task = impala::run::resolve_task(&args.task)?;
        let seed = args
            .exp
            .seed
            .as_deref()
            .unwrap_or("1")
            .parse::<u64>()
            .context("--seed: expected an integer")?;
        let returns = impala::bench::random_policy_returns(&task, 20, episodes, seed)?;
        let mean = returns.iter().sum::<f64>() / returns.len() as f64;
        let sd =
            (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / returns.len() as f64).sqrt();
        println!(
            "random policy on {}: {} episodes, mean return {mean:.3} (sd {sd:.3}), seed {seed}",
            task.name,
            returns.len()
        );
        return Ok(());
    }
    let split = |v: &Option<String>| -> Vec<Option<String>> {
        match v {
            Some(s) => s.split(',').map(|x| Some(x.trim().to_string())).collect(),
            None => vec![None],
        }
    };
    let torch: Vec<Option<usize>> = if args.torch_threads.is_empty() {
        vec![None]
    } else {
        args.torch_threads.iter().map(|&t| Some(t)).collect()
    };
    let stop = StopFlag::with_signals().context("installing the SIGINT/SIGTERM handler")?;
    if !args.json {
        println!(
            "{:>7} {:>6} {:>4} {:>4} {:>4} {:>7} {:>10} {:>10} {:>9} {:>9} {:>8} {:>6}",
            "actors",
            "groups",
            "env",
            "inf",
            "lrn",
            "updates",
            "frames/s",
            "steady/s",
            "env f/s",
            "update s",
            "wait s",
            "lag"
        );
    }
    for env in split(&args.exp.env_threads) {
        for groups in split(&args.exp.actor_groups) {
            for &t in &torch {
                let mut overrides = vec![("task".to_string(), args.task.clone())];
                let mut exp_over = args.exp.overrides()?;
                exp_over.retain(|(k, _)| k != "threads.env" && k != "threads.actor_groups");
                if let Some(t) = t {
                    overrides.push(("threads.inference".into(), t.to_string()));
                    overrides.push(("threads.learner".into(), t.to_string()));
                }
                if let Some(e) = &env {
                    overrides.push(("threads.env".into(), e.clone()));
                }
                if let Some(g) = &groups {
                    overrides.push(("threads.actor_groups".into(), g.clone()));
                }
                overrides.extend(exp_over);
                let config = ExperimentConfig::load(args.exp.config.as_deref(), &overrides)
                    .context("invalid experiment configuration")?;
                let r = impala::bench::bench_train(config, args.seconds, stop.clone())?;
                if args.json {
                    println!("{}", serde_json::to_string(&r)?);
                } else {
                    let steady = r.steady_fps.map_or("-".into(), |f| format!("{f:.0}"));
                    println!(
                        "{:>7} {:>6} {:>4} {:>4} {:>4} {:>7} {:>10.0} {:>10} {:>9.0} {:>9.2} {:>8.2} {:>6.2}",
                        r.actors,
                        r.actor_groups,
                        r.env_threads,
                        r.inference_threads,
                        r.learner_threads,
                        r.updates,
                        r.learner_fps,
                        steady,
                        r.env_fps,
                        r.mean_update_s,
                        r.mean_wait_s,
                        r.mean_policy_lag
                    );
                    let phases: Vec<String> = r
                        .phases
                        .named()
                        .iter()
                        .map(|(name, s)| format!("{name} {s:.3}"))
                        .collect();
                    println!("    per update, s: {}", phases.join(" | "));
                    let busy: Vec<String> = r
                        .core_busy
                        .iter()
                        .enumerate()
                        .map(|(i, b)| format!("core {i} {:.0} %", 100.0 * b))
                        .collect();
                    println!(
                        "    CPU: {} busy; this process {:.2} cores",
                        busy.join(", "),
                        r.process_cores
                    );
                }
                if stop.is_set() {
                    return Ok(());
                }
            }
        }
    }
    Ok(())
}
