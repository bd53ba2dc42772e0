//! The evaluation protocol of thesis §5-6: R independent runs of E episodes each on one test
//! (Table 5-5); a run's score is the mean return of its episodes, and Figure 5-5 shows the
//! distribution of those run scores. Every episode is recorded in full ([`EvalEpisode`]:
//! return, levels, frames, coverage, trajectory, apples) in the report crate's schema.

use std::fmt::Write as _;
use std::path::Path;

use lab::{Action, Apple, GroundTruth, TaskConfig, World};
use report::schema::{EvalEpisode, EvalFile, EvalRun, Target, Waypoint};

use crate::agents::sensor::in_view;
use crate::agents::{Agent, Observation, APPLE_RANGE};
use crate::coverage::{targets_per_minute, Coverage};
use crate::seeds::{agent_seed, world_seed};
use crate::EvalError;

/// One evaluation: which test, how many runs and episodes, which seed, which agent.
#[derive(Clone, Debug)]
pub struct EvalConfig {
    /// The test world (`test1`..`test3` in the thesis; any task works).
    pub task: TaskConfig,
    /// Independent runs. Thesis: 10.
    pub runs: u32,
    /// Episodes per run; a run's score is their mean return. Thesis: 10.
    pub episodes: u32,
    /// Evaluation seed: episode e of run r plays world [`world_seed`]`(seed, r, e)`.
    pub seed: u64,
    /// Argmax actions instead of sampling (learned agents only; recorded in the file).
    pub greedy: bool,
    /// Agent name written into the file: `"impala-lm"`, `"random"`, `"frontier"`, a label.
    pub agent: String,
    /// Checkpoint the agent came from, if any.
    pub checkpoint: Option<String>,
}

impl EvalConfig {
    /// Checks the counts: at least one run and one episode.
    pub fn validate(&self) -> Result<(), EvalError> {
        for (what, value) in [("--runs", self.runs), ("--episodes", self.episodes)] {
            if value == 0 {
                return Err(EvalError::Invalid {
                    what,
                    value: value.to_string(),
                    fix: "must be at least 1 (the thesis uses 10)".into(),
                });
            }
        }
        Ok(())
    }
}

/// Runs the protocol with `agent` on every (run, episode); `progress` sees each finished
/// episode as (run, episode, result).
pub fn evaluate(
    cfg: &EvalConfig,
    agent: &mut dyn Agent,
    mut progress: impl FnMut(u32, u32, &EvalEpisode),
) -> Result<EvalFile, EvalError> {
    evaluate_with(cfg, |run, episode| {
        let result = play_episode(
            &cfg.task,
            world_seed(cfg.seed, run, episode),
            agent_seed(cfg.seed, run, episode),
            agent,
        )?;
        progress(run, episode, &result);
        Ok(result)
    })
}

/// [`evaluate`] that ends early when `stop` is set (SIGINT/SIGTERM): the episode in progress
/// finishes, then [`EvalError::Interrupted`] is returned. No partial file: an evaluation file
/// holds complete runs only.
pub fn evaluate_until(
    cfg: &EvalConfig,
    agent: &mut dyn Agent,
    stop: &impala::signal::StopFlag,
    mut progress: impl FnMut(u32, u32, &EvalEpisode),
) -> Result<EvalFile, EvalError> {
    let mut done = 0usize;
    evaluate_with(cfg, |run, episode| {
        if stop.is_set() {
            return Err(EvalError::Interrupted { episodes: done });
        }
        let result = play_episode(
            &cfg.task,
            world_seed(cfg.seed, run, episode),
            agent_seed(cfg.seed, run, episode),
            agent,
        )?;
        done += 1;
        progress(run, episode, &result);
        Ok(result)
    })
}

