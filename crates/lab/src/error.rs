//! The one error type of the lab crate: every way a task configuration, an
//! action or a caller's buffer can be wrong, each naming what was wrong and the
//! allowed values, so the CLI can print it as is.

use std::path::PathBuf;

/// Everything that can go wrong when building or driving a world.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// A task field is out of its allowed range.
    #[error("{field} = {value}: must be in {allowed}")]
    InvalidField {
        /// TOML name of the field, e.g. `targets` or `maze.height`.
        field: &'static str,
        /// The offending value, as written.
        value: String,
        /// The allowed range or set, e.g. `1..=64`.
        allowed: String,
    },
    /// Two fields that are each valid do not fit together.
    #[error("{0}")]
    Inconsistent(String),
    /// `TaskConfig::named` got a name that is not shipped.
    #[error("unknown task `{name}`; known tasks: {known}")]
    UnknownTask {
        /// The requested name.
        name: String,
        /// The shipped task names, comma separated.
        known: String,
    },
    /// The TOML text does not parse into a task.
    #[error("task configuration is not valid TOML for a task: {0}")]
    Toml(#[from] toml::de::Error),
    /// A task file could not be read.
    #[error("cannot read task file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A PNG file could not be written.
    #[error("cannot write image {path}: {reason}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// The maze generator refused the parameters.
    #[error("maze generation failed for task `{task}`: {source}")]
    Maze {
        /// The task's name.
        task: String,
        /// The generator's reason.
        source: maze::MazeError,
    },
    /// No maze with enough `A` cells for the targets was found.
    #[error(
        "task `{task}`: {tries} generated mazes in a row had fewer than {targets} `A` cells \
         (the most was {best}); lower `targets` or allow more rooms (`maze.max_rooms`)"
    )]
    TooFewTargetCells {
        /// The task's name.
        task: String,
        /// Requested apples per level.
        targets: usize,
        /// Seeds tried.
        tries: usize,
        /// Most `A` cells seen in any try.
        best: usize,
    },
    /// A fixed layout has no `P` cell to spawn on.
    #[error("task `{task}`: the maze has no spawn cell `P`")]
    NoSpawn {
        /// The task's name.
        task: String,
    },
    /// An action index outside `0..NUM_ACTIONS`.
    #[error("action {0} does not exist: actions are 0 forward, 1 backward, 2 strafe left, 3 strafe right, 4 look left, 5 look right")]
    BadAction(i64),
    /// A caller's buffer has the wrong length.
    #[error("buffer `{what}` has length {got}, expected {expected}")]
    BufferSize {
        /// Which buffer.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A thread pool could not be built.
    #[error("cannot build a thread pool of {threads} threads: {reason}")]
    ThreadPool {
        /// Requested threads.
        threads: usize,
        /// rayon's reason.
        reason: String,
    },
    /// DeepMind Lab's textures or sky faces are missing or unreadable.
    #[error(transparent)]
    Assets(#[from] crate::assets::AssetError),
}
