//! The one entry point: load a directory, draw every figure that has inputs, and put the
//! numbers behind them into text tables.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::analysis::{self, LabelCurve, MazeMap, Smoothing};
use crate::load::{self, Evals, Run};
use crate::plot::{
    self, BoxesFigure, CurvesFigure, SeedsFigure, ThresholdFigure, TrajectoryFigure,
};
use crate::schema::{EXPERIMENT_FILE, LEARNER_FILE};
use crate::stats::Band;
use crate::ReportError;

/// What to read, where to write, and how to smooth.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// Experiment directory (holding `experiment.json`, `eval/`, `human.jsonl`).
    pub dir: PathBuf,
    /// Output folder; `None` = `dir/figures`.
    pub out: Option<PathBuf>,
    /// Return threshold of the frames-to-threshold figure. Default 8 (apples per level, §5-4).
    pub threshold: f64,
    /// Smoothing window in frames; `None` = max(span / 50, 5 · span / fewest episodes of a
    /// run, 2 × the widest gap between episodes), span = the frames shown (per stage for the
    /// curriculum).
    pub window: Option<f64>,
    /// Points per smoothed curve. Default 200.
    pub points: usize,
    /// What the band around a mean curve shows. Default min–max over seeds.
    pub band: Band,
    /// Label the savings are measured against; `None` = `"IMPALA"` if present, else the first.
    pub reference: Option<String>,
    /// Trajectory plots per (test, agent): the highest-return episodes. Default 1.
    pub trajectories: usize,
}

impl ReportOptions {
    /// Defaults for `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: dir.into(),
            out: None,
            threshold: 8.0,
            window: None,
            points: 200,
            band: Band::MinMax,
            reference: None,
            trajectories: 1,
        }
    }
}

/// Per-label numbers of the learning-curve figures.
#[derive(Clone, Debug, PartialEq)]
pub struct CurveSummary {
    /// Legend label.
    pub label: String,
    /// Seeds with data.
    pub seeds: usize,
    /// Last value of the mean smoothed curve.
    pub final_return: Option<f64>,
    /// Frames at which the mean curve reaches the threshold; `None` if never.
    pub frames_to_threshold: Option<f64>,
    /// `1 − frames / reference frames` (0.4 = 40 % fewer samples).
    pub saving: Option<f64>,
}

/// Per (test, agent) numbers of the evaluation figure.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalSummary {
    /// Test name.
    pub task: String,
    /// Agent name.
    pub agent: String,
    /// Runs (human: episodes).
    pub runs: usize,
    /// Median of the per-run mean returns.
    pub median: f64,
    /// Mean of the per-run mean returns.
    pub mean: f64,
}

/// What [`build_report`] made.
#[derive(Clone, Debug)]
pub struct Report {
    /// Every figure file written.
    pub files: Vec<PathBuf>,
    /// One line per figure skipped or input left out.
    pub notes: Vec<String>,
    /// The text tables, ready to print.
    pub tables: String,
    /// Learning-curve numbers (single-stage runs).
    pub curves: Vec<CurveSummary>,
    /// Evaluation numbers.
    pub evals: Vec<EvalSummary>,
}

/// Reads `options.dir`, writes every figure it has inputs for, and returns what it did.
pub fn build_report(options: &ReportOptions) -> Result<Report, ReportError> {
    check(options)?;
    let dir = &options.dir;
    if !dir.is_dir() {
        return Err(ReportError::NoDir { path: dir.clone() });
    }
    let out = options.out.clone().unwrap_or_else(|| dir.join("figures"));
    let mut notes = Vec::new();
    let experiment = load::experiment(dir, &mut notes)?;
    let evals = load::evals(dir, &mut notes)?;
    std::fs::create_dir_all(&out).map_err(|source| ReportError::Io {
        path: out.clone(),
        source,
    })?;
    let mut report = Report {
        files: Vec::new(),
        notes,
        tables: String::new(),
        curves: Vec::new(),
        evals: Vec::new(),
    };
    if let Some(experiment) = experiment {
        curve_figures(
            options,
            &experiment.name,
            &experiment.runs,
            &out,
            &mut report,
        )?;
        for run in &experiment.runs {
            diagnostics_of(&dir.join(&run.meta.dir), &out, &mut report)?;
        }
    } else if dir.join(LEARNER_FILE).is_file() {
        // A single training run: its diagnostics alone.
        diagnostics_of(dir, &out, &mut report)?;
    }
    if !evals.is_empty() {
        eval_figures(options, &evals, &out, &mut report)?;
    }
    Ok(report)
}

/// `out/diagnostics/<run folder>.png|svg` when the run has learner metrics.
fn diagnostics_of(run: &Path, out: &Path, report: &mut Report) -> Result<(), ReportError> {
    if !run.join(LEARNER_FILE).is_file() {
        return Ok(());
    }
    let name = run
        .file_name()
        .map_or_else(|| "run".to_string(), |n| file_part(&n.to_string_lossy()));
    let files = crate::diagnostics::diagnostics_figure(run, &out.join("diagnostics"), &name)?;
    report.files.extend(files);
    Ok(())
}

