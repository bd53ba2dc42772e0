//! PLACEHOLDER API (the maze owner replaces the body, keeps these names).

/// Parameters of labmaze's `RandomMaze`, with labmaze 1.0.6's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct MazeParams {
    pub height: usize,
    pub width: usize,
    pub max_rooms: usize,
    pub room_min_size: usize,
    pub room_max_size: usize,
    pub retry_count: usize,
    pub extra_connection_probability: f64,
    pub max_variations: usize,
    pub has_doors: bool,
    pub simplify: bool,
    pub spawns_per_room: usize,
    pub spawn_token: u8,
    pub objects_per_room: usize,
    pub object_token: u8,
    pub random_seed: u64,
}

/// A generated maze: two H×W character layers, row-major, row 0 = first text line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Maze {
    pub height: usize,
    pub width: usize,
    /// `*` wall, ` ` floor, `P` spawn, `A` object, `H`/`I` doors.
    pub entity: Vec<u8>,
    /// `.` default, `A`..`Z` room variations.
    pub variations: Vec<u8>,
}

/// Why a parameter set is refused.
#[derive(Debug, thiserror::Error)]
pub enum MazeError {
    #[error("{0}")]
    Invalid(String),
}

pub fn generate(_params: &MazeParams) -> Result<Maze, MazeError> {
    Err(MazeError::Invalid("not built yet".into()))
}
