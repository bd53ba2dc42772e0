//! The small contract between the watch mode and whatever plays: a [`Pilot`] sees the
//! agent's observation and answers with an action and its auxiliary predictions. The
//! server depends only on this trait; the network behind it is plugged in by the
//! binary, so the session logic is tested without a checkpoint.

use lab::Action;

use crate::error::PlayError;

/// What the network predicted at its last step (thesis §4 auxiliary heads).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Prediction {
    /// Predicted local map, `size²` values in [0, 1] (same layout as `lab::local_map`);
    /// empty when the network has no map head.
    pub map: Vec<f32>,
    /// Predicted position (x, y) in world units, if the network has a position head.
    pub position: Option<(f32, f32)>,
    /// Predicted heading in degrees, if the network has a yaw head.
    pub yaw_deg: Option<f32>,
}

/// One agent playing one world, step by step.
pub trait Pilot: Send {
    /// Forgets the recurrent state: a new episode starts, from world seed `seed`
    /// (a sampling pilot seeds its generator with it, so episodes replay).
    fn reset(&mut self, seed: u64);

    /// One agent step. `observation` is the agent's view ([72, 96, 3] RGB u8 at the
    /// task's observation size); `last_action` / `last_reward` are those of the previous
    /// step (`None` / 0 at an episode's start). Writes the predictions into `prediction`.
    fn act(
        &mut self,
        observation: &[u8],
        last_action: Option<Action>,
        last_reward: f32,
        prediction: &mut Prediction,
    ) -> Result<Action, PlayError>;
}

/// Makes one [`Pilot`] per watching page (each has its own recurrent state).
pub type PilotFactory = std::sync::Arc<dyn Fn() -> Result<Box<dyn Pilot>, PlayError> + Send + Sync>;
