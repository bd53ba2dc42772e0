//! Task configurations: everything that defines one curriculum stage or test of
//! the thesis (Table 5-1, Table 5-5) — maze parameters, apples per level, episode
//! length, action repeat, observation and local-map sizes — read from TOML and
//! validated before any world is built ("parse, then build").

use serde::{Deserialize, Serialize};

use crate::error::LabError;

/// Engine frames per external second (DMLab `fps = 60`, ENV_SPEC §7).
pub const FRAMES_PER_SECOND: u32 = 60;

/// The shipped tasks, embedded in the binary: (name, TOML text).
const SHIPPED: [(&str, &str); 8] = [
    ("stage1", include_str!("../tasks/stage1.toml")),
    ("stage2", include_str!("../tasks/stage2.toml")),
    ("stage3", include_str!("../tasks/stage3.toml")),
    ("stage4", include_str!("../tasks/stage4.toml")),
    ("test1", include_str!("../tasks/test1.toml")),
    ("test2", include_str!("../tasks/test2.toml")),
    ("test3", include_str!("../tasks/test3.toml")),
    ("smoke", include_str!("../tasks/smoke.toml")),
];

/// One task: a maze distribution, a number of apples per level and an episode length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// Name used in messages and run folders; a file without one takes its file stem.
    #[serde(default)]
    pub name: String,
    /// Parameters of the random maze drawn at every level (ENV_SPEC §1–2).
    pub maze: MazeConfig,
    /// Apples per level, placed on distinct `A` cells (THESIS: 8 / 10 / 18). Range 1..=64.
    pub targets: usize,
    /// Episode length in external seconds; frames = seconds · 60 (ENV_SPEC §7). Range 1..=3600.
    pub episode_seconds: u32,
    /// Engine frames per agent step, same action each frame (ENV_SPEC §8). Default 4, range 1..=60.
    #[serde(default = "default_action_repeat")]
    pub action_repeat: u32,
    /// First-person observation size.
    #[serde(default)]
    pub observation: ObservationConfig,
    /// Local-map ground truth (thesis Table 5-2).
    #[serde(default)]
    pub local_map: LocalMapConfig,
    /// Consecutive maze seeds tried per level until one has ≥ `targets` `A` cells
    /// (see [`crate::world`]). Default 100, range 1..=10000.
    #[serde(default = "default_maze_retries")]
    pub maze_retries: usize,
    /// A fixed entity layer (rows separated by newlines, `*` wall, `P` spawn, `A`
    /// object cell, anything else floor) used for every level instead of random
    /// mazes: hand-made worlds and tests. Default: none (random mazes).
    #[serde(default)]
    pub layout: Option<String>,
}

/// labmaze `RandomMaze` parameters of a task (ENV_SPEC §2.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MazeConfig {
    /// Rows, odd, 5..=101.
    pub height: usize,
    /// Columns, odd, 5..=101.
    pub width: usize,
    /// Rooms at which placement stops, 0..=64 (0 = as many as fit).
    pub max_rooms: usize,
    /// Smallest room side, odd, 3..=room_max_size.
    pub room_min_size: usize,
    /// Largest room side, odd, room_min_size..=min(height, width) − 2.
    pub room_max_size: usize,
    /// Probability of each extra doorway between regions, 0..=1. Default 0 (DMLab).
    #[serde(default)]
    pub extra_connection_probability: f64,
    /// Distinct room themes (Table 5-1 "Variation"), 1..=26. Default 1.
    #[serde(default = "one")]
    pub max_variations: usize,
    /// `P` cells per room, 1..=25. Default 5 (DMLab `spawnCount`).
    #[serde(default = "default_spawns")]
    pub spawns_per_room: usize,
    /// `A` cells per room, 1..=25. Default 4 (DMLab `objectCount`).
    #[serde(default = "default_objects")]
    pub objects_per_room: usize,
}

