//! Ray casting against DMLab's wall slabs (ENV_SPEC §3): every open cell has a
//! 1-unit-thick slab along each side that borders a solid cell, so the visible face
//! sits 1 unit inside the open cell. One exact 2-D caster serves the renderer's
//! columns and the public range sensor, so what the agent sees and senses agree.

use crate::geometry::{Grid, CELL_SIZE};

/// Thickness of a wall slab inside its open cell (ENV_SPEC §3, source tag TLE).
pub const WALL_THICKNESS: f32 = 1.0;

/// Which way a hit face looks (its outward normal).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Facing {
    /// Normal +x.
    East,
    /// Normal −x.
    West,
    /// Normal +y.
    North,
    /// Normal −y.
    South,
}

/// The first wall face along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Hit {
    /// Ray parameter of the hit: origin + t · (rx, ry).
    pub t: f32,
    /// Orientation of the face.
    pub facing: Facing,
    /// The open cell the slab belongs to, as (⌊x/100⌋, ⌊y/100⌋) (y up, not the text row).
    pub cell: (i64, i64),
    /// World coordinate along the face: y for East/West faces, x for North/South.
    pub along: f32,
}

/// `sides` bit: the east (+x) neighbour is solid, so the cell has a slab on that side.
pub(crate) const EAST: u8 = 1;
/// `sides` bit: west (−x) neighbour solid.
pub(crate) const WEST: u8 = 2;
/// `sides` bit: north (+y) neighbour solid.
pub(crate) const NORTH: u8 = 4;
/// `sides` bit: south (−y) neighbour solid.
pub(crate) const SOUTH: u8 = 8;
/// `sides` bit: the cell itself is solid.
pub(crate) const SOLID_CELL: u8 = 16;

/// The `sides` bits of cell (cx, cy) (y-up cell coordinates) from a solidity test.
pub(crate) fn sides_of(solid: impl Fn(i64, i64) -> bool, cx: i64, cy: i64) -> u8 {
    let bit = |b: bool, v: u8| if b { v } else { 0 };
    bit(solid(cx + 1, cy), EAST)
        | bit(solid(cx - 1, cy), WEST)
        | bit(solid(cx, cy + 1), NORTH)
        | bit(solid(cx, cy - 1), SOUTH)
        | bit(solid(cx, cy), SOLID_CELL)
}

