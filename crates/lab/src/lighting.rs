//! The map's light (ENV_SPEC §3): DeepMind Lab bakes a light map from a point light at
//! z = 70 in every open cell with (H − 1 − row + col) even, of brightness 5 × U{10..19},
//! plus a world ambient of 100 [TTL][TLE]. Its sky light comes from straight overhead, so
//! it adds nothing to walls and nothing that depends on a wall's direction: a wall's
//! brightness must not tell the agent which way it faces (a compass DeepMind Lab does not
//! have). This module evaluates that light the way q3map2 does for a point light —
//! `ambient + scale · intensity · cos θ / d²`, blocked by walls, clamped to 255 — and the
//! renderer samples it smoothly (bilinear on the floor, piecewise linear along walls).
//!
//! INFERRED: q3map2's constants (point scale 7500, overbright handling) and the exact
//! light-map resolution are not in the level sources; the constants below give lit cells
//! ≈ 1.0 and the darkest open floor ≈ 0.6 of full brightness. Walls are sampled at the
//! eye's height (z = 50) only, so they do not darken towards the floor.

use rand::Rng;

use crate::geometry::{Grid, CELL_SIZE};
use crate::render::cast_ray;

/// Height of every point light [TTL].
pub const LIGHT_Z: f32 = 70.0;
/// World ambient light, in light-map units of 255 [TLE].
pub const AMBIENT: f32 = 100.0;
/// q3map2's point-light scale (INFERRED): light = intensity · this · cos θ / d².
pub const POINT_SCALE: f32 = 7500.0;
/// Lights farther than this add less than 3/255 and are skipped.
pub const RANGE: f32 = 250.0;

/// One point light of a level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// East.
    pub x: f32,
    /// North.
    pub y: f32,
    /// Brightness, 5 × U{10..19} = 50..=95.
    pub intensity: f32,
}

/// The level's lights: one in every open cell with (H − 1 − row + col) even, brightness
/// 5 × U{10..19} drawn from `rng` in row-major cell order.
pub fn place(grid: &Grid, rng: &mut impl Rng) -> Vec<Light> {
    let mut lights = vec![];
    for row in 0..grid.height {
        for col in 0..grid.width {
            if grid.is_open(row as i64, col as i64) && (grid.height - 1 - row + col) & 1 == 0 {
                let (x, y) = grid.cell_centre(row, col);
                lights.push(Light {
                    x,
                    y,
                    intensity: 5.0 * rng.gen_range(10..20) as f32,
                });
            }
        }
    }
    lights
}

/// Light (0..=255) at point `p` of a surface with unit normal `n`. `p` must lie in an open
/// cell, outside the wall slabs (the renderer nudges its samples off the walls).
pub fn light_at(grid: &Grid, lights: &[Light], p: [f32; 3], n: [f32; 3]) -> u8 {
    light_with(lights, p, n, |l, horizontal| {
        visible(grid, p, l, horizontal)
    })
}

/// [`light_at`] with the wall test given: `seen((x, y), horizontal distance)` says whether the
/// light at (x, y) is visible from `p` (the renderer traces its own cell table).
pub fn light_with(
    lights: &[Light],
    p: [f32; 3],
    n: [f32; 3],
    seen: impl Fn((f32, f32), f32) -> bool,
) -> u8 {
    let mut total = AMBIENT;
    for l in lights {
        let d = [l.x - p[0], l.y - p[1], LIGHT_Z - p[2]];
        let horizontal = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if horizontal > RANGE {
            continue;
        }
        let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let cos = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / d2.sqrt();
        if cos <= 0.0 || !seen((l.x, l.y), horizontal) {
            continue;
        }
        total += POINT_SCALE * l.intensity * cos / d2;
    }
    total.round().clamp(0.0, 255.0) as u8
}

/// Whether the light at (x, y) (z = 70, below the 100-high walls) is seen from `p`: no wall
/// face between them in plan view.
fn visible(grid: &Grid, p: [f32; 3], light: (f32, f32), horizontal: f32) -> bool {
    if horizontal < 1e-3 {
        return true;
    }
    let yaw = (light.1 - p[1]).atan2(light.0 - p[0]).to_degrees();
    cast_ray(grid, p[0], p[1], yaw, horizontal) >= horizontal - 1e-2
}

/// Where the renderer samples a cell's floor: 3 × 3 points (corners, edge midpoints, centre)
/// at z = 1, each nudged this far into the cell so that it lies outside any wall slab.
pub const FLOOR_NUDGE: f32 = 1.5;
/// Samples along each wall face (at 0, ¼, ½, ¾, 1 of its width), at z = 50.
pub const WALL_SAMPLES: usize = 5;

/// World (x, y) of floor sample (i, j) ∈ {0, 1, 2}² of the cell whose south-west corner is
/// (x0, y0) (i east, j north).
pub fn floor_sample(x0: f32, y0: f32, i: usize, j: usize) -> (f32, f32) {
    let at = |k: usize| match k {
        0 => FLOOR_NUDGE,
        1 => CELL_SIZE / 2.0,
        _ => CELL_SIZE - FLOOR_NUDGE,
    };
    (x0 + at(i), y0 + at(j))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn lights_sit_on_the_checkerboard_with_dmlab_brightness() {
        let g = Grid::from_rows(&["*****", "*   *", "*   *", "*****"]);
        let lights = place(&g, &mut rand_pcg::Pcg64::seed_from_u64(1));
        // H = 4: open (row, col) with (3 − row + col) even: (1, 2), (2, 1), (2, 3).
        let at: Vec<(f32, f32)> = lights.iter().map(|l| (l.x, l.y)).collect();
        assert_eq!(at, vec![(250.0, 250.0), (150.0, 150.0), (350.0, 150.0)]);
        for l in &lights {
            assert!((50.0..=95.0).contains(&l.intensity) && l.intensity % 5.0 == 0.0);
        }
    }

    #[test]
    fn light_falls_off_smoothly_and_walls_block_it() {
        let g = Grid::from_rows(&["*******", "*     *", "*******"]);
        let lights = [Light {
            x: 150.0,
            y: 150.0,
            intensity: 75.0,
        }];
        let up = [0.0, 0.0, 1.0];
        let at = |x: f32| light_at(&g, &lights, [x, 150.0, 1.0], up) as i32;
        let profile: Vec<i32> = (0..9).map(|k| at(150.0 + 40.0 * k as f32)).collect();
        assert!(profile[0] > 200, "{profile:?}");
        assert!(
            profile.windows(2).all(|w| w[0] >= w[1] && w[0] - w[1] < 60),
            "not a smooth falloff: {profile:?}"
        );
        assert!(
            (*profile.last().unwrap() - AMBIENT as i32).abs() <= 1,
            "{profile:?}"
        );
        // Behind a wall: a corridor below, separated by solid row 2.
        let g2 = Grid::from_rows(&["*****", "*   *", "*****", "*   *", "*****"]);
        let lit = [Light {
            x: 150.0,
            y: 350.0,
            intensity: 95.0,
        }];
        assert_eq!(
            light_at(&g2, &lit, [150.0, 150.0, 1.0], up),
            AMBIENT as u8,
            "light through a wall"
        );
    }
}