/// Size of the rendered first-person view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationConfig {
    /// Pixels across, 8..=2048. Default 96 (thesis Table 5-2).
    pub width: usize,
    /// Pixels down, 8..=2048. Default 72.
    pub height: usize,
}

impl Default for ObservationConfig {
    fn default() -> Self {
        ObservationConfig {
            width: 96,
            height: 72,
        }
    }
}

/// Local map excerpt around the agent (thesis §4, Table 5-2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalMapConfig {
    /// Pixels per side, 1..=256. Default 20 (Table 5-2).
    pub size: usize,
    /// World units per pixel, (0, 1000]. Default 25 (INFERRED: 20 px × 25 = 5 cells
    /// across, the agent's "local proximity"; the thesis gives no scale).
    pub units_per_pixel: f32,
    /// Rotate so the agent's heading points up; default false (allocentric, north up).
    pub heading_up: bool,
}

impl Default for LocalMapConfig {
    fn default() -> Self {
        LocalMapConfig {
            size: 20,
            units_per_pixel: 25.0,
            heading_up: false,
        }
    }
}

fn default_action_repeat() -> u32 {
    4
}
fn default_maze_retries() -> usize {
    100
}
fn one() -> usize {
    1
}
fn default_spawns() -> usize {
    5
}
fn default_objects() -> usize {
    4
}

fn check<T: PartialOrd + std::fmt::Display>(
    field: &'static str,
    value: T,
    lo: T,
    hi: T,
    allowed: impl Into<String>,
) -> Result<(), LabError> {
    if value < lo || value > hi {
        return Err(LabError::InvalidField {
            field,
            value: value.to_string(),
            allowed: allowed.into(),
        });
    }
    Ok(())
}

// `usize::is_multiple_of` needs Rust 1.87; the workspace's rust-version is 1.85.
#[allow(clippy::manual_is_multiple_of)]
fn odd(field: &'static str, value: usize, lo: usize, hi: usize) -> Result<(), LabError> {
    if value % 2 == 0 || value < lo || value > hi {
        return Err(LabError::InvalidField {
            field,
            value: value.to_string(),
            allowed: format!("{lo}..={hi} and odd"),
        });
    }
    Ok(())
}

