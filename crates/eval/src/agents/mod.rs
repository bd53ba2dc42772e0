//! The players the evaluation protocol can seat: one small [`Agent`] trait, so the learned
//! agent and the non-learned yardsticks (uniform random, see-and-grab, frontier exploration) are run by
//! the same loop on the same mazes.

mod frontier;
mod learned;
mod random;
mod reactive;
pub mod sensor;

pub use frontier::{
    nearest_frontier, Bfs, FrontierAgent, FrontierConfig, Frontiers, Occupancy, OccupancyGrid,
};
pub use learned::{resolve_checkpoint, CheckpointAgent};
pub use random::RandomAgent;
pub use reactive::ReactiveAgent;

/// Range of apple detection of the planners and of the evaluation's "in view" record,
/// world units.
pub const APPLE_RANGE: f32 = 800.0;

use lab::{Action, World};

use crate::EvalError;

/// What an agent gets at every agent step.
pub struct Observation<'a> {
    /// The world now. The learned agent reads only `pixels`; the frontier planner reads the
    /// world only through [`sensor`] (range rays, its own pose, apples in view).
    pub world: &'a World,
    /// The rendered view, [height, width, 3] RGB, when [`Agent::wants_pixels`]; else empty.
    pub pixels: &'a [u8],
    /// The previous step's action (`None` at the first step of an episode).
    pub last_action: Option<Action>,
    /// The previous step's reward (0 at the first step).
    pub last_reward: f32,
}

/// A player of evaluation episodes.
pub trait Agent {
    /// Whether [`Observation::pixels`] must be rendered (costly; only the learned agent).
    fn wants_pixels(&self) -> bool {
        false
    }

    /// A new episode starts in `world`; `seed` seeds the agent's own randomness.
    fn begin_episode(&mut self, world: &World, seed: u64) -> Result<(), EvalError>;

    /// The action for this step.
    fn act(&mut self, observation: &Observation<'_>) -> Result<Action, EvalError>;
}
