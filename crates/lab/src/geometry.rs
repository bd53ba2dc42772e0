//! The maze as the world sees it: open and solid cells, their themes, and the
//! conversions between cells and world coordinates (ENV_SPEC §3). Physics, the
//! renderer and the ground truth all read this one grid, so they cannot disagree.

use maze::Maze;

/// Side of one maze cell in world units (DMLab `kGridWidth`).
pub const CELL_SIZE: f32 = 100.0;
/// Walls are 100 units high (one cell, ENV_SPEC §3).
pub const WALL_HEIGHT: f32 = 100.0;
/// Top of the floor slab.
pub const FLOOR_Z: f32 = 1.0;

/// Index of a texture theme: 0 is the default theme (corridors, doorways),
/// 1..=26 are the room variations `A`..`Z`.
pub type ThemeIndex = u8;

/// The open/solid layout of one level plus each open cell's theme.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Grid {
    /// Rows (the maze text's line count).
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// Row-major: `true` where the cell is open (anything but `*`).
    open: Vec<bool>,
    /// Row-major theme index per cell (0 for walls and corridors).
    theme: Vec<ThemeIndex>,
}

impl Grid {
    /// Builds the grid from a maze's entity and variations layers.
    pub fn from_maze(maze: &Maze) -> Grid {
        let open = maze.entity.iter().map(|&c| c != b'*').collect();
        let theme = maze
            .variations
            .iter()
            .map(|&c| {
                if c.is_ascii_uppercase() {
                    c - b'A' + 1
                } else {
                    0
                }
            })
            .collect();
        Grid {
            height: maze.height,
            width: maze.width,
            open,
            theme,
        }
    }

    /// Builds a grid from text rows (`*` wall, anything else open, default theme);
    /// for hand-made test mazes.
    pub fn from_rows(rows: &[&str]) -> Grid {
        let height = rows.len();
        let width = rows.first().map_or(0, |r| r.len());
        assert!(
            rows.iter().all(|r| r.len() == width),
            "rows of unequal length"
        );
        let open = rows
            .iter()
            .flat_map(|r| r.bytes().map(|c| c != b'*'))
            .collect();
        Grid {
            height,
            width,
            open,
            theme: vec![0; height * width],
        }
    }

    /// Whether cell (row, col) is open; anything outside the map is solid.
    #[inline]
    pub fn is_open(&self, row: i64, col: i64) -> bool {
        row >= 0
            && col >= 0
            && (row as usize) < self.height
            && (col as usize) < self.width
            && self.open[row as usize * self.width + col as usize]
    }

    /// Openness of every cell of row `row`, west to east; empty outside the map.
    #[inline]
    pub fn open_row(&self, row: i64) -> &[bool] {
        if (0..self.height as i64).contains(&row) {
            &self.open[row as usize * self.width..][..self.width]
        } else {
            &[]
        }
    }

    /// Theme of cell (row, col); 0 outside the map.
    #[inline]
    pub fn theme(&self, row: i64, col: i64) -> ThemeIndex {
        if row >= 0 && col >= 0 && (row as usize) < self.height && (col as usize) < self.width {
            self.theme[row as usize * self.width + col as usize]
        } else {
            0
        }
    }

    /// Whether the world point (x, y) lies in an open cell.
    #[inline]
    pub fn is_open_at(&self, x: f32, y: f32) -> bool {
        let (row, col) = self.cell_at(x, y);
        self.is_open(row, col)
    }

    /// The (row, col) containing world point (x, y): row = H−1−⌊y/100⌋, col = ⌊x/100⌋.
    /// May lie outside the map.
    #[inline]
    pub fn cell_at(&self, x: f32, y: f32) -> (i64, i64) {
        let col = (x / CELL_SIZE).floor() as i64;
        let row = self.height as i64 - 1 - (y / CELL_SIZE).floor() as i64;
        (row, col)
    }

    /// World (x, y) of the centre of cell (row, col): x = 100·col + 50, y = 100·(H−1−row) + 50.
    #[inline]
    pub fn cell_centre(&self, row: usize, col: usize) -> (f32, f32) {
        (
            CELL_SIZE * col as f32 + CELL_SIZE / 2.0,
            CELL_SIZE * (self.height - 1 - row) as f32 + CELL_SIZE / 2.0,
        )
    }

    /// World extent in x (east) and y (north).
    pub fn extent(&self) -> (f32, f32) {
        (
            CELL_SIZE * self.width as f32,
            CELL_SIZE * self.height as f32,
        )
    }
}

/// Floor and wall texture of one theme (indices into `textures::FLOOR_NAMES` / `textures::WALL_NAMES`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Theme {
    /// Index into the 20 MISHMASH floor textures.
    pub floor: u8,
    /// Index into the 20 MISHMASH wall textures.
    pub wall: u8,
}

/// The themes of a level: entry 0 is the default theme, entries 1..=26 the variations.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Themes(pub [Theme; 27]);

impl Themes {
    /// The default theme (first floor, first wall: ENV_SPEC §4) everywhere.
    pub fn all_default() -> Themes {
        Themes([Theme { floor: 0, wall: 0 }; 27])
    }

    /// The theme of a theme index.
    #[inline]
    pub fn get(&self, index: ThemeIndex) -> Theme {
        self.0[index as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_centre_and_cell_at_agree_with_env_spec() {
        let grid = Grid::from_rows(&["***", "* *", "***"]);
        // Row 1, col 1 of a 3×3 map: x = 150, y = 100·(3−1−1)+50 = 150.
        assert_eq!(grid.cell_centre(1, 1), (150.0, 150.0));
        assert_eq!(grid.cell_at(150.0, 150.0), (1, 1));
        // Row 0 is north: y in [200, 300).
        assert_eq!(grid.cell_at(10.0, 250.0), (0, 0));
        assert!(grid.is_open(1, 1));
        assert!(!grid.is_open(0, 1));
        assert!(!grid.is_open(-1, 1));
        assert!(!grid.is_open(1, 3));
    }
}
