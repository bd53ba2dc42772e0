//! Reading an experiment directory into the few numbers the figures need. Every parse error
//! names its file and line; inputs that are simply absent become notes, not errors.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Deserialize;

use crate::schema::{
    EpisodeRecord, EvalFile, ExperimentFile, ExperimentRun, HumanEpisode, Target, Waypoint,
    EPISODES_FILE, EVAL_DIR, EXPERIMENT_FILE, HUMAN_AGENT, HUMAN_FILE, LEARNER_FILE,
};
use crate::ReportError;

/// One training run with its episodes.
pub(crate) struct Run {
    /// Its line of `experiment.json`.
    pub meta: ExperimentRun,
    /// `(frames, return)` of each finished episode, sorted by frames.
    pub episodes: Vec<(f64, f64)>,
    /// Frames the run lasted: `frames` of the last learner step, else of the last episode.
    pub length: f64,
}

/// The runs of `experiment.json` that have metrics.
pub(crate) struct Experiment {
    /// `name` of `experiment.json`.
    pub name: String,
    /// Runs in file order.
    pub runs: Vec<Run>,
}

/// One evaluated or human-played episode, as far as the trajectory figure needs it.
pub(crate) struct Played {
    pub ret: f64,
    pub maze: String,
    pub trajectory: Vec<Waypoint>,
    pub targets: Vec<Target>,
}

/// All results of one agent on one test.
pub(crate) struct AgentResults {
    pub agent: String,
    /// One value per run: its mean return (a human episode is a run of its own).
    pub run_means: Vec<f64>,
    pub episodes: Vec<Played>,
}

/// Evaluation results by test name (sorted), agents in first-appearance order.
pub(crate) type Evals = BTreeMap<String, Vec<AgentResults>>;

fn read(path: &Path) -> Result<String, ReportError> {
    fs::read_to_string(path).map_err(|source| ReportError::Io {
        path: path.into(),
        source,
    })
}

/// One JSON document.
fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, ReportError> {
    serde_json::from_str(&read(path)?).map_err(|source| ReportError::Json {
        path: path.into(),
        line: source.line(),
        source,
    })
}

/// One JSON document per non-blank line.
fn read_jsonl<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, ReportError> {
    read(path)?
        .lines()
        .enumerate()
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(i, line)| {
            serde_json::from_str(line).map_err(|source| ReportError::Json {
                path: path.into(),
                line: i + 1,
                source,
            })
        })
        .collect()
}

/// `DIR/experiment.json` and its runs; `None` (with a note) when there is none.
pub(crate) fn experiment(
    dir: &Path,
    notes: &mut Vec<String>,
) -> Result<Option<Experiment>, ReportError> {
    let path = dir.join(EXPERIMENT_FILE);
    if !path.is_file() {
        notes.push(format!(
            "no {}: learning-curve figures skipped",
            path.display()
        ));
        return Ok(None);
    }
    let file: ExperimentFile = read_json(&path)?;
    let mut runs = Vec::with_capacity(file.runs.len());
    for meta in file.runs {
        if meta.label.trim().is_empty() {
            let message = format!(
                "run `{}` has an empty label; give every run a legend label",
                meta.dir
            );
            return Err(ReportError::Invalid { path, message });
        }
        let run_dir = dir.join(&meta.dir);
        let episodes_path = run_dir.join(EPISODES_FILE);
        if !episodes_path.is_file() {
            notes.push(format!("{} missing: run left out", episodes_path.display()));
            continue;
        }
        let mut episodes: Vec<(f64, f64)> = read_jsonl::<EpisodeRecord>(&episodes_path)?
            .iter()
            .map(|e| (e.frames as f64, e.ret))
            .collect();
        if episodes.is_empty() {
            notes.push(format!(
                "{} has no episodes yet: run left out",
                episodes_path.display()
            ));
            continue;
        }
        episodes.sort_by(|a, b| a.0.total_cmp(&b.0));
        let length = last_learner_frames(&run_dir.join(LEARNER_FILE))?
            .unwrap_or(0.0)
            .max(episodes[episodes.len() - 1].0);
        runs.push(Run {
            meta,
            episodes,
            length,
        });
    }
    Ok(Some(Experiment {
        name: file.name,
        runs,
    }))
}

/// `frames` of the last line of `metrics/learner.jsonl`, if the file exists and has lines.
fn last_learner_frames(path: &Path) -> Result<Option<f64>, ReportError> {
    #[derive(Deserialize)]
    struct Frames {
        frames: u64,
    }
    if !path.is_file() {
        return Ok(None);
    }
    // Every line is parsed so a broken file is reported, not silently half-read.
    Ok(read_jsonl::<Frames>(path)?.last().map(|f| f.frames as f64))
}

