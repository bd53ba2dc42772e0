//! SIGINT / SIGTERM turn into a stop request that the program polls, so it can write a final
//! checkpoint and its results before exiting; a *deliberate* second signal exits at once.
//!
//! "Deliberate" matters: `timeout`, `kill -INT -PGID`, Slurm and process managers deliver the
//! signal to the process *and* to its process group, so two copies arrive microseconds apart.
//! A repeat is therefore only a second request when it comes at least [`GRACE`] after the stop
//! message was printed; earlier copies are ignored. The signals are received on a thread of
//! their own (signal-hook's self-pipe), so the decision and the messages run as ordinary code,
//! not inside a signal handler.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// How long after the stop message a repeated signal still counts as a copy of the first.
pub const GRACE: Duration = Duration::from_millis(1500);

/// A shared stop request, set by a signal or by the program itself.
#[derive(Clone, Debug, Default)]
pub struct StopFlag(Arc<AtomicBool>);

/// What a received signal means, given when the first one was acknowledged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SignalAction {
    /// The first signal: request a graceful stop (and print the stop message).
    Stop,
    /// A copy of the first (within [`GRACE`] of the stop message): ignore it.
    Ignore,
    /// A deliberate second request: exit at once.
    Exit,
}

/// The decision rule of the module header. `acknowledged` is when the stop message of the first
/// signal was printed (`None`: no signal yet).
pub fn classify(acknowledged: Option<Instant>, now: Instant, grace: Duration) -> SignalAction {
    match acknowledged {
        None => SignalAction::Stop,
        Some(t) if now.saturating_duration_since(t) >= grace => SignalAction::Exit,
        Some(_) => SignalAction::Ignore,
    }
}

static INSTALLED: OnceLock<StopFlag> = OnceLock::new();

impl StopFlag {
    /// A flag that only the program sets.
    pub fn new() -> Self {
        StopFlag::default()
    }

    /// The process's flag set by SIGINT and SIGTERM (installed on the first call; later calls
    /// return the same flag). On the first signal the flag is set and a message saying what
    /// happens now is printed to stderr; copies within [`GRACE`] are ignored; a later signal
    /// exits at once with status 128 + signal number (130 for SIGINT, 143 for SIGTERM), without
    /// running destructors.
    pub fn with_signals() -> std::io::Result<Self> {
        Self::with_signals_doing(
            "finishing the current step, writing the final checkpoint and results",
        )
    }

    /// [`StopFlag::with_signals`] with `doing` (what a graceful stop does) in the stop message.
    pub fn with_signals_doing(doing: &'static str) -> std::io::Result<Self> {
        if let Some(flag) = INSTALLED.get() {
            return Ok(flag.clone());
        }
        let flag = StopFlag::new();
        let mut signals = signal_hook::iterator::Signals::new([
            signal_hook::consts::SIGINT,
            signal_hook::consts::SIGTERM,
        ])?;
        let set = flag.clone();
        std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                let mut acknowledged = None;
                for sig in signals.forever() {
                    let name = if sig == signal_hook::consts::SIGINT {
                        "SIGINT"
                    } else {
                        "SIGTERM"
                    };
                    match classify(acknowledged, Instant::now(), GRACE) {
                        SignalAction::Stop => {
                            set.stop();
                            eprintln!(
                                "impala-lm: {name}: stopping cleanly ({doing}); \
                                 send it again to exit at once"
                            );
                            acknowledged = Some(Instant::now());
                        }
                        SignalAction::Ignore => {
                            tracing::debug!("{name} again within the grace window: ignored");
                        }
                        SignalAction::Exit => {
                            eprintln!("impala-lm: {name} again: exiting at once");
                            signal_hook::low_level::exit(128 + sig);
                        }
                    }
                }
            })?;
        // Two threads racing here would both install handlers; the loser's flag is never
        // handed out, and its thread only mirrors signals into an unused flag.
        Ok(INSTALLED.get_or_init(|| flag).clone())
    }

    /// Requests a stop.
    pub fn stop(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was requested.
    pub fn is_set(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_within_the_grace_window_are_ignored_and_a_later_repeat_exits() {
        let t0 = Instant::now();
        let g = Duration::from_secs(1);
        assert_eq!(classify(None, t0, g), SignalAction::Stop);
        // `timeout` / process-group delivery: the second copy arrives microseconds later.
        assert_eq!(
            classify(Some(t0), t0 + Duration::from_micros(30), g),
            SignalAction::Ignore
        );
        assert_eq!(
            classify(Some(t0), t0 + Duration::from_millis(999), g),
            SignalAction::Ignore
        );
        assert_eq!(classify(Some(t0), t0 + g, g), SignalAction::Exit);
        assert_eq!(
            classify(Some(t0), t0 + Duration::from_secs(30), g),
            SignalAction::Exit
        );
        assert!(
            GRACE >= Duration::from_secs(1),
            "the issue asks for at least a second"
        );
    }

    #[test]
    fn a_program_set_flag_is_seen_by_clones() {
        let f = StopFlag::new();
        let g = f.clone();
        assert!(!g.is_set());
        f.stop();
        assert!(g.is_set());
    }
}
