//! Evaluation of impala-lm agents (thesis §5-6, Table 5-5, Figure 5-5) and the baselines
//! and metrics it is compared with.
//!
//! * [`protocol`]: R runs × E episodes on a test, a run's score = mean return of its
//!   episodes; [`evaluate`] writes the report crate's [`report::EvalFile`].
//! * [`seeds`]: episode e of run r under seed S plays the same world for every agent.
//! * [`coverage`]: floor cells visited and seen (the renderer's 90° view, occluded by
//!   walls), targets per minute — beyond the thesis, which reports only returns.
//! * [`agents`]: the [`Agent`] trait and the non-learned yardsticks: [`RandomAgent`]
//!   (uniform over the six actions), [`ReactiveAgent`] (walks to apples in view, else
//!   wanders; no memory) and [`FrontierAgent`], a Yamauchi-style frontier
//!   explorer (thesis ch. 1 ref. [1]) that sees through a simulated depth sensor; and the
//!   learned [`CheckpointAgent`], a trained network restored from a checkpoint.
//! * [`experiment`]: the named training experiments of chapter 5 (`weights`, `ablation`,
//!   `curriculum`) as resumable sets of runs in one directory.
//!
//! (`no_run`: doctest binaries, built outside `target/`, cannot find libtorch at run time;
//! `tests/episodes.rs` runs the same.)
//!
//! ```no_run
//! use eval::{evaluate, EvalConfig, FrontierAgent, FrontierConfig};
//!
//! let cfg = EvalConfig {
//!     task: lab::TaskConfig::named("smoke").unwrap(),
//!     runs: 1,
//!     episodes: 1,
//!     seed: 0,
//!     greedy: false,
//!     agent: "frontier".into(),
//!     checkpoint: None,
//! };
//! let mut agent = FrontierAgent::new(FrontierConfig::default());
//! let file = evaluate(&cfg, &mut agent, |_, _, _| {})?;
//! let episode = &file.runs[0].episodes[0];
//! assert_eq!(episode.trajectory.len() as u32, cfg.task.episode_steps());
//! print!("{}", eval::format_table(&file));
//! # Ok::<(), eval::EvalError>(())
//! ```
#![deny(missing_docs)]

pub mod agents;
pub mod coverage;
mod error;
pub mod experiment;
pub mod protocol;
mod raster;
pub mod seeds;

pub use agents::{
    Agent, CheckpointAgent, FrontierAgent, FrontierConfig, Observation, RandomAgent, ReactiveAgent,
};
pub use error::EvalError;
pub use protocol::{
    evaluate, evaluate_until, evaluate_with, format_table, play_episode, summarize,
    write_eval_file, EvalConfig, Summary,
};
