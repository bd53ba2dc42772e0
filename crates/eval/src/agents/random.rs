//! The floor of the comparison: an agent that picks each action uniformly at random.

use lab::{Action, World, NUM_ACTIONS};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use super::{Agent, Observation};
use crate::EvalError;

/// Uniform over the six actions, independently at every step.
pub struct RandomAgent {
    rng: Pcg64,
}

impl RandomAgent {
    /// A random agent (reseeded at every episode).
    pub fn new() -> RandomAgent {
        RandomAgent {
            rng: Pcg64::seed_from_u64(0),
        }
    }
}

impl Default for RandomAgent {
    fn default() -> Self {
        Self::new()
    }
}

impl Agent for RandomAgent {
    fn begin_episode(&mut self, _world: &World, seed: u64) -> Result<(), EvalError> {
        self.rng = Pcg64::seed_from_u64(seed);
        Ok(())
    }

    fn act(&mut self, _observation: &Observation<'_>) -> Result<Action, EvalError> {
        Ok(Action::ALL[self.rng.gen_range(0..NUM_ACTIONS)])
    }
}
