//! N worlds stepped in parallel into caller-owned, reusable buffers: the contract
//! between the lab and the training runtime (actors), which depends on nothing
//! else of this crate.
//!
//! # Contract
//!
//! * **Build once.** [`VecLab::new`]`(task, seed, N, threads)` builds N [`World`]s;
//!   world i is seeded with [`world_seed`]`(seed, i)`, so world i's whole history
//!   depends only on (task, seed, i) — never on N's other members, the thread
//!   count or timing. `threads = 0` uses one thread per core.
//! * **Allocate once.** [`VecLab::buffers`] returns a [`VecBuffers`] sized for this
//!   VecLab. Every field is a flat, contiguous, row-major `Vec` (shapes below, N =
//!   worlds, H × W = `task.observation`, S = `task.local_map.size`) that
//!   [`VecLab::observe`] and [`VecLab::step`] overwrite in place; they allocate
//!   nothing per step (level changes allocate the new maze, a few hundred bytes).
//! * **Initial output.** [`VecLab::observe`] writes the current state of every world
//!   with `rewards = 0` and `dones = true`: scalable_agent's initial env output
//!   (AGENT_SPEC §2). Call it once before the first step.
//! * **Step.** [`VecLab::step`]`(actions, buffers)` takes one action index per
//!   world (0 forward, 1 backward, 2 strafe left, 3 strafe right, 4 look left,
//!   5 look right; anything else → [`LabError::BadAction`] before any world
//!   moves), runs `action_repeat` engine frames in each world, renders each new
//!   observation and writes rewards, dones and ground truth.
//! * **Episode ends (IMPALA convention).** Where `dones[i]` is true, world i's
//!   episode ended during this step and the world has *already reset*: the
//!   observation and all ground truth written for i are the first state of the
//!   next episode, `rewards[i]` is the last reward of the finished episode, and
//!   `episode_returns[i]` / `episode_levels[i]` summarise the finished episode
//!   (0 where `dones[i]` is false).
//! * **Determinism.** Same task, seed and action sequence → byte-identical buffers
//!   on any thread count.
//!
//! ```
//! use lab::{TaskConfig, VecLab};
//!
//! let task = TaskConfig::named("smoke").unwrap();
//! let mut lab = VecLab::new(&task, 7, 4, 2).unwrap();
//! let mut buf = lab.buffers();
//! lab.observe(&mut buf).unwrap();
//! lab.step(&[0, 4, 5, 1], &mut buf).unwrap();
//! assert_eq!(buf.observations.len(), 4 * 72 * 96 * 3);
//! assert!(buf.dones.iter().all(|&d| !d));
//! ```

use rayon::prelude::*;

use crate::error::LabError;
use crate::task::TaskConfig;
use crate::world::{Action, GroundTruth, StepOutcome, World};

/// Outputs of one [`VecLab::observe`] or [`VecLab::step`], for N worlds.
/// Allocate with [`VecLab::buffers`]; reuse for every step.
#[derive(Clone, Debug, PartialEq)]
pub struct VecBuffers {
    /// Worlds N.
    pub num_worlds: usize,
    /// Observation height H.
    pub height: usize,
    /// Observation width W.
    pub width: usize,
    /// Local map side S.
    pub map_size: usize,
    /// First-person views, `[N, H, W, 3]` RGB u8 (`RGB_INTERLEAVED`).
    pub observations: Vec<u8>,
    /// Reward of the step, `[N]` (apples picked up in its frames; unclipped).
    pub rewards: Vec<f32>,
    /// Episode ended in this step and the world reset, `[N]`.
    pub dones: Vec<bool>,
    /// Player origin (x east, y north, z up) in world units, `[N, 3]`; /100 = cells.
    pub positions: Vec<f32>,
    /// View yaw in degrees, [−180, 180), `[N]`.
    pub yaw_deg: Vec<f32>,
    /// Yaw bin ⌊(yaw + 180) / 30⌋ in 0..12, `[N]`.
    pub yaw_bins: Vec<u8>,
    /// Local maps, `[N, S, S]`, 1.0 wall/outside, 0.0 free, row 0 at the top.
    pub local_maps: Vec<f32>,
    /// Level index within the episode, `[N]`.
    pub levels: Vec<u32>,
    /// Apples left in the current level, `[N]`.
    pub targets_left: Vec<u32>,
    /// Return of the episode that ended in this step (0 where not done), `[N]`.
    pub episode_returns: Vec<f32>,
    /// Levels cleared in the episode that ended in this step (0 where not done), `[N]`.
    pub episode_levels: Vec<u32>,
}

