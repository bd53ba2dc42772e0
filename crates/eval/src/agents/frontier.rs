//! The non-learned yardstick: classical frontier-based exploration (Yamauchi 1997, thesis
//! ch. 1 ref. [1]) driving the six actions. The planner builds an occupancy grid from a
//! simulated depth sensor, walks the shortest known-free path to the nearest frontier (a
//! free cell next to unknown space), and goes for an apple as soon as one is in view.
//!
//! What it knows (module [`super::sensor`]): depth rays, its pose, apples in view, the level
//! index (a new level is a new map) and the map's bounding box (to size the grid). Never
//! the maze itself.
//!
//! Each step: (1) integrate the scan into the grid, (2) update the remembered apples,
//! (3) BFS over free cells from the agent's cell, (4) goal = the nearest reachable
//! remembered apple, else the nearest frontier cell of a frontier region with at least
//! `min_frontier` cells (else of any region), (5) aim at the farthest path cell (up to
//! `lookahead`) that a straight, clear line reaches, (6) turn towards it if the heading
//! error exceeds `turn_threshold_deg`, else walk forward.

use std::collections::VecDeque;

use lab::geometry::Grid;
use lab::world::touches;
use lab::world::APPLE_Z;
use lab::{Action, World};

use super::sensor::{in_view, visible_apples, wrap_deg, RangeSensor};
use super::{Agent, Observation};
use crate::raster::walk_cells;
use crate::EvalError;

/// Settings of the frontier planner.
#[derive(Clone, Debug, PartialEq)]
pub struct FrontierConfig {
    /// Depth rays across the 90° field of view. Default 64.
    pub rays: usize,
    /// Range of the depth sensor and of apple detection, world units. Default 800.
    pub max_range: f32,
    /// Side of an occupancy cell, world units. Default 25 (4 × 4 per maze cell, so the
    /// wall faces, 1 unit inside open cells, fall in the outer ring of sub-cells).
    pub cell: f32,
    /// Frontier regions (8-connected frontier cells) smaller than this are goals only when
    /// no larger one is reachable: single cells next to a wall corner no ray has hit yet are
    /// not worth a detour. Default 3.
    pub min_frontier: usize,
    /// Heading error above which the planner turns instead of walking, degrees. Default 12
    /// (one turn step is 8.45°, so this cannot oscillate).
    pub turn_threshold_deg: f32,
    /// Path cells looked ahead for a straight, clear shortcut. Default 8.
    pub lookahead: usize,
    /// Half-width of the corridor a shortcut must keep clear, world units. Default 10.
    pub clearance: f32,
}

impl Default for FrontierConfig {
    fn default() -> Self {
        FrontierConfig {
            rays: 64,
            max_range: super::APPLE_RANGE,
            cell: 25.0,
            min_frontier: 3,
            turn_threshold_deg: 12.0,
            lookahead: 8,
            clearance: 10.0,
        }
    }
}

/// State of one occupancy cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Occupancy {
    /// No ray has crossed or ended in it.
    Unknown,
    /// A ray crossed it.
    Free,
    /// A ray ended on a wall face inside it.
    Occupied,
}

/// A 2-D occupancy grid over [0, width) × [0, height) world units, cells indexed y-up
/// (i, j) = (⌊x / cell⌋, ⌊y / cell⌋); everything outside is occupied.
#[derive(Clone, Debug)]
pub struct OccupancyGrid {
    cols: usize,
    rows: usize,
    cell: f32,
    /// Row-major in j: index j · cols + i.
    cells: Vec<Occupancy>,
}

impl OccupancyGrid {
    /// An all-unknown grid covering `width` × `height` world units.
    pub fn new(width: f32, height: f32, cell: f32) -> OccupancyGrid {
        let cols = (width / cell).ceil().max(1.0) as usize;
        let rows = (height / cell).ceil().max(1.0) as usize;
        OccupancyGrid {
            cols,
            rows,
            cell,
            cells: vec![Occupancy::Unknown; cols * rows],
        }
    }