impl TaskConfig {
    /// Names of the shipped tasks.
    pub fn names() -> Vec<&'static str> {
        SHIPPED.iter().map(|(n, _)| *n).collect()
    }

    /// A shipped task by name (`stage1`..`stage4`, `test1`..`test3`, `smoke`).
    pub fn named(name: &str) -> Result<TaskConfig, LabError> {
        let Some((_, text)) = SHIPPED.iter().find(|(n, _)| *n == name) else {
            return Err(LabError::UnknownTask {
                name: name.to_string(),
                known: Self::names().join(", "),
            });
        };
        let mut task = Self::from_toml_str(text)?;
        if task.name.is_empty() {
            task.name = name.to_string();
        }
        Ok(task)
    }

    /// Parses and validates a task from TOML text.
    pub fn from_toml_str(text: &str) -> Result<TaskConfig, LabError> {
        let mut task: TaskConfig = toml::from_str(text)?;
        if task.name.is_empty() {
            task.name = "custom".to_string();
        }
        task.validate()?;
        Ok(task)
    }

    /// Reads, parses and validates a task file; a missing `name` becomes the file stem.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<TaskConfig, LabError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| LabError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut task: TaskConfig = toml::from_str(&text)?;
        if task.name.is_empty() {
            task.name = path
                .file_stem()
                .map_or("custom".into(), |s| s.to_string_lossy().into());
        }
        task.validate()?;
        Ok(task)
    }

    /// The task as TOML (for run folders: every run says how it was made).
    pub fn to_toml_string(&self) -> String {
        // Serialising plain structs of numbers, strings and booleans cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), LabError> {
        let m = &self.maze;
        odd("maze.height", m.height, 5, 101)?;
        odd("maze.width", m.width, 5, 101)?;
        check(
            "maze.max_rooms",
            m.max_rooms,
            0,
            64,
            "0..=64 (0 = as many as fit)",
        )?;
        let side = m.height.min(m.width);
        odd("maze.room_max_size", m.room_max_size, 3, side - 2)?;
        odd("maze.room_min_size", m.room_min_size, 3, m.room_max_size)?;
        let p = m.extra_connection_probability;
        if !(0.0..=1.0).contains(&p) {
            return Err(LabError::InvalidField {
                field: "maze.extra_connection_probability",
                value: p.to_string(),
                allowed: "[0, 1]".into(),
            });
        }
        check("maze.max_variations", m.max_variations, 1, 26, "1..=26")?;
        check("maze.spawns_per_room", m.spawns_per_room, 1, 25, "1..=25")?;
        check("maze.objects_per_room", m.objects_per_room, 1, 25, "1..=25")?;
        check("targets", self.targets, 1, 64, "1..=64")?;
        check("episode_seconds", self.episode_seconds, 1, 3600, "1..=3600")?;
        check("action_repeat", self.action_repeat, 1, 60, "1..=60")?;
        check(
            "observation.width",
            self.observation.width,
            8,
            2048,
            "8..=2048",
        )?;
        check(
            "observation.height",
            self.observation.height,
            8,
            2048,
            "8..=2048",
        )?;
        check("local_map.size", self.local_map.size, 1, 256, "1..=256")?;
        let u = self.local_map.units_per_pixel;
        if !(u > 0.0 && u <= 1000.0) {
            return Err(LabError::InvalidField {
                field: "local_map.units_per_pixel",
                value: u.to_string(),
                allowed: "(0, 1000]".into(),
            });
        }
        check("maze_retries", self.maze_retries, 1, 10_000, "1..=10000")?;
        if let Some(layout) = &self.layout {
            validate_layout(layout)?;
        }
        Ok(())
    }

    /// Frames per episode: seconds · 60 (ENV_SPEC §7: 90 s → 5 400).
    pub fn episode_frames(&self) -> u32 {
        self.episode_seconds * FRAMES_PER_SECOND
    }

    /// Agent steps per episode, the last one possibly shorter than `action_repeat`.
    pub fn episode_steps(&self) -> u32 {
        self.episode_frames().div_ceil(self.action_repeat)
    }

    /// labmaze parameters for one level's maze seed (ENV_SPEC §1: no doors, simplify).
    pub fn maze_params(&self, seed: u64) -> maze::MazeParams {
        let m = &self.maze;
        maze::MazeParams {
            height: m.height,
            width: m.width,
            max_rooms: m.max_rooms,
            room_min_size: m.room_min_size,
            room_max_size: m.room_max_size,
            retry_count: 1000,
            extra_connection_probability: m.extra_connection_probability,
            max_variations: m.max_variations,
            has_doors: false,
            simplify: true,
            spawns_per_room: m.spawns_per_room,
            spawn_token: b'P',
            objects_per_room: m.objects_per_room,
            object_token: b'A',
            random_seed: seed,
        }
    }

    /// The fixed layout as a maze (default theme everywhere), if the task has one.
    pub fn layout_maze(&self) -> Option<maze::Maze> {
        let text = self.layout.as_ref()?;
        let rows: Vec<&str> = text.lines().filter(|l| !l.is_empty()).collect();
        let height = rows.len();
        let width = rows.first().map_or(0, |r| r.len());
        let entity: Vec<u8> = rows.iter().flat_map(|r| r.bytes()).collect();
        let variations = vec![b'.'; entity.len()];
        Some(maze::Maze {
            height,
            width,
            entity,
            variations,
        })
    }
}

