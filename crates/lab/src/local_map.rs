//! The local-map ground truth of the thesis' map-prediction auxiliary task
//! (thesis §4, Table 5-2): a small occupancy image of the maze around the agent,
//! sampled from the same [`Grid`] the physics and renderer use.

use crate::geometry::Grid;
use crate::task::LocalMapConfig;

/// Writes the `size × size` local map around (x, y) into `out` (row-major, row 0
/// at the top): 1.0 where the pixel centre lies in a `*` cell or outside the map,
/// 0.0 on open floor.
///
/// North-up (allocentric, the default): up = +y, right = +x, pixel (r, c) centre at
/// (x + (c + ½ − size/2)·u, y + (size/2 − r − ½)·u) with u = `units_per_pixel`, so
/// the agent sits at the image centre. Heading-up: the same offsets are taken
/// along the agent's forward (up) and right axes (ENV_SPEC §9.2 vectors).
///
/// `out.len()` must be `size²` (checked by the callers that take user buffers).
pub fn local_map(grid: &Grid, x: f32, y: f32, yaw_deg: f32, cfg: &LocalMapConfig, out: &mut [f32]) {
    let n = cfg.size;
    debug_assert_eq!(out.len(), n * n);
    let u = cfg.units_per_pixel;
    let half = n as f32 / 2.0;
    if !cfg.heading_up && n <= 256 {
        north_up(grid, x, y, cfg, out);
        return;
    }
    // Map axes in world coordinates: `east` = image right, `north` = image up.
    let (east, north) = if cfg.heading_up {
        let yaw = yaw_deg.to_radians();
        ([yaw.sin(), -yaw.cos()], [yaw.cos(), yaw.sin()])
    } else {
        ([1.0, 0.0], [0.0, 1.0])
    };
    for (r, row) in out.chunks_exact_mut(n).enumerate() {
        let v = (half - r as f32 - 0.5) * u;
        for (c, px) in row.iter_mut().enumerate() {
            let h = (c as f32 + 0.5 - half) * u;
            let wx = x + h * east[0] + v * north[0];
            let wy = y + h * east[1] + v * north[1];
            *px = if grid.is_open_at(wx, wy) { 0.0 } else { 1.0 };
        }
    }
}