    /// Cells across (x).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Cells up (y).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Everything unknown again.
    pub fn reset(&mut self) {
        self.cells.fill(Occupancy::Unknown);
    }

    /// Flat index of (i, j), if inside.
    pub fn index(&self, i: i64, j: i64) -> Option<usize> {
        (i >= 0 && j >= 0 && (i as usize) < self.cols && (j as usize) < self.rows)
            .then(|| j as usize * self.cols + i as usize)
    }

    /// (i, j) of a flat index.
    pub fn coords(&self, k: usize) -> (i64, i64) {
        ((k % self.cols) as i64, (k / self.cols) as i64)
    }

    /// State of (i, j); outside the grid is [`Occupancy::Occupied`].
    pub fn get(&self, i: i64, j: i64) -> Occupancy {
        self.index(i, j)
            .map_or(Occupancy::Occupied, |k| self.cells[k])
    }

    /// Sets (i, j) if inside.
    pub fn set(&mut self, i: i64, j: i64, state: Occupancy) {
        if let Some(k) = self.index(i, j) {
            self.cells[k] = state;
        }
    }

    /// The cell containing world point (x, y).
    pub fn cell_of(&self, x: f32, y: f32) -> (i64, i64) {
        (
            (x / self.cell).floor() as i64,
            (y / self.cell).floor() as i64,
        )
    }

    /// World centre of cell (i, j).
    pub fn centre(&self, i: i64, j: i64) -> (f32, f32) {
        ((i as f32 + 0.5) * self.cell, (j as f32 + 0.5) * self.cell)
    }

    /// One depth reading: the cells the ray from (x, y) at `angle_deg` crossed up to `dist`
    /// become free (an occupied cell stays occupied), and, if the ray hit something before
    /// `max_range`, the cell of the hit point becomes occupied.
    pub fn integrate_ray(&mut self, x: f32, y: f32, angle_deg: f32, dist: f32, max_range: f32) {
        let (sin, cos) = angle_deg.to_radians().sin_cos();
        let cell = self.cell;
        walk_cells(x, y, cos, sin, dist, cell, |i, j| {
            if let Some(k) = self.index(i, j) {
                if self.cells[k] == Occupancy::Unknown {
                    self.cells[k] = Occupancy::Free;
                }
            }
        });
        if dist < max_range {
            let (i, j) = self.cell_of(x + dist * cos, y + dist * sin);
            self.set(i, j, Occupancy::Occupied);
        }
    }

    /// Whether (i, j) is a frontier cell: free, with an unknown 4-neighbour.
    pub fn is_frontier(&self, i: i64, j: i64) -> bool {
        self.get(i, j) == Occupancy::Free
            && NEIGHBOURS_4
                .iter()
                .any(|(di, dj)| self.get(i + di, j + dj) == Occupancy::Unknown)
    }
}

const NEIGHBOURS_4: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
const NEIGHBOURS_8: [(i64, i64); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];
const UNSEEN: u32 = u32::MAX;

/// Breadth-first search scratch over an [`OccupancyGrid`], reused every step.
#[derive(Clone, Debug, Default)]
pub struct Bfs {
    /// Per cell: steps from the start over free cells, [`UNSEEN`] if unreachable.
    dist: Vec<u32>,
    /// Per cell: the previous cell on a shortest path.
    parent: Vec<u32>,
    /// Cells in the order they were reached (the BFS queue, kept).
    order: Vec<u32>,
    queue: VecDeque<u32>,
}

impl Bfs {
    /// Shortest 4-connected paths from `start` through free cells (`start` itself may be
    /// in any state: the agent can stand next to a wall face).
    pub fn run(&mut self, map: &OccupancyGrid, start: (i64, i64)) {
        let n = map.cells.len();
        self.dist.clear();
        self.dist.resize(n, UNSEEN);
        self.parent.clear();
        self.parent.resize(n, UNSEEN);
        self.order.clear();
        self.queue.clear();
        let Some(s) = map.index(start.0, start.1) else {
            return;
        };
        self.dist[s] = 0;
        self.queue.push_back(s as u32);
        while let Some(k) = self.queue.pop_front() {
            self.order.push(k);
            let (i, j) = map.coords(k as usize);
            for (di, dj) in NEIGHBOURS_4 {
                let Some(m) = map.index(i + di, j + dj) else {
                    continue;
                };
                if self.dist[m] == UNSEEN && map.cells[m] == Occupancy::Free {
                    self.dist[m] = self.dist[k as usize] + 1;
                    self.parent[m] = k;
                    self.queue.push_back(m as u32);
                }
            }
        }
    }