fn check(options: &ReportOptions) -> Result<(), ReportError> {
    let bad = |message: String| Err(ReportError::Options { message });
    if !options.threshold.is_finite() {
        return bad(format!("threshold {} is not a number", options.threshold));
    }
    if options.window.is_some_and(|w| !(w > 0.0 && w.is_finite())) {
        return bad(format!(
            "window {:?} must be a positive number of frames",
            options.window
        ));
    }
    if options.points < 2 {
        return bad(format!("points {} must be at least 2", options.points));
    }
    Ok(())
}

/// Figures 1–4 and the learning-curve tables.
fn curve_figures(
    options: &ReportOptions,
    name: &str,
    runs: &[Run],
    out: &Path,
    report: &mut Report,
) -> Result<(), ReportError> {
    let all_labels = analysis::labels(runs);
    let smoothing = Smoothing {
        points: options.points,
        window: options.window,
        band: options.band,
    };
    let single: Vec<&Run> = runs.iter().filter(|r| r.meta.stage.is_none()).collect();
    let staged: Vec<&Run> = runs.iter().filter(|r| r.meta.stage.is_some()).collect();
    if single.is_empty() {
        report.notes.push(format!("{name}: no single-stage runs with episodes: learning-curve, seed and threshold figures skipped"));
    } else {
        let (curves, window) = analysis::learning_curves(&single, &all_labels, &smoothing);
        let labels: Vec<&str> = curves.iter().map(|c| c.label.as_str()).collect();
        let reference = match &options.reference {
            Some(r) if labels.contains(&r.as_str()) => r.clone(),
            Some(r) => {
                let message = format!("reference label `{r}` is not among the labels {labels:?}");
                return Err(ReportError::Invalid {
                    path: options.dir.join(EXPERIMENT_FILE),
                    message,
                });
            }
            None if labels.contains(&"IMPALA") => "IMPALA".to_string(),
            None => labels[0].to_string(),
        };
        let rows = analysis::threshold_rows(&curves, options.threshold, &reference);
        let title = format!(
            "{name}: mean over seeds (band {}), return smoothed over {} frames",
            options.band.describe(),
            plot::frames_text(window)
        );
        let figure = CurvesFigure {
            title,
            y_desc: "episode return".into(),
            curves: &curves,
            threshold: Some(options.threshold),
            boundaries: Vec::new(),
        };
        report
            .files
            .extend(plot::save(&figure, &out.join("learning_curves"))?);
        let seeds = SeedsFigure {
            title: format!("{name}: every seed"),
            curves: &curves,
        };
        report.files.extend(plot::save(&seeds, &out.join("seeds"))?);
        let bars = ThresholdFigure {
            threshold: options.threshold,
            reference: reference.clone(),
            rows: &rows,
        };
        report
            .files
            .extend(plot::save(&bars, &out.join("frames_to_threshold"))?);
        report.curves = curves
            .iter()
            .zip(&rows)
            .map(|(c, r)| CurveSummary {
                label: c.label.clone(),
                seeds: c.seeds.len(),
                final_return: c.final_mean(),
                frames_to_threshold: r.frames,
                saving: r.saving,
            })
            .collect();
        write_curve_table(
            &mut report.tables,
            name,
            window,
            options,
            &reference,
            &report.curves,
        );
    }
    if staged.is_empty() {
        report.notes.push(format!(
            "{name}: no runs with a stage: curriculum figure skipped"
        ));
    } else {
        let (curves, starts) = analysis::curriculum_curves(&staged, &all_labels, &smoothing);
        let title = match options.window {
            Some(w) => format!(
                "{name}: stages, band {}, smoothed over {} frames",
                options.band.describe(),
                plot::frames_text(w)
            ),
            None => format!(
                "{name}: stages, band {}, each stage smoothed on its own",
                options.band.describe()
            ),
        };
        let figure = CurvesFigure {
            title,
            y_desc: "episode return".into(),
            curves: &curves,
            threshold: None,
            boundaries: starts
                .iter()
                .map(|&(x, s)| (x, format!(" stage {s}")))
                .collect(),
        };
        report
            .files
            .extend(plot::save(&figure, &out.join("curriculum"))?);
        write_stage_table(&mut report.tables, &curves, &starts);
    }
    Ok(())
}