/// The north-up map: pixel columns are world columns and rows world rows, so each
/// column's cell is looked up once, and a row in the same cell row as the one above it
/// is a copy of it (same sample points as the general path). `cfg.size` ≤ 256.
fn north_up(grid: &Grid, x: f32, y: f32, cfg: &LocalMapConfig, out: &mut [f32]) {
    let (n, u) = (cfg.size, cfg.units_per_pixel);
    let half = n as f32 / 2.0;
    // Grid column of each pixel column; usize::MAX outside the map (solid).
    let mut cols = [usize::MAX; 256];
    for (c, col) in cols.iter_mut().take(n).enumerate() {
        let cell = grid.cell_at(x + (c as f32 + 0.5 - half) * u, y).1;
        if (0..grid.width as i64).contains(&cell) {
            *col = cell as usize;
        }
    }
    let mut above = None;
    for r in 0..n {
        let cell_row = grid.cell_at(x, y + (half - r as f32 - 0.5) * u).0;
        if above == Some(cell_row) {
            out.copy_within((r - 1) * n..r * n, r * n);
            continue;
        }
        above = Some(cell_row);
        let open = grid.open_row(cell_row);
        for (px, &col) in out[r * n..(r + 1) * n].iter_mut().zip(&cols) {
            *px = if open.get(col) == Some(&true) {
                0.0
            } else {
                1.0
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        // 5 × 7: world x ∈ [0, 700), y ∈ [0, 500).
        Grid::from_rows(&[
            "*******", // y 400..500
            "*   * *", // y 300..400
            "* *   *", // y 200..300
            "*     *", // y 100..200
            "*******", // y   0..100
        ])
    }

    fn render(cfg: &LocalMapConfig, x: f32, y: f32, yaw: f32) -> Vec<String> {
        let mut out = vec![0.5; cfg.size * cfg.size];
        local_map(&grid(), x, y, yaw, cfg, &mut out);
        out.chunks(cfg.size)
            .map(|r| {
                r.iter()
                    .map(|&v| {
                        if v == 1.0 {
                            '#'
                        } else if v == 0.0 {
                            '.'
                        } else {
                            '?'
                        }
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn one_pixel_per_cell_reproduces_the_maze_around_the_agent() {
        // 8 px of 100 units centred on the cell corner (300, 200): pixel centres at
        // x = 300 + (c − 3.5)·100 (columns −1..=6), y = 200 + (3.5 − r)·100 (rows −1..=6).
        let cfg = LocalMapConfig {
            size: 8,
            units_per_pixel: 100.0,
            heading_up: false,
        };
        let expected = [
            "########", // row −1 (outside)
            "########", // row 0
            "##...#.#", // row 1, after column −1 (outside)
            "##.#...#", // row 2
            "##.....#", // row 3
            "########", // row 4
            "########", // row 5 (outside)
            "########", // row 6 (outside)
        ];
        assert_eq!(render(&cfg, 300.0, 200.0, 0.0), expected);
    }

    #[test]
    fn default_scale_is_20_pixels_of_25_units() {
        // Agent at the centre of cell (3, 3) = (350, 150); 20 · 25 = 500 units across:
        // x ∈ [100, 600) = columns 1..=5, y ∈ [−100, 400), 4 pixels per cell.
        let cfg = LocalMapConfig::default();
        let mut expected = vec![];
        expected.extend(["............####...."; 4]); // row 1, columns 1..=5 = "   * "
        expected.extend(["....####............"; 4]); // row 2: " *   "
        expected.extend(["...................."; 4]); // row 3: "     "
        expected.extend(["####################"; 8]); // row 4 (wall), then outside
        assert_eq!(render(&cfg, 350.0, 150.0, 123.0), expected);
    }

    #[test]
    fn fast_north_up_path_matches_the_literal_definition() {
        let g = grid();
        for (i, cfg) in [(20, 25.0), (7, 33.0), (16, 12.5)].into_iter().enumerate() {
            let cfg = LocalMapConfig {
                size: cfg.0,
                units_per_pixel: cfg.1,
                heading_up: false,
            };
            let n = cfg.size;
            let mut out = vec![0.5; n * n];
            for k in 0..50 {
                let (x, y) = (
                    13.7 * (k * 7 + i) as f32 % 700.0,
                    9.1 * (k * 5 + i) as f32 % 500.0,
                );
                local_map(&g, x, y, 0.0, &cfg, &mut out);
                for r in 0..n {
                    for c in 0..n {
                        let wx = x + (c as f32 + 0.5 - n as f32 / 2.0) * cfg.units_per_pixel;
                        let wy = y + (n as f32 / 2.0 - r as f32 - 0.5) * cfg.units_per_pixel;
                        let slow = if g.is_open_at(wx, wy) { 0.0 } else { 1.0 };
                        assert_eq!(out[r * n + c], slow, "({x}, {y}) pixel ({r}, {c})");
                    }
                }
            }
        }
    }

    #[test]
    fn heading_up_rotates_the_view() {
        let north = LocalMapConfig {
            size: 8,
            units_per_pixel: 100.0,
            heading_up: false,
        };
        let heading = LocalMapConfig {
            heading_up: true,
            ..north
        };
        let n = render(&north, 300.0, 200.0, 0.0);
        // Facing north (yaw 90) heading-up equals north-up.
        assert_eq!(render(&heading, 300.0, 200.0, 90.0), n);
        // Facing east (yaw 0): image up = east, image right = south, i.e. the
        // north-up image rotated 90° anticlockwise: h[r][c] = n[c][7 − r].
        let h = render(&heading, 300.0, 200.0, 0.0);
        #[allow(clippy::needless_range_loop)] // r and c index two images symmetrically
        for r in 0..8 {
            for c in 0..8 {
                assert_eq!(h[r].as_bytes()[c], n[c].as_bytes()[7 - r], "({r}, {c})");
            }
        }
    }
}
