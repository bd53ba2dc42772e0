//! Parameter publishing from the learner to the inference loop: the learner copies its network
//! into one shared VarStore after every update and bumps a version; the inference loop copies
//! the newest version into its own network before a forward pass. The version is the learner's
//! update count, so `learner steps − version used for acting` is the policy lag.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use tch::nn;

use crate::error::TrainError;

/// The newest published network parameters.
pub struct ParamServer {
    /// Version of the parameters in `store` (learner updates so far).
    version: AtomicU64,
    /// A network-shaped VarStore on the inference device.
    store: Mutex<nn::VarStore>,
}

impl ParamServer {
    /// A server whose store has the variables of `network_vs` (built for the same config; its
    /// values are overwritten by the first [`publish`](Self::publish)).
    pub fn new(store: nn::VarStore) -> Self {
        ParamServer {
            version: AtomicU64::new(0),
            store: Mutex::new(store),
        }
    }

    /// The version of the newest parameters.
    pub fn version(&self) -> u64 {
        self.version.load(Ordering::Acquire)
    }

    /// Publishes the learner's network as `version`.
    pub fn publish(&self, learner: &agent::Learner, version: u64) -> Result<(), TrainError> {
        let mut store = self.store.lock().unwrap_or_else(|p| p.into_inner());
        learner
            .publish(&mut store)
            .map_err(|e| TrainError::Agent(e.to_string()))?;
        self.version.store(version, Ordering::Release);
        Ok(())
    }

    /// Copies the newest parameters into `dst` if they are newer than `have` (always when
    /// `have` is `None`); returns the version `dst` now holds.
    pub fn fetch(&self, dst: &mut nn::VarStore, have: Option<u64>) -> Result<u64, TrainError> {
        if let Some(have) = have {
            if self.version() <= have {
                return Ok(have);
            }
        }
        let store = self.store.lock().unwrap_or_else(|p| p.into_inner());
        // Read the version under the lock: `publish` stores it while holding the lock.
        let version = self.version();
        dst.copy(&store)
            .map_err(|e| TrainError::Agent(e.to_string()))?;
        Ok(version)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::tiny_agent_config;
    use tch::{Device, Kind, Tensor};

    fn network_vs(cfg: &agent::AgentConfig) -> nn::VarStore {
        let vs = nn::VarStore::new(Device::Cpu);
        agent::Network::new(&vs.root(), cfg).unwrap();
        vs
    }

    fn sum_of(vs: &nn::VarStore) -> f64 {
        let mut vars = vs.variables().into_iter().collect::<Vec<_>>();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        vars.iter()
            .map(|(_, t)| f64::try_from(t.sum(Kind::Double)).unwrap())
            .sum()
    }

    #[test]
    fn published_parameters_reach_the_inference_copy() {
        tch::manual_seed(3);
        let cfg = tiny_agent_config(agent::AuxSet::all());
        let learner = agent::Learner::new(&cfg, Device::Cpu).unwrap();
        let server = ParamServer::new(network_vs(&cfg));
        let mut inference = network_vs(&cfg);
        assert_ne!(
            sum_of(&inference),
            sum_of(learner.var_store()),
            "independent initialisations"
        );
        // Nothing newer than version 0 yet: no copy.
        assert_eq!(server.fetch(&mut inference, Some(0)).unwrap(), 0);
        server.publish(&learner, 1).unwrap();
        assert_eq!(server.fetch(&mut inference, Some(0)).unwrap(), 1);
        let learner_vars = learner.var_store().variables();
        for (name, t) in inference.variables() {
            let src = &learner_vars[&name];
            assert!(t.equal(src), "{name} differs after publishing");
        }
        // Changing the learner later does not leak into the copy until the next publish.
        tch::no_grad(|| {
            for (_, t) in learner.var_store().variables() {
                let _ = t.shallow_clone().g_add_(&Tensor::ones_like(&t));
            }
        });
        assert_eq!(server.fetch(&mut inference, Some(1)).unwrap(), 1);
        let before = sum_of(&inference);
        server.publish(&learner, 2).unwrap();
        assert_eq!(server.fetch(&mut inference, Some(1)).unwrap(), 2);
        let n: usize = inference.variables().values().map(|t| t.numel()).sum();
        assert!((sum_of(&inference) - before - n as f64).abs() < 1e-3 * n as f64);
    }
}
