//! Random text mazes, byte-identical to PyPI labmaze 1.0.6 [`RandomMaze`] — the
//! generator DeepMind Lab uses for `explore_object_locations` (ENV_SPEC §2).
//!
//! [`MazeParams`] holds labmaze's constructor arguments (its [`Default`] is
//! labmaze's defaults); [`generate`] validates them and returns a [`Maze`] with the
//! entity layer (`*` wall, ` ` floor, spawn/object tokens, `H`/`I` doors) and the
//! variations layer (`.` or a room letter). [`Maze::entity_layer`] and
//! [`Maze::variations_layer`] give the exact strings labmaze prints. Bad parameters
//! give a [`MazeError`] naming the parameter, its value and the allowed range.
//!
//! Random numbers come from a hand-written `std::mt19937_64` with GNU libstdc++ 10's
//! integer/real distributions and `std::shuffle` (ENV_SPEC §2.3); golden mazes
//! written by the real labmaze wheel (`tools/labmaze_golden.py`) are compared byte
//! for byte in `tests/golden.rs`.
//!
//! [`RandomMaze`]: https://github.com/deepmind/labmaze
//!
//! ```
//! use maze::{generate, MazeParams};
//!
//! // DeepMind Lab's `explore_object_locations_small`.
//! let params = MazeParams {
//!     max_variations: 1,
//!     spawns_per_room: 5,
//!     objects_per_room: 4,
//!     object_token: b'A',
//!     random_seed: 1,
//!     ..MazeParams::default()
//! };
//! let maze = generate(&params).unwrap();
//! let text = maze.entity_layer();
//! assert_eq!(text.lines().count(), 11);
//! assert!(text.lines().next().unwrap().bytes().all(|c| c == b'*'));
//! assert_eq!(maze.at(0, 0), b'*');
//!
//! // Parameters labmaze would mishandle are refused with a message.
//! let err = generate(&MazeParams { height: 10, ..params }).unwrap_err();
//! assert!(err.to_string().contains("height"));
//! ```
#![deny(missing_docs)]

mod generate;
mod rng;

/// Largest accepted height or width: keeps memory and generation time bounded (generation is
/// super-linear in the area: 0.5 s at 101 × 101, 5 s at 301 × 301, 28 s at 501 × 501 in a
/// release build; the thesis's largest maze is 19 × 19). At 127 × 127 the worst case found by
/// fuzzing takes about a second.
pub const MAX_SIDE: usize = 127;

/// Largest count parameter: labmaze stores counts in a C++ `int`.
const MAX_INT: usize = i32::MAX as usize;

/// Parameters of labmaze's `RandomMaze` (ENV_SPEC §2.1). `Default` = labmaze 1.0.6's
/// defaults (`labmaze/cc/defaults.h`, height/width from `random_maze.py`).
#[derive(Clone, Debug, PartialEq)]
pub struct MazeParams {
    /// Rows, odd, 3..=[`MAX_SIDE`]. Default 11.
    pub height: usize,
    /// Columns, odd, 3..=[`MAX_SIDE`]. Default 11.
    pub width: usize,
    /// Room count at which placement stops; 0 = as many as fit. Default 4.
    pub max_rooms: usize,
    /// Smallest room side in cells (even values act as the odd value below). Default 3.
    pub room_min_size: usize,
    /// Largest room side, ≥ `room_min_size` and ≤ min(height, width) − 1 so rooms
    /// stay inside the border wall. Default 5.
    pub room_max_size: usize,
    /// Overlapping room proposals tolerated before placement stops. Default 1000.
    pub retry_count: usize,
    /// Probability in [0, 1] of each extra doorway between two regions. Default 0.
    pub extra_connection_probability: f64,
    /// Number of distinct room letters, 1..=26 (rooms cycle through `A`, `B`, …). Default 26.
    pub max_variations: usize,
    /// Doorways become `H`/`I` instead of floor. Default false.
    pub has_doors: bool,
    /// Remove dead ends and horseshoe detours. Default true.
    pub simplify: bool,
    /// Spawn tokens per room. Default 0.
    pub spawns_per_room: usize,
    /// Spawn token, printable ASCII other than `*` and space. Default `P`.
    pub spawn_token: u8,
    /// Object tokens per room. Default 0.
    pub objects_per_room: usize,
    /// Object token, printable ASCII other than `*` and space. Default `G`.
    pub object_token: u8,
    /// Seed of `std::mt19937_64`. labmaze's Python API takes a C++ `int`; a
    /// negative `s` there equals `s as u64` here (two's complement). Default 0.
    pub random_seed: u64,
}