fn write_curve_table(
    t: &mut String,
    name: &str,
    window: f64,
    options: &ReportOptions,
    reference: &str,
    rows: &[CurveSummary],
) {
    let w = rows
        .iter()
        .map(|r| r.label.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    let threshold = options.threshold;
    let _ = writeln!(
        t,
        "{name}: learning curves (window {} frames, band {})",
        plot::frames_text(window),
        options.band.describe()
    );
    let _ = writeln!(
        t,
        "  {:<w$}  seeds  final return  frames to {threshold}  vs {reference}",
        "label"
    );
    for r in rows {
        let final_return = r.final_return.map_or("-".into(), |v| format!("{v:.2}"));
        let frames = r
            .frames_to_threshold
            .map_or("not reached".into(), plot::frames_text);
        let saving = match r.saving {
            _ if r.label == reference => "reference".to_string(),
            Some(s) if s >= 0.0 => format!("{:.1} % fewer", 100.0 * s),
            Some(s) => format!("{:.1} % more", -100.0 * s),
            None => "-".into(),
        };
        let _ = writeln!(
            t,
            "  {:<w$}  {:>5}  {final_return:>12}  {frames:>11}  {saving}",
            r.label, r.seeds
        );
    }
    t.push('\n');
}

fn write_stage_table(t: &mut String, curves: &[LabelCurve], starts: &[(f64, u32)]) {
    let _ = writeln!(t, "curriculum: mean return at the end of each stage");
    for c in curves {
        let _ = write!(t, "  {}:", c.label);
        for (k, &(_, stage)) in starts.iter().enumerate() {
            // A stage's points run up to the next stage's gap point (or the end).
            let end = starts.get(k + 1).map_or(c.x.len(), |next| {
                c.x.iter().position(|&x| x == next.0).unwrap_or(c.x.len())
            });
            let last = c.mean[..end].last().copied().flatten().map(|p| p.mean);
            let _ = write!(
                t,
                "  stage {stage} {}",
                last.map_or("-".into(), |v| format!("{v:.2}"))
            );
        }
        t.push('\n');
    }
    t.push('\n');
}

/// Figures 5 and 6 and the evaluation table.
fn eval_figures(
    options: &ReportOptions,
    evals: &Evals,
    out: &Path,
    report: &mut Report,
) -> Result<(), ReportError> {
    let tasks = analysis::task_boxes(evals);
    if tasks.is_empty() {
        report
            .notes
            .push("evaluation files hold no runs: evaluation figure skipped".into());
    } else {
        report.files.extend(plot::save(
            &BoxesFigure { tasks: &tasks },
            &out.join("eval_boxes"),
        )?);
        let _ = writeln!(report.tables, "evaluation: per-run mean return");
        let w = tasks
            .iter()
            .flat_map(|t| t.agents.iter().map(|a| a.agent.chars().count()))
            .max()
            .unwrap_or(5);
        let _ = writeln!(
            report.tables,
            "  {:<8}  {:<w$}  runs  median    mean",
            "test", "agent"
        );
        for task in &tasks {
            for a in &task.agents {
                let s = &a.stats;
                let _ = writeln!(
                    report.tables,
                    "  {:<8}  {:<w$}  {:>4}  {:>6.2}  {:>6.2}",
                    task.task, a.agent, s.n, s.median, s.mean
                );
                report.evals.push(EvalSummary {
                    task: task.task.clone(),
                    agent: a.agent.clone(),
                    runs: s.n,
                    median: s.median,
                    mean: s.mean,
                });
            }
        }
        report.tables.push('\n');
    }
    for (task, agents) in evals {
        for agent in agents {
            let mut order: Vec<usize> = (0..agent.episodes.len()).collect();
            // Highest return first; ties keep file order.
            order.sort_by(|&a, &b| agent.episodes[b].ret.total_cmp(&agent.episodes[a].ret));
            for (k, &i) in order.iter().take(options.trajectories).enumerate() {
                let episode = &agent.episodes[i];
                let what = format!("{task}/{} episode {i}", agent.agent);
                let Some(map) = MazeMap::parse(&episode.maze) else {
                    report
                        .notes
                        .push(format!("{what}: empty maze text: trajectory skipped"));
                    continue;
                };
                let Some(level) = episode.trajectory.first().map(|p| p.2) else {
                    report
                        .notes
                        .push(format!("{what}: empty trajectory: trajectory skipped"));
                    continue;
                };
                let levels = episode
                    .trajectory
                    .iter()
                    .map(|p| p.2)
                    .max()
                    .unwrap_or(level)
                    .saturating_sub(level)
                    + 1;
                let shown = if levels > 1 {
                    format!(" · first of {levels} levels shown")
                } else {
                    String::new()
                };
                let figure = TrajectoryFigure {
                    title: format!("{task} · {} · return {}{shown}", agent.agent, episode.ret),
                    map: &map,
                    path: episode
                        .trajectory
                        .iter()
                        .filter(|p| p.2 == level)
                        .map(|p| (p.0, p.1))
                        .collect(),
                    targets: episode
                        .targets
                        .iter()
                        .filter(|t| t.level == level)
                        .map(|t| (t.x, t.y, t.found))
                        .collect(),
                };
                let stem = out.join(format!(
                    "trajectory_{}_{}_{k}",
                    file_part(task),
                    file_part(&agent.agent)
                ));
                report.files.extend(plot::save(&figure, &stem)?);
            }
        }
    }
    Ok(())
}

/// A label as a file-name part: lower-case ASCII letters and digits, runs of others as `-`.
fn file_part(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').to_string()
}

#[cfg(test)]
mod tests {
    #[test]
    fn file_part_is_safe() {
        assert_eq!(
            super::file_part("IMPALA-LM +pose+map"),
            "impala-lm-pose-map"
        );
        assert_eq!(super::file_part("test1"), "test1");
    }
}
