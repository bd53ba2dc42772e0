//! One page's session, free of sockets and clocks so it can be tested frame by frame:
//! it turns [`ClientMessage`]s into mode changes, plays one engine frame per
//! [`Session::tick`] (the server calls it 60 times a second), renders the view, and
//! records every finished human episode to the shared [`ResultsFile`].
//!
//! Seeds: the server's `k`-th episode (human or watched, over all pages) is
//! `World::new(task, seed + k)`, so a recorded seed reproduces its episode.
//! Watching runs two worlds from the same seed with the same actions — one at the
//! agent's observation size (what the network sees), one at the view size (what the
//! page shows) — and checks every frame that their ground truths agree.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use lab::{Action, TaskConfig, World};

use crate::episode::HumanGame;
use crate::error::PlayError;
use crate::pilot::{Pilot, PilotFactory, Prediction};
use crate::protocol::{ClientMessage, MapView, Mode, ServerMessage, Status};
use crate::results::ResultsFile;

/// Largest view side, pixels (the lab's observation limit).
const MAX_VIEW: usize = 2048;

/// Everything `impala-lm play` was told (validated by [`Shared::new`]).
#[derive(Clone, Debug)]
pub struct PlayConfig {
    /// The task; its observation size is what a watched agent sees.
    pub task: TaskConfig,
    /// View width on the page; keeps the task's aspect ratio (same 90° field of view).
    /// Default 480.
    pub view_width: usize,
    /// View height on the page. Default 360.
    pub view_height: usize,
    /// Base seed: the server's k-th episode uses world seed `seed + k`.
    pub seed: u64,
    /// Where finished human episodes are appended (default `runs/human/<task>.jsonl`).
    pub results: PathBuf,
}

impl PlayConfig {
    /// Defaults for `task`: a 480 × 360 view, seed 0, `runs/human/<task>.jsonl`.
    pub fn new(task: TaskConfig) -> PlayConfig {
        let results = PathBuf::from("runs/human").join(format!("{}.jsonl", task.name));
        PlayConfig {
            task,
            view_width: 480,
            view_height: 360,
            seed: 0,
            results,
        }
    }
}

/// What all sessions of one server share.
pub struct Shared {
    config: PlayConfig,
    /// The task at the view size: what the human plays and the page shows.
    view_task: TaskConfig,
    episodes: AtomicU64,
    results: ResultsFile,
    pilots: Option<PilotFactory>,
}

impl Shared {
    /// Validates `config` (view size, task, a first world) and builds the shared state;
    /// `pilots` makes the watched agent, if a checkpoint was given.
    pub fn new(config: PlayConfig, pilots: Option<PilotFactory>) -> Result<Arc<Shared>, PlayError> {
        let obs = config.task.observation;
        let (w, h) = (config.view_width, config.view_height);
        let in_range = |v: usize| (8..=MAX_VIEW).contains(&v);
        if !in_range(w) || !in_range(h) || w * obs.height != h * obs.width {
            return Err(PlayError::BadView {
                width: w,
                height: h,
                obs_width: obs.width,
                obs_height: obs.height,
            });
        }
        let mut view_task = config.task.clone();
        view_task.observation.width = w;
        view_task.observation.height = h;
        view_task.validate()?;
        World::new(&view_task, config.seed)?;
        let results = ResultsFile::new(config.results.clone());
        Ok(Arc::new(Shared {
            config,
            view_task,
            episodes: AtomicU64::new(0),
            results,
            pilots,
        }))
    }

    /// The validated configuration.
    pub fn config(&self) -> &PlayConfig {
        &self.config
    }

    /// The results file.
    pub fn results(&self) -> &ResultsFile {
        &self.results
    }

    /// Whether a checkpoint can be watched.
    pub fn can_watch(&self) -> bool {
        self.pilots.is_some()
    }

    /// The greeting a new page gets.
    pub fn hello(&self) -> ServerMessage {
        ServerMessage::Hello {
            task: self.config.task.name.clone(),
            width: self.config.view_width,
            height: self.config.view_height,
            episode_seconds: self.config.task.episode_seconds,
            targets: self.config.task.targets,
            watch: self.can_watch(),
            results: self.results.path().display().to_string(),
        }
    }

    fn next_seed(&self) -> u64 {
        self.config
            .seed
            .wrapping_add(self.episodes.fetch_add(1, Ordering::Relaxed))
    }
}

