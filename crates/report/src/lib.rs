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
//! # Figures (PNG + SVG each, into `DIR/figures/` unless [`ReportOptions::out`] says otherwise)
//! Curves live on a grid of [`ReportOptions::points`] frame counts up to the last episode of
//! the longest run. At each grid point g a seed's value is [`stats::smooth`]: the mean return
//! of the episodes that finished in the trailing window (g − w, g], w = [`ReportOptions::window`]
//! (default: the grid's end / 50, but at least 5 mean episode gaps of the run with the fewest
//! episodes, i.e. 5·end/n_min, and twice the widest gap between episodes, so short runs and
//! runs whose actors finish their episodes together have no holes). A label's mean (and [`Band`]: min–max over seeds by
//! default, or ±1 sample std) is drawn only where every seed has a value.
//! 1. `learning_curves` (Figures 5-2, 5-3): mean and band per label, threshold dashed.
//! 2. `seeds` (Appendix B-1, B-2): one panel per seed with every label's curve.
//! 3. `frames_to_threshold`: frames at which each label's mean curve first reaches
//!    [`ReportOptions::threshold`] (default 8; linear interpolation between grid points),
//!    single seeds as dots, and the saving `1 − frames/frames_ref` against the reference label
//!    (`"IMPALA"` if present, else the first) — the thesis's "40 % fewer samples to return 8".
//! 4. `curriculum` (Figure 5-4): stage s is smoothed on its own and shifted by the summed
//!    lengths of the stages before it (a stage's length: its longest seed's last learner
//!    `frames`, or last episode); stage starts dashed.
//! 5. `eval_boxes` (Figure 5-5): one panel per test, one Tukey box per agent over the per-run
//!    mean returns (quartiles by linear interpolation, whiskers at 1.5 IQR, × = mean);
//!    trained agents first, then human, frontier, random.
//! 6. `trajectory_<task>_<agent>_<k>` (Appendix B-3): for the [`ReportOptions::trajectories`]
//!    highest-return episodes of each (test, agent), the first level's path over its map
//!    (walls dark, floor light), coloured by agent step (viridis), start ▲, end ■, found
//!    targets filled, missed ones hollow.
//!
//! [`Report::tables`] holds per label the final mean return and frames to the threshold,
//! per curriculum stage the final mean return, per (test, agent) the median and mean of the
//! run means. An absent input (no `experiment.json`, no eval files, a run without
//! `metrics/episodes.jsonl`) skips what needs it with a note in [`Report::notes`]; a missing
//! `DIR` or a malformed file is a [`ReportError`] naming the file and line.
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
pub mod diagnostics;
mod error;
mod load;
mod plot;
mod report;
pub mod schema;
pub mod stats;

pub use error::ReportError;
pub use report::{build_report, CurveSummary, EvalSummary, Report, ReportOptions};
pub use schema::{
    EpisodeRecord, EvalEpisode, EvalFile, EvalRun, ExperimentFile, ExperimentRun, HumanEpisode,
    LearnerRecord, Target, Waypoint,
};
pub use stats::Band;