/// An episode's numbers must be drawable: a finite return, and every waypoint and target inside
/// its maze (100 units per cell, one cell of slack), else the file is refused by name.
fn check_played(path: &Path, p: &Played) -> Result<(), ReportError> {
    let rows = p.maze.lines().count().max(1) as f64;
    let cols = p
        .maze
        .lines()
        .map(|l| l.chars().count())
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    // Without a maze text only finiteness and a generous bound are checked.
    let (x_max, y_max) = if p.maze.trim().is_empty() {
        (1e7, 1e7)
    } else {
        (100.0 * (cols + 1.0), 100.0 * (rows + 1.0))
    };
    let inside = |x: f64, y: f64| {
        x.is_finite()
            && y.is_finite()
            && (-100.0..=x_max).contains(&x)
            && (-100.0..=y_max).contains(&y)
    };
    let bad = |message: String| {
        Err(ReportError::Invalid {
            path: path.into(),
            message,
        })
    };
    if !p.ret.is_finite() {
        return bad(format!("an episode's return is {}", p.ret));
    }
    if let Some(w) = p.trajectory.iter().find(|w| !inside(w.0, w.1)) {
        return bad(format!(
            "waypoint ({}, {}) lies outside its {cols}×{rows}-cell maze",
            w.0, w.1
        ));
    }
    if let Some(t) = p.targets.iter().find(|t| !inside(t.x, t.y)) {
        return bad(format!(
            "target ({}, {}) lies outside its {cols}×{rows}-cell maze",
            t.x, t.y
        ));
    }
    Ok(())
}

/// `DIR/eval/*.json` (by file name) and `DIR/human.jsonl`, merged per (test, agent).
pub(crate) fn evals(dir: &Path, notes: &mut Vec<String>) -> Result<Evals, ReportError> {
    let mut evals = Evals::new();
    let eval_dir = dir.join(EVAL_DIR);
    let mut files: Vec<PathBuf> = match fs::read_dir(&eval_dir) {
        Ok(entries) => entries
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()
            .map_err(|source| ReportError::Io {
                path: eval_dir.clone(),
                source,
            })?,
        Err(_) => Vec::new(),
    };
    files.retain(|p| p.extension().is_some_and(|e| e == "json") && p.is_file());
    files.sort();
    for path in &files {
        let file: EvalFile = read_json(path)?;
        let human = file.agent == HUMAN_AGENT;
        let results = agent_entry(&mut evals, &file.task, &file.agent);
        for run in file.runs {
            if !human {
                results.run_means.push(run.mean_return);
            }
            for e in run.episodes {
                if human {
                    results.run_means.push(e.ret);
                }
                let played = Played {
                    ret: e.ret,
                    maze: e.maze,
                    trajectory: e.trajectory,
                    targets: e.targets,
                };
                check_played(path, &played)?;
                results.episodes.push(played);
            }
        }
    }
    let human_path = dir.join(HUMAN_FILE);
    if human_path.is_file() {
        for e in read_jsonl::<HumanEpisode>(&human_path)? {
            let results = agent_entry(&mut evals, &e.task, HUMAN_AGENT);
            let played = Played {
                ret: e.ret,
                maze: e.maze,
                trajectory: e.trajectory,
                targets: e.targets,
            };
            check_played(&human_path, &played)?;
            results.run_means.push(e.ret);
            results.episodes.push(played);
        }
    }
    if evals.is_empty() {
        notes.push(format!(
            "no evaluation files ({}/*.json, {}): evaluation and trajectory figures skipped",
            eval_dir.display(),
            human_path.display()
        ));
    }
    Ok(evals)
}

fn agent_entry<'a>(evals: &'a mut Evals, task: &str, agent: &str) -> &'a mut AgentResults {
    let agents = evals.entry(task.to_string()).or_default();
    let i = match agents.iter().position(|a| a.agent == agent) {
        Some(i) => i,
        None => {
            agents.push(AgentResults {
                agent: agent.to_string(),
                run_means: Vec::new(),
                episodes: Vec::new(),
            });
            agents.len() - 1
        }
    };
    &mut agents[i]
}

#[cfg(test)]
mod check_tests {
    use super::*;

    fn played(x: f64) -> Played {
        Played {
            ret: 3.0,
            maze: "*****\n*P A*\n*****".into(),
            trajectory: vec![Waypoint(150.0, 150.0, 0), Waypoint(x, 150.0, 0)],
            targets: Vec::new(),
        }
    }

    #[test]
    fn waypoints_outside_the_maze_are_refused_by_file() {
        let path = Path::new("eval/test1.json");
        assert!(check_played(path, &played(350.0)).is_ok());
        // The value the long fuzz run found: plotters panicked on it before.
        let err = check_played(path, &played(7_515_869_140_625.0))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("eval/test1.json") && err.contains("outside"),
            "{err}"
        );
        assert!(check_played(path, &played(f64::NAN)).is_err());
    }
}
