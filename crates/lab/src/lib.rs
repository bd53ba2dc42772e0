//! The lab: a fast re-creation of DeepMind Lab's `explore_object_locations` level as
//! the thesis modified it (ENV_SPEC; thesis §5-1): a random maze of rooms and
//! corridors, apples on random room cells, a first-person 96 × 72 RGB view, and
//! Quake III walking physics at 60 engine frames per second.
//!
//! * [`TaskConfig`] — one curriculum stage or test (thesis Tables 5-1, 5-5), from
//!   the shipped TOML files (`stage1`..`stage4`, `test1`..`test3`, `smoke`) or your own.
//! * [`World`] — one environment: [`World::step`] applies an [`Action`] for
//!   `action_repeat` frames and returns a [`StepOutcome`]; [`World::render`] draws
//!   the current view into a caller's buffer; [`World::ground_truth`] and
//!   [`World::local_map`] give the auxiliary-task targets.
//! * [`VecLab`] — N worlds stepped in parallel into one reusable [`VecBuffers`]:
//!   the contract the training runtime depends on (see [`vec_env`]).
//! * [`geometry`] (the shared grid and coordinates), [`physics`], [`render`],
//!   [`textures`] (DeepMind Lab's textures and skybox, found by [`assets`]; a procedural
//!   fallback), [`decals`] (wall pictures), [`lighting`] (the map's point lights),
//!   [`local_map`], [`picture`] (top-down maps and PNG files).
//!
//! ```
//! use lab::{Action, TaskConfig, World};
//!
//! let task = TaskConfig::named("smoke").unwrap();
//! let mut world = World::new(&task, 3).unwrap();
//! let mut frame = vec![0u8; 72 * 96 * 3];
//! let mut steps = 0;
//! loop {
//!     let outcome = world.step(Action::Forward);
//!     steps += 1;
//!     if outcome.done {
//!         break; // the world has already reset to a new episode
//!     }
//! }
//! assert_eq!(steps, task.episode_steps());
//! world.render(&mut frame).unwrap();
//! let truth = world.ground_truth();
//! assert!(truth.yaw_bin < 12);
//! ```
#![deny(missing_docs)]

pub mod assets;
pub mod decals;
pub mod error;
pub mod geometry;
pub mod lighting;
pub mod local_map;
pub mod physics;
pub mod picture;
pub mod render;
pub mod task;
pub mod textures;
pub mod vec_env;
pub mod world;

pub use assets::AssetError;
pub use error::LabError;
pub use task::{LocalMapConfig, MazeConfig, ObservationConfig, TaskConfig};
pub use vec_env::{VecBuffers, VecLab};
pub use world::{Action, Apple, EpisodeSummary, GroundTruth, StepOutcome, World, NUM_ACTIONS};
