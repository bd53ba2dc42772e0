//! The on-disk contract between training, evaluation and this report, as serde types.
//! Writers (the trainer, the evaluator, the human-play recorder) serialize these
//! structs; the report reads them back, so both sides cannot drift apart.

use serde::{Deserialize, Serialize};

/// `experiment.json`, at the root of an experiment directory.
pub const EXPERIMENT_FILE: &str = "experiment.json";
/// Per-episode training metrics inside a run directory.
pub const EPISODES_FILE: &str = "metrics/episodes.jsonl";
/// Per-learner-step training metrics inside a run directory.
pub const LEARNER_FILE: &str = "metrics/learner.jsonl";
/// Folder of evaluation files (`*.json`, each one [`EvalFile`]) inside an experiment directory.
pub const EVAL_DIR: &str = "eval";
/// Human play, one [`HumanEpisode`] per line, inside an experiment directory.
pub const HUMAN_FILE: &str = "human.jsonl";
/// The agent name that marks human play in an [`EvalFile`].
pub const HUMAN_AGENT: &str = "human";

/// `DIR/experiment.json`: which runs make up one experiment (one figure of chapter 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentFile {
    /// Experiment name: `"ablation"`, `"weights"`, `"curriculum"`, ...
    pub name: String,
    /// The runs, in the order their labels should appear in legends and tables.
    pub runs: Vec<ExperimentRun>,
}

/// One training run of an experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentRun {
    /// Run directory relative to the experiment directory, e.g. `"runs/impala-seed1"`.
    pub dir: String,
    /// Legend label; runs with the same label are seeds of one curve, e.g. `"IMPALA-LM +pose+map"`.
    pub label: String,
    /// Agent variant name as the trainer knows it (informational).
    #[serde(default)]
    pub variant: String,
    /// Training seed.
    pub seed: u64,
    /// Curriculum stage 1..=4 (thesis Table 5-1), or `null` for a single-stage run.
    /// Each stage's frames count from 0 inside its own run directory.
    #[serde(default)]
    pub stage: Option<u32>,
}

/// One line of `metrics/episodes.jsonl`: an episode that finished during training.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Total environment frames of the run (all actors, after action repeats) when it finished.
    pub frames: u64,
    /// Episode return (3-1): the number of apples found.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Levels started in the episode.
    pub levels: u32,
    /// Frames of this episode.
    pub episode_frames: u64,
    /// Actor that played it.
    pub actor: u32,
    /// Seconds since the start of training when it finished.
    pub wall_s: f64,
}

/// One line of `metrics/learner.jsonl`: one learner step. Besides the three fixed keys it
/// holds namespaced scalars (`losses/policy`, `weights/alpha`, `perf/fps`, ...); a variant
/// without a term leaves that key out. The report only reads `frames`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnerRecord {
    /// Learner step, from 0.
    pub step: u64,
    /// Total environment frames consumed so far.
    pub frames: u64,
    /// Seconds since the start of training.
    pub wall_s: f64,
    /// All other keys, e.g. `"losses/total"`, `"charts/learning_rate"`.
    #[serde(flatten)]
    pub scalars: std::collections::BTreeMap<String, f64>,
}

/// `DIR/eval/<anything>.json`: greedy or sampled play of one agent on one test (Table 5-5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalFile {
    /// Test name: `"test1"`, `"test2"`, `"test3"`.
    pub task: String,
    /// `"impala-lm"`, `"random"`, `"frontier"`, `"human"` or a training label.
    pub agent: String,
    /// Checkpoint file the agent was loaded from, if any.
    pub checkpoint: Option<String>,
    /// Evaluation seed.
    pub seed: u64,
    /// Whether actions were the policy's argmax (true) or sampled.
    pub greedy: bool,
    /// Independent runs; Figure 5-5 shows the distribution of their `mean_return`.
    pub runs: Vec<EvalRun>,
}

/// One evaluation run: several episodes (10 in the thesis).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalRun {
    /// Run index.
    pub run: u32,
    /// Mean of the episodes' returns.
    pub mean_return: f64,
    /// The episodes of this run.
    pub episodes: Vec<EvalEpisode>,
}

/// One evaluated episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalEpisode {
    /// Episode return: apples found.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Levels started.
    pub levels: u32,
    /// Frames played.
    pub frames: u64,
    /// Targets found (over all levels).
    pub targets_found: u32,
    /// Fraction of floor cells visited (first level).
    pub coverage_visited: f64,
    /// Fraction of floor cells seen (first level).
    pub coverage_seen: f64,
    /// Targets found per minute of episode time.
    pub targets_per_minute: f64,
    /// Entity layer of the first level: rows joined by `\n` (a trailing `\n` is allowed),
    /// row 0 = first line = north, `*` = wall, any other char = floor.
    pub maze: String,
    /// The agent's position at every agent step.
    pub trajectory: Vec<Waypoint>,
    /// The targets (apples) of every level with whether they were found.
    pub targets: Vec<Target>,
    /// How often each action was taken, in the thesis's order (forward, backward, strafe
    /// left, strafe right, turn left, turn right); empty where not recorded.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub action_counts: Vec<u32>,
}

/// A position `[x, y, level]` in world units: a cell centre is x = 100·col + 50,
/// y = 100·(H−1−row) + 50 (ENV_SPEC §3); `level` counts levels from 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Waypoint(pub f64, pub f64, pub u32);

/// An apple of one level.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// World x.
    pub x: f64,
    /// World y.
    pub y: f64,
    /// Level index, from 0.
    pub level: u32,
    /// Whether the agent reached it.
    pub found: bool,
    /// Whether it was ever in view (at the start of an agent step) before it was found or
    /// the level ended (the planners' apple detector: field of view, 800 units, no wall in
    /// between); `None` where not recorded (human play, files written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seen: Option<bool>,
    /// The nearest distance at which it was in view, world units (a maze cell is 100);
    /// `None` where never in view or not recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view_distance: Option<f64>,
}

/// One line of `DIR/human.jsonl`: one episode of human play. Each one counts as one "run"
/// in Figure 5-5.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumanEpisode {
    /// Test name: `"test1"`, ...
    pub task: String,
    /// Episode seed.
    pub seed: u64,
    /// Episode return.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Levels started.
    pub levels: u32,
    /// Frames played.
    pub frames: u64,
    /// Positions, as in [`EvalEpisode::trajectory`].
    pub trajectory: Vec<Waypoint>,
    /// Targets, as in [`EvalEpisode::targets`].
    pub targets: Vec<Target>,
    /// Entity layer of the first level, as in [`EvalEpisode::maze`].
    pub maze: String,
}
