//! `impala-lm`: the command line. All logic lives in the library crates; each
//! subcommand parses its flags, validates them, and hands over to one function.

mod cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Learning exploration and coverage from pixels: IMPALA-LM in a DeepMind-Lab-like maze world.
#[derive(Parser)]
#[command(name = "impala-lm", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a random maze exactly as labmaze 1.0.6 `RandomMaze` would.
    Maze(cmd::maze::Args),
    /// Look at the world: render views and maps, replay action sequences.
    #[command(subcommand)]
    Lab(cmd::lab::LabCommand),
    /// Measure speed: the lab, the network, end-to-end training.
    #[command(subcommand)]
    Bench(cmd::bench::BenchCommand),
    /// Draw the chapter-5 figures and tables of an experiment directory.
    Report(cmd::report::Args),
    /// Train one agent (default: Stage 1 with the thesis settings into runs/stage1).
    Train(cmd::train::TrainArgs),
    /// Train the four-stage curriculum of thesis Table 5-1.
    Curriculum(cmd::curriculum::Args),
    /// Play the task in the browser in real time (recorded as human results).
    Play(cmd::play::Args),
    /// Evaluate a checkpoint or a baseline on a test (thesis §5-6): runs × episodes, JSON + table.
    Eval(cmd::eval::Args),
    /// Run a named set of training runs (weights, ablation, curriculum); resumable.
    Experiment(cmd::experiment::Args),
}

/// libgomp reads `OMP_WAIT_POLICY` once, when libtorch loads it at process start, so setting it
/// from `main` is too late: without a user's own choice, set PASSIVE and re-execute this binary
/// (same pid, same arguments). Idle OpenMP threads then sleep instead of spinning on the core the
/// actors need (docs/PERFORMANCE.md: 1 086 → 1 394 frames/s with Table 5-4 settings).
fn ensure_passive_openmp() {
    use std::os::unix::process::CommandExt;
    if std::env::var_os("OMP_WAIT_POLICY").is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else {
        return;
    };
    let args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    // Only returns on failure; then run on with libgomp's default policy.
    let _ = std::process::Command::new(exe)
        .args(args)
        .env("OMP_WAIT_POLICY", "PASSIVE")
        .exec();
}

fn main() -> ExitCode {
    ensure_passive_openmp();
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let result = match cli.command {
        Command::Maze(args) => cmd::maze::run(args),
        Command::Lab(command) => cmd::lab::run(command),
        Command::Bench(command) => cmd::bench::run(command),
        Command::Report(args) => cmd::report::run(args),
        Command::Train(args) => cmd::train::run(args),
        Command::Curriculum(args) => cmd::curriculum::run(args),
        Command::Play(args) => cmd::play::run(args),
        Command::Eval(args) => cmd::eval::run(args),
        Command::Experiment(args) => cmd::experiment::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("impala-lm: error: {err:#}");
            // Exit code 2: the input was wrong (bad flags, bad configuration, bad files).
            ExitCode::from(2)
        }
    }
}
