//! `impala-lm`: the command line. All logic lives in the library crates; each
//! subcommand parses its flags, validates them, and hands over to one function.

mod cmd;

use std::io::IsTerminal;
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

/// Whether log lines carry ANSI colour: only on a terminal, and never with `NO_COLOR` set
/// (<https://no-color.org>).
fn log_colour(stderr_is_terminal: bool) -> bool {
    stderr_is_terminal && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}

/// The error and its causes, `outer: inner: …`, leaving out a cause whose text the message
/// already holds (library errors often print their source themselves).
fn chain_message(err: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if message.is_empty() {
            message = text;
        } else if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
    }
    message
}

fn main() -> ExitCode {
    ensure_passive_openmp();
    agent::retain_freed_memory();
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        // Colour only on a terminal: a log redirected to a file or pipe stays plain text.
        .with_ansi(log_colour(std::io::stderr().is_terminal()))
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
        // Already explained; 130 is the shell's status of a command ended by SIGINT.
        Err(err) if err.is::<cmd::Interrupted>() => ExitCode::from(130),
        Err(err) => {
            eprintln!("impala-lm: error: {}", chain_message(&err));
            // Exit code 2: the input was wrong (bad flags, bad configuration, bad files).
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_already_in_the_message_are_not_repeated() {
        let io = std::io::Error::other("File too large");
        let err =
            anyhow::Error::new(impala::TrainError::io("/r/ckpt", io)).context("training into /r");
        assert_eq!(
            chain_message(&err),
            "training into /r: writing /r/ckpt: File too large"
        );
        let err = anyhow::anyhow!("inner").context("outer");
        assert_eq!(chain_message(&err), "outer: inner");
    }

    #[test]
    fn colour_only_on_a_terminal() {
        assert!(!log_colour(false));
    }
}
