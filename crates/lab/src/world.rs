//! One environment: the thesis' modified `explore_object_locations` (thesis §5-1,
//! ENV_SPEC §5–7) — levels of random mazes with apples, fixed-length episodes,
//! six actions repeated for `action_repeat` frames, and the ground truth the
//! auxiliary tasks learn from.
//!
//! Choices where DMLab and the thesis leave room (each INFERRED or THESIS):
//! * **Seeding.** One `Pcg64` seeded from the world seed draws one seed per
//!   episode; a second `Pcg64` seeded from that draws everything inside the
//!   episode (maze seeds, themes, spawn cells, apple cells) in a fixed order.
//!   Same world seed → same mazes, frames and rewards.
//! * **Levels.** When the last apple is picked up, a new level starts at the
//!   next frame (ENV_SPEC §6), even inside an action repeat: a new maze from the
//!   next maze seed, a spawn drawn uniformly among the `P` cells facing east
//!   (yaw 0), `targets` apples on distinct `A` cells, and new themes (THESIS:
//!   "the layout is randomized"; whether themes change is NOT FOUND — we redraw
//!   them so each level looks new). There are no separate loading frames: the
//!   first frame of the new level is an ordinary frame and counts toward the
//!   episode, so an episode is always exactly `episode_seconds · 60` frames.
//! * **Too few `A` cells.** A maze with fewer `A` cells than `targets` is
//!   replaced by the one of the next seed, up to `maze_retries` seeds. If the
//!   first level of a world fails, [`World::new`] returns
//!   [`LabError::TooFewTargetCells`] naming the task. If a later level fails,
//!   the previous maze is kept (with a new spawn and new apples) so a step never
//!   fails; [`World::maze_fallbacks`] counts these.
//! * **Episode end.** The step that uses the last frame returns `done = true`,
//!   and the world has already reset: everything observed afterwards is the
//!   first state of the next episode (IMPALA convention, AGENT_SPEC §2).
//!   [`World::set_auto_reset`]`(false)` defers that reset instead (Gymnasium
//!   convention: the last state of an episode stays observable until
//!   [`World::reset`] or the next frame starts the next episode); the sequence of
//!   episodes drawn from the world seed is the same either way.
//! * **Themes.** Theme 0 (corridors, doorways) is the default (floor 0, wall 0,
//!   ENV_SPEC §4); each room variation 1..=max_variations gets a floor and a wall
//!   drawn uniformly from the 20 + 20.
//! * **Decals and lights** ([`crate::decals`], [`crate::lighting`]) are drawn per level from
//!   their own stream, a `Pcg64` seeded from the episode seed and the level index, so they
//!   leave every maze, theme, spawn and apple draw above exactly as it was.
//! * **Images.** [`World::new`] renders with DeepMind Lab's textures and skybox
//!   ([`crate::textures::shared`]) and fails with [`LabError::Assets`] if they are not
//!   installed; [`World::with_textures`] takes another set, e.g. the procedural fallback.
//!
//! Only the observed frame is rendered, on demand ([`World::render`]).

use rand::seq::SliceRandom;
use rand::{Rng, RngCore, SeedableRng};
use rand_pcg::Pcg64;

use crate::decals::{self, Decal};
use crate::error::LabError;
use crate::geometry::{Grid, Theme, Themes};
use crate::lighting::{self, Light};
use crate::local_map;
use crate::physics::{self, MoveCommand, Player, MOVE_SCALE, TURN_DEGREES_PER_FRAME};
use crate::render::{Camera, Renderer, Scene, Sprite};
use crate::task::TaskConfig;
use crate::textures::{self, TextureSet};

/// Number of actions (the first six of scalable_agent's set, thesis Table 5-3).
pub const NUM_ACTIONS: usize = 6;
/// Apple origin height: floor top 1 + the ±15 drop box (ENV_SPEC §5).
pub const APPLE_Z: f32 = 16.0;
/// Apple model footprint and height (ENV_SPEC §5: ≈ 25 × 25 × 30).
pub const APPLE_WIDTH: f32 = 25.0;
/// Apple model height.
pub const APPLE_HEIGHT: f32 = 30.0;
/// Number of 30° yaw bins over [−180, 180) (thesis pose-estimation target).
pub const YAW_BINS: u8 = 12;

