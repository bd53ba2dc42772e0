//! The watched agent: a network restored from a training checkpoint, acting from pixels as
//! its actors did in training (previous action and reward as inputs, recurrent state
//! carried and reset at each episode's start, actions sampled from the policy, thesis
//! §5-6), and reporting what its auxiliary heads predict (thesis §4-2: position, yaw
//! bin, local map).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use agent::{CoreState, Network, POSITION_SCALE};
use impala::checkpoint::CheckpointDir;
use impala::ExperimentConfig;
use lab::{Action, TaskConfig};
use tch::{nn, Device, Kind, Tensor};

use crate::error::PlayError;
use crate::pilot::{Pilot, PilotFactory, Prediction};

fn pilot_err(e: impl std::fmt::Display) -> PlayError {
    PlayError::Pilot(e.to_string())
}

/// The checkpoint file `path` names: the file itself, or the newest `ckpt-*.safetensors` of
/// a run directory (in its `checkpoints/`) or of a checkpoints folder.
pub fn resolve_checkpoint(path: &Path) -> Result<PathBuf, PlayError> {
    if path.is_file() {
        return Ok(path.to_path_buf());
    }
    let missing = |fix: &str| PlayError::Checkpoint {
        path: path.to_path_buf(),
        fix: fix.into(),
    };
    if !path.exists() {
        return Err(missing(
            "no such file or directory; pass a checkpoint file or a run directory",
        ));
    }
    for dir in [path.join("checkpoints"), path.to_path_buf()] {
        let list = CheckpointDir::new(&dir, 1).list().map_err(pilot_err)?;
        if let Some((_, newest)) = list.last() {
            return Ok(newest.clone());
        }
    }
    Err(missing(
        "this directory holds no ckpt-*.safetensors (in it or in its checkpoints/)",
    ))
}

/// A restored network playing one world (module header).
pub struct CheckpointPilot {
    net: Network,
    /// Owns the parameters `net` refers to.
    _vs: nn::VarStore,
    state: CoreState,
    /// The next step is the first of an episode (state reset, AGENT_SPEC §3).
    first: bool,
    height: i64,
    width: i64,
}

impl CheckpointPilot {
    /// Restores the network of the checkpoint file `path` (see [`resolve_checkpoint`]),
    /// built for `task`'s observation and local-map sizes, on the CPU.
    pub fn load(path: &Path, task: &TaskConfig) -> Result<CheckpointPilot, PlayError> {
        let bad = |e: &dyn std::fmt::Display| PlayError::Checkpoint {
            path: path.to_path_buf(),
            fix: e.to_string(),
        };
        let ckpt = CheckpointDir::load(path).map_err(|e| bad(&e))?;
        let config = ExperimentConfig::from_toml(&ckpt.meta.config)
            .map_err(|e| bad(&format!("the run configuration inside does not parse: {e}")))?;
        let obs = task.observation;
        let cfg =
            impala::batch::inference_config(&config, obs.height, obs.width, task.local_map.size);
        let mut vs = nn::VarStore::new(Device::Cpu);
        let net = Network::new(&vs.root(), &cfg).map_err(|e| bad(&e))?;
        agent::load_network(&mut vs, path).map_err(|e| {
            bad(&format!(
                "{e}; was it trained on a task with {}×{} views?",
                obs.width, obs.height
            ))
        })?;
        let state = net.initial_state(1, Device::Cpu);
        Ok(CheckpointPilot {
            net,
            _vs: vs,
            state,
            first: true,
            height: obs.height as i64,
            width: obs.width as i64,
        })
    }