/// The protocol's bookkeeping with any episode player: `play(run, episode)` for every run
/// and episode in order, run means, and the file.
pub fn evaluate_with(
    cfg: &EvalConfig,
    mut play: impl FnMut(u32, u32) -> Result<EvalEpisode, EvalError>,
) -> Result<EvalFile, EvalError> {
    cfg.validate()?;
    let mut runs = Vec::with_capacity(cfg.runs as usize);
    for run in 0..cfg.runs {
        let episodes = (0..cfg.episodes)
            .map(|e| play(run, e))
            .collect::<Result<Vec<_>, _>>()?;
        // §5-6: "the score of each run represents the mean over 10 episodes".
        let mean_return = episodes.iter().map(|e| e.ret).sum::<f64>() / episodes.len() as f64;
        runs.push(EvalRun {
            run,
            mean_return,
            episodes,
        });
    }
    Ok(EvalFile {
        task: cfg.task.name.clone(),
        agent: cfg.agent.clone(),
        checkpoint: cfg.checkpoint.clone(),
        seed: cfg.seed,
        greedy: cfg.greedy,
        runs,
    })
}

/// Plays one episode of `task` in world `world_seed` and records it.
pub fn play_episode(
    task: &TaskConfig,
    world_seed: u64,
    agent_seed: u64,
    agent: &mut dyn Agent,
) -> Result<EvalEpisode, EvalError> {
    let mut world = World::new(task, world_seed)?;
    agent.begin_episode(&world, agent_seed)?;
    let (w, h) = (task.observation.width, task.observation.height);
    let mut pixels = if agent.wants_pixels() {
        vec![0u8; w * h * 3]
    } else {
        Vec::new()
    };
    let maze = world.maze_text();
    let mut coverage = Coverage::new(world.grid(), w);
    let mut trajectory = Vec::with_capacity(task.episode_steps() as usize);
    let mut targets: Vec<Target> = Vec::new();
    // The current level's apples as of the last frame: a level's apples are gone from the
    // world one frame after its last pickup, and the episode's from the final frame on.
    let mut apples: Vec<Apple> = world.apples().to_vec();
    // Per apple of the current level: the nearest distance at which it was in view before
    // it was found (infinite: never).
    let mut seen = vec![f32::INFINITY; apples.len()];
    let mut level = 0u32;
    let (mut last_action, mut last_reward) = (None::<Action>, 0.0f32);
    let mut action_counts = vec![0u32; Action::ALL.len()];
    let summary = 'episode: loop {
        let truth = world.ground_truth();
        trajectory.push(Waypoint(f64::from(truth.x), f64::from(truth.y), level));
        if level == 0 {
            coverage.visit(truth.x, truth.y);
            coverage.look(world.grid(), truth.x, truth.y, truth.yaw_deg);
        }
        mark_seen(&world, &truth, &mut seen);
        if !pixels.is_empty() {
            world.render(&mut pixels)?;
        }
        let action = agent.act(&Observation {
            world: &world,
            pixels: &pixels,
            last_action,
            last_reward,
        })?;
        action_counts[action as usize] += 1;
        // `World::step`'s loop, frame by frame, to watch apples and levels change.
        let mut reward = 0.0;
        for _ in 0..task.action_repeat {
            let (px, py) = (world.player().x, world.player().y);
            let outcome = world.frame(action);
            reward += outcome.reward;
            if outcome.done {
                // The world has reset; this frame's pickups are the nearest apples left.
                mark_nearest(&mut apples, outcome.reward.round() as usize, px, py);
                flush(&apples, &seen, level, &mut targets);
                break 'episode outcome.episode.unwrap_or_default();
            }
            let now = world.ground_truth().level;
            if now != level {
                flush(&apples, &seen, level, &mut targets);
                level = now;
                seen = vec![f32::INFINITY; world.apples().len()];
            }
            apples.clear();
            apples.extend_from_slice(world.apples());
            if level == 0 {
                coverage.visit(world.player().x, world.player().y);
            }
        }
        (last_action, last_reward) = (Some(action), reward);
    };
    let found = targets.iter().filter(|t| t.found).count() as u32;
    let frames = u64::from(summary.frames);
    Ok(EvalEpisode {
        ret: f64::from(summary.episode_return),
        levels: level + 1,
        frames,
        targets_found: found,
        coverage_visited: coverage.visited_fraction(),
        coverage_seen: coverage.seen_fraction(),
        targets_per_minute: targets_per_minute(found, frames),
        maze,
        trajectory,
        targets,
        action_counts,
    })
}