/// The six actions (ENV_SPEC §8, thesis Table 5-3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Action {
    /// forwardmove +127.
    Forward = 0,
    /// forwardmove −127.
    Backward = 1,
    /// rightmove −127.
    StrafeLeft = 2,
    /// rightmove +127.
    StrafeRight = 3,
    /// yaw += 2.112° per frame.
    LookLeft = 4,
    /// yaw −= 2.112° per frame.
    LookRight = 5,
}

impl Action {
    /// All actions in index order.
    pub const ALL: [Action; NUM_ACTIONS] = [
        Action::Forward,
        Action::Backward,
        Action::StrafeLeft,
        Action::StrafeRight,
        Action::LookLeft,
        Action::LookRight,
    ];

    /// The action with this index, or [`LabError::BadAction`].
    pub fn from_index(index: i64) -> Result<Action, LabError> {
        usize::try_from(index)
            .ok()
            .and_then(|i| Action::ALL.get(i).copied())
            .ok_or(LabError::BadAction(index))
    }

    /// Index in 0..NUM_ACTIONS.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The per-frame user command (ENV_SPEC §8 table).
    pub fn command(self) -> MoveCommand {
        let (forward, right, turn) = match self {
            Action::Forward => (MOVE_SCALE, 0.0, 0.0),
            Action::Backward => (-MOVE_SCALE, 0.0, 0.0),
            Action::StrafeLeft => (0.0, -MOVE_SCALE, 0.0),
            Action::StrafeRight => (0.0, MOVE_SCALE, 0.0),
            Action::LookLeft => (0.0, 0.0, TURN_DEGREES_PER_FRAME),
            Action::LookRight => (0.0, 0.0, -TURN_DEGREES_PER_FRAME),
        };
        MoveCommand {
            forward,
            right,
            turn_degrees: turn,
        }
    }
}

/// One apple of the current level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Apple {
    /// Maze cell (row, col).
    pub cell: (usize, usize),
    /// Origin east (cell centre).
    pub x: f32,
    /// Origin north (cell centre).
    pub y: f32,
    /// Picked up already (apples never respawn within a level).
    pub found: bool,
}

/// What one agent step (or one engine frame) produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// Apples picked up during the step's frames (+1 each, ENV_SPEC §5).
    pub reward: f32,
    /// The step used the episode's last frame; the world has already reset.
    pub done: bool,
    /// Engine frames simulated (action_repeat, fewer only at the episode's end).
    pub frames: u32,
    /// The finished episode's summary when `done`.
    pub episode: Option<EpisodeSummary>,
}

/// Summary of a finished episode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeSummary {
    /// Sum of rewards (unclipped).
    pub episode_return: f32,
    /// Levels whose every apple was found.
    pub levels_cleared: u32,
    /// Engine frames (always the task's episode frames).
    pub frames: u32,
}

/// Privileged state for auxiliary targets and evaluation (ENV_SPEC §11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundTruth {
    /// Player origin east, world units (cells = x / 100).
    pub x: f32,
    /// Player origin north.
    pub y: f32,
    /// Player origin up (25 standing).
    pub z: f32,
    /// View yaw, degrees in [−180, 180), 0 = east, 90 = north.
    pub yaw_deg: f32,
    /// ⌊(yaw + 180) / 30⌋ in 0..12.
    pub yaw_bin: u8,
    /// World-frame velocity (east, north, up), units per engine second.
    pub velocity: [f32; 3],
    /// Apples of this level not yet found.
    pub targets_left: u32,
    /// Level index within the episode, from 0.
    pub level: u32,
    /// Engine frames left in the episode.
    pub frames_left: u32,
    /// Reward collected so far in the episode.
    pub episode_return: f32,
}

/// One world (see the module header for its rules).
pub struct World {
    task: TaskConfig,
    /// Draws one seed per episode.
    world_rng: Pcg64,
    /// Everything random inside the current episode.
    episode_rng: Pcg64,
    episode_seed: u64,
    maze: maze::Maze,
    grid: Grid,
    themes: Themes,
    /// The current level's wall pictures.
    decals: Vec<Decal>,
    /// The current level's point lights.
    lights: Vec<Light>,
    /// The current level's apples; capacity reserved once at `targets`.
    apples: Vec<Apple>,
    targets_left: u32,
    player: Player,
    level: u32,
    levels_cleared: u32,
    episode_frame: u32,
    level_frame: u32,
    episode_return: f32,
    restart_pending: bool,
    /// Start the next episode inside the frame that ends one (default), or on the next call.
    auto_reset: bool,
    maze_fallbacks: u64,
    wall_violations: u64,
    renderer: Renderer,
    /// Sprites of the apples still present, rebuilt per render (capacity `targets`).
    sprites: Vec<Sprite>,
}

