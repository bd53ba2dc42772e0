//! A memoryless yardstick: "see and grab". It walks straight to the nearest apple in view
//! (the same apple detector as the frontier planner: field of view, range, no wall in
//! between) and otherwise wanders — forward until a wall is close ahead, then a turn of
//! random direction and length. It keeps no map and no memory of apples out of view, so
//! what it scores is what a policy with perfect perception and no memory can reach: the
//! level a learned agent stalls at when it has learned to approach apples but not to
//! explore. It reads the world like the planner does (pose, one depth ray ahead, apples
//! in view), never the maze.

use lab::{Action, World};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use super::sensor::{visible_apples, wrap_deg};
use super::{Agent, Observation, APPLE_RANGE};
use crate::EvalError;
use lab::render::cast_ray;

/// A wall closer than this straight ahead ends a forward walk, world units (a maze cell
/// is 100).
const WALL_AHEAD: f32 = 60.0;
/// Heading error above which the agent turns towards an apple instead of walking, degrees
/// (one turn step is 8.45°, so this cannot oscillate).
const TURN_THRESHOLD_DEG: f32 = 12.0;
/// Per walking step, the chance of starting a turn with no wall ahead (so that long
/// corridors and open rooms do not trap the wanderer on one line).
const TURN_CHANCE: f64 = 0.05;
/// A turn lasts 2..=MAX_TURN_STEPS steps (up to ≈ 190°).
const MAX_TURN_STEPS: u32 = 22;
/// Walking steps over which less progress than `STUCK_DIST` counts as stuck.
const STUCK_STEPS: u32 = 8;
const STUCK_DIST: f32 = 8.0;

/// The see-and-grab agent (module docs).
pub struct ReactiveAgent {
    rng: Pcg64,
    visible: Vec<(f32, f32)>,
    /// Turn in progress: the action and the steps left.
    turn: Option<(Action, u32)>,
    /// Where the current walk was `STUCK_STEPS` walking steps ago, and the count.
    walk_from: (f32, f32),
    walk_steps: u32,
}

impl ReactiveAgent {
    /// A see-and-grab agent (reseeded at every episode).
    pub fn new() -> ReactiveAgent {
        ReactiveAgent {
            rng: Pcg64::seed_from_u64(0),
            visible: Vec::new(),
            turn: None,
            walk_from: (0.0, 0.0),
            walk_steps: 0,
        }
    }

    fn start_turn(&mut self) -> Action {
        let action = if self.rng.gen_bool(0.5) {
            Action::LookLeft
        } else {
            Action::LookRight
        };
        self.turn = Some((action, self.rng.gen_range(2..=MAX_TURN_STEPS)));
        self.continue_turn()
    }

    fn continue_turn(&mut self) -> Action {
        let (action, left) = self.turn.expect("a turn in progress");
        self.turn = (left > 1).then_some((action, left - 1));
        action
    }

    /// Forward, unless the last `STUCK_STEPS` walking steps went nowhere (then back off by
    /// turning away).
    fn walk(&mut self, (x, y): (f32, f32)) -> Action {
        if self.walk_steps == 0 {
            self.walk_from = (x, y);
        }
        self.walk_steps += 1;
        if self.walk_steps > STUCK_STEPS {
            let moved = (x - self.walk_from.0).hypot(y - self.walk_from.1);
            self.walk_steps = 0;
            if moved < STUCK_DIST {
                return self.start_turn();
            }
        }
        Action::Forward
    }
}

impl Default for ReactiveAgent {
    fn default() -> Self {
        Self::new()
    }
}

impl Agent for ReactiveAgent {
    fn begin_episode(&mut self, _world: &World, seed: u64) -> Result<(), EvalError> {
        *self = ReactiveAgent::new();
        self.rng = Pcg64::seed_from_u64(seed);
        Ok(())
    }

    fn act(&mut self, observation: &Observation<'_>) -> Result<Action, EvalError> {
        let world = observation.world;
        let truth = world.ground_truth();
        let (x, y, yaw) = (truth.x, truth.y, truth.yaw_deg);
        self.visible.clear();
        visible_apples(
            world.grid(),
            world.apples(),
            x,
            y,
            yaw,
            APPLE_RANGE,
            &mut self.visible,
        );
        let nearest = self.visible.iter().min_by(|a, b| {
            (a.0 - x)
                .hypot(a.1 - y)
                .total_cmp(&(b.0 - x).hypot(b.1 - y))
        });
        if let Some(&(ax, ay)) = nearest {
            self.turn = None;
            let err = wrap_deg((ay - y).atan2(ax - x).to_degrees() - yaw);
            if err.abs() > TURN_THRESHOLD_DEG {
                self.walk_steps = 0;
                return Ok(if err > 0.0 {
                    Action::LookLeft
                } else {
                    Action::LookRight
                });
            }
            return Ok(self.walk((x, y)));
        }
        if self.turn.is_some() {
            self.walk_steps = 0;
            return Ok(self.continue_turn());
        }
        if cast_ray(world.grid(), x, y, yaw, WALL_AHEAD) < WALL_AHEAD
            || self.rng.gen_bool(TURN_CHANCE)
        {
            self.walk_steps = 0;
            return Ok(self.start_turn());
        }
        Ok(self.walk((x, y)))
    }
}