impl VecBuffers {
    /// Zeroed buffers for N worlds of H × W observations and S × S local maps.
    pub fn new(num_worlds: usize, height: usize, width: usize, map_size: usize) -> VecBuffers {
        let n = num_worlds;
        VecBuffers {
            num_worlds,
            height,
            width,
            map_size,
            observations: vec![0; n * height * width * 3],
            rewards: vec![0.0; n],
            dones: vec![false; n],
            positions: vec![0.0; n * 3],
            yaw_deg: vec![0.0; n],
            yaw_bins: vec![0; n],
            local_maps: vec![0.0; n * map_size * map_size],
            levels: vec![0; n],
            targets_left: vec![0; n],
            episode_returns: vec![0.0; n],
            episode_levels: vec![0; n],
        }
    }

    /// One world's observation, `[H, W, 3]`.
    pub fn observation(&self, i: usize) -> &[u8] {
        let len = self.height * self.width * 3;
        &self.observations[i * len..(i + 1) * len]
    }

    /// One world's local map, `[S, S]`.
    pub fn local_map(&self, i: usize) -> &[f32] {
        let len = self.map_size * self.map_size;
        &self.local_maps[i * len..(i + 1) * len]
    }

    fn check(&self, n: usize, h: usize, w: usize, s: usize) -> Result<(), LabError> {
        let lens: [(&'static str, usize, usize); 11] = [
            ("observations", self.observations.len(), n * h * w * 3),
            ("rewards", self.rewards.len(), n),
            ("dones", self.dones.len(), n),
            ("positions", self.positions.len(), n * 3),
            ("yaw_deg", self.yaw_deg.len(), n),
            ("yaw_bins", self.yaw_bins.len(), n),
            ("local_maps", self.local_maps.len(), n * s * s),
            ("levels", self.levels.len(), n),
            ("targets_left", self.targets_left.len(), n),
            ("episode_returns", self.episode_returns.len(), n),
            ("episode_levels", self.episode_levels.len(), n),
        ];
        for (what, got, expected) in lens {
            if got != expected {
                return Err(LabError::BufferSize {
                    what,
                    expected,
                    got,
                });
            }
        }
        Ok(())
    }
}

/// Per-world scalars produced in the parallel pass, scattered serially afterwards.
#[derive(Clone, Copy)]
struct Record {
    outcome: StepOutcome,
    truth: GroundTruth,
}

/// N worlds on a private rayon pool (module header: the contract).
pub struct VecLab {
    worlds: Vec<World>,
    pool: rayon::ThreadPool,
    /// Parsed actions of the current step, `[N]`.
    actions: Vec<Action>,
    /// Filled by the parallel pass, read by the scatter, `[N]`.
    records: Vec<Record>,
}

/// The seed of world `index` of a VecLab seeded with `seed` (SplitMix64 of both,
/// so neighbouring seeds and indices give unrelated worlds).
pub fn world_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ splitmix64(index as u64 ^ 0x5851_F42D_4C95_7F2D);
    z = splitmix64(z);
    z
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl VecLab {
    /// `num_worlds` worlds of `task` on `threads` threads (0 = one per core).
    pub fn new(
        task: &TaskConfig,
        seed: u64,
        num_worlds: usize,
        threads: usize,
    ) -> Result<VecLab, LabError> {
        if num_worlds == 0 || num_worlds > 4096 {
            return Err(LabError::InvalidField {
                field: "num_worlds",
                value: num_worlds.to_string(),
                allowed: "1..=4096".into(),
            });
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("lab-{i}"))
            .build()
            .map_err(|e| LabError::ThreadPool {
                threads,
                reason: e.to_string(),
            })?;
        let worlds = pool.install(|| {
            (0..num_worlds)
                .into_par_iter()
                .map(|i| World::new(task, world_seed(seed, i)))
                .collect::<Result<Vec<World>, LabError>>()
        })?;
        let first = worlds[0].ground_truth();
        let blank = StepOutcome {
            reward: 0.0,
            done: true,
            frames: 0,
            episode: None,
        };
        Ok(VecLab {
            worlds,
            pool,
            actions: vec![Action::Forward; num_worlds],
            records: vec![
                Record {
                    outcome: blank,
                    truth: first
                };
                num_worlds
            ],
        })
    }

    /// Number of worlds N.
    pub fn num_worlds(&self) -> usize {
        self.worlds.len()
    }

    /// Threads of the pool.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// The task all worlds run.
    pub fn task(&self) -> &TaskConfig {
        self.worlds[0].task()
    }

    /// The worlds, for inspection (top-down maps, evaluation).
    pub fn worlds(&self) -> &[World] {
        &self.worlds
    }

    /// [`World::advance_episode_clock`] on world i by `frames[i]` (missing entries: 0).
    pub fn advance_episode_clocks(&mut self, frames: &[u32]) {
        for (world, &f) in self.worlds.iter_mut().zip(frames) {
            world.advance_episode_clock(f);
        }
    }

    /// Frames, over all worlds, that ended inside a wall (must be 0).
    pub fn wall_violations(&self) -> u64 {
        self.worlds.iter().map(World::wall_violations).sum()
    }

    /// Buffers sized for this VecLab.
    pub fn buffers(&self) -> VecBuffers {
        let t = self.task();
        VecBuffers::new(
            self.num_worlds(),
            t.observation.height,
            t.observation.width,
            t.local_map.size,
        )
    }

    /// Writes every world's current state: the initial output (rewards 0, dones true).
    pub fn observe(&mut self, buf: &mut VecBuffers) -> Result<(), LabError> {
        self.run(false, buf)
    }

    /// One agent step of every world with `actions[i]` (module header).
    pub fn step(&mut self, actions: &[i64], buf: &mut VecBuffers) -> Result<(), LabError> {
        if actions.len() != self.worlds.len() {
            return Err(LabError::BufferSize {
                what: "actions",
                expected: self.worlds.len(),
                got: actions.len(),
            });
        }
        for (slot, &a) in self.actions.iter_mut().zip(actions) {
            *slot = Action::from_index(a)?;
        }
        self.run(true, buf)
    }

    fn run(&mut self, step: bool, buf: &mut VecBuffers) -> Result<(), LabError> {
        let t = self.worlds[0].task();
        let (h, w, s) = (t.observation.height, t.observation.width, t.local_map.size);
        buf.check(self.worlds.len(), h, w, s)?;
        let (obs_len, map_len) = (h * w * 3, s * s);
        let worlds = &mut self.worlds;
        let records = &mut self.records;
        let actions = &self.actions;
        let (observations, local_maps) = (&mut buf.observations, &mut buf.local_maps);
        if self.pool.current_num_threads() == 1 {
            // One thread: step on the caller's thread. Handing every step to the pool's one
            // thread and waiting for it costs two futex wake-ups per step (PERFORMANCE.md).
            let per_world = worlds
                .iter_mut()
                .zip(observations.chunks_mut(obs_len))
                .zip(local_maps.chunks_mut(map_len))
                .zip(records.iter_mut())
                .zip(actions.iter());
            for ((((world, obs), map), record), &action) in per_world {
                advance(world, obs, map, record, action, step);
            }
        } else {
            self.pool.install(|| {
                worlds
                    .par_iter_mut()
                    .zip(observations.par_chunks_mut(obs_len))
                    .zip(local_maps.par_chunks_mut(map_len))
                    .zip(records.par_iter_mut())
                    .zip(actions.par_iter())
                    .for_each(|((((world, obs), map), record), &action)| {
                        advance(world, obs, map, record, action, step)
                    })
            });
        }
        for (i, r) in self.records.iter().enumerate() {
            buf.rewards[i] = r.outcome.reward;
            buf.dones[i] = r.outcome.done;
            buf.positions[i * 3..i * 3 + 3].copy_from_slice(&[r.truth.x, r.truth.y, r.truth.z]);
            buf.yaw_deg[i] = r.truth.yaw_deg;
            buf.yaw_bins[i] = r.truth.yaw_bin;
            buf.levels[i] = r.truth.level;
            buf.targets_left[i] = r.truth.targets_left;
            let summary = r.outcome.episode.unwrap_or_default();
            buf.episode_returns[i] = summary.episode_return;
            buf.episode_levels[i] = summary.levels_cleared;
        }
        Ok(())
    }
}

/// One world's share of a [`VecLab`] step (or of the initial observation when `!step`).
fn advance(
    world: &mut World,
    obs: &mut [u8],
    map: &mut [f32],
    record: &mut Record,
    action: Action,
    step: bool,
) {
    record.outcome = if step {
        world.step(action)
    } else {
        StepOutcome {
            reward: 0.0,
            done: true,
            frames: 0,
            episode: None,
        }
    };
    // Buffer sizes were checked by the caller, so these cannot fail.
    let _ = world.render(obs);
    let _ = world.local_map(map);
    record.truth = world.ground_truth();
}