impl World {
    /// Builds a world for a validated task and starts its first episode, rendering with
    /// DeepMind Lab's textures ([`LabError::Assets`] if they are not installed).
    pub fn new(task: &TaskConfig, seed: u64) -> Result<World, LabError> {
        World::with_textures(task, seed, textures::shared()?)
    }

    /// [`World::new`] rendering with `textures` (e.g. [`textures::procedural`]).
    pub fn with_textures(
        task: &TaskConfig,
        seed: u64,
        textures: &'static TextureSet,
    ) -> Result<World, LabError> {
        task.validate()?;
        let mut world_rng = Pcg64::seed_from_u64(seed);
        let episode_seed = world_rng.next_u64();
        let mut world = World {
            task: task.clone(),
            world_rng,
            episode_rng: Pcg64::seed_from_u64(episode_seed),
            episode_seed,
            maze: maze::Maze {
                height: 0,
                width: 0,
                entity: vec![],
                variations: vec![],
            },
            grid: Grid::from_rows(&[]),
            themes: Themes::all_default(),
            decals: vec![],
            lights: vec![],
            apples: Vec::with_capacity(task.targets),
            targets_left: 0,
            player: Player::spawn(0.0, 0.0),
            level: 0,
            levels_cleared: 0,
            episode_frame: 0,
            level_frame: 0,
            episode_return: 0.0,
            restart_pending: false,
            auto_reset: true,
            maze_fallbacks: 0,
            wall_violations: 0,
            renderer: Renderer::new(task.observation.width, task.observation.height, textures),
            sprites: Vec::with_capacity(task.targets),
        };
        let maze = world.draw_maze()?;
        world.start_level(maze)?;
        Ok(world)
    }

    /// Applies `action` for `action_repeat` frames (ENV_SPEC §8), fewer if the
    /// episode ends first; rewards are summed.
    pub fn step(&mut self, action: Action) -> StepOutcome {
        let mut total = StepOutcome {
            reward: 0.0,
            done: false,
            frames: 0,
            episode: None,
        };
        for _ in 0..self.task.action_repeat {
            let frame = self.frame(action);
            total.reward += frame.reward;
            total.frames += 1;
            if frame.done {
                total.done = true;
                total.episode = frame.episode;
                break;
            }
        }
        total
    }

    /// Moves the episode clock `frames` forward (at most to one frame before the end), so this
    /// episode ends sooner. Actors use it once at start to spread their episode ends.
    pub fn advance_episode_clock(&mut self, frames: u32) {
        let last = self.task.episode_frames().saturating_sub(1);
        self.episode_frame = (self.episode_frame + frames).min(last);
    }

    /// One engine frame: pending level restart, move, pickups, clock (ENV_SPEC §9.7, §5–7).
    pub fn frame(&mut self, action: Action) -> StepOutcome {
        if self.episode_over() {
            // Only reachable with auto-reset off: the deferred reset happens now.
            self.new_episode();
        }
        if self.restart_pending {
            self.restart_pending = false;
            self.level += 1;
            let maze = match self.draw_maze() {
                Ok(maze) => maze,
                Err(_) => {
                    self.maze_fallbacks += 1;
                    self.maze.clone()
                }
            };
            // The maze has ≥ targets `A` cells and a `P` (first level checked both).
            let _ = self.start_level(maze);
        }
        self.player.frame(&self.grid, action.command());
        if physics::origin_blocked(&self.grid, self.player.x, self.player.y) {
            self.wall_violations += 1;
        }
        let reward = self.pickups();
        self.episode_frame += 1;
        self.level_frame += 1;
        self.episode_return += reward;
        if self.targets_left == 0 {
            self.levels_cleared += 1;
            self.restart_pending = true;
        }
        let mut outcome = StepOutcome {
            reward,
            done: false,
            frames: 1,
            episode: None,
        };
        if self.episode_frame >= self.task.episode_frames() {
            outcome.done = true;
            outcome.episode = Some(EpisodeSummary {
                episode_return: self.episode_return,
                levels_cleared: self.levels_cleared,
                frames: self.episode_frame,
            });
            if self.auto_reset {
                self.new_episode();
            }
        }
        outcome
    }