/// Marks the `n` unfound apples nearest to (x, y) as found.
fn mark_nearest(apples: &mut [Apple], n: usize, x: f32, y: f32) {
    for _ in 0..n {
        let nearest = apples.iter_mut().filter(|a| !a.found).min_by(|a, b| {
            (a.x - x)
                .hypot(a.y - y)
                .total_cmp(&(b.x - x).hypot(b.y - y))
        });
        match nearest {
            Some(a) => a.found = true,
            None => return,
        }
    }
}

/// Lowers each present apple's nearest in-view distance where it is in view now (the
/// planners' detector).
fn mark_seen(world: &World, t: &GroundTruth, seen: &mut [f32]) {
    let grid = world.grid();
    for (a, s) in world.apples().iter().zip(seen.iter_mut()) {
        if !a.found && in_view(grid, t.x, t.y, t.yaw_deg, a.x, a.y, APPLE_RANGE) {
            *s = s.min((a.x - t.x).hypot(a.y - t.y));
        }
    }
}

fn flush(apples: &[Apple], seen: &[f32], level: u32, out: &mut Vec<Target>) {
    out.extend(apples.iter().zip(seen).map(|(a, &d)| Target {
        x: f64::from(a.x),
        y: f64::from(a.y),
        level,
        found: a.found,
        seen: Some(d.is_finite()),
        view_distance: d.is_finite().then_some(f64::from(d)),
    }));
}

/// Overall numbers of an evaluation, over its runs' mean returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Per run: mean return of its episodes.
    pub run_means: Vec<f64>,
    /// Mean of the run means.
    pub mean: f64,
    /// Median of the run means.
    pub median: f64,
    /// Sample standard deviation of the run means (n − 1; 0 for one run).
    pub std: f64,
    /// Mean over all episodes of the fraction of floor cells visited (first level).
    pub coverage_visited: f64,
    /// Mean over all episodes of the fraction of floor cells seen (first level).
    pub coverage_seen: f64,
    /// Mean over all episodes of targets found per minute.
    pub targets_per_minute: f64,
    /// Of every level's targets, the share ever in view (`Target::seen`); `None` when the
    /// file does not record it.
    pub targets_seen: Option<f64>,
    /// Of the targets in view at some step, the share found: below 1, an agent passes
    /// apples it has seen; near 1 with few seen, what it lacks is exploration.
    pub found_of_seen: Option<f64>,
    /// Of the targets in view within [`NEAR_VIEW`] at some step, the share found.
    pub found_of_near: Option<f64>,
    /// Of the targets found, the share never in view before (walked into backwards or
    /// sideways).
    pub found_unseen: Option<f64>,
    /// Share of each action over all steps (thesis order); empty when not recorded.
    pub action_shares: Vec<f64>,
}

/// "Near" for [`Summary::found_of_near`]: three maze cells, world units (an apple is then
/// ≈ 8 pixels wide in the 96-pixel view).
pub const NEAR_VIEW: f64 = 300.0;