/// What one [`Session::tick`] did.
#[derive(Debug)]
pub struct Tick {
    /// The view changed: send it.
    pub show: bool,
    /// A human episode finished: the message for the page, and the error if recording failed.
    pub finished: Option<(ServerMessage, Option<PlayError>)>,
}

/// The agent playing its own pair of worlds (module header).
struct WatchGame {
    /// At the agent's observation size.
    eye: World,
    /// At the view size.
    shown: World,
    pilot: Box<dyn Pilot>,
    /// [obs_h, obs_w, 3] RGB, what the network sees.
    observation: Vec<u8>,
    action: Action,
    last_action: Option<Action>,
    /// Reward since the last decision (summed over the action repeat, ENV_SPEC §8).
    reward: f32,
    frames_to_decision: u32,
    prediction: Prediction,
    /// True local map of the shown world, size².
    truth_map: Vec<f32>,
}

impl WatchGame {
    fn new(
        task: &TaskConfig,
        view_task: &TaskConfig,
        seed: u64,
        mut pilot: Box<dyn Pilot>,
    ) -> Result<WatchGame, PlayError> {
        let obs = task.observation;
        let map = task.local_map.size;
        let eye = World::new(task, seed)?;
        pilot.reset(eye.episode_seed());
        Ok(WatchGame {
            eye,
            shown: World::new(view_task, seed)?,
            pilot,
            observation: vec![0; obs.width * obs.height * 3],
            action: Action::Forward,
            last_action: None,
            reward: 0.0,
            frames_to_decision: 0,
            prediction: Prediction::default(),
            truth_map: vec![0.0; map * map],
        })
    }

    /// One engine frame; the pilot decides every `action_repeat` frames.
    fn frame(&mut self) -> Result<(), PlayError> {
        if self.frames_to_decision == 0 {
            self.eye.render(&mut self.observation)?;
            self.action = self.pilot.act(
                &self.observation,
                self.last_action,
                self.reward,
                &mut self.prediction,
            )?;
            self.last_action = Some(self.action);
            self.reward = 0.0;
            self.frames_to_decision = self.eye.task().action_repeat;
        }
        let frame = self.eye.ground_truth().frames_left;
        let outcome = self.eye.frame(self.action);
        self.shown.frame(self.action);
        if self.eye.ground_truth() != self.shown.ground_truth() {
            return Err(PlayError::WorldsDiverged {
                frame: self.eye.task().episode_frames() - frame,
            });
        }
        self.reward += outcome.reward;
        self.frames_to_decision -= 1;
        if outcome.done {
            // World::step ends the repeat at the episode's end; a new episode starts fresh.
            self.pilot.reset(self.eye.episode_seed());
            self.last_action = None;
            self.reward = 0.0;
            self.frames_to_decision = 0;
        }
        Ok(())
    }
}

/// One page's session (module header).
pub struct Session {
    shared: Arc<Shared>,
    mode: Mode,
    /// The running human episode, or the next one (shown while idle).
    human: HumanGame,
    watch: Option<WatchGame>,
    /// The key held now.
    held: Option<Action>,
    /// The view, [view_h, view_w, 3] RGB.
    view: Vec<u8>,
}

impl Session {
    /// A session showing the first frame of its next human episode.
    pub fn new(shared: Arc<Shared>) -> Result<Session, PlayError> {
        let human = HumanGame::new(&shared.view_task, shared.next_seed())?;
        let (w, h) = (shared.config.view_width, shared.config.view_height);
        let mut session = Session {
            shared,
            mode: Mode::Idle,
            human,
            watch: None,
            held: None,
            view: vec![0; w * h * 3],
        };
        session.render()?;
        Ok(session)
    }

    /// What runs now.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether [`Session::tick`] plays frames now (false while idle).
    pub fn running(&self) -> bool {
        self.mode != Mode::Idle
    }

    /// The last rendered view, [height, width, 3] RGB.
    pub fn view(&self) -> &[u8] {
        &self.view
    }

    fn render(&mut self) -> Result<(), PlayError> {
        match &mut self.watch {
            Some(watch) => Ok(watch.shown.render(&mut self.view)?),
            None => self.human.render(&mut self.view),
        }
    }