    /// With `on` (the default) the frame that ends an episode starts the next one
    /// (IMPALA convention); with `on = false` the world keeps the episode's last
    /// state ([`World::episode_over`]) until [`World::reset`] or the next frame.
    pub fn set_auto_reset(&mut self, on: bool) {
        self.auto_reset = on;
    }

    /// The episode's last frame has run and its reset is still deferred
    /// (only with [`World::set_auto_reset`]`(false)`).
    pub fn episode_over(&self) -> bool {
        self.episode_frame >= self.task.episode_frames()
    }

    /// Abandons the current episode (finished or not) and starts the next one
    /// drawn from the world seed, exactly as an episode end would.
    pub fn reset(&mut self) {
        self.new_episode();
    }

    /// §5 pickup test with d = player − apple: −50 ≤ dx ≤ 44, |dy| ≤ 36, |dz| ≤ 36.
    fn pickups(&mut self) -> f32 {
        let p = &self.player;
        let mut reward = 0.0;
        for apple in self.apples.iter_mut().filter(|a| !a.found) {
            if touches(p.x - apple.x, p.y - apple.y, p.z - APPLE_Z) {
                apple.found = true;
                reward += 1.0;
                self.targets_left -= 1;
            }
        }
        reward
    }

    fn new_episode(&mut self) {
        self.episode_seed = self.world_rng.next_u64();
        self.episode_rng = Pcg64::seed_from_u64(self.episode_seed);
        self.level = 0;
        self.levels_cleared = 0;
        self.episode_frame = 0;
        self.episode_return = 0.0;
        self.restart_pending = false;
        let maze = self.draw_maze().unwrap_or_else(|_| {
            self.maze_fallbacks += 1;
            self.maze.clone()
        });
        let _ = self.start_level(maze);
    }

    /// The next level's maze: the fixed layout, or random mazes from consecutive
    /// seeds until one has ≥ `targets` `A` cells (module header).
    fn draw_maze(&mut self) -> Result<maze::Maze, LabError> {
        if let Some(maze) = self.task.layout_maze() {
            return Ok(maze);
        }
        let seed = self.episode_rng.next_u64();
        let mut best = 0;
        for k in 0..self.task.maze_retries {
            let params = self.task.maze_params(seed.wrapping_add(k as u64));
            let maze = maze::generate(&params).map_err(|source| LabError::Maze {
                task: self.task.name.clone(),
                source,
            })?;
            let objects = maze.entity.iter().filter(|&&c| c == b'A').count();
            if objects >= self.task.targets {
                return Ok(maze);
            }
            best = best.max(objects);
        }
        Err(LabError::TooFewTargetCells {
            task: self.task.name.clone(),
            targets: self.task.targets,
            tries: self.task.maze_retries,
            best,
        })
    }

    /// Installs `maze` as the current level: themes, spawn, apples (module header).
    fn start_level(&mut self, maze: maze::Maze) -> Result<(), LabError> {
        let cells = |token: u8| -> Vec<(usize, usize)> {
            (0..maze.entity.len())
                .filter(|&i| maze.entity[i] == token)
                .map(|i| (i / maze.width, i % maze.width))
                .collect()
        };
        let spawns = cells(b'P');
        let mut objects = cells(b'A');
        if spawns.is_empty() {
            return Err(LabError::NoSpawn {
                task: self.task.name.clone(),
            });
        }
        if objects.len() < self.task.targets {
            return Err(LabError::TooFewTargetCells {
                task: self.task.name.clone(),
                targets: self.task.targets,
                tries: 1,
                best: objects.len(),
            });
        }
        let rng = &mut self.episode_rng;
        let mut themes = Themes::all_default();
        for theme in themes
            .0
            .iter_mut()
            .skip(1)
            .take(self.task.maze.max_variations)
        {
            *theme = Theme {
                floor: rng.gen_range(0..20),
                wall: rng.gen_range(0..20),
            };
        }
        let grid = Grid::from_maze(&maze);
        let (row, col) = spawns[rng.gen_range(0..spawns.len())];
        let (sx, sy) = grid.cell_centre(row, col);
        let (chosen, _) = objects.partial_shuffle(rng, self.task.targets);
        self.apples.clear();
        for &(r, c) in chosen.iter() {
            let (x, y) = grid.cell_centre(r, c);
            self.apples.push(Apple {
                cell: (r, c),
                x,
                y,
                found: false,
            });
        }
        self.targets_left = self.task.targets as u32;
        self.player = Player::spawn(sx, sy);
        let mut decor = self.decor_rng();
        self.decals = decals::place(&grid, &mut decor);
        self.lights = lighting::place(&grid, &mut decor);
        self.themes = themes;
        self.grid = grid;
        self.maze = maze;
        self.level_frame = 0;
        Ok(())
    }

