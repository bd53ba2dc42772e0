//! Coverage metrics (beyond the thesis, which reports only returns): which floor cells of a
//! level the agent stood in and which it saw, so exploration can be compared directly.
//! "Seen" follows the renderer: one ray per image column of the 90° field of view, cast
//! with the renderer's own caster [`lab::render::cast_ray`], marks the cells it crosses up
//! to the first wall.

use lab::geometry::{Grid, CELL_SIZE};
use lab::render::cast_ray;

use crate::raster::walk_cells;

/// Visited and seen floor cells of one level.
pub struct Coverage {
    height: usize,
    width: usize,
    /// Row-major: open cell (`*` is solid, anything else floor).
    open: Vec<bool>,
    /// Row-major: the player's origin has been in this cell.
    visited: Vec<bool>,
    /// Row-major: a view ray crossed this cell.
    seen: Vec<bool>,
    floor: usize,
    /// Per image column: angle to the view axis, degrees, + = left (the renderer's pinhole).
    column_angles: Vec<f32>,
    /// Ray length cap: the map's diagonal.
    max_dist: f32,
}

impl Coverage {
    /// Tracks `grid`'s floor cells as seen through an image `columns` pixels wide
    /// (96 for the agent's view: one ray per rendered column).
    pub fn new(grid: &Grid, columns: usize) -> Coverage {
        let (height, width) = (grid.height, grid.width);
        let open: Vec<bool> = (0..height * width)
            .map(|k| grid.is_open((k / width) as i64, (k % width) as i64))
            .collect();
        let floor = open.iter().filter(|&&o| o).count();
        // Focal length f = W/2 (90° FOV, ENV_SPEC §10); column c looks along slope (c + ½ − W/2)/f.
        let half = columns as f32 / 2.0;
        let column_angles = (0..columns)
            .map(|c| -((c as f32 + 0.5 - half) / half).atan().to_degrees())
            .collect();
        let (ex, ey) = grid.extent();
        Coverage {
            height,
            width,
            open,
            visited: vec![false; height * width],
            seen: vec![false; height * width],
            floor,
            column_angles,
            max_dist: ex.hypot(ey),
        }
    }

    /// Row-major index of the floor cell containing y-up cell (i, j), if it is one.
    fn floor_index(&self, i: i64, j: i64) -> Option<usize> {
        let row = self.height as i64 - 1 - j;
        let inside =
            i >= 0 && row >= 0 && (i as usize) < self.width && (row as usize) < self.height;
        let k = inside.then(|| row as usize * self.width + i as usize)?;
        self.open[k].then_some(k)
    }

    /// The player's origin is at (x, y).
    pub fn visit(&mut self, x: f32, y: f32) {
        let (i, j) = (
            (x / CELL_SIZE).floor() as i64,
            (y / CELL_SIZE).floor() as i64,
        );
        if let Some(k) = self.floor_index(i, j) {
            self.visited[k] = true;
        }
    }

    /// The eye at (x, y) looks along `yaw_deg`: marks the cells every column's ray crosses.
    pub fn look(&mut self, grid: &Grid, x: f32, y: f32, yaw_deg: f32) {
        for c in 0..self.column_angles.len() {
            let angle = yaw_deg + self.column_angles[c];
            let dist = cast_ray(grid, x, y, angle, self.max_dist);
            let (sin, cos) = angle.to_radians().sin_cos();
            // The hit face lies 1 unit inside the last open cell, so the walk ends in floor.
            walk_cells(x, y, cos, sin, dist, CELL_SIZE, |i, j| {
                if let Some(k) = self.floor_index(i, j) {
                    self.seen[k] = true;
                }
            });
        }
    }

    /// Floor cells of the level.
    pub fn floor_cells(&self) -> usize {
        self.floor
    }

    /// Fraction of floor cells visited, in [0, 1].
    pub fn visited_fraction(&self) -> f64 {
        fraction(&self.visited, self.floor)
    }

    /// Fraction of floor cells seen, in [0, 1].
    pub fn seen_fraction(&self) -> f64 {
        fraction(&self.seen, self.floor)
    }
}

fn fraction(marks: &[bool], floor: usize) -> f64 {
    if floor == 0 {
        return 0.0;
    }
    marks.iter().filter(|&&m| m).count() as f64 / floor as f64
}

/// Targets found per minute of episode time: found / (frames / 60 fps / 60 s).
pub fn targets_per_minute(found: u32, frames: u64) -> f64 {
    if frames == 0 {
        return 0.0;
    }
    f64::from(found) * 3600.0 / frames as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Z-shaped corridor of 7 floor cells: (1,1) (1,2) (1,3) / (2,3) / (3,1) (3,2) (3,3).
    const ROWS: [&str; 5] = ["*****", "*...*", "***.*", "*...*", "*****"];

    fn centre(grid: &Grid, row: usize, col: usize) -> (f32, f32) {
        grid.cell_centre(row, col)
    }

    #[test]
    fn visited_counts_floor_cells_once() {
        let grid = Grid::from_rows(&ROWS);
        let mut cov = Coverage::new(&grid, 96);
        assert_eq!(cov.floor_cells(), 7);
        let (x, y) = centre(&grid, 1, 1);
        cov.visit(x, y);
        cov.visit(x + 10.0, y);
        assert!((cov.visited_fraction() - 1.0 / 7.0).abs() < 1e-12);
        let (x, y) = centre(&grid, 2, 3);
        cov.visit(x, y);
        cov.visit(-500.0, 3.0); // outside the map: ignored
        assert!((cov.visited_fraction() - 2.0 / 7.0).abs() < 1e-12);
    }

    #[test]
    fn seen_stops_at_walls() {
        let grid = Grid::from_rows(&ROWS);
        let mut cov = Coverage::new(&grid, 96);
        // From (1,1) = (150, 350) looking east: the top corridor, and (2,3) through the rays
        // 11.3°..18.1° below the axis (they cross y = 300 at x in [300, 400] after clearing
        // the south slab of (1,2), which ends at x = 300); (3,3) is hidden behind (2,2).
        let (x, y) = centre(&grid, 1, 1);
        cov.look(&grid, x, y, 0.0);
        assert!(
            (cov.seen_fraction() - 4.0 / 7.0).abs() < 1e-12,
            "{}",
            cov.seen_fraction()
        );
        // From (3,3) = (350, 150) looking west: the bottom corridor; rays up-left end on the
        // north slab of (3,2) at y = 199 before reaching (2,3).
        let (x, y) = centre(&grid, 3, 3);
        cov.look(&grid, x, y, 180.0);
        assert!(
            (cov.seen_fraction() - 1.0).abs() < 1e-12,
            "{}",
            cov.seen_fraction()
        );
    }

    #[test]
    fn facing_a_wall_sees_only_its_own_cell() {
        let grid = Grid::from_rows(&ROWS);
        let mut cov = Coverage::new(&grid, 96);
        let (x, y) = centre(&grid, 1, 1);
        // Looking west from (1,1): the wall is 49 units away; the FOV spans ±45°, so
        // every ray ends inside (1,1).
        cov.look(&grid, x, y, 180.0);
        assert!(
            (cov.seen_fraction() - 1.0 / 7.0).abs() < 1e-12,
            "{}",
            cov.seen_fraction()
        );
    }

    #[test]
    fn targets_per_minute_by_hand() {
        // 8 targets in a 90 s episode (5400 frames): 8 / 1.5 min.
        assert!((targets_per_minute(8, 5400) - 8.0 / 1.5).abs() < 1e-12);
        assert_eq!(targets_per_minute(3, 0), 0.0);
    }
}