    /// Goes idle with a fresh human episode; the unfinished one is dropped, not recorded.
    fn reset_to_idle(&mut self) -> Result<(), PlayError> {
        self.watch = None;
        self.mode = Mode::Idle;
        self.human = HumanGame::new(&self.shared.view_task, self.shared.next_seed())?;
        self.render()
    }

    /// Applies one message from the page. Returns whether the view changed.
    pub fn handle(&mut self, message: ClientMessage) -> Result<bool, PlayError> {
        match message {
            ClientMessage::Action { action } => {
                self.held = action.map(Action::from);
                Ok(false)
            }
            ClientMessage::Start => match self.mode {
                Mode::Playing => Ok(false),
                Mode::Idle => {
                    self.mode = Mode::Playing;
                    Ok(false)
                }
                Mode::Watching => {
                    self.reset_to_idle()?;
                    self.mode = Mode::Playing;
                    Ok(true)
                }
            },
            ClientMessage::Stop => match self.mode {
                Mode::Idle => Ok(false),
                Mode::Playing | Mode::Watching => {
                    self.reset_to_idle()?;
                    Ok(true)
                }
            },
            ClientMessage::Watch => {
                let Some(pilots) = &self.shared.pilots else {
                    return Err(PlayError::NoCheckpoint);
                };
                if self.mode == Mode::Watching {
                    return Ok(false);
                }
                let pilot = pilots()?;
                if self.mode == Mode::Playing {
                    self.reset_to_idle()?;
                }
                let seed = self.shared.next_seed();
                self.watch = Some(WatchGame::new(
                    &self.shared.config.task,
                    &self.shared.view_task,
                    seed,
                    pilot,
                )?);
                self.mode = Mode::Watching;
                self.render()?;
                Ok(true)
            }
        }
    }

    /// Plays one engine frame (nothing while idle). A finished human episode is appended
    /// to the results file and the session goes idle with the next episode. An error of
    /// the watched agent ends watching.
    pub fn tick(&mut self) -> Result<Tick, PlayError> {
        match self.mode {
            Mode::Idle => Ok(Tick {
                show: false,
                finished: None,
            }),
            Mode::Playing => {
                let frame = self.human.frame(self.held);
                let Some(episode) = frame.finished else {
                    if frame.show {
                        self.render()?;
                    }
                    return Ok(Tick {
                        show: frame.show,
                        finished: None,
                    });
                };
                let error = self.shared.results.append(&episode).err();
                if let Some(err) = &error {
                    tracing::error!("{err}");
                }
                let message = ServerMessage::Episode {
                    seed: episode.seed,
                    ret: episode.ret,
                    levels: episode.levels,
                    frames: episode.frames,
                    recorded: error.is_none(),
                };
                self.reset_to_idle()?;
                Ok(Tick {
                    show: true,
                    finished: Some((message, error)),
                })
            }
            Mode::Watching => {
                let stepped = match &mut self.watch {
                    Some(watch) => watch.frame(),
                    None => Ok(()),
                };
                if let Err(err) = stepped {
                    self.reset_to_idle()?;
                    return Err(err);
                }
                self.render()?;
                Ok(Tick {
                    show: true,
                    finished: None,
                })
            }
        }
    }

