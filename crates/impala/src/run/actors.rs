//! The actor side of a run: the parameter server, the bounded trajectory queue (and the
//! channel that returns used trajectories as buffers), and the actor-group threads.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, Sender};
use rand::Rng;
use tch::nn;

use super::prepare::{agent_error, Position, Prepared};
use super::TrainOptions;
use crate::actor::{run_group, ActorEvent, ActorShared, GroupConfig};
use crate::error::TrainError;
use crate::params::ParamServer;
use crate::signal::StopFlag;
use crate::trajectory::Trajectory;

/// Running actor groups and the channels to them.
pub(super) struct ActorPool {
    pub params: Arc<ParamServer>,
    pub trajectories: Receiver<Trajectory>,
    pub recycle: Sender<Trajectory>,
    pub events: Receiver<ActorEvent>,
    pub shared: Arc<ActorShared>,
    /// Capacity of the trajectory queue.
    pub capacity: usize,
    handles: Vec<JoinHandle<()>>,
    /// Any early return of the run (a metrics write failing on a full disk) stops the actors.
    _stop_on_drop: StopOnDrop,
}

impl ActorPool {
    /// Publishes the learner's parameters as version `pos.steps` and starts the groups, each
    /// seeded from `pos.rng`.
    pub fn start(
        opts: &TrainOptions,
        prep: &Prepared,
        learner: &agent::Learner,
        pos: &mut Position,
    ) -> Result<Self, TrainError> {
        let cfg = &opts.config;
        let store = nn::VarStore::new(prep.device);
        agent::Network::new(&store.root(), &prep.acfg).map_err(agent_error)?;
        let params = Arc::new(ParamServer::new(store));
        params.publish(learner, pos.steps)?;
        let capacity = cfg.queue_capacity();
        let (traj_tx, trajectories) = crossbeam_channel::bounded::<Trajectory>(capacity);
        let (recycle, recycle_rx) =
            crossbeam_channel::bounded::<Trajectory>(capacity + 2 * cfg.hyper.batch_size);
        let (event_tx, events) = crossbeam_channel::unbounded::<ActorEvent>();
        let stop = StopFlag::new();
        let shared = Arc::new(ActorShared {
            stop: stop.clone(),
            params: Arc::clone(&params),
            env_frames: AtomicU64::new(pos.frames),
            restarts: AtomicU64::new(0),
            recycle: recycle_rx,
            episode_spread: AtomicU64::new(0),
        });
        let groups = cfg.threads.actor_groups;
        let mut handles = Vec::with_capacity(groups);
        let mut first = 0;
        for g in 0..groups {
            let n = cfg.actors / groups + usize::from(g < cfg.actors % groups);
            let gcfg = GroupConfig {
                first_actor: first,
                actors: n,
                task: prep.task.clone(),
                agent: prep.acfg.clone(),
                unroll: cfg.hyper.unroll_length,
                env_threads: cfg.threads.env,
                torch_threads: cfg.threads.inference,
                device: prep.device,
                seed: pos.rng.gen(),
                panic_after: if g == 0 { opts.panic_actor_after } else { None },
                stagger: cfg.hyper.stagger_episodes,
            };
            first += n;
            let (shared, tx, events) = (Arc::clone(&shared), traj_tx.clone(), event_tx.clone());
            let handle = std::thread::Builder::new()
                .name(format!("actors-{g}"))
                .spawn(move || run_group(gcfg, shared, tx, events))
                .map_err(|e| TrainError::io("actor thread", e))?;
            handles.push(handle);
        }
        Ok(ActorPool {
            params,
            trajectories,
            recycle,
            events,
            shared,
            capacity,
            handles,
            _stop_on_drop: StopOnDrop(stop),
        })
    }

    /// Environment frames generated so far (this run's whole length).
    pub fn env_frames(&self) -> u64 {
        self.shared.env_frames.load(Ordering::SeqCst)
    }

    /// Group restarts after panics.
    pub fn restarts(&self) -> u64 {
        self.shared.restarts.load(Ordering::SeqCst)
    }

    /// Stops the groups and waits for them.
    pub fn stop(&mut self) {
        self.shared.stop.stop();
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

/// Requests a stop when dropped.
struct StopOnDrop(StopFlag);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        self.0.stop();
    }
}