    /// BFS distance of cell `k`, if reached.
    pub fn dist(&self, k: usize) -> Option<u32> {
        (self.dist[k] != UNSEEN).then_some(self.dist[k])
    }

    /// Cells in order of increasing distance.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// The path from the start to `goal` (both included) into `out`; empty if unreachable.
    pub fn path_to(&self, goal: usize, out: &mut Vec<u32>) {
        out.clear();
        if self.dist[goal] == UNSEEN {
            return;
        }
        let mut k = goal as u32;
        out.push(k);
        while self.parent[k as usize] != UNSEEN {
            k = self.parent[k as usize];
            out.push(k);
        }
        out.reverse();
    }
}

/// Frontier regions: 8-connected components of frontier cells, with their sizes.
#[derive(Clone, Debug, Default)]
pub struct Frontiers {
    /// Per cell: region label + 1, 0 = not a frontier cell.
    label: Vec<u32>,
    /// Per region: number of cells.
    sizes: Vec<usize>,
    stack: Vec<usize>,
}

impl Frontiers {
    /// Labels every frontier cell of `map`.
    pub fn label(&mut self, map: &OccupancyGrid) {
        let n = map.cells.len();
        self.label.clear();
        self.label.resize(n, 0);
        self.sizes.clear();
        for k in 0..n {
            let (i, j) = map.coords(k);
            if self.label[k] != 0 || !map.is_frontier(i, j) {
                continue;
            }
            let region = self.sizes.len() as u32 + 1;
            self.sizes.push(0);
            self.label[k] = region;
            self.stack.push(k);
            while let Some(c) = self.stack.pop() {
                *self.sizes.last_mut().expect("pushed above") += 1;
                let (ci, cj) = map.coords(c);
                for (di, dj) in NEIGHBOURS_8 {
                    let Some(m) = map.index(ci + di, cj + dj) else {
                        continue;
                    };
                    if self.label[m] == 0 && map.is_frontier(ci + di, cj + dj) {
                        self.label[m] = region;
                        self.stack.push(m);
                    }
                }
            }
        }
    }

    /// Size of the frontier region of cell `k`, 0 if `k` is not a frontier cell.
    pub fn region_size(&self, k: usize) -> usize {
        match self.label[k] {
            0 => 0,
            l => self.sizes[l as usize - 1],
        }
    }

    /// Number of regions.
    pub fn regions(&self) -> usize {
        self.sizes.len()
    }
}

/// The nearest frontier cell by BFS distance (ties: BFS order), preferring regions of at
/// least `min_size` cells; `None` when no frontier cell is reachable. The start cell itself
/// is never chosen: standing on a frontier, the way on is to one of its neighbours (or to
/// look around).
pub fn nearest_frontier(bfs: &Bfs, frontiers: &Frontiers, min_size: usize) -> Option<usize> {
    let frontier =
        |k: &&u32| bfs.dist(**k as usize) != Some(0) && frontiers.region_size(**k as usize) > 0;
    let big = bfs
        .order()
        .iter()
        .filter(frontier)
        .find(|k| frontiers.region_size(**k as usize) >= min_size);
    big.or_else(|| bfs.order().iter().find(frontier))
        .map(|k| *k as usize)
}

/// What the planner is heading for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Goal {
    /// A remembered apple at (x, y).
    Apple(f32, f32),
    /// A frontier cell.
    Frontier,
}

