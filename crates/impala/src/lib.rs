//! The training system of impala-lm: IMPALA's actor–learner architecture on one machine.
//!
//! - [`config`]: the experiment configuration ([`ExperimentConfig`]), parsed and validated
//!   before anything starts.
//! - [`trajectory`]: the actor–learner contract, a time-major [`Trajectory`] of T+1 steps.
//! - [`checkpoint`], [`output`], [`tensorboard`]: what a run leaves on disk.
//! - [`signal`], [`progress`]: stopping cleanly and showing progress.
#![deny(missing_docs)]

pub mod checkpoint;
pub mod config;
mod error;
pub mod output;
pub mod progress;
pub mod signal;
pub mod tensorboard;
pub mod trajectory;

pub use config::ExperimentConfig;
pub use error::{CheckpointError, ConfigError, TrainError};
pub use trajectory::Trajectory;
