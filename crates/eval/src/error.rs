//! The one error type of the crate: each variant names what was wrong and, where there
//! is one, how to fix it, so the command line can print it as is.

use std::path::PathBuf;

/// Why an evaluation or an experiment could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The world refused the task or a buffer.
    #[error(transparent)]
    Lab(#[from] lab::LabError),
    /// An argument is out of range.
    #[error("{what} = {value}: {fix}")]
    Invalid {
        /// The argument, as the user wrote it (`--runs`, `agent`, ...).
        what: &'static str,
        /// The offending value.
        value: String,
        /// What is allowed.
        fix: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A JSON file did not parse or match its schema.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What serde_json said.
        source: serde_json::Error,
    },
    /// A stop was requested (SIGINT/SIGTERM) before the evaluation finished.
    #[error(
        "stopped by a signal after {episodes} episodes; no evaluation file written (it holds \
         complete runs only), run the same command again"
    )]
    Interrupted {
        /// Episodes finished before the stop.
        episodes: usize,
    },
    /// A learned agent failed (checkpoint loading, inference).
    #[error("agent: {0}")]
    Agent(String),
    /// A training run of an experiment failed.
    #[error("training run {label} (seed {seed}) in {dir}: {reason}")]
    Training {
        /// The run's label.
        label: String,
        /// The run's seed.
        seed: u64,
        /// The run directory.
        dir: PathBuf,
        /// What failed.
        reason: String,
    },
}

impl EvalError {
    /// An [`EvalError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        EvalError::Io {
            path: path.into(),
            source,
        }
    }
}
