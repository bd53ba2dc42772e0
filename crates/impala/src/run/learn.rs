//! The learner loop: take B trajectories from the queue, build the batch, update (AGENT_SPEC
//! §5), publish the parameters, log, checkpoint — until the frame budget, a stop request or
//! the wall limit. A non-finite update is skipped (quarantine); `max_bad_updates` in a row end
//! the run as diverged.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crossbeam_channel::RecvTimeoutError;

use super::actors::ActorPool;
use super::metrics::{EpisodeLog, UpdateLog};
use super::persist::{meta_at, save_checkpoint};
use super::prepare::{agent_error, Position, Prepared};
use super::{PhaseTimes, TrainOptions};
use crate::actor::ActorEvent;
use crate::batch::BatchBuilder;
use crate::error::TrainError;
use crate::marginals::Marginals;
use crate::progress::Progress;
use crate::replay::Replay;
use crate::trajectory::Trajectory;

/// How the loop ended: by a stop request, or with a failure to report after shutting down.
pub(super) struct LoopEnd {
    pub interrupted: bool,
    pub failure: Option<TrainError>,
}

impl LoopEnd {
    fn failed(failure: TrainError) -> Self {
        LoopEnd {
            interrupted: false,
            failure: Some(failure),
        }
    }
}

/// The loop's state; what the outcome reports is read from it after [`LearnerLoop::run`].
pub(super) struct LearnerLoop<'a> {
    opts: &'a TrainOptions,
    prep: &'a Prepared,
    pub pos: Position,
    pub progress: Progress,
    pub start: Instant,
    pub session_start_frames: u64,
    pub env_start: u64,
    builder: BatchBuilder,
    replay: Replay,
    marginals: Marginals,
    bad_streak: usize,
    last_checkpoint: Instant,
    pub checkpoint: Option<PathBuf>,
    /// (session seconds, frames) at the first and the last good update.
    pub first_update: Option<(f64, u64)>,
    pub last_update: Option<(f64, u64)>,
    /// Sums over this session's good updates.
    pub totals: PhaseTimes,
    pub update_s: f64,
    pub lag_sum: f64,
    pub updates: u64,
}

impl<'a> LearnerLoop<'a> {
    pub fn new(opts: &'a TrainOptions, prep: &'a Prepared, pos: Position) -> Self {
        let cfg = &opts.config;
        let frames = pos.frames;
        LearnerLoop {
            opts,
            prep,
            pos,
            progress: Progress::new(cfg.total_frames, frames, opts.progress),
            start: Instant::now(),
            session_start_frames: frames,
            env_start: frames,
            builder: BatchBuilder::new(&prep.acfg),
            replay: Replay::new(
                if cfg.hyper.replay_fraction > 0.0 {
                    cfg.hyper.replay_capacity
                } else {
                    0
                },
                cfg.seed,
            ),
            marginals: Marginals::new(cfg.hyper.reward_horizon as i64),
            bad_streak: 0,
            last_checkpoint: Instant::now(),
            checkpoint: None,
            first_update: None,
            last_update: None,
            totals: PhaseTimes::default(),
            update_s: 0.0,
            lag_sum: 0.0,
            updates: 0,
        }
    }

    /// Run wall seconds (earlier sessions included).
    pub fn wall(&self) -> f64 {
        self.pos.wall_offset + self.start.elapsed().as_secs_f64()
    }

    /// Learner frames per second of this session.
    pub fn session_fps(&self) -> f64 {
        (self.pos.frames - self.session_start_frames) as f64
            / self.start.elapsed().as_secs_f64().max(1e-9)
    }