fn validate_layout(text: &str) -> Result<(), LabError> {
    let rows: Vec<&str> = text.lines().filter(|l| !l.is_empty()).collect();
    let width = rows.first().map_or(0, |r| r.len());
    if rows.len() < 3 || width < 3 || rows.iter().any(|r| r.len() != width) {
        return Err(LabError::Inconsistent(format!(
            "layout: {} rows; a layout needs at least 3 rows, all of the same length ≥ 3",
            rows.len()
        )));
    }
    if let Some(c) = text
        .bytes()
        .find(|&c| c != b'\n' && !(c == b' ' || c.is_ascii_graphic()))
    {
        return Err(LabError::Inconsistent(format!(
            "layout: character {:?} is not allowed; use printable ASCII \
             (`*` wall, `P` spawn, `A` object cell, anything else floor)",
            c as char
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stage1() -> TaskConfig {
        TaskConfig::named("stage1").unwrap()
    }

    /// Asserts that `edit` makes validation fail with a message naming `field`.
    fn refuses(field: &str, edit: impl FnOnce(&mut TaskConfig)) {
        let mut t = stage1();
        edit(&mut t);
        let err = t.validate().expect_err(field).to_string();
        assert!(err.starts_with(&format!("{field} = ")), "{field}: {err}");
        assert!(err.contains("must be in"), "{err}");
    }

    #[test]
    fn shipped_tasks_parse_and_match_the_thesis_tables() {
        for name in TaskConfig::names() {
            let t = TaskConfig::named(name).unwrap();
            assert_eq!(t.name, name);
            assert_eq!(t.action_repeat, 4);
            assert_eq!(
                t.observation,
                ObservationConfig {
                    width: 96,
                    height: 72
                }
            );
            assert_eq!(t.local_map, LocalMapConfig::default());
        }
        // (name, side, max_rooms, room max, targets, variations, seconds)
        let table = [
            ("stage1", 11, 4, 5, 8, 1, 90),
            ("stage2", 11, 4, 5, 8, 1, 90),
            ("stage3", 15, 4, 5, 8, 1, 90),
            ("stage4", 19, 5, 5, 10, 5, 90),
            ("test1", 11, 4, 5, 8, 1, 90),
            ("test2", 19, 5, 5, 10, 5, 90),
            ("test3", 17, 9, 3, 18, 5, 120),
            ("smoke", 7, 1, 5, 2, 1, 20),
        ];
        for (name, side, rooms, max, targets, var, secs) in table {
            let t = TaskConfig::named(name).unwrap();
            assert_eq!((t.maze.height, t.maze.width), (side, side), "{name}");
            assert_eq!(t.maze.max_rooms, rooms, "{name}");
            assert_eq!(
                (t.maze.room_min_size, t.maze.room_max_size),
                (3, max),
                "{name}"
            );
            assert_eq!(t.targets, targets, "{name}");
            assert_eq!(t.maze.max_variations, var, "{name}");
            assert_eq!(t.episode_seconds, secs, "{name}");
            assert_eq!((t.maze.spawns_per_room, t.maze.objects_per_room), (5, 4));
        }
        let t = stage1();
        assert_eq!(t.episode_frames(), 5400);
        assert_eq!(t.episode_steps(), 1350);
        assert_eq!(TaskConfig::named("test3").unwrap().episode_frames(), 7200);
    }

    #[test]
    fn unknown_task_lists_the_known_ones() {
        let err = TaskConfig::named("stage9").unwrap_err().to_string();
        assert!(
            err.contains("stage9") && err.contains("stage1, stage2"),
            "{err}"
        );
        assert!(err.contains("smoke"), "{err}");
    }

    #[test]
    fn toml_round_trip_and_unknown_fields() {
        let t = stage1();
        assert_eq!(TaskConfig::from_toml_str(&t.to_toml_string()).unwrap(), t);
        let err = TaskConfig::from_toml_str("targets = 3\nbogus = 1")
            .unwrap_err()
            .to_string();
        assert!(err.contains("TOML"), "{err}");
    }

    #[test]
    fn from_file_takes_the_stem_and_reports_unreadable_files() {
        let dir = std::env::temp_dir().join(format!("lab-task-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("mine.toml");
        let mut t = stage1();
        t.name.clear();
        std::fs::write(&path, t.to_toml_string()).unwrap();
        assert_eq!(TaskConfig::from_file(&path).unwrap().name, "mine");
        let err = TaskConfig::from_file(dir.join("missing.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing.toml"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn targets_out_of_range() {
        let mut t = stage1();
        t.targets = 0;
        assert_eq!(
            t.validate().unwrap_err().to_string(),
            "targets = 0: must be in 1..=64"
        );
        refuses("targets", |t| t.targets = 65);
    }

    #[test]
    fn maze_height() {
        refuses("maze.height", |t| t.maze.height = 12);
        refuses("maze.height", |t| t.maze.height = 3);
        refuses("maze.height", |t| t.maze.height = 103);
    }

    #[test]
    fn maze_width() {
        refuses("maze.width", |t| t.maze.width = 10);
        refuses("maze.width", |t| t.maze.width = 1);
    }

    #[test]
    fn maze_max_rooms() {
        refuses("maze.max_rooms", |t| t.maze.max_rooms = 65);
    }

    #[test]
    fn maze_room_sizes() {
        refuses("maze.room_max_size", |t| t.maze.room_max_size = 11);
        refuses("maze.room_max_size", |t| t.maze.room_max_size = 4);
        refuses("maze.room_min_size", |t| t.maze.room_min_size = 7);
        refuses("maze.room_min_size", |t| t.maze.room_min_size = 1);
    }

    #[test]
    fn maze_extra_connection_probability() {
        refuses("maze.extra_connection_probability", |t| {
            t.maze.extra_connection_probability = 1.5
        });
        refuses("maze.extra_connection_probability", |t| {
            t.maze.extra_connection_probability = f64::NAN
        });
    }

    #[test]
    fn maze_max_variations() {
        refuses("maze.max_variations", |t| t.maze.max_variations = 0);
        refuses("maze.max_variations", |t| t.maze.max_variations = 27);
    }

    #[test]
    fn maze_tokens_per_room() {
        refuses("maze.spawns_per_room", |t| t.maze.spawns_per_room = 0);
        refuses("maze.objects_per_room", |t| t.maze.objects_per_room = 26);
    }

    #[test]
    fn episode_seconds() {
        refuses("episode_seconds", |t| t.episode_seconds = 0);
        refuses("episode_seconds", |t| t.episode_seconds = 3601);
    }

    #[test]
    fn action_repeat() {
        refuses("action_repeat", |t| t.action_repeat = 0);
        refuses("action_repeat", |t| t.action_repeat = 61);
    }

    #[test]
    fn observation_size() {
        refuses("observation.width", |t| t.observation.width = 4);
        refuses("observation.height", |t| t.observation.height = 4096);
    }

    #[test]
    fn local_map() {
        refuses("local_map.size", |t| t.local_map.size = 0);
        refuses("local_map.units_per_pixel", |t| {
            t.local_map.units_per_pixel = 0.0
        });
        refuses("local_map.units_per_pixel", |t| {
            t.local_map.units_per_pixel = f32::NAN
        });
    }

    #[test]
    fn maze_retries() {
        refuses("maze_retries", |t| t.maze_retries = 0);
    }

    #[test]
    fn layout() {
        for bad in ["***\n**\n***", "***\n*\t*\n***", "***\n***"] {
            let mut t = stage1();
            t.layout = Some(bad.into());
            let err = t.validate().unwrap_err().to_string();
            assert!(err.starts_with("layout: "), "{err}");
        }
        let mut t = stage1();
        t.layout = Some("*****\n*P A*\n*****\n".into());
        t.validate().unwrap();
        let m = t.layout_maze().unwrap();
        assert_eq!((m.height, m.width), (3, 5));
        assert_eq!(m.entity_layer(), "*****\n*P A*\n*****\n");
    }
}
