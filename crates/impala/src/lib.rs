//! The training system of impala-lm: IMPALA's actor–learner architecture on one machine
//! (thesis 2-6, AGENT_SPEC §4–§6), with the thesis's experiment settings (Tables 5-1, 5-4).
//!
//! - [`config`]: the experiment ([`ExperimentConfig`]), parsed and validated before anything
//!   starts; every field can be overridden by a dotted `key=value`.
//! - [`trajectory`]: the actor–learner contract, a time-major [`Trajectory`] of T+1 steps.
//! - actors with batched inference (one forward pass per step over all actors of a group),
//!   [`params`] publishing, and the learner loop in [`run::train`].
//! - [`replay`]: the optional replayed share of each learner batch.
//! - [`curriculum`]: stages 1 → 4 of Table 5-1, each starting from the previous network.
//! - [`checkpoint`], [`output`], [`tensorboard`]: what a run leaves on disk (the run-directory
//!   contract is in [`output`]).
//! - [`signal`], [`progress`], [`threads`]: stopping cleanly, progress, thread counts.
//! - [`bench`]: end-to-end training throughput.
//!
//! ```no_run
//! use impala::{run::{train, TrainOptions}, ExperimentConfig};
//!
//! let overrides = vec![("task".to_string(), "smoke".to_string()), ("out".into(), "runs/smoke".into())];
//! let config = ExperimentConfig::load(None, &overrides)?;
//! let outcome = train(TrainOptions::new(config))?;
//! println!("{} frames, mean return {:?}", outcome.summary.frames, outcome.summary.mean_return_last_100);
//! # Ok::<(), impala::TrainError>(())
//! ```
#![deny(missing_docs)]

mod actor;
pub mod batch;
pub mod bench;
pub mod checkpoint;
pub mod config;
pub mod curriculum;
mod error;
pub mod marginals;
pub mod output;
pub mod params;
pub mod progress;
pub mod replay;
pub mod run;
pub mod signal;
pub mod tensorboard;
pub mod threads;
pub mod trajectory;

pub use config::ExperimentConfig;
pub use error::{CheckpointError, ConfigError, TrainError};
pub use trajectory::Trajectory;

#[cfg(test)]
mod testutil;