    /// The status line for the page; `fps` is what the server measured.
    pub fn status(&mut self, fps: f32) -> Status {
        let frames = self.shared.view_task.episode_frames();
        let (truth, predicted, gt) = match &mut self.watch {
            Some(watch) => {
                let gt = watch.shown.ground_truth();
                // The buffer has the task's map size: cannot fail.
                let _ = watch.shown.local_map(&mut watch.truth_map);
                let size = watch.eye.task().local_map.size;
                let truth = MapView {
                    size,
                    map: watch.truth_map.clone(),
                    position: Some([gt.x, gt.y]),
                    yaw_deg: Some(gt.yaw_deg),
                };
                let p = &watch.prediction;
                let predicted = MapView {
                    size,
                    map: if p.map.len() == size * size {
                        p.map.clone()
                    } else {
                        Vec::new()
                    },
                    position: p.position.map(|(x, y)| [x, y]),
                    yaw_deg: p.yaw_deg,
                };
                (Some(truth), Some(predicted), gt)
            }
            None => (None, None, self.human.world().ground_truth()),
        };
        Status {
            mode: self.mode,
            frame: frames - gt.frames_left,
            time_left_s: gt.frames_left as f32 / lab::task::FRAMES_PER_SECOND as f32,
            score: gt.episode_return,
            level: gt.level,
            targets_left: gt.targets_left,
            fps: if self.running() { fps } else { 0.0 },
            truth,
            predicted,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::KeyAction;
    use report::HumanEpisode;
    use std::sync::atomic::AtomicUsize;

    fn config(dir: &std::path::Path, seconds: u32) -> PlayConfig {
        let mut task = TaskConfig::named("smoke").unwrap();
        task.episode_seconds = seconds;
        let mut config = PlayConfig::new(task);
        config.view_width = 192;
        config.view_height = 144;
        config.seed = 40;
        config.results = dir.join("human/smoke.jsonl");
        config
    }

    fn lines(path: &std::path::Path) -> Vec<HumanEpisode> {
        match std::fs::read_to_string(path) {
            Ok(text) => text
                .lines()
                .map(|l| serde_json::from_str(l).unwrap())
                .collect(),
            Err(_) => vec![],
        }
    }

    #[test]
    fn a_finished_episode_is_one_recorded_line() {
        let dir = tempfile::tempdir().unwrap();
        let shared = Shared::new(config(dir.path(), 1), None).unwrap();
        let mut session = Session::new(shared.clone()).unwrap();
        let first_view = session.view().to_vec();
        assert!(!session.tick().unwrap().show, "idle plays nothing");
        session
            .handle(ClientMessage::Action {
                action: Some(KeyAction::LookLeft),
            })
            .unwrap();
        session.handle(ClientMessage::Start).unwrap();
        assert_eq!(session.mode(), Mode::Playing);
        let mut finished = None;
        for frame in 0..60 {
            let tick = session.tick().unwrap();
            assert!(tick.show);
            if frame == 0 {
                assert_ne!(session.view(), &first_view[..], "turning changes the view");
            }
            if let Some(done) = tick.finished {
                assert_eq!(frame, 59);
                finished = Some(done);
            }
            let status = session.status(60.0);
            if frame < 59 {
                assert_eq!(status.frame, frame + 1);
                assert!((status.time_left_s - (59 - frame) as f32 / 60.0).abs() < 1e-4);
            }
        }
        let (message, error) = finished.expect("a 1 s episode ends after 60 frames");
        assert!(error.is_none());
        assert_eq!(
            message,
            ServerMessage::Episode {
                seed: 40,
                ret: 0.0,
                levels: 1,
                frames: 60,
                recorded: true
            }
        );
        let recorded = lines(&shared.config().results);
        assert_eq!(recorded.len(), 1);
        let ep = &recorded[0];
        assert_eq!(
            (ep.task.as_str(), ep.seed, ep.frames, ep.trajectory.len()),
            ("smoke", 40, 60, 60)
        );
        assert_eq!(ep.targets.len(), 2);
        assert_eq!(
            ep.maze,
            World::new(&shared.config().task, 40).unwrap().maze_text()
        );
        // Idle again, with the next seed's episode, and nothing more is recorded.
        assert_eq!(session.mode(), Mode::Idle);
        assert_eq!(session.status(60.0).fps, 0.0);
        assert_eq!(session.status(60.0).frame, 0);
        for _ in 0..10 {
            session.tick().unwrap();
        }
        assert_eq!(lines(&shared.config().results).len(), 1);
    }

    #[test]
    fn stopping_discards_the_episode() {
        let dir = tempfile::tempdir().unwrap();
        let shared = Shared::new(config(dir.path(), 1), None).unwrap();
        let mut session = Session::new(shared.clone()).unwrap();
        session.handle(ClientMessage::Start).unwrap();
        for _ in 0..30 {
            session.tick().unwrap();
        }
        assert!(session.handle(ClientMessage::Stop).unwrap());
        assert_eq!(session.mode(), Mode::Idle);
        assert!(lines(&shared.config().results).is_empty());
    }

    #[test]
    fn watching_without_a_checkpoint_is_an_error_and_the_session_goes_on() {
        let dir = tempfile::tempdir().unwrap();
        let shared = Shared::new(config(dir.path(), 1), None).unwrap();
        let mut session = Session::new(shared).unwrap();
        let err = session.handle(ClientMessage::Watch).unwrap_err();
        assert!(matches!(err, PlayError::NoCheckpoint), "{err}");
        assert!(err.to_string().contains("--checkpoint"));
        session
            .handle(ClientMessage::Action {
                action: Some(KeyAction::Forward),
            })
            .unwrap();
        session.handle(ClientMessage::Start).unwrap();
        assert!(session.tick().unwrap().show);
    }

    #[test]
    fn bad_view_sizes_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        for (w, h) in [(480, 300), (4, 3), (4096, 3072)] {
            let mut c = config(dir.path(), 1);
            c.view_width = w;
            c.view_height = h;
            let err = Shared::new(c, None).err().expect("refused");
            assert!(matches!(err, PlayError::BadView { .. }), "{err}");
        }
    }

    /// Walks forward, predicts an all-wall map and a fixed pose, counts its calls.
    struct Scripted {
        acts: Arc<AtomicUsize>,
        resets: Arc<AtomicUsize>,
        fail_after: usize,
    }

    impl Pilot for Scripted {
        fn reset(&mut self, _: u64) {
            self.resets.fetch_add(1, Ordering::Relaxed);
        }
        fn act(
            &mut self,
            observation: &[u8],
            _: Option<Action>,
            _: f32,
            p: &mut Prediction,
        ) -> Result<Action, PlayError> {
            assert_eq!(observation.len(), 96 * 72 * 3);
            if self.acts.fetch_add(1, Ordering::Relaxed) >= self.fail_after {
                return Err(PlayError::Pilot("scripted failure".into()));
            }
            p.map = vec![1.0; 400];
            p.position = Some((1.0, 2.0));
            p.yaw_deg = Some(-90.0);
            Ok(Action::Forward)
        }
    }

    fn scripted(fail_after: usize) -> (PilotFactory, Arc<AtomicUsize>, Arc<AtomicUsize>) {
        let acts = Arc::new(AtomicUsize::new(0));
        let resets = Arc::new(AtomicUsize::new(0));
        let (a, r) = (acts.clone(), resets.clone());
        let factory: PilotFactory = Arc::new(move || {
            Ok(Box::new(Scripted {
                acts: a.clone(),
                resets: r.clone(),
                fail_after,
            }) as Box<dyn Pilot>)
        });
        (factory, acts, resets)
    }

    #[test]
    fn watching_steps_the_pilot_every_action_repeat_frames() {
        let dir = tempfile::tempdir().unwrap();
        let (factory, acts, resets) = scripted(usize::MAX);
        let shared = Shared::new(config(dir.path(), 1), Some(factory)).unwrap();
        let mut session = Session::new(shared.clone()).unwrap();
        assert!(session.handle(ClientMessage::Watch).unwrap());
        assert_eq!(session.mode(), Mode::Watching);
        let before = session.view().to_vec();
        for _ in 0..70 {
            assert!(session.tick().unwrap().show);
        }
        assert_ne!(session.view(), &before[..], "walking changes the view");
        // 60 frames at repeat 4 = 15 decisions, then the next episode's first 10 frames: 3 more.
        assert_eq!(acts.load(Ordering::Relaxed), 18);
        assert_eq!(
            resets.load(Ordering::Relaxed),
            2,
            "at the start and after the episode"
        );
        let status = session.status(60.0);
        let (truth, predicted) = (status.truth.unwrap(), status.predicted.unwrap());
        assert_eq!(truth.map.len(), 400);
        assert!(truth.map.contains(&0.0), "the agent stands on open floor");
        assert_eq!(predicted.map, vec![1.0; 400]);
        assert_eq!(predicted.position, Some([1.0, 2.0]));
        assert_eq!(predicted.yaw_deg, Some(-90.0));
        assert_eq!(status.frame, 10);
        // Watched episodes are not human results.
        assert!(lines(&shared.config().results).is_empty());
        assert!(session.handle(ClientMessage::Stop).unwrap());
        assert_eq!(session.status(0.0).truth, None);
    }

    #[test]
    fn a_failing_pilot_ends_watching_with_its_error() {
        let dir = tempfile::tempdir().unwrap();
        let (factory, _, _) = scripted(2);
        let shared = Shared::new(config(dir.path(), 1), Some(factory)).unwrap();
        let mut session = Session::new(shared).unwrap();
        session.handle(ClientMessage::Watch).unwrap();
        let mut error = None;
        for _ in 0..20 {
            if let Err(err) = session.tick() {
                error = Some(err);
                break;
            }
        }
        assert!(error.unwrap().to_string().contains("scripted failure"));
        assert_eq!(session.mode(), Mode::Idle);
    }
}
