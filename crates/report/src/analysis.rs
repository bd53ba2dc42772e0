//! From loaded runs and evaluation results to the series the figures draw: smoothed curves
//! per seed and label, threshold crossings, box-plot numbers, parsed maze maps.

use crate::load::{Evals, Run};
use crate::schema::HUMAN_AGENT;
use crate::stats::{self, Band, BandPoint, BoxStats};

/// One legend entry of a learning-curve figure.
pub(crate) struct LabelCurve {
    pub label: String,
    /// Palette index: the label's position in the experiment.
    pub colour: usize,
    /// Frames of every point.
    pub x: Vec<f64>,
    /// `(seed, smoothed return at each x)`, seeds ascending.
    pub seeds: Vec<(u64, Vec<Option<f64>>)>,
    /// Mean and band over seeds at each x.
    pub mean: Vec<Option<BandPoint>>,
}

impl LabelCurve {
    /// The last defined mean value.
    pub fn final_mean(&self) -> Option<f64> {
        self.mean.iter().rev().flatten().next().map(|p| p.mean)
    }
}

/// Smoothing settings shared by all curves of a figure.
pub(crate) struct Smoothing {
    pub points: usize,
    /// Window in frames; `None` = [`default_window`].
    pub window: Option<f64>,
    pub band: Band,
}

impl Smoothing {
    fn window_for(&self, span: f64, runs: &[&Run]) -> f64 {
        self.window.unwrap_or_else(|| default_window(span, runs))
    }
}

/// A fiftieth of the frames shown, but at least five mean gaps between episodes of the
/// sparsest run and twice the widest gap of any run, so that short runs with few episodes, and
/// runs whose actors all finish their episodes at once (long fixed-length episodes), still give
/// a curve without holes.
pub(crate) fn default_window(span: f64, runs: &[&Run]) -> f64 {
    let fewest = runs
        .iter()
        .map(|r| r.episodes.len())
        .min()
        .unwrap_or(1)
        .max(1);
    let widest_gap = runs
        .iter()
        .flat_map(|r| r.episodes.windows(2).map(|w| w[1].0 - w[0].0))
        .fold(0.0, f64::max);
    (span / 50.0)
        .max(5.0 * span / fewest as f64)
        .max(2.0 * widest_gap)
}

/// Labels in first-appearance order.
pub(crate) fn labels<'a>(runs: impl IntoIterator<Item = &'a Run>) -> Vec<String> {
    let mut labels: Vec<String> = Vec::new();
    for run in runs {
        if !labels.contains(&run.meta.label) {
            labels.push(run.meta.label.clone());
        }
    }
    labels
}

/// Per seed: the smoothed curve on `grid`, seeds ascending.
fn seed_curves(runs: &[&Run], grid: &[f64], window: f64) -> Vec<(u64, Vec<Option<f64>>)> {
    let mut seeds: Vec<(u64, Vec<Option<f64>>)> = runs
        .iter()
        .map(|r| (r.meta.seed, stats::smooth(&r.episodes, grid, window)))
        .collect();
    seeds.sort_by_key(|s| s.0);
    seeds
}

/// Mean learning curves of single-stage runs; all labels share one frame grid that ends at
/// the last episode of the longest run.
pub(crate) fn learning_curves(
    runs: &[&Run],
    all_labels: &[String],
    smoothing: &Smoothing,
) -> (Vec<LabelCurve>, f64) {
    let end = runs
        .iter()
        .map(|r| r.episodes[r.episodes.len() - 1].0)
        .fold(0.0, f64::max);
    let (grid, window) = (
        stats::grid(end, smoothing.points),
        smoothing.window_for(end, runs),
    );
    let curves = labels(runs.iter().copied())
        .into_iter()
        .map(|label| {
            let mine: Vec<&Run> = runs
                .iter()
                .copied()
                .filter(|r| r.meta.label == label)
                .collect();
            let seeds = seed_curves(&mine, &grid, window);
            let values: Vec<Vec<Option<f64>>> = seeds.iter().map(|s| s.1.clone()).collect();
            let mean = stats::band(&values, smoothing.band);
            let colour = all_labels.iter().position(|l| *l == label).unwrap_or(0);
            LabelCurve {
                label,
                colour,
                x: grid.clone(),
                seeds,
                mean,
            }
        })
        .collect();
    (curves, window)
}