impl Default for MazeParams {
    fn default() -> Self {
        MazeParams {
            height: 11,
            width: 11,
            max_rooms: 4,
            room_min_size: 3,
            room_max_size: 5,
            retry_count: 1000,
            extra_connection_probability: 0.0,
            max_variations: 26,
            has_doors: false,
            simplify: true,
            spawns_per_room: 0,
            spawn_token: b'P',
            objects_per_room: 0,
            object_token: b'G',
            random_seed: 0,
        }
    }
}

/// A generated maze: two H×W character layers, row-major, row 0 = first text line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Maze {
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// `*` wall, ` ` floor, spawn/object tokens, `H`/`I` doors; `height·width` bytes.
    pub entity: Vec<u8>,
    /// `.` default, `A`..`Z` room variations; `height·width` bytes.
    pub variations: Vec<u8>,
}

impl Maze {
    /// The entity layer exactly as labmaze's `entity_layer` string: each row then `\n`.
    pub fn entity_layer(&self) -> String {
        layer_text(&self.entity, self.width)
    }

    /// The variations layer exactly as labmaze's `variations_layer` string.
    pub fn variations_layer(&self) -> String {
        layer_text(&self.variations, self.width)
    }

    /// Entity character at (row, col); `'\0'` outside the maze, like labmaze's grids.
    pub fn at(&self, row: usize, col: usize) -> u8 {
        if row < self.height && col < self.width {
            self.entity[row * self.width + col]
        } else {
            0
        }
    }
}

fn layer_text(cells: &[u8], width: usize) -> String {
    let mut s = String::with_capacity(cells.len() + cells.len() / width.max(1));
    for row in cells.chunks(width.max(1)) {
        // Layers hold printable ASCII only (validated tokens, fixed symbols).
        s.extend(row.iter().map(|&b| b as char));
        s.push('\n');
    }
    s
}

/// Why a parameter set is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MazeError {
    /// A parameter is outside its allowed range.
    #[error("invalid maze parameter `{name}` = {value}: {allowed}")]
    Invalid {
        /// Field name in [`MazeParams`].
        name: &'static str,
        /// The offending value, as text.
        value: String,
        /// The allowed range and, where useful, how to fix it.
        allowed: String,
    },
}

fn invalid(name: &'static str, value: impl ToString, allowed: impl Into<String>) -> MazeError {
    MazeError::Invalid {
        name,
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

impl MazeParams {
    /// Checks every parameter (labmaze's own checks plus those it lacks: it divides
    /// by zero for `max_variations = 0` and lets rooms overrun the border).
    pub fn validate(&self) -> Result<(), MazeError> {
        for (name, v) in [("height", self.height), ("width", self.width)] {
            if v % 2 == 0 || !(3..=MAX_SIDE).contains(&v) {
                return Err(invalid(
                    name,
                    v,
                    format!("must be an odd integer in 3..={MAX_SIDE}"),
                ));
            }
        }
        if self.room_min_size == 0 {
            return Err(invalid("room_min_size", 0, "must be at least 1"));
        }
        if self.room_min_size > self.room_max_size {
            return Err(invalid(
                "room_min_size",
                self.room_min_size,
                format!("must be ≤ room_max_size (= {})", self.room_max_size),
            ));
        }
        let side = self.height.min(self.width);
        if self.room_max_size > side - 1 {
            return Err(invalid(
                "room_max_size",
                self.room_max_size,
                format!(
                    "a room must fit inside the border wall of a {}×{} maze: allowed {}..={} \
                     (even sizes act as the odd size below)",
                    self.height,
                    self.width,
                    self.room_min_size,
                    side - 1
                ),
            ));
        }
        // labmaze takes these as C++ `int`s; larger values have no labmaze equivalent.
        for (name, v) in [
            ("max_rooms", self.max_rooms),
            ("retry_count", self.retry_count),
            ("spawns_per_room", self.spawns_per_room),
            ("objects_per_room", self.objects_per_room),
        ] {
            if v > MAX_INT {
                return Err(invalid(name, v, format!("must be in 0..={MAX_INT}")));
            }
        }
        let p = self.extra_connection_probability;
        if !(0.0..=1.0).contains(&p) {
            return Err(invalid(
                "extra_connection_probability",
                p,
                "must be a number in [0, 1]",
            ));
        }
        if !(1..=26).contains(&self.max_variations) {
            return Err(invalid(
                "max_variations",
                self.max_variations,
                "must be in 1..=26",
            ));
        }
        for (name, t) in [
            ("spawn_token", self.spawn_token),
            ("object_token", self.object_token),
        ] {
            if !t.is_ascii_graphic() || t == b'*' {
                return Err(invalid(
                    name,
                    format!("{:?}", t as char),
                    "must be a printable ASCII character other than '*' (wall) and ' ' (floor)",
                ));
            }
        }
        Ok(())
    }
}

/// Validates `params` and generates the maze labmaze 1.0.6 would for them.
pub fn generate(params: &MazeParams) -> Result<Maze, MazeError> {
    params.validate()?;
    Ok(generate::run(params))
}