/// The frontier-exploration agent (module header).
pub struct FrontierAgent {
    cfg: FrontierConfig,
    sensor: RangeSensor,
    map: OccupancyGrid,
    /// One reading per ray, reused.
    ranges: Vec<f32>,
    /// Apples seen and not known to be gone, (x, y).
    apples: Vec<(f32, f32)>,
    /// Apples in view this step.
    visible: Vec<(f32, f32)>,
    bfs: Bfs,
    frontiers: Frontiers,
    path: Vec<u32>,
    level: u32,
    /// Positions of the last `STUCK_STEPS` steps (ring), for stuck detection.
    recent: [(f32, f32); STUCK_STEPS],
    steps: usize,
    /// Steps of backing off left after being stuck.
    escape: u32,
    /// Times the planner got stuck this episode.
    stuck_events: u32,
    /// The frontier cell pursued at the last step.
    goal: Option<usize>,
    /// Consecutive steps turned on the spot for want of a goal.
    idle_turns: u32,
}

/// Agent steps of one full turn on the spot: 360° / (4 frames × 2.112°).
const FULL_TURN_STEPS: u32 = 43;

/// Steps over which too little progress while walking counts as stuck.
const STUCK_STEPS: usize = 8;
/// Progress below this over `STUCK_STEPS` walking steps is stuck, world units.
const STUCK_DIST: f32 = 8.0;

impl FrontierAgent {
    /// A planner with `cfg` (the map is sized at each episode start).
    pub fn new(cfg: FrontierConfig) -> FrontierAgent {
        let sensor = RangeSensor::new(cfg.rays, cfg.max_range);
        FrontierAgent {
            ranges: vec![0.0; sensor.rays()],
            sensor,
            map: OccupancyGrid::new(1.0, 1.0, cfg.cell),
            cfg,
            apples: Vec::new(),
            visible: Vec::new(),
            bfs: Bfs::default(),
            frontiers: Frontiers::default(),
            path: Vec::new(),
            level: 0,
            recent: [(0.0, 0.0); STUCK_STEPS],
            steps: 0,
            escape: 0,
            stuck_events: 0,
            goal: None,
            idle_turns: 0,
        }
    }

    /// The occupancy grid as built so far.
    pub fn map(&self) -> &OccupancyGrid {
        &self.map
    }

    /// Apples seen and not known to be gone, (x, y).
    pub fn remembered_apples(&self) -> &[(f32, f32)] {
        &self.apples
    }

    /// Times the planner got stuck against a wall this episode (and backed off).
    pub fn stuck_events(&self) -> u32 {
        self.stuck_events
    }

    fn new_map(&mut self, grid: &Grid) {
        let (w, h) = grid.extent();
        if self.map.cols() * self.map.rows() == 0
            || self.map.cols() != (w / self.cfg.cell).ceil() as usize
            || self.map.rows() != (h / self.cfg.cell).ceil() as usize
        {
            self.map = OccupancyGrid::new(w, h, self.cfg.cell);
        } else {
            self.map.reset();
        }
        self.apples.clear();
        self.path.clear();
        self.escape = 0;
        self.goal = None;
    }

    /// Steps (1) and (2) of the module header.
    fn sense(&mut self, world: &World, (x, y, z): (f32, f32, f32), yaw: f32) {
        let grid = world.grid();
        self.sensor.scan(grid, x, y, yaw, &mut self.ranges);
        for k in 0..self.ranges.len() {
            let angle = self.sensor.angle(k, yaw);
            self.map
                .integrate_ray(x, y, angle, self.ranges[k], self.cfg.max_range);
        }
        self.visible.clear();
        visible_apples(
            grid,
            world.apples(),
            x,
            y,
            yaw,
            self.cfg.max_range,
            &mut self.visible,
        );
        // A sight line to an apple is free space.
        for &(ax, ay) in &self.visible {
            let (dx, dy) = (ax - x, ay - y);
            let (bearing, dist) = (dy.atan2(dx).to_degrees(), dx.hypot(dy));
            // max_range = dist: the ray ends at the apple without hitting a wall.
            self.map.integrate_ray(x, y, bearing, dist, dist);
        }
        // Forget apples that should be in view but are not (picked up), or that we touch.
        let (visible, range) = (&self.visible, self.cfg.max_range);
        self.apples.retain(|&(ax, ay)| {
            let gone = in_view(grid, x, y, yaw, ax, ay, range)
                && !visible.iter().any(|v| same(*v, (ax, ay)));
            !gone && !touches(x - ax, y - ay, z - APPLE_Z)
        });
        for &v in &self.visible {
            if !self.apples.iter().any(|a| same(*a, v)) {
                self.apples.push(v);
            }
        }
    }

