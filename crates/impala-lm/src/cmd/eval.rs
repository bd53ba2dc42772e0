//! `impala-lm eval`: the evaluation protocol of thesis §5-6 (runs × episodes on a test of
//! Table 5-5) for a trained checkpoint or a baseline, written as the report crate's eval file
//! and printed as a table.

use std::path::PathBuf;

use anyhow::{bail, Context};
use eval::{
    evaluate_until, format_table, write_eval_file, Agent, CheckpointAgent, EvalConfig,
    FrontierAgent, FrontierConfig, RandomAgent, ReactiveAgent,
};

/// Who plays.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum AgentKind {
    /// The trained network of --checkpoint.
    Checkpoint,
    /// Uniformly random actions.
    Random,
    /// See and grab: walks to any apple in view, else wanders; no memory (no learning).
    Reactive,
    /// Classical frontier exploration with a simulated depth sensor (no learning).
    Frontier,
}

/// Flags of `impala-lm eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Test world: test1, test2, test3 (Table 5-5), any shipped task or a task TOML file.
    #[arg(long)]
    task: String,
    /// Who plays.
    #[arg(long, value_enum, default_value = "checkpoint")]
    agent: AgentKind,
    /// Checkpoint file or run directory (its newest checkpoint) of the trained agent.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Independent runs (thesis: 10).
    #[arg(long, default_value_t = 10)]
    runs: u32,
    /// Episodes per run; a run's score is their mean return (thesis: 10).
    #[arg(long, default_value_t = 10)]
    episodes: u32,
    /// Evaluation seed: fixes every episode's maze, the same for every agent.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Take the policy's most probable action instead of sampling from it.
    #[arg(long)]
    greedy: bool,
    /// Device of the network: cpu | cuda.
    #[arg(long, default_value = "cpu")]
    device: String,
    /// Agent name in the file (default: impala / impala-lm / random / reactive / frontier).
    #[arg(long)]
    label: Option<String>,
    /// Output JSON file; default eval/<task>-<agent>-seed<seed>.json.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn device(name: &str) -> anyhow::Result<tch::Device> {
    match name {
        "cpu" => Ok(tch::Device::Cpu),
        "cuda" => Ok(impala::run::device_of(impala::config::DeviceKind::Cuda)?),
        other => bail!("--device {other}: use cpu or cuda"),
    }
}

/// Runs `impala-lm eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut task = impala::run::resolve_task(&args.task).context("--task")?;
    if args.agent != AgentKind::Checkpoint && args.checkpoint.is_some() {
        bail!("--checkpoint is only used with --agent checkpoint (the default)");
    }
    // (player, default name, checkpoint file)
    let (mut agent, name, checkpoint): (Box<dyn Agent>, &str, Option<String>) = match args.agent {
        AgentKind::Checkpoint => {
            let Some(path) = &args.checkpoint else {
                bail!(
                    "--agent checkpoint needs --checkpoint PATH (a checkpoint file or a run \
                     directory); or use --agent random|reactive|frontier"
                );
            };
            let agent = CheckpointAgent::load(path, &task, device(&args.device)?, args.greedy)
                .with_context(|| format!("loading {}", path.display()))?;
            let repeat = agent.config().hyper.action_repeat as u32;
            if repeat != task.action_repeat {
                tracing::info!(
                    "the agent was trained with action repeat {repeat}; using it on `{}`",
                    task.name
                );
                task.action_repeat = repeat;
            }
            let (name, file) = (agent.variant_name(), agent.path().display().to_string());
            (Box::new(agent), name, Some(file))
        }
        AgentKind::Random => (Box::new(RandomAgent::new()), "random", None),
        AgentKind::Reactive => (Box::new(ReactiveAgent::new()), "reactive", None),
        AgentKind::Frontier => (
            Box::new(FrontierAgent::new(FrontierConfig::default())),
            "frontier",
            None,
        ),
    };
    let name = args.label.clone().unwrap_or_else(|| name.to_string());
    let cfg = EvalConfig {
        task,
        runs: args.runs,
        episodes: args.episodes,
        seed: args.seed,
        greedy: args.greedy,
        agent: name.clone(),
        checkpoint,
    };
    cfg.validate()?;
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("eval").join(format!(
            "{}-{}-seed{}.json",
            cfg.task.name,
            name.replace(['/', ' '], "_"),
            cfg.seed
        ))
    });
    let stop = impala::signal::StopFlag::with_signals_doing("finishing the current episode")
        .context("installing the SIGINT/SIGTERM handler")?;
    let file = match evaluate_until(&cfg, agent.as_mut(), &stop, |run, episode, result| {
        tracing::info!(
            "run {run} episode {episode}: return {}, levels {}, seen {:.0}%",
            result.ret,
            result.levels,
            100.0 * result.coverage_seen
        );
    }) {
        Err(e @ eval::EvalError::Interrupted { .. }) => {
            eprintln!("impala-lm: {e}");
            return Err(super::Interrupted.into());
        }
        other => other?,
    };
    write_eval_file(&out, &file)?;
    print!("{}", format_table(&file));
    eprintln!("wrote {}", out.display());
    Ok(())
}
