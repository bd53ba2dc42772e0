//! `impala-lm play`: serve the local page on which a person plays the task in real time
//! (and, with `--checkpoint`, watches the trained agent play beside its predicted map and pose); finished human episodes are
//! appended to the human results file that `impala-lm report` reads.

use std::io::Write;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

use anyhow::{bail, Context};
use play::{CheckpointPilot, PlayConfig, Shared};

/// Play in the browser.
#[derive(clap::Args)]
pub struct Args {
    /// A shipped task (stage1..stage4, test1..test3, smoke) or a task file ending in `.toml`.
    #[arg(long, default_value = "test1")]
    task: String,
    /// Port to listen on; 0 picks a free one (the URL is printed).
    #[arg(long, default_value_t = 8080)]
    port: u16,
    /// Address to listen on; keep 127.0.0.1 unless other machines must reach the page (anyone
    /// who can reach it can play and append to the results file).
    #[arg(long, default_value = "127.0.0.1")]
    host: IpAddr,
    /// Game sessions (browser tabs, each a 60 frames/s render loop) that may run at once;
    /// one more is refused with a message.
    #[arg(long, default_value_t = 4)]
    max_sessions: usize,
    /// Base seed: the server's k-th episode is the world of seed S + k. Default: from the clock (printed).
    #[arg(long)]
    seed: Option<u64>,
    /// Results file, one JSON line per finished human episode. Default: runs/human/<task>.jsonl.
    #[arg(long)]
    results: Option<PathBuf>,
    /// A checkpoint file or run directory (its newest checkpoint) to watch play: enables the
    /// page's Watch button. The network sees the task's own observation size.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// View size on the page, WIDTHxHEIGHT, with the task's aspect ratio (same 90° field of view).
    #[arg(long, default_value = "480x360")]
    view: String,
}

fn parse_view(text: &str) -> anyhow::Result<(usize, usize)> {
    let parsed = text
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)));
    match parsed {
        Some(size) => Ok(size),
        None => bail!("--view {text:?} is not WIDTHxHEIGHT, e.g. --view 480x360"),
    }
}

/// Runs the server until Ctrl-C.
pub fn run(args: Args) -> anyhow::Result<()> {
    let task = super::lab::load_task(&args.task)?;
    let mut config = PlayConfig::new(task);
    (config.view_width, config.view_height) = parse_view(&args.view)?;
    config.seed = match args.seed {
        Some(seed) => seed,
        None => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .context("the system clock is before 1970; pass --seed")?
            .as_secs(),
    };
    if let Some(results) = args.results {
        config.results = results;
    }
    let (seed, results, name) = (
        config.seed,
        config.results.clone(),
        config.task.name.clone(),
    );
    let pilots = match &args.checkpoint {
        Some(path) => {
            Some(CheckpointPilot::factory(path, &config.task).context("fix --checkpoint")?)
        }
        None => None,
    };
    if !(1..=64).contains(&args.max_sessions) {
        bail!("--max-sessions {}: allowed 1 ..= 64", args.max_sessions);
    }
    let shared = Shared::new(config, pilots).context("fix --task or --view")?;
    let loopback = args.host.is_loopback();
    if !loopback {
        let line = format!(
            "WARNING: --host {} makes the play server reachable from other machines: anyone who \
             can reach port {} can play and append episodes to {}. There is no authentication. \
             Use the default --host 127.0.0.1 unless that is what you want.",
            args.host,
            args.port,
            results.display()
        );
        tracing::warn!("{line}");
        eprintln!("impala-lm play: {line}");
    }
    let options = play::server::ServerOptions {
        max_sessions: args.max_sessions,
        loopback,
    };
    let stop = impala::signal::StopFlag::with_signals_doing("closing the pages' sessions")
        .context("installing the SIGINT/SIGTERM handler")?;
    play::server::run_until_stopped(
        SocketAddr::new(args.host, args.port),
        shared,
        options,
        stop,
        |addr| {
            // The first stdout line is the URL (tests read it when --port 0).
            println!(
                "impala-lm play: open http://{addr}/ (task {name}, seed {seed}, results {})",
                results.display()
            );
            let _ = std::io::stdout().flush();
        },
    )?;
    Ok(())
}