    /// The stream that draws this level's decals and lights: seeded from the episode seed
    /// and the level index only (module header).
    fn decor_rng(&self) -> Pcg64 {
        let salt = 0xDEC0_u64 << 48 | self.level as u64;
        Pcg64::seed_from_u64(self.episode_seed ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    /// Renders the current first-person view into `out` ([height, width, 3] RGB u8).
    pub fn render(&mut self, out: &mut [u8]) -> Result<(), LabError> {
        let (w, h) = (self.task.observation.width, self.task.observation.height);
        if out.len() != w * h * 3 {
            return Err(LabError::BufferSize {
                what: "observation",
                expected: w * h * 3,
                got: out.len(),
            });
        }
        let camera = self.camera();
        self.sprites.clear();
        // Cosmetic bob of Quake items (ENV_SPEC §5, [CGENTS]), entity numbers 64 + i (INFERRED).
        let t_ms = self.level_frame as f32 * physics::FRAME_SECONDS * 1000.0;
        for (i, apple) in self.apples.iter().enumerate().filter(|(_, a)| !a.found) {
            let bob = 4.0 + 4.0 * ((t_ms + 1000.0) * (0.005 + (64 + i) as f32 * 1e-5)).cos();
            self.sprites.push(Sprite {
                x: apple.x,
                y: apple.y,
                z: APPLE_Z + bob,
                width: APPLE_WIDTH,
                height: APPLE_HEIGHT,
            });
        }
        let scene = Scene {
            grid: &self.grid,
            themes: &self.themes,
            decals: &self.decals,
            lights: &self.lights,
        };
        self.renderer.render(&scene, &camera, &self.sprites, out);
        Ok(())
    }

    /// The eye: origin + view height 26, current yaw (ENV_SPEC §10; no view bob).
    pub fn camera(&self) -> Camera {
        Camera {
            x: self.player.x,
            y: self.player.y,
            z: self.player.z + physics::VIEW_HEIGHT,
            yaw_deg: self.player.yaw_deg(),
        }
    }

    /// Position, pose, clock and score now.
    pub fn ground_truth(&self) -> GroundTruth {
        let yaw = self.player.yaw_deg();
        GroundTruth {
            x: self.player.x,
            y: self.player.y,
            z: self.player.z,
            yaw_deg: yaw,
            yaw_bin: yaw_bin(yaw),
            velocity: self.player.velocity,
            targets_left: self.targets_left,
            level: self.level,
            frames_left: self.task.episode_frames() - self.episode_frame,
            episode_return: self.episode_return,
        }
    }

    /// Writes the local map (task's `local_map` settings) into `out` (size² floats).
    pub fn local_map(&self, out: &mut [f32]) -> Result<(), LabError> {
        let cfg = &self.task.local_map;
        if out.len() != cfg.size * cfg.size {
            return Err(LabError::BufferSize {
                what: "local map",
                expected: cfg.size * cfg.size,
                got: out.len(),
            });
        }
        local_map::local_map(
            &self.grid,
            self.player.x,
            self.player.y,
            self.player.yaw_deg(),
            cfg,
            out,
        );
        Ok(())
    }

    /// The current level's entity layer as text (`DEBUG.MAZE.LAYOUT`, updated every level).
    pub fn maze_text(&self) -> String {
        self.maze.entity_layer()
    }

    /// The current level's maze (entity and variations layers).
    pub fn maze(&self) -> &maze::Maze {
        &self.maze
    }

    /// The current level's grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The current level's themes.
    pub fn themes(&self) -> &Themes {
        &self.themes
    }

    /// The current level's wall pictures.
    pub fn decals(&self) -> &[Decal] {
        &self.decals
    }

    /// The current level's point lights.
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// The scene the renderer draws (grid, themes, decals, lights).
    pub fn scene(&self) -> Scene<'_> {
        Scene {
            grid: &self.grid,
            themes: &self.themes,
            decals: &self.decals,
            lights: &self.lights,
        }
    }

    /// The current level's apples, found or not.
    pub fn apples(&self) -> &[Apple] {
        &self.apples
    }

    /// The player's physical state.
    pub fn player(&self) -> &Player {
        &self.player
    }

    /// The task this world runs.
    pub fn task(&self) -> &TaskConfig {
        &self.task
    }

    /// Seed of the current episode (drawn from the world seed).
    pub fn episode_seed(&self) -> u64 {
        self.episode_seed
    }

    /// Levels whose maze had to be reused because no seed gave enough `A` cells.
    pub fn maze_fallbacks(&self) -> u64 {
        self.maze_fallbacks
    }

    /// Frames that ended with the player box inside a wall (must stay 0).
    pub fn wall_violations(&self) -> u64 {
        self.wall_violations
    }
}

/// ⌊(yaw + 180) / 30⌋, clamped into 0..12.
pub fn yaw_bin(yaw_deg: f32) -> u8 {
    (((yaw_deg + 180.0) / 30.0).floor() as i32).clamp(0, YAW_BINS as i32 - 1) as u8
}

/// Quake III `BG_PlayerTouchesItem` with d = player origin − item origin (ENV_SPEC §5).
#[inline]
pub fn touches(dx: f32, dy: f32, dz: f32) -> bool {
    (-50.0..=44.0).contains(&dx) && (-36.0..=36.0).contains(&dy) && (-36.0..=36.0).contains(&dz)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pickup_box_edges_are_inclusive_and_asymmetric_in_x() {
        let e = 0.01;
        // (dx, dy, dz) just inside each of the six faces, then just outside.
        let faces = [
            ([-50.0, 0.0, 0.0], [-50.0 - e, 0.0, 0.0]),
            ([44.0, 0.0, 0.0], [44.0 + e, 0.0, 0.0]),
            ([0.0, -36.0, 0.0], [0.0, -36.0 - e, 0.0]),
            ([0.0, 36.0, 0.0], [0.0, 36.0 + e, 0.0]),
            ([0.0, 0.0, -36.0], [0.0, 0.0, -36.0 - e]),
            ([0.0, 0.0, 36.0], [0.0, 0.0, 36.0 + e]),
        ];
        for (inside, outside) in faces {
            assert!(touches(inside[0], inside[1], inside[2]), "{inside:?}");
            assert!(!touches(outside[0], outside[1], outside[2]), "{outside:?}");
        }
        assert!(touches(-50.0, 36.0, -36.0));
    }

    #[test]
    fn yaw_bins_are_30_degrees_from_minus_180() {
        assert_eq!(yaw_bin(-180.0), 0);
        assert_eq!(yaw_bin(-150.01), 0);
        assert_eq!(yaw_bin(-150.0), 1);
        assert_eq!(yaw_bin(0.0), 6);
        assert_eq!(yaw_bin(-0.01), 5);
        assert_eq!(yaw_bin(179.99), 11);
    }

    #[test]
    fn actions_map_to_env_spec_commands() {
        for (i, a) in Action::ALL.iter().enumerate() {
            assert_eq!(Action::from_index(i as i64).unwrap(), *a);
            assert_eq!(a.index(), i);
        }
        for bad in [-1, 6, 100] {
            let err = Action::from_index(bad).unwrap_err().to_string();
            assert!(
                err.contains(&bad.to_string()) && err.contains("5 look right"),
                "{err}"
            );
        }
        assert_eq!(Action::StrafeLeft.command().right, -127.0);
        assert_eq!(
            Action::LookLeft.command().turn_degrees,
            TURN_DEGREES_PER_FRAME
        );
    }
}