    /// Runs until the budget, a stop, the wall limit or a failure. `Err`: an error that ends the
    /// run at once (a metrics write failing); `LoopEnd::failure`: one reported after shutdown.
    pub fn run(
        &mut self,
        learner: &mut agent::Learner,
        actors: &ActorPool,
        episodes: &mut EpisodeLog,
        log: &mut UpdateLog,
    ) -> Result<LoopEnd, TrainError> {
        let cfg = &self.opts.config;
        let mut batch: Vec<Trajectory> = Vec::with_capacity(cfg.hyper.batch_size);
        let mut wait_start = Instant::now();
        loop {
            if let Some(interrupted) = self.should_stop() {
                return Ok(LoopEnd {
                    interrupted,
                    failure: None,
                });
            }
            if let Some(failure) = self.drain_events(actors, episodes)? {
                return Ok(LoopEnd::failed(failure));
            }
            match actors.trajectories.recv_timeout(Duration::from_millis(100)) {
                Ok(t) => batch.push(t),
                Err(RecvTimeoutError::Timeout) => {
                    let fps = self.session_fps();
                    let (ret, levels) = (episodes.mean_last100(), episodes.levels);
                    self.progress.update(self.pos.frames, fps, ret, levels);
                    continue;
                }
                Err(RecvTimeoutError::Disconnected) => {
                    let e = TrainError::Agent("all actor groups stopped".into());
                    return Ok(LoopEnd::failed(e));
                }
            }
            // Once the buffer holds a batch, the replayed share is drawn from it.
            let replaying = self.replay.len() >= cfg.hyper.batch_size;
            let fresh = if replaying {
                cfg.fresh_per_batch()
            } else {
                cfg.hyper.batch_size
            };
            if batch.len() < fresh {
                continue;
            }
            self.replay
                .sample_into(cfg.hyper.batch_size - fresh, &mut batch);
            let waited = wait_start.elapsed().as_secs_f64();
            if let Some(failure) =
                self.update(learner, &mut batch, fresh, actors, episodes, log, waited)?
            {
                return Ok(LoopEnd::failed(failure));
            }
            if let Some(failure) = self.checkpoint_if_due(learner, actors, episodes) {
                return Ok(LoopEnd::failed(failure));
            }
            wait_start = Instant::now();
        }
    }

    /// `Some(interrupted)` when the loop must end.
    fn should_stop(&self) -> Option<bool> {
        let cfg = &self.opts.config;
        if self.pos.frames >= cfg.total_frames {
            return Some(false);
        }
        if self.opts.stop.is_set() {
            return Some(true);
        }
        let limit = self.opts.wall_limit;
        limit
            .is_some_and(|limit| self.start.elapsed() >= limit)
            .then_some(false)
    }

    /// Actor events: episodes, restarts, failures.
    fn drain_events(
        &self,
        actors: &ActorPool,
        episodes: &mut EpisodeLog,
    ) -> Result<Option<TrainError>, TrainError> {
        let wall = self.wall();
        let mut failure = None;
        while let Ok(ev) = actors.events.try_recv() {
            match ev {
                ActorEvent::Episode(ep) => episodes.record(ep, u64::MAX, wall)?,
                ActorEvent::Restarted {
                    first_actor,
                    message,
                } => {
                    let line = format!(
                        "actor group from actor {first_actor} panicked ({message}); restarted"
                    );
                    tracing::warn!("{line}");
                    self.progress.println(line);
                }
                ActorEvent::Failed(message) => {
                    failure = Some(TrainError::Agent(format!("actors failed: {message}")));
                }
            }
        }
        Ok(failure)
    }