    /// Steps (3) and (4): the goal cell and what it is, or `None` when nothing is left.
    fn choose_goal(&mut self, start: (i64, i64)) -> Option<(usize, Goal)> {
        self.bfs.run(&self.map, start);
        let apple = self
            .apples
            .iter()
            .filter_map(|&(ax, ay)| {
                let (i, j) = self.map.cell_of(ax, ay);
                let k = self.map.index(i, j)?;
                Some((self.bfs.dist(k)?, k, ax, ay))
            })
            .min_by_key(|&(d, ..)| d);
        if let Some((_, k, ax, ay)) = apple {
            return Some((k, Goal::Apple(ax, ay)));
        }
        // Arrived at the frontier cell pursued so far and its unknown neighbours are still
        // unknown: they cannot be seen from here (behind a corner), so they are given up.
        if let Some(goal) = self.goal.filter(|&g| self.bfs.dist(g) == Some(0)) {
            let (i, j) = self.map.coords(goal);
            for (di, dj) in NEIGHBOURS_4 {
                if self.map.get(i + di, j + dj) == Occupancy::Unknown {
                    self.map.set(i + di, j + dj, Occupancy::Occupied);
                }
            }
        }
        self.frontiers.label(&self.map);
        let k = nearest_frontier(&self.bfs, &self.frontiers, self.cfg.min_frontier)?;
        Some((k, Goal::Frontier))
    }

    /// Whether a body of half-width `clearance` can go straight from (x0, y0) to (x1, y1)
    /// over free cells.
    fn clear_line(&self, (x0, y0): (f32, f32), (x1, y1): (f32, f32)) -> bool {
        let (dx, dy) = (x1 - x0, y1 - y0);
        let len = dx.hypot(dy);
        if len < 1e-3 {
            return true;
        }
        let (ux, uy) = (dx / len, dy / len);
        let c = self.cfg.clearance;
        [0.0, c, -c].iter().all(|&off| {
            let (ox, oy) = (x0 - uy * off, y0 + ux * off);
            let mut clear = true;
            walk_cells(ox, oy, ux, uy, len, self.map.cell, |i, j| {
                clear &= self.map.get(i, j) == Occupancy::Free;
            });
            clear
        })
    }

    /// Step (5): the point to head for along `self.path`.
    fn aim(&self, from: (f32, f32), goal: Goal) -> (f32, f32) {
        let last = self.path.len() - 1;
        let centre = |n: usize| {
            let (i, j) = self.map.coords(self.path[n] as usize);
            self.map.centre(i, j)
        };
        if let Goal::Apple(ax, ay) = goal {
            if last <= self.cfg.lookahead && self.clear_line(from, (ax, ay)) {
                return (ax, ay);
            }
        }
        let far = last.min(self.cfg.lookahead);
        (2..=far)
            .rev()
            .map(centre)
            .find(|&p| self.clear_line(from, p))
            .unwrap_or_else(|| centre(far.min(1)))
    }

    /// Step (6) plus stuck handling.
    fn steer(&mut self, (x, y): (f32, f32), yaw: f32, (tx, ty): (f32, f32)) -> Action {
        let err = wrap_deg((ty - y).atan2(tx - x).to_degrees() - yaw);
        if err.abs() > self.cfg.turn_threshold_deg {
            return if err > 0.0 {
                Action::LookLeft
            } else {
                Action::LookRight
            };
        }
        let (ox, oy) = self.recent[self.steps % STUCK_STEPS];
        if self.steps >= STUCK_STEPS && (x - ox).hypot(y - oy) < STUCK_DIST {
            self.stuck_events += 1;
            self.escape = 4;
            return Action::Backward;
        }
        Action::Forward
    }
}

