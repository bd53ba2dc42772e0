//! One error type for the play server, so that every failure — a malformed message from
//! the page, a bad view size, an unwritable results file — reaches the page or the
//! command line as a message that says what was wrong and how to fix it.

use std::path::PathBuf;

use lab::LabError;

/// Everything that can go wrong in the play server.
#[derive(Debug, thiserror::Error)]
pub enum PlayError {
    /// The page sent something that is not one of the [`crate::protocol::ClientMessage`]s.
    #[error(
        "malformed message from the page: {reason}; expected JSON such as \
         {{\"type\":\"action\",\"action\":\"forward\"}}, {{\"type\":\"start\"}}, \
         {{\"type\":\"watch\"}} or {{\"type\":\"stop\"}}"
    )]
    BadMessage {
        /// What was wrong with it.
        reason: String,
    },
    /// The page asked to watch an agent, but the server was started without one.
    #[error("no checkpoint to watch: start the server with `impala-lm play --checkpoint PATH`")]
    NoCheckpoint,
    /// The view size is not usable.
    #[error(
        "view {width}×{height} is not usable: it must be 8..=2048 pixels each way and keep the \
         task's aspect ratio {obs_width}:{obs_height} (same 90° field of view), e.g. 480×360"
    )]
    BadView {
        /// Requested width.
        width: usize,
        /// Requested height.
        height: usize,
        /// The task's observation width.
        obs_width: usize,
        /// The task's observation height.
        obs_height: usize,
    },
    /// The world refused the task or a buffer.
    #[error(transparent)]
    Lab(#[from] LabError),
    /// Appending a finished episode to the results file failed.
    #[error("cannot append the episode to results file {path}: {source}")]
    Results {
        /// The results file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The checkpoint to watch cannot be used.
    #[error("checkpoint {path}: {fix}")]
    Checkpoint {
        /// The file or directory given.
        path: PathBuf,
        /// What is wrong with it and how to fix it.
        fix: String,
    },
    /// The watched agent failed to choose an action.
    #[error("the watched agent failed: {0}")]
    Pilot(String),
    /// The agent's world and the displayed world, stepped with the same actions from the
    /// same seed, no longer agree (a determinism bug in the lab).
    #[error("the agent's world and the displayed world diverged at frame {frame}")]
    WorldsDiverged {
        /// Engine frame of the episode.
        frame: u32,
    },
    /// A page opened the game socket while the session limit was reached.
    #[error(
        "{max} game sessions are already open (the limit; each runs a render loop); close \
         another tab of this page, or restart the server with a larger --max-sessions"
    )]
    TooManySessions {
        /// The limit.
        max: usize,
    },
    /// The server could not listen on the address.
    #[error("cannot listen on {addr}: {source}; pick another one with --port or --host")]
    Bind {
        /// The address.
        addr: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The server stopped with an I/O error.
    #[error("the web server failed: {0}")]
    Serve(std::io::Error),
}
