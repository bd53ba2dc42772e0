//! The figures and tables of the thesis's chapter 5 (Figures 5-2 … 5-5, Appendix B), drawn
//! from what training and evaluation leave on disk.
//!
//! [`build_report`] reads an experiment directory, draws every figure it has inputs for
//! (PNG and SVG) into an output folder and returns a [`Report`]: the files written, a note
//! for every figure it skipped, and the text tables. The serde types in [`schema`] are the
//! file contract; writers should serialize them rather than hand-build JSON.
//!
//! # Input contract
//!
//! **Run directory** (written by the trainer):
//! - `config.toml`, `summary.json`: not read here.
//! - `metrics/episodes.jsonl`: one [`EpisodeRecord`] per finished episode, in finishing order:
//!   `{"frames": u64 total env frames of the run when it finished, "return": f64,
//!   "levels": u32, "episode_frames": u64, "actor": u32, "wall_s": f64}`.
//! - `metrics/learner.jsonl`: one [`LearnerRecord`] per learner step:
//!   `{"step": u64, "frames": u64, "wall_s": f64, "losses/policy": f64, "losses/baseline",
//!   "losses/entropy", "losses/position", "losses/yaw", "losses/map", "losses/reward",
//!   "losses/consistency", "losses/total", "weights/alpha", "weights/beta_<term>",
//!   "charts/learning_rate", "perf/fps", "perf/policy_lag", ...}`; keys of terms a variant
//!   does not have are absent. Only `frames` of the last line is read (a curriculum stage's
//!   length); the file may be missing.
//!
//! **Experiment directory** `DIR`:
//! - `DIR/experiment.json`: [`ExperimentFile`] `{"name": "ablation"|"weights"|"curriculum"|…,
//!   "runs": [{"dir": "runs/<label>-seed<k>" (relative to DIR), "label": str, "variant": str,
//!   "seed": u64, "stage": null | 1..4}]}`. Runs sharing a label are the seeds of one curve;
//!   labels keep their first-appearance order. Runs with `"stage": null` make Figures 1–3;
//!   runs with a stage make the curriculum figure, one run per (seed, stage), each stage's
//!   `frames` counting from 0 in its own run directory.
//! - `DIR/eval/<anything>.json`: [`EvalFile`] `{"task": "test1"|"test2"|"test3"|…,
//!   "agent": "impala-lm"|"random"|"frontier"|"human"|label, "checkpoint": str|null,
//!   "seed": u64, "greedy": bool, "runs": [{"run": u32, "mean_return": f64, "episodes":
//!   [{"return": f64, "levels": u32, "frames": u64, "targets_found": u32,
//!   "coverage_visited": f64 (fraction of floor cells visited), "coverage_seen": f64,
//!   "targets_per_minute": f64, "maze": str (entity layer of the first level, rows joined by
//!   `\n`), "trajectory": [[x, y, level], …] (world units, one per agent step),
//!   "targets": [{"x": f64, "y": f64, "level": u32, "found": bool}]}]}]}`.
//!   Several files for the same (task, agent) are merged.
//! - `DIR/human.jsonl`: one [`HumanEpisode`] per line `{"task", "seed", "return", "levels",
//!   "frames", "trajectory", "targets", "maze"}`. Each human episode counts as one run, also
//!   the episodes of an eval file whose agent is `"human"`.
//!
//! World coordinates (ENV_SPEC §3): the centre of cell (row, col) of an H-row maze is
//! x = 100·col + 50, y = 100·(H−1−row) + 50; row 0 = first text line = north.
//!
//! # Figures (into `DIR/figures/` unless told otherwise)
//! 1. `learning_curves`: mean over seeds per label with a min–max or ±1 sample-std band
//!    ([`Band`]); x = frames, y = return smoothed by [`stats::smooth`] (mean of the episodes
//!    that finished in the trailing window of frames).
//! 2. `seeds`: one panel per seed with every label's smoothed curve (Appendix B-1/B-2).
//! 3. `frames_to_threshold`: frames at which each label's mean curve first reaches the
//!    threshold (linear interpolation), and the saving relative to the reference label.
//! 4. `curriculum`: the curve across stages on cumulative frames, stage boundaries dashed.
//! 5. `eval_boxes`: per test a box plot of per-run mean returns per agent (Figure 5-5).
//! 6. `trajectory_<task>_<agent>_<k>`: the path over the first level's map coloured by time,
//!    start marker, found targets filled and missed ones hollow (Appendix B-3).
//!
//! A figure without inputs is skipped with a note; a missing `DIR` or a malformed file is
//! an error naming the file and line.
//!
//! # Example
//! ```no_run
//! let options = report::ReportOptions::new("experiments/ablation");
//! let report = report::build_report(&options)?;
//! print!("{}", report.tables);
//! # Ok::<(), report::ReportError>(())
//! ```
#![deny(missing_docs)]

mod analysis;
mod error;
mod load;
mod plot;
mod report;
pub mod schema;
pub mod stats;

pub use error::ReportError;
pub use report::{build_report, CurveSummary, EvalSummary, Report, ReportOptions};
pub use stats::Band;
pub use schema::{
    EpisodeRecord, EvalEpisode, EvalFile, EvalRun, ExperimentFile, ExperimentRun, HumanEpisode,
    LearnerRecord, Target, Waypoint,
};
