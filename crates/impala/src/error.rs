//! The crate's typed errors: one enum per concern, each variant carrying what a user needs to
//! fix the problem (the field and its allowed range, the file and what is wrong with it).

use std::path::PathBuf;

/// A configuration could not be read or is invalid.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The config file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The config file is not valid TOML.
    #[error("config file {path} is not valid TOML: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A field has a wrong type or an unknown name in the file.
    #[error("invalid config: {message}")]
    Field {
        /// The deserialiser's message (names the field).
        message: String,
    },
    /// An override names a field that does not exist.
    #[error("unknown config field `{field}`; known fields: {known}")]
    UnknownField {
        /// The unknown key.
        field: String,
        /// Every known key.
        known: String,
    },
    /// A field is outside its allowed range.
    #[error("invalid value {value} for `{field}`: allowed {allowed}")]
    Invalid {
        /// The dotted field name.
        field: String,
        /// The rejected value.
        value: String,
        /// The allowed range or set.
        allowed: String,
    },
}

/// A checkpoint could not be written, read, or is unusable.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// File-system failure.
    #[error("checkpoint I/O on {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a readable safetensors checkpoint of this program.
    #[error("checkpoint {path} is corrupt: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The checkpoint was made with a configuration that cannot be resumed with this one.
    #[error("checkpoint {path} does not match this run: {reason}")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// Which setting differs.
        reason: String,
    },
    /// `--resume` was given but no usable checkpoint exists.
    #[error("no usable checkpoint in {dir}{}", tried_list(.tried))]
    NoneUsable {
        /// The checkpoint directory.
        dir: PathBuf,
        /// Why each candidate was refused.
        tried: Vec<String>,
    },
}

fn tried_list(tried: &[String]) -> String {
    if tried.is_empty() {
        " (the directory holds no checkpoint; start without --resume)".into()
    } else {
        format!(": {}", tried.join("; "))
    }
}

/// Training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Invalid configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Checkpoint problem.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// The task could not be loaded or the world failed.
    #[error("task `{task}`: {message}")]
    Task {
        /// The task name or file.
        task: String,
        /// The lab's message.
        message: String,
    },
    /// The network or learner failed.
    #[error("agent: {0}")]
    Agent(String),
    /// Writing results failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// CUDA was requested but is not available.
    #[error("--device cuda: {0}; or use `--device cpu`")]
    NoCuda(String),
    /// Too many consecutive updates had non-finite losses or gradients.
    #[error("{count} consecutive updates had a NaN/inf loss or gradient; stopped (the last good checkpoint is kept)")]
    Diverged {
        /// The consecutive count that stopped the run.
        count: usize,
    },
    /// The output directory already holds a run and `--resume` was not given.
    #[error("{dir} already holds a run; pass --resume to continue it or choose another --out")]
    OutputExists {
        /// The output directory.
        dir: PathBuf,
    },
}

impl TrainError {
    /// Wraps an I/O error with its path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        TrainError::Io {
            path: path.into(),
            source,
        }
    }
}