    /// One update on the B trajectories of `batch`, of which the first `fresh` came from the
    /// actors (kept for replay, then returned to them as buffers) and the rest are replayed
    /// copies. `Ok(Some(failure))`: the run must stop (divergence, a learner error).
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        learner: &mut agent::Learner,
        batch: &mut Vec<Trajectory>,
        fresh: usize,
        actors: &ActorPool,
        episodes: &mut EpisodeLog,
        log: &mut UpdateLog,
        waited: f64,
    ) -> Result<Option<TrainError>, TrainError> {
        let cfg = &self.opts.config;
        let steps = self.pos.steps;
        let batch_size = batch.len();
        // Policy lag = updates since acting (replayed trajectories included).
        let lags: Vec<u64> = batch
            .iter()
            .map(|t| steps.saturating_sub(t.param_version.min(steps)))
            .collect();
        let lag = lags.iter().sum::<u64>() as f64 / lags.len() as f64;
        let max_lag = lags.iter().copied().max().unwrap_or(0);
        let queue_fill = actors.trajectories.len() as f64 / actors.capacity as f64;
        let lr = cfg.learning_rate_at(self.pos.frames);

        let t0 = Instant::now();
        let mut tensors = self.builder.build(batch, self.prep.device);
        if self.opts.poison_after.is_some_and(|n| steps >= n) {
            tensors.rewards = tensors.rewards.full_like(f64::NAN);
        }
        self.marginals.add(&tensors);
        let batch_s = t0.elapsed().as_secs_f64();
        let every = cfg.hyper.diagnostics_every;
        let diagnose = every > 0 && steps.is_multiple_of(every);
        learner.set_gradient_fault(self.opts.poison_gradients_after.is_some_and(|n| steps >= n));
        let result = learner.update_diagnosed(&tensors, lr, diagnose);
        drop(tensors);
        let dt = t0.elapsed().as_secs_f64();
        for t in batch.drain(..fresh) {
            self.replay.push(&t);
            let _ = actors.recycle.try_send(t);
        }
        batch.clear(); // the replayed copies
        let report = match result {
            Ok(report) => report,
            Err(agent::AgentError::NonFinite { what, value }) => {
                // Quarantine: the update was skipped inside the learner; count it.
                self.pos.skipped += 1;
                self.bad_streak += 1;
                let line = format!("skipped update {steps}: non-finite {what} ({value})");
                tracing::warn!("{line}");
                self.progress.println(line);
                let diverged = self.bad_streak >= cfg.max_bad_updates;
                return Ok(diverged.then_some(TrainError::Diverged {
                    count: self.bad_streak,
                }));
            }
            Err(e) => return Ok(Some(agent_error(e))),
        };
        self.bad_streak = 0;
        self.pos.frames += (fresh * cfg.hyper.unroll_length * cfg.hyper.action_repeat) as u64;
        self.pos.steps += 1;
        let published = Instant::now();
        actors.params.publish(learner, self.pos.steps)?;
        let publish_s = published.elapsed().as_secs_f64();

        let logged = Instant::now();
        let now_s = self.start.elapsed().as_secs_f64();
        let frames = self.pos.frames;
        self.first_update.get_or_insert((now_s, frames));
        self.last_update = Some((now_s, frames));
        let phases = PhaseTimes {
            wait_s: waited,
            batch_s,
            forward_s: report.timings.forward_s,
            diagnostics_s: report.timings.diagnostics_s,
            backward_s: report.timings.backward_s,
            optimiser_s: report.timings.optimiser_s,
            publish_s,
            log_s: 0.0,
            checkpoint_s: 0.0,
        };
        let env_fps = (actors.env_frames() - self.env_start) as f64 / now_s.max(1e-9);
        let mut scalars = report.metrics();
        scalars.push(("charts/entropy".into(), report.mean_entropy));
        if let Some(m) = episodes.mean_last100() {
            scalars.push(("charts/episodic_return".into(), m));
        }
        scalars.extend(self.marginals.metrics());
        let spread = f64::from_bits(
            actors
                .shared
                .episode_spread
                .load(std::sync::atomic::Ordering::Relaxed),
        );
        scalars.extend([
            ("charts/episode_spread".to_string(), spread),
            ("perf/fps".to_string(), self.session_fps()),
            ("perf/env_fps".into(), env_fps),
            ("perf/policy_lag".into(), lag),
            ("perf/policy_lag_max".into(), max_lag as f64),
            ("perf/replayed".into(), (batch_size - fresh) as f64),
            ("perf/queue_fill".into(), queue_fill),
            ("perf/update_s".into(), dt),
            ("perf/skipped_updates".into(), self.pos.skipped as f64),
            ("perf/actor_restarts".into(), actors.restarts() as f64),
        ]);
        scalars.extend(phases.metrics());
        log.write(steps, frames, self.wall(), now_s, &scalars)?;
        episodes.flush()?;
        let fps = self.session_fps();
        let (ret, levels) = (episodes.mean_last100(), episodes.levels);
        self.progress.update(frames, fps, ret, levels);

        self.totals.add(&PhaseTimes {
            log_s: logged.elapsed().as_secs_f64(),
            ..phases
        });
        self.update_s += dt;
        self.lag_sum += lag;
        self.updates += 1;
        Ok(None)
    }

    /// A periodic checkpoint, only after a good update (the newest checkpoint is never one
    /// taken mid-divergence). `Some`: the write failed (full disk, read-only); the previous
    /// checkpoint stays and the run stops.
    fn checkpoint_if_due(
        &mut self,
        learner: &agent::Learner,
        actors: &ActorPool,
        episodes: &EpisodeLog,
    ) -> Option<TrainError> {
        let every = Duration::from_secs_f64(self.opts.config.checkpoint_minutes * 60.0);
        let due = self.opts.checkpoints
            && self.bad_streak == 0
            && self.last_checkpoint.elapsed() >= every;
        if !due {
            return None;
        }
        let clock = Instant::now();
        let meta = meta_at(
            &self.opts.config,
            &self.pos,
            episodes.count,
            self.wall(),
            actors.env_frames(),
        );
        let saved = save_checkpoint(learner, &self.prep.ckdir, meta);
        self.totals.checkpoint_s += clock.elapsed().as_secs_f64();
        self.last_checkpoint = Instant::now();
        match saved {
            Ok(path) => {
                self.checkpoint = Some(path);
                None
            }
            Err(e) => Some(e),
        }
    }
}