/// Two apple positions are the same apple (apples sit on distinct cell centres).
fn same(a: (f32, f32), b: (f32, f32)) -> bool {
    (a.0 - b.0).abs() < 1.0 && (a.1 - b.1).abs() < 1.0
}

impl Agent for FrontierAgent {
    fn begin_episode(&mut self, world: &World, _seed: u64) -> Result<(), EvalError> {
        self.new_map(world.grid());
        self.level = world.ground_truth().level;
        self.steps = 0;
        self.stuck_events = 0;
        self.idle_turns = 0;
        Ok(())
    }

    fn act(&mut self, observation: &Observation<'_>) -> Result<Action, EvalError> {
        let world = observation.world;
        let truth = world.ground_truth();
        if truth.level != self.level {
            self.level = truth.level;
            self.new_map(world.grid());
        }
        let (x, y, yaw) = (truth.x, truth.y, truth.yaw_deg);
        self.sense(world, (x, y, truth.z), yaw);
        let action = if self.escape > 0 {
            // Back off, then side-step, away from whatever blocked the last walk.
            self.escape -= 1;
            if self.escape >= 2 {
                Action::Backward
            } else if self.stuck_events.is_multiple_of(2) {
                Action::StrafeLeft
            } else {
                Action::StrafeRight
            }
        } else {
            let start = self.map.cell_of(x, y);
            match self.choose_goal(start) {
                Some((goal_cell, goal)) => {
                    self.goal = (goal == Goal::Frontier).then_some(goal_cell);
                    self.idle_turns = 0;
                    self.bfs.path_to(goal_cell, &mut self.path);
                    let target = self.aim((x, y), goal);
                    self.steer((x, y), yaw, target)
                }
                None => {
                    // No frontier in reach: look around on the spot (the scan fills the
                    // map); after a full turn, everything reachable is explored and no
                    // apple is left in memory, so forget the map and explore again.
                    self.goal = None;
                    self.idle_turns += 1;
                    if self.idle_turns > FULL_TURN_STEPS {
                        self.new_map(world.grid());
                        self.idle_turns = 0;
                    }
                    Action::LookLeft
                }
            }
        };
        // Only walking steps count towards stuck detection.
        if action == Action::Forward {
            self.recent[self.steps % STUCK_STEPS] = (x, y);
            self.steps += 1;
        } else {
            self.steps = 0;
        }
        Ok(action)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Occupancy::{Free as F, Occupied as O, Unknown as U};

    fn grid_from(rows: &[&[Occupancy]]) -> OccupancyGrid {
        // rows[0] is the top (largest j).
        let h = rows.len();
        let w = rows[0].len();
        let mut map = OccupancyGrid::new(w as f32 * 25.0, h as f32 * 25.0, 25.0);
        for (r, row) in rows.iter().enumerate() {
            for (i, &s) in row.iter().enumerate() {
                map.set(i as i64, (h - 1 - r) as i64, s);
            }
        }
        map
    }

    #[test]
    fn ray_integration_marks_free_cells_and_the_hit() {
        let mut map = OccupancyGrid::new(200.0, 100.0, 25.0);
        assert_eq!((map.cols(), map.rows()), (8, 4));
        // From (12.5, 12.5) east, hitting something at x = 99 (inside cell i = 3).
        map.integrate_ray(12.5, 12.5, 0.0, 86.5, 800.0);
        assert_eq!(map.get(0, 0), F);
        assert_eq!(map.get(1, 0), F);
        assert_eq!(map.get(2, 0), F);
        assert_eq!(map.get(3, 0), O, "the hit point's cell");
        assert_eq!(map.get(4, 0), U, "beyond the hit");
        assert_eq!(map.get(0, 1), U, "beside the ray");
        // A ray that reaches max range marks no hit.
        map.integrate_ray(12.5, 37.5, 0.0, 150.0, 150.0);
        assert_eq!((map.get(5, 1), map.get(6, 1), map.get(7, 1)), (F, F, U));
        // Free never overwrites occupied.
        map.integrate_ray(12.5, 12.5, 0.0, 150.0, 800.0);
        assert_eq!(map.get(3, 0), O);
        assert_eq!(map.get(-1, 0), O, "outside is occupied");
    }

    #[test]
    fn frontier_regions_and_nearest_by_bfs() {
        // j = 3 (top) … j = 0 (bottom); the agent at (0, 0).
        let map = grid_from(&[
            &[O, O, O, O, O, O],
            &[F, F, F, F, F, U],
            &[F, O, O, O, F, U],
            &[F, F, U, O, F, F],
        ]);
        // Frontier cells: (1,0) next to unknown (2,0); (4,2) next to (5,2); (4,1) and (5,0)
        // next to (5,1). The last three touch diagonally: one region of 3.
        assert!(map.is_frontier(1, 0) && map.is_frontier(4, 2) && map.is_frontier(4, 1));
        assert!(map.is_frontier(5, 0));
        assert!(!map.is_frontier(0, 0) && !map.is_frontier(4, 0) && !map.is_frontier(2, 0));
        let mut frontiers = Frontiers::default();
        frontiers.label(&map);
        assert_eq!(frontiers.regions(), 2);
        let k = |i, j| map.index(i, j).unwrap();
        assert_eq!(frontiers.region_size(k(1, 0)), 1);
        assert_eq!(frontiers.region_size(k(4, 1)), 3);
        assert_eq!(frontiers.region_size(k(0, 0)), 0);
        let mut bfs = Bfs::default();
        bfs.run(&map, (0, 0));
        assert_eq!(bfs.dist(k(1, 0)), Some(1));
        // (4,1) is reached around the top: (0,0)→(0,1)→(0,2)→(1,2)…(4,2)→(4,1): 7 steps.
        assert_eq!(bfs.dist(k(4, 2)), Some(6));
        assert_eq!(bfs.dist(k(4, 1)), Some(7));
        assert_eq!(
            bfs.dist(k(2, 0)),
            None,
            "unknown cells are not walked through"
        );
        assert_eq!(nearest_frontier(&bfs, &frontiers, 1), Some(k(1, 0)));
        assert_eq!(bfs.dist(k(5, 0)), Some(9));
        // Preferring regions of ≥ 2 cells skips the single cell next door.
        assert_eq!(nearest_frontier(&bfs, &frontiers, 2), Some(k(4, 2)));
        // No region is that large: fall back to the nearest of any size.
        assert_eq!(nearest_frontier(&bfs, &frontiers, 9), Some(k(1, 0)));
        let mut path = Vec::new();
        bfs.path_to(k(4, 1), &mut path);
        let cells: Vec<(i64, i64)> = path.iter().map(|&c| map.coords(c as usize)).collect();
        assert_eq!(
            cells,
            vec![
                (0, 0),
                (0, 1),
                (0, 2),
                (1, 2),
                (2, 2),
                (3, 2),
                (4, 2),
                (4, 1)
            ]
        );
        // Standing on the frontier cell (1,0), the next one is chosen, never the start.
        let mut from_frontier = Bfs::default();
        from_frontier.run(&map, (1, 0));
        // (1,0) → (0,0) → (0,1) → (0,2) → (1,2) → (2,2) → (3,2) → (4,2).
        assert_eq!(from_frontier.dist(k(4, 2)), Some(7));
        assert_eq!(
            nearest_frontier(&from_frontier, &frontiers, 1),
            Some(k(4, 2))
        );
    }

    #[test]
    fn no_frontier_when_everything_is_known() {
        let map = grid_from(&[&[O, O, O], &[F, F, O]]);
        let mut frontiers = Frontiers::default();
        frontiers.label(&map);
        let mut bfs = Bfs::default();
        bfs.run(&map, (0, 0));
        assert_eq!(nearest_frontier(&bfs, &frontiers, 1), None);
    }
}