/// Curriculum curves: each stage smoothed on its own (default window from its own length)
/// and shifted by the lengths of the stages before it, the longest seed's length per stage;
/// a gap separates stages. Also returns `(start frame, stage)` of every stage.
pub(crate) fn curriculum_curves(
    runs: &[&Run],
    all_labels: &[String],
    smoothing: &Smoothing,
) -> (Vec<LabelCurve>, Vec<(f64, u32)>) {
    let mut stages: Vec<u32> = runs.iter().filter_map(|r| r.meta.stage).collect();
    stages.sort_unstable();
    stages.dedup();
    let mut seeds: Vec<u64> = runs.iter().map(|r| r.meta.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    // Stage lengths and starts over all labels, so every label shares the boundaries.
    let mut starts = Vec::with_capacity(stages.len());
    let mut offset = 0.0;
    for &stage in &stages {
        starts.push((offset, stage));
        offset += runs
            .iter()
            .filter(|r| r.meta.stage == Some(stage))
            .map(|r| r.length)
            .fold(0.0, f64::max);
    }
    let total = offset;
    let curves = labels(runs.iter().copied())
        .into_iter()
        .map(|label| {
            let mut x = Vec::new();
            let mut mean = Vec::new();
            let mut per_seed: Vec<(u64, Vec<Option<f64>>)> =
                seeds.iter().map(|&s| (s, Vec::new())).collect();
            for (k, &(start, stage)) in starts.iter().enumerate() {
                let length = starts.get(k + 1).map_or(total, |s| s.0) - start;
                let points = ((smoothing.points as f64 * length / total).round() as usize).max(10);
                let grid = stats::grid(length, points);
                let mine: Vec<&Run> = runs
                    .iter()
                    .copied()
                    .filter(|r| r.meta.label == label && r.meta.stage == Some(stage))
                    .collect();
                let curves = seed_curves(&mine, &grid, smoothing.window_for(length, &mine));
                let values: Vec<Vec<Option<f64>>> = curves.iter().map(|c| c.1.clone()).collect();
                // The gap point at the stage start breaks lines between stages.
                x.push(start);
                x.extend(grid.iter().map(|g| g + start));
                mean.push(None);
                mean.extend(stats::band(&values, smoothing.band));
                for (seed, values) in &mut per_seed {
                    values.push(None);
                    match curves.iter().find(|c| c.0 == *seed) {
                        Some(c) => values.extend(c.1.iter().copied()),
                        None => values.extend(std::iter::repeat_n(None, grid.len())),
                    }
                }
            }
            per_seed.retain(|s| s.1.iter().any(Option::is_some));
            let colour = all_labels.iter().position(|l| *l == label).unwrap_or(0);
            LabelCurve {
                label,
                colour,
                x,
                seeds: per_seed,
                mean,
            }
        })
        .collect();
    (curves, starts)
}

/// One bar of the frames-to-threshold chart.
pub(crate) struct ThresholdRow {
    pub label: String,
    pub colour: usize,
    /// Where the mean curve first reaches the threshold.
    pub frames: Option<f64>,
    /// The same for each seed's own curve.
    pub seeds: Vec<Option<f64>>,
    /// Fraction of frames saved against the reference label.
    pub saving: Option<f64>,
}

/// Threshold crossings of every curve and their saving against `reference`.
pub(crate) fn threshold_rows(
    curves: &[LabelCurve],
    threshold: f64,
    reference: &str,
) -> Vec<ThresholdRow> {
    let crossing = |c: &LabelCurve| {
        let means: Vec<Option<f64>> = c.mean.iter().map(|p| p.map(|p| p.mean)).collect();
        stats::frames_to_threshold(&c.x, &means, threshold)
    };
    let reference = curves
        .iter()
        .find(|c| c.label == reference)
        .and_then(crossing);
    curves
        .iter()
        .map(|c| {
            let frames = crossing(c);
            ThresholdRow {
                label: c.label.clone(),
                colour: c.colour,
                frames,
                seeds: c
                    .seeds
                    .iter()
                    .map(|s| stats::frames_to_threshold(&c.x, &s.1, threshold))
                    .collect(),
                saving: reference.zip(frames).map(|(r, f)| stats::saving(r, f)),
            }
        })
        .collect()
}

/// One box of the evaluation figure.
pub(crate) struct AgentBox {
    pub agent: String,
    pub colour: usize,
    pub stats: BoxStats,
}

/// One panel of the evaluation figure.
pub(crate) struct TaskBoxes {
    pub task: String,
    pub agents: Vec<AgentBox>,
}

/// Box-plot order: trained agents first (as they appear), then human, frontier planner, random.
fn agent_rank(agent: &str) -> usize {
    match agent {
        HUMAN_AGENT => 1,
        "frontier" => 2,
        "random" => 3,
        _ => 0,
    }
}

/// Box numbers per test and agent; an agent keeps one colour across tests.
pub(crate) fn task_boxes(evals: &Evals) -> Vec<TaskBoxes> {
    let mut all_agents: Vec<&str> = Vec::new();
    for agents in evals.values() {
        for a in agents {
            if !all_agents.contains(&a.agent.as_str()) {
                all_agents.push(&a.agent);
            }
        }
    }
    all_agents.sort_by_key(|a| agent_rank(a));
    evals
        .iter()
        .map(|(task, agents)| {
            let mut boxes: Vec<AgentBox> = agents
                .iter()
                .filter_map(|a| {
                    let stats = stats::box_stats(&a.run_means)?;
                    let colour = all_agents.iter().position(|n| *n == a.agent).unwrap_or(0);
                    Some(AgentBox {
                        agent: a.agent.clone(),
                        colour,
                        stats,
                    })
                })
                .collect();
            boxes.sort_by_key(|b| (agent_rank(&b.agent), b.colour));
            TaskBoxes {
                task: task.clone(),
                agents: boxes,
            }
        })
        .filter(|t| !t.agents.is_empty())
        .collect()
}

/// The walls of a maze's entity layer: row 0 = first line = north, `*` = wall.
pub(crate) struct MazeMap {
    walls: Vec<Vec<bool>>,
    width: usize,
}

impl MazeMap {
    /// Parses an entity layer; `None` when it has no rows. Short rows are padded with wall.
    pub fn parse(text: &str) -> Option<Self> {
        let walls: Vec<Vec<bool>> = text
            .lines()
            .map(|l| l.chars().map(|c| c == '*').collect())
            .collect();
        let width = walls.iter().map(Vec::len).max().filter(|&w| w > 0)?;
        Some(Self { walls, width })
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.walls.len()
    }

    /// Every cell as `(row, col, is_wall)`.
    pub fn cells(&self) -> impl Iterator<Item = (usize, usize, bool)> + '_ {
        self.walls.iter().enumerate().flat_map(move |(row, cells)| {
            (0..self.width).map(move |col| (row, col, cells.get(col).copied().unwrap_or(true)))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::ExperimentRun;

    fn run(
        label: &str,
        seed: u64,
        stage: Option<u32>,
        episodes: Vec<(f64, f64)>,
        length: f64,
    ) -> Run {
        let meta = ExperimentRun {
            dir: String::new(),
            label: label.into(),
            variant: String::new(),
            seed,
            stage,
        };
        Run {
            meta,
            episodes,
            length,
        }
    }

    #[test]
    fn curriculum_offsets_stages_by_the_longest_seed() {
        let runs = [
            run("c", 1, Some(1), vec![(50.0, 1.0), (100.0, 2.0)], 100.0),
            run("c", 2, Some(1), vec![(60.0, 3.0), (120.0, 4.0)], 120.0),
            run("c", 1, Some(2), vec![(40.0, 5.0), (80.0, 6.0)], 80.0),
        ];
        let refs: Vec<&Run> = runs.iter().collect();
        let smoothing = Smoothing {
            points: 20,
            window: Some(1000.0),
            band: Band::MinMax,
        };
        let (curves, starts) = curriculum_curves(&refs, &["c".to_string()], &smoothing);
        assert_eq!(starts, vec![(0.0, 1), (120.0, 2)]);
        let c = &curves[0];
        assert_eq!(c.x.len(), c.mean.len());
        assert_eq!(c.mean[0], None, "gap at the first stage start");
        // Stage 2 only has seed 1: its last point is seed 1's mean over the whole stage.
        assert_eq!(*c.x.last().unwrap(), 120.0 + 80.0);
        assert_eq!(c.mean.last().unwrap().unwrap().mean, 5.5);
        // End of stage 1: both seeds, window covers everything: (1+2)/2 and (3+4)/2.
        let end1 = c.x.iter().position(|&x| x == 120.0).unwrap();
        assert_eq!(
            c.mean[end1].unwrap(),
            BandPoint {
                mean: 2.5,
                lo: 1.5,
                hi: 3.5
            }
        );
    }

    #[test]
    fn default_window_covers_sparse_runs() {
        let episodes = |n: usize| (1..=n).map(|k| (k as f64 * 10.0, 1.0)).collect();
        let (sparse, dense) = (
            run("a", 1, None, episodes(10), 100.0),
            run("a", 2, None, episodes(1000), 1e4),
        );
        // max(1000 / 50, 5 · 1000 / 10) = 500: the sparse run decides.
        assert_eq!(default_window(1000.0, &[&sparse, &dense]), 500.0);
        // max(1e6 / 50, 5 · 1e6 / 1000) = 20 000: a fiftieth decides.
        assert_eq!(default_window(1e6, &[&dense]), 20_000.0);
        // Bursts: 8 episodes at once every 40 000 frames → twice the 40 000 gap.
        let bursts = (1..=40)
            .flat_map(|b| std::iter::repeat_n((b as f64 * 40_000.0, 1.0), 8))
            .collect();
        let bursty = run("a", 3, None, bursts, 1.6e6);
        assert_eq!(default_window(1.6e6, &[&bursty]), 80_000.0);
    }

    #[test]
    fn threshold_rows_saving_against_reference() {
        let curve = |label: &str, ys: [f64; 4]| LabelCurve {
            label: label.into(),
            colour: 0,
            x: vec![1.0, 2.0, 3.0, 4.0],
            seeds: vec![(1, ys.map(Some).to_vec())],
            mean: ys
                .map(|y| {
                    Some(BandPoint {
                        mean: y,
                        lo: y,
                        hi: y,
                    })
                })
                .to_vec(),
        };
        let curves = [
            curve("IMPALA", [0.0, 2.0, 4.0, 8.0]),
            curve("LM", [0.0, 8.0, 9.0, 9.0]),
            curve("bad", [0.0; 4]),
        ];
        let rows = threshold_rows(&curves, 8.0, "IMPALA");
        assert_eq!(rows[0].frames, Some(4.0));
        assert_eq!(rows[1].frames, Some(2.0));
        assert_eq!(rows[1].saving, Some(0.5));
        assert_eq!((rows[2].frames, rows[2].saving), (None, None));
    }

    #[test]
    fn maze_map_parses_rows_north_first() {
        let map = MazeMap::parse("***\n*P \n***\n").unwrap();
        assert_eq!((map.width(), map.height()), (3, 3));
        let open: Vec<(usize, usize)> = map.cells().filter(|c| !c.2).map(|c| (c.0, c.1)).collect();
        assert_eq!(open, vec![(1, 1), (1, 2)]);
        assert!(MazeMap::parse("").is_none());
    }
}
