//! Human play and live watching in the browser: `impala-lm play` serves a page on which
//! a person plays the lab's world in real time — 60 engine frames per second, the six
//! actions of thesis Table 5-3 one at a time on the keyboard, at a larger view with the
//! same 90° field of view — or watches a checkpoint play with its predicted local map
//! and pose beside the true ones. Every finished human episode becomes one line of the
//! report's human results (Figure 5-5's human row).
//!
//! * [`Shared`] (built from a [`PlayConfig`]) holds what every page shares: the task, the
//!   seed counter, the [`ResultsFile`] and the [`PilotFactory`] of the watched agent.
//! * [`Session`] is one page's state machine: [`ClientMessage`]s in, one engine frame per
//!   [`Session::tick`], the view and a [`Status`] out. No sockets, no clock: tested frame
//!   by frame.
//! * [`HumanGame`] plays and records one human episode as a [`report::HumanEpisode`].
//! * [`Pilot`] is the contract of a watched agent; [`CheckpointPilot`] is the trained
//!   network behind it, restored from a training checkpoint.
//! * [`server`] is the axum WebSocket server around sessions; [`protocol`] the messages.
//!
//! `no_run`: this crate links libtorch, which doctest binaries (built outside the target
//! folder's rpath) cannot load; the same steps run in `session`'s unit tests.
//!
//! ```no_run
//! use play::{ClientMessage, KeyAction, PlayConfig, Session, Shared};
//!
//! let dir = tempfile::tempdir().unwrap();
//! let mut config = PlayConfig::new(lab::TaskConfig::named("smoke").unwrap());
//! config.results = dir.path().join("human.jsonl");
//! let shared = Shared::new(config, None).unwrap();
//! let mut session = Session::new(shared).unwrap();
//! session.handle(ClientMessage::parse(r#"{"type":"start"}"#).unwrap()).unwrap();
//! session.handle(ClientMessage::Action { action: Some(KeyAction::Forward) }).unwrap();
//! let tick = session.tick().unwrap();
//! assert!(tick.show);
//! assert_eq!(session.view().len(), 480 * 360 * 3);
//! assert_eq!(session.status(60.0).frame, 1);
//! ```
#![deny(missing_docs)]

pub mod checkpoint_pilot;
pub mod episode;
pub mod error;
pub mod pilot;
pub mod protocol;
pub mod results;
pub mod server;
pub mod session;

pub use checkpoint_pilot::CheckpointPilot;
pub use episode::{HumanFrame, HumanGame};
pub use error::PlayError;
pub use pilot::{Pilot, PilotFactory, Prediction};
pub use protocol::{ClientMessage, KeyAction, MapView, Mode, ServerMessage, Status};
pub use results::ResultsFile;
pub use session::{PlayConfig, Session, Shared, Tick};