/// Walks the cells along origin + t·(rx, ry) (Amanatides–Woo DDA) and returns the
/// first slab face with t ≤ `max_t`, or None. `sides(cx, cy)` gives a cell's
/// [`EAST`]… bits in y-up cell coordinates. Inside each open cell, the slab towards a
/// solid x (y) neighbour starts `WALL_THICKNESS / |rx|` before the cell boundary; a
/// ray that enters a cell already inside that slab (through the other axis) hits the
/// slab's 1-unit end face at the entry point; so does one that enters inside the slab
/// of the side it moves away from. Exact for the slab geometry of ENV_SPEC §3.
#[inline(always)]
pub(crate) fn trace(
    sides: impl Fn(i64, i64) -> u8,
    (ox, oy): (f32, f32),
    (rx, ry): (f32, f32),
    max_t: f32,
    max_steps: usize,
) -> Option<Hit> {
    let mut cx = (ox / CELL_SIZE).floor() as i64;
    let mut cy = (oy / CELL_SIZE).floor() as i64;
    let (sx, sy) = (
        if rx >= 0.0 { 1 } else { -1 },
        if ry >= 0.0 { 1 } else { -1 },
    );
    // Per axis: t of the next cell boundary, t per cell, slab thickness in t.
    let axis = |o: f32, r: f32, c: i64| -> (f32, f32, f32) {
        if r == 0.0 {
            return (f32::INFINITY, 0.0, 0.0);
        }
        let inv = 1.0 / r.abs();
        let to_edge = if r > 0.0 {
            (c + 1) as f32 * CELL_SIZE - o
        } else {
            o - c as f32 * CELL_SIZE
        };
        (to_edge * inv, CELL_SIZE * inv, WALL_THICKNESS * inv)
    };
    let (mut tmax_x, tdx, slab_x) = axis(ox, rx, cx);
    let (mut tmax_y, tdy, slab_y) = axis(oy, ry, cy);
    let hit = |t: f32, facing: Facing, cell| {
        let along = match facing {
            Facing::East | Facing::West => oy + t * ry,
            Facing::North | Facing::South => ox + t * rx,
        };
        Hit {
            t,
            facing,
            cell,
            along,
        }
    };
    // Faces met head-on when moving along x / y, and the end faces met when entering across y / x.
    let x_face = if sx > 0 { Facing::West } else { Facing::East };
    let y_face = if sy > 0 { Facing::South } else { Facing::North };
    let (ahead_x, behind_x) = if sx > 0 { (EAST, WEST) } else { (WEST, EAST) };
    let (ahead_y, behind_y) = if sy > 0 {
        (NORTH, SOUTH)
    } else {
        (SOUTH, NORTH)
    };
    // Whether coordinate `p` of a point in cell `c` lies in the slab on the side the
    // ray moves away from (direction sign `s`).
    let in_back_slab = |p: f32, c: i64, s: i64| {
        let depth = if s > 0 {
            p - c as f32 * CELL_SIZE
        } else {
            (c + 1) as f32 * CELL_SIZE - p
        };
        depth < WALL_THICKNESS
    };
    let mut t_enter = 0.0f32;
    // None in the start cell, else whether the ray entered across an x boundary.
    let mut entered_across_x: Option<bool> = None;
    for _ in 0..max_steps {
        let here = sides(cx, cy);
        if here & SOLID_CELL != 0 {
            return (t_enter <= max_t).then(|| hit(t_enter, x_face, (cx, cy)));
        }
        // Slabs behind the ray can only be met at the entry point (their end face).
        if here & behind_x != 0
            && entered_across_x != Some(true)
            && in_back_slab(ox + t_enter * rx, cx, sx)
        {
            return (t_enter <= max_t).then(|| hit(t_enter, y_face, (cx, cy)));
        }
        if here & behind_y != 0
            && entered_across_x != Some(false)
            && in_back_slab(oy + t_enter * ry, cy, sy)
        {
            return (t_enter <= max_t).then(|| hit(t_enter, x_face, (cx, cy)));
        }
        let t_exit = tmax_x.min(tmax_y);
        let mut best: Option<(f32, Facing)> = None;
        if here & ahead_x != 0 {
            let plane = tmax_x - slab_x;
            let t = plane.max(t_enter);
            if t <= t_exit {
                // Entered across y already inside the slab: its end face.
                let face = if plane >= t_enter || entered_across_x != Some(false) {
                    x_face
                } else {
                    y_face
                };
                best = Some((t, face));
            }
        }
        if here & ahead_y != 0 {
            let plane = tmax_y - slab_y;
            let t = plane.max(t_enter);
            if t <= t_exit && best.is_none_or(|(b, _)| t < b) {
                let face = if plane >= t_enter || entered_across_x != Some(true) {
                    y_face
                } else {
                    x_face
                };
                best = Some((t, face));
            }
        }
        if let Some((t, facing)) = best {
            return (t <= max_t).then(|| hit(t, facing, (cx, cy)));
        }
        // Also stops on NaN (non-finite camera).
        if t_exit.is_nan() || t_exit > max_t {
            return None;
        }
        if tmax_x < tmax_y {
            cx += sx;
            t_enter = tmax_x;
            tmax_x += tdx;
            entered_across_x = Some(true);
        } else {
            cy += sy;
            t_enter = tmax_y;
            tmax_y += tdy;
            entered_across_x = Some(false);
        }
    }
    None
}

/// Distance along the ray from (x, y) at `angle_deg` (0 = east, counter-clockwise,
/// ENV_SPEC §3) to the first wall face, capped at `max_dist`: a range sensor.
/// Returns 0 when (x, y) is inside a solid cell or outside the map.
pub fn cast_ray(grid: &Grid, x: f32, y: f32, angle_deg: f32, max_dist: f32) -> f32 {
    let (sin, cos) = angle_deg.to_radians().sin_cos();
    let h = grid.height as i64;
    let solid = |cx: i64, cy: i64| !grid.is_open(h - 1 - cy, cx);
    let steps = 2 * (grid.width + grid.height) + 4;
    match trace(
        |cx, cy| sides_of(solid, cx, cy),
        (x, y),
        (cos, sin),
        max_dist,
        steps,
    ) {
        Some(hit) => hit.t.min(max_dist),
        None => max_dist,
    }
}
