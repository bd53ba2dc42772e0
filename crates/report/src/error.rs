//! The one error type of the crate: every variant names the file (and line) that was wrong,
//! so a user can open it and fix it.

use std::path::PathBuf;

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The experiment directory is missing.
    #[error("directory {path} does not exist; pass an experiment directory (the one holding experiment.json and/or eval/)")]
    NoDir {
        /// The directory asked for.
        path: PathBuf,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A JSON or JSON-lines file did not parse or did not match the schema (see the crate docs).
    #[error("{path}:{line}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// What serde_json said.
        source: serde_json::Error,
    },
    /// A file parsed but its content cannot be used.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// A report option is out of range.
    #[error("{message}")]
    Options {
        /// Which option and why.
        message: String,
    },
    /// Drawing a figure failed.
    #[error("drawing {path}: {message}")]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
}