    /// A factory for the server: resolves and loads `path` once now (so a bad checkpoint
    /// fails at start-up), then restores one network per watching page. Sets torch's
    /// process-wide intra-op threads to 1: one small network per step, the other core
    /// stays free for the server and the renderer.
    pub fn factory(path: &Path, task: &TaskConfig) -> Result<PilotFactory, PlayError> {
        agent::set_torch_threads(1);
        let file = if path.is_dir() {
            // The newest checkpoint that loads; damaged newer ones are skipped with a warning.
            resolve_checkpoint(path)?;
            let dir = CheckpointDir::of_run_or_folder(path)
                .map_err(pilot_err)?
                .ok_or_else(|| pilot_err("the checkpoint directory emptied while it was read"))?;
            dir.load_newest(
                |file, _| {
                    CheckpointPilot::load(file, task)
                        .map(|_| file.to_path_buf())
                        .map_err(|e| impala::CheckpointError::Mismatch {
                            path: file.to_owned(),
                            reason: e.to_string(),
                        })
                },
                |refused| tracing::warn!("skipping checkpoint: {refused}; trying the previous one"),
            )
            .map_err(|e| PlayError::Checkpoint {
                path: path.to_path_buf(),
                fix: e.to_string(),
            })?
        } else {
            let file = resolve_checkpoint(path)?;
            CheckpointPilot::load(&file, task)?;
            file
        };
        let task = task.clone();
        Ok(Arc::new(move || {
            Ok(Box::new(CheckpointPilot::load(&file, &task)?) as Box<dyn Pilot>)
        }))
    }
}

/// Centre of yaw bin `bin` in degrees: bins are ⌊(yaw + 180) / 30⌋ (lab::world::yaw_bin).
fn yaw_bin_centre(bin: i64) -> f32 {
    -180.0 + 30.0 * (bin as f32 + 0.5)
}

impl Pilot for CheckpointPilot {
    fn reset(&mut self, seed: u64) {
        // Sampling uses torch's global generator: seeded per episode, so episodes replay.
        tch::manual_seed(seed as i64);
        self.state = self.net.initial_state(1, Device::Cpu);
        self.first = true;
    }

    fn act(
        &mut self,
        observation: &[u8],
        last_action: Option<Action>,
        last_reward: f32,
        p: &mut Prediction,
    ) -> Result<Action, PlayError> {
        let expected = (self.height * self.width * 3) as usize;
        if observation.len() != expected {
            return Err(pilot_err(format!(
                "observation of {} bytes, the network expects {expected}",
                observation.len()
            )));
        }
        let obs = Tensor::from_slice(observation).view([1, self.height, self.width, 3]); // [1, H, W, 3] u8
        let prev = Tensor::from_slice(&[last_action.map_or(0, |a| a.index() as i64)]); // [1] i64
        let reward = Tensor::from_slice(&[last_reward]); // [1] f32, clipped inside
        let done = Tensor::from_slice(&[self.first]); // [1] bool
        let (out, next) = tch::no_grad(|| self.net.step(&obs, &prev, &reward, &done, &self.state))
            .map_err(pilot_err)?;
        self.state = next;
        self.first = false;
        // Thesis §4-2-1: the position head predicts p / 100 [1, 3].
        p.position = match &out.position {
            Some(pos) => {
                let v =
                    Vec::<f32>::try_from(pos.to_kind(Kind::Float).view([-1])).map_err(pilot_err)?;
                Some((
                    (v[0] as f64 * POSITION_SCALE) as f32,
                    (v[1] as f64 * POSITION_SCALE) as f32,
                ))
            }
            None => None,
        };
        // Yaw-bin logits [1, 12] → the most probable bin's centre.
        p.yaw_deg = out
            .yaw_logits
            .as_ref()
            .map(|logits| yaw_bin_centre(logits.argmax(-1, false).int64_value(&[0])));
        // Local-map probabilities [1, S²] (sigmoid), row-major like lab::local_map.
        p.map.clear();
        if let Some(map) = &out.local_map {
            let v = Vec::<f32>::try_from(map.to_kind(Kind::Float).view([-1])).map_err(pilot_err)?;
            p.map.extend_from_slice(&v);
        }
        Action::from_index(out.action.int64_value(&[0])).map_err(pilot_err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_bin_centres_invert_the_lab_binning() {
        for bin in 0..12 {
            let centre = yaw_bin_centre(bin);
            assert_eq!(
                lab::world::yaw_bin(centre) as i64,
                bin,
                "bin {bin} centre {centre}"
            );
        }
    }

    #[test]
    fn missing_checkpoints_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let err = resolve_checkpoint(&dir.path().join("nope"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("nope") && err.contains("no such file"),
            "{err}"
        );
        let err = resolve_checkpoint(dir.path()).unwrap_err().to_string();
        assert!(err.contains("no ckpt-"), "{err}");
        let file = dir.path().join("junk.safetensors");
        std::fs::write(&file, b"not a checkpoint").unwrap();
        let err = CheckpointPilot::load(&file, &TaskConfig::named("smoke").unwrap())
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("junk.safetensors"), "{err}");
    }
}