/// The [`Summary`] of `file`.
pub fn summarize(file: &EvalFile) -> Summary {
    let run_means: Vec<f64> = file.runs.iter().map(|r| r.mean_return).collect();
    let n = run_means.len() as f64;
    let mean = run_means.iter().sum::<f64>() / n;
    let mut sorted = run_means.clone();
    sorted.sort_by(f64::total_cmp);
    let median = if sorted.is_empty() {
        f64::NAN
    } else {
        report::stats::quantile(&sorted, 0.5)
    };
    let std = if run_means.len() > 1 {
        (run_means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    let episodes: Vec<&EvalEpisode> = file.runs.iter().flat_map(|r| &r.episodes).collect();
    let avg = |f: fn(&EvalEpisode) -> f64| {
        episodes.iter().map(|e| f(e)).sum::<f64>() / episodes.len() as f64
    };
    Summary {
        mean,
        median,
        std,
        coverage_visited: avg(|e| e.coverage_visited),
        coverage_seen: avg(|e| e.coverage_seen),
        targets_per_minute: avg(|e| e.targets_per_minute),
        targets_seen: share(&episodes, |_| true, |t| t.seen),
        found_of_seen: share(&episodes, |t| t.seen == Some(true), |t| Some(t.found)),
        found_unseen: share(&episodes, |t| t.found, |t| t.seen.map(|s| !s)),
        found_of_near: share(
            &episodes,
            |t| t.view_distance.is_some_and(|d| d <= NEAR_VIEW),
            |t| Some(t.found),
        ),
        action_shares: action_shares(&episodes),
        run_means,
    }
}

fn action_shares(episodes: &[&EvalEpisode]) -> Vec<f64> {
    let n = Action::ALL.len();
    let mut counts = vec![0u64; n];
    for e in episodes.iter().filter(|e| e.action_counts.len() == n) {
        for (c, &n) in counts.iter_mut().zip(&e.action_counts) {
            *c += u64::from(n);
        }
    }
    let total: u64 = counts.iter().sum();
    if total == 0 {
        return Vec::new();
    }
    counts.iter().map(|&c| c as f64 / total as f64).collect()
}

/// Among the targets `of` picks, the share for which `is` holds; `None` when `is` is not
/// recorded for any of them.
fn share(
    episodes: &[&EvalEpisode],
    of: impl Fn(&Target) -> bool,
    is: impl Fn(&Target) -> Option<bool>,
) -> Option<f64> {
    let (mut yes, mut all) = (0usize, 0usize);
    for t in episodes.iter().flat_map(|e| &e.targets).filter(|t| of(t)) {
        if let Some(v) = is(t) {
            all += 1;
            yes += usize::from(v);
        }
    }
    (all > 0).then(|| yes as f64 / all as f64)
}

/// The text table of an evaluation: one line per run, then the overall numbers.
pub fn format_table(file: &EvalFile) -> String {
    let mut out = String::new();
    let mode = if file.greedy { "greedy" } else { "sampled" };
    let _ = writeln!(
        out,
        "{} on {} (seed {}, {mode})",
        file.agent, file.task, file.seed
    );
    let _ = writeln!(
        out,
        "{:>4}  {:>8}  {:>7}  {:>7}  {:>6}  {:>6}  {:>7}",
        "run", "return", "min", "max", "levels", "seen", "visited"
    );
    for run in &file.runs {
        let rets = run.episodes.iter().map(|e| e.ret);
        let min = rets.clone().fold(f64::INFINITY, f64::min);
        let max = rets.fold(f64::NEG_INFINITY, f64::max);
        let n = run.episodes.len() as f64;
        let levels = run
            .episodes
            .iter()
            .map(|e| f64::from(e.levels))
            .sum::<f64>()
            / n;
        let seen = run.episodes.iter().map(|e| e.coverage_seen).sum::<f64>() / n;
        let visited = run.episodes.iter().map(|e| e.coverage_visited).sum::<f64>() / n;
        let _ = writeln!(
            out,
            "{:>4}  {:>8.3}  {min:>7.1}  {max:>7.1}  {levels:>6.2}  {:>5.1}%  {:>6.1}%",
            run.run,
            run.mean_return,
            100.0 * seen,
            100.0 * visited
        );
    }
    let s = summarize(file);
    let _ = writeln!(
        out,
        "over {} runs of {} episodes: mean {:.3}, median {:.3}, std {:.3}; \
         seen {:.1}%, visited {:.1}%, {:.2} targets/min",
        file.runs.len(),
        file.runs.first().map_or(0, |r| r.episodes.len()),
        s.mean,
        s.median,
        s.std,
        100.0 * s.coverage_seen,
        100.0 * s.coverage_visited,
        s.targets_per_minute
    );
    if let (Some(seen), Some(found)) = (s.targets_seen, s.found_of_seen) {
        let near = s
            .found_of_near
            .map_or("–".into(), |f| format!("{:.1}%", 100.0 * f));
        let _ = writeln!(
            out,
            "targets in view at some step: {:.1}%, of those found: {:.1}%; \
             of those in view within {NEAR_VIEW} units: {near}; found unseen: {:.1}%",
            100.0 * seen,
            100.0 * found,
            100.0 * s.found_unseen.unwrap_or(f64::NAN)
        );
    }
    if !s.action_shares.is_empty() {
        let names = [
            "forward",
            "backward",
            "left",
            "right",
            "turn left",
            "turn right",
        ];
        let parts: Vec<String> = names
            .iter()
            .zip(&s.action_shares)
            .map(|(n, f)| format!("{n} {:.1}%", 100.0 * f))
            .collect();
        let _ = writeln!(out, "actions: {}", parts.join(", "));
    }
    out
}

/// Writes `file` as pretty JSON to `path`, creating parent folders.
pub fn write_eval_file(path: &Path, file: &EvalFile) -> Result<(), EvalError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| EvalError::io(parent, e))?;
    }
    let json = serde_json::to_string(file).map_err(|source| EvalError::Json {
        path: path.into(),
        source,
    })?;
    std::fs::write(path, json).map_err(|e| EvalError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(runs: u32, episodes: u32) -> EvalConfig {
        EvalConfig {
            task: TaskConfig::named("smoke").unwrap(),
            runs,
            episodes,
            seed: 5,
            greedy: false,
            agent: "fake".into(),
            checkpoint: None,
        }
    }

    fn episode(ret: f64) -> EvalEpisode {
        EvalEpisode {
            ret,
            levels: 1,
            frames: 1200,
            targets_found: ret as u32,
            coverage_visited: 0.5,
            coverage_seen: 0.25,
            targets_per_minute: ret * 3.0,
            maze: "***\n*P*\n***\n".into(),
            trajectory: vec![],
            targets: vec![],
            action_counts: vec![],
        }
    }

    #[test]
    fn run_means_and_overall_stats_of_a_fake_agent() {
        // Episode e of run r returns r + e: run means r + 1 (e = 0, 1, 2) → 1, 2, 3, 4.
        let mut calls = Vec::new();
        let file = evaluate_with(&config(4, 3), |r, e| {
            calls.push((r, e));
            Ok(episode(f64::from(r + e)))
        })
        .unwrap();
        assert_eq!(calls.len(), 12);
        assert_eq!(calls[..4], [(0, 0), (0, 1), (0, 2), (1, 0)]);
        let means: Vec<f64> = file.runs.iter().map(|r| r.mean_return).collect();
        assert_eq!(means, vec![1.0, 2.0, 3.0, 4.0]);
        let s = summarize(&file);
        assert_eq!(s.mean, 2.5);
        assert_eq!(s.median, 2.5);
        // Sample std of 1, 2, 3, 4: sqrt((2.25 + 0.25 + 0.25 + 2.25) / 3) = sqrt(5/3).
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!((s.coverage_visited, s.coverage_seen), (0.5, 0.25));
        // targets/min: mean of 3·(r + e) over all 12 episodes = 3 · 2.5.
        assert!((s.targets_per_minute - 7.5).abs() < 1e-12);
        let table = format_table(&file);
        assert!(
            table.contains("mean 2.500, median 2.500, std 1.291"),
            "{table}"
        );
        assert_eq!(table.lines().count(), 2 + 4 + 1);
        // An odd count: the median is the middle value.
        let file = evaluate_with(&config(3, 1), |r, _| {
            Ok(episode([7.0, 1.0, 4.0][r as usize]))
        })
        .unwrap();
        let s = summarize(&file);
        assert_eq!((s.mean, s.median), (4.0, 4.0));
        assert_eq!(
            summarize(&evaluate_with(&config(1, 2), |_, e| Ok(episode(e.into()))).unwrap()).std,
            0.0
        );
    }

    #[test]
    fn zero_runs_or_episodes_are_refused() {
        let err = evaluate_with(&config(0, 3), |_, _| Ok(episode(0.0)))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("--runs = 0: must be at least 1"), "{err}");
        let err = evaluate_with(&config(2, 0), |_, _| Ok(episode(0.0)))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("--episodes = 0"), "{err}");
    }

    #[test]
    fn nearest_unfound_apples_are_marked() {
        let apple = |x: f32, found| Apple {
            cell: (0, 0),
            x,
            y: 0.0,
            found,
        };
        let mut apples = [
            apple(0.0, true),
            apple(10.0, false),
            apple(300.0, false),
            apple(20.0, false),
        ];
        mark_nearest(&mut apples, 2, 1.0, 0.0);
        assert_eq!(apples.map(|a| a.found), [true, true, false, true]);
        mark_nearest(&mut apples, 5, 1.0, 0.0);
        assert!(apples.iter().all(|a| a.found));
    }
}
