//! The learned agent: an IMPALA or IMPALA-LM network restored from a training checkpoint,
//! acting from pixels exactly as its actors did in training (previous action and reward as
//! inputs, recurrent state carried from step to step and reset at the episode start),
//! sampling from its policy (§5-6) or, with `greedy`, taking the most probable action.

use std::path::{Path, PathBuf};

use agent::{CoreState, Network};
use impala::checkpoint::CheckpointDir;
use impala::config::Variant;
use impala::ExperimentConfig;
use lab::{Action, TaskConfig, World};
use tch::{nn, Device, Kind, Tensor};

use super::{Agent, Observation};
use crate::EvalError;

/// A trained network playing from its observations.
pub struct CheckpointAgent {
    net: Network,
    /// Owns the parameters `net` refers to.
    _vs: nn::VarStore,
    state: CoreState,
    device: Device,
    greedy: bool,
    /// Observation size the network was built for.
    height: i64,
    width: i64,
    /// The next step is the first of an episode (state reset, AGENT_SPEC §3).
    first: bool,
    config: ExperimentConfig,
    path: PathBuf,
}

fn agent_err(e: impl std::fmt::Display) -> EvalError {
    EvalError::Agent(e.to_string())
}

/// The newest checkpoint file `path` names: the file itself, or the newest checkpoint of a run
/// directory (`path/checkpoints/ckpt-*.safetensors`) or of a `checkpoints/` folder. (Loading a
/// directory with [`CheckpointAgent::load`] also skips damaged files; this only names one.)
pub fn resolve_checkpoint(path: &Path) -> Result<PathBuf, EvalError> {
    if path.is_file() {
        return Ok(path.to_path_buf());
    }
    checkpoints_of(path)?
        .list()
        .map_err(agent_err)?
        .pop()
        .map(|(_, p)| p)
        .ok_or_else(|| agent_err("the checkpoint directory emptied while it was read"))
}

/// The checkpoint directory of a `--checkpoint` directory argument, or why there is none.
fn checkpoints_of(path: &Path) -> Result<CheckpointDir, EvalError> {
    let invalid = |fix: &str| EvalError::Invalid {
        what: "--checkpoint",
        value: path.display().to_string(),
        fix: fix.into(),
    };
    if !path.exists() {
        return Err(invalid(
            "no such file or directory; pass a checkpoint file or a run directory",
        ));
    }
    CheckpointDir::of_run_or_folder(path)
        .map_err(agent_err)?
        .ok_or_else(|| {
            invalid(
                "this directory holds no ckpt-*.safetensors (in it or in its checkpoints/); \
                 has the run written its first checkpoint yet?",
            )
        })
}

impl CheckpointAgent {
    /// Restores the network of the checkpoint at `path` on `device`, built for `task`'s
    /// observation and local-map sizes. `path` is a checkpoint file, or a run directory /
    /// checkpoints folder: then the newest checkpoint that loads is used, and each damaged or
    /// unusable newer one is skipped with a warning naming it.
    pub fn load(
        path: &Path,
        task: &TaskConfig,
        device: Device,
        greedy: bool,
    ) -> Result<CheckpointAgent, EvalError> {
        if path.is_file() {
            let ckpt = CheckpointDir::load(path).map_err(agent_err)?;
            return Self::restore(path, ckpt, task, device, greedy);
        }
        let dir = checkpoints_of(path)?;
        dir.load_newest(
            |file, ckpt| {
                Self::restore(file, ckpt, task, device, greedy).map_err(|e| {
                    impala::CheckpointError::Mismatch {
                        path: file.to_owned(),
                        reason: e.to_string(),
                    }
                })
            },
            |refused| tracing::warn!("skipping checkpoint: {refused}; trying the previous one"),
        )
        .map_err(agent_err)
    }

    /// Builds the network of the verified checkpoint `ckpt` read from `path`.
    fn restore(
        path: &Path,
        ckpt: impala::checkpoint::Checkpoint,
        task: &TaskConfig,
        device: Device,
        greedy: bool,
    ) -> Result<CheckpointAgent, EvalError> {
        let path = path.to_path_buf();
        let config = ExperimentConfig::from_toml(&ckpt.meta.config).map_err(|e| {
            agent_err(format!(
                "{}: the run configuration inside does not parse: {e}",
                path.display()
            ))
        })?;
        let acfg = impala::batch::inference_config(
            &config,
            task.observation.height,
            task.observation.width,
            task.local_map.size,
        );
        let mut vs = nn::VarStore::new(device);
        let net = Network::new(&vs.root(), &acfg).map_err(agent_err)?;
        agent::load_network(&mut vs, &path).map_err(agent_err)?;
        let state = net.initial_state(1, device);
        Ok(CheckpointAgent {
            net,
            _vs: vs,
            state,
            device,
            greedy,
            height: acfg.obs_height,
            width: acfg.obs_width,
            first: true,
            config,
            path,
        })
    }

    /// The training configuration stored in the checkpoint.
    pub fn config(&self) -> &ExperimentConfig {
        &self.config
    }

    /// The restored network (for probes that step many worlds at once).
    pub fn network(&self) -> &Network {
        &self.net
    }

    /// The checkpoint file loaded.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `"impala"` or `"impala-lm"`, for the evaluation file's `agent` field.
    pub fn variant_name(&self) -> &'static str {
        match self.config.variant {
            Variant::Impala => "impala",
            Variant::ImpalaLm => "impala-lm",
        }
    }
}

impl Agent for CheckpointAgent {
    fn wants_pixels(&self) -> bool {
        true
    }

    fn begin_episode(&mut self, _world: &World, seed: u64) -> Result<(), EvalError> {
        // Sampling uses torch's global generator: seeded per episode, so episodes replay.
        tch::manual_seed(seed as i64);
        self.state = self.net.initial_state(1, self.device);
        self.first = true;
        Ok(())
    }

    fn act(&mut self, o: &Observation<'_>) -> Result<Action, EvalError> {
        let expected = (self.height * self.width * 3) as usize;
        if o.pixels.len() != expected {
            return Err(EvalError::Agent(format!(
                "observation of {} bytes, the network expects {}×{}×3 = {expected}",
                o.pixels.len(),
                self.height,
                self.width
            )));
        }
        let obs = Tensor::from_slice(o.pixels)
            .view([1, self.height, self.width, 3])
            .to_device(self.device); // [1, H, W, 3] u8
        let prev = Tensor::from_slice(&[o.last_action.map_or(0, |a| a.index() as i64)])
            .to_device(self.device); // [1]
        let reward = Tensor::from_slice(&[o.last_reward]).to_device(self.device); // [1]
        let done = Tensor::from_slice(&[self.first]).to_device(self.device); // [1]
        let (out, next) = tch::no_grad(|| self.net.step(&obs, &prev, &reward, &done, &self.state))
            .map_err(agent_err)?;
        self.state = next;
        self.first = false;
        let action = if self.greedy {
            out.policy_logits.argmax(-1, false)
        } else {
            out.action
        }; // [1] i64
        let index = action
            .to_device(Device::Cpu)
            .to_kind(Kind::Int64)
            .int64_value(&[0]);
        Action::from_index(index).map_err(EvalError::from)
    }
}
