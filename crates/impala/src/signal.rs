//! SIGINT / SIGTERM turn into a stop request that the training loop polls, so it can write a
//! final checkpoint and the results before exiting; a second signal exits at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A shared stop request, set by a signal or by the program itself.
#[derive(Clone, Debug, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// A flag that only the program sets.
    pub fn new() -> Self {
        StopFlag::default()
    }

    /// A flag also set by SIGINT and SIGTERM. A second signal while the flag is already set
    /// terminates the process (exit status 130 semantics come from the default action).
    pub fn with_signals() -> std::io::Result<Self> {
        let flag = StopFlag::new();
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            // Order matters: the conditional shutdown checks the flag before it is set.
            signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&flag.0))?;
            signal_hook::flag::register(sig, Arc::clone(&flag.0))?;
        }
        Ok(flag)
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
