//! The column pass's rays, 8 columns at a time (AVX2): [`ray::trace`]'s DDA with one lane
//! per column.
//!
//! Why: traced one by one, a column cost ≈ 70 instructions of set-up (two divisions, the
//! sign-dependent face and slab choices) and ≈ 45 per cell visited (≈ 2.6 cells per
//! column), most of it branches on the cell's slab bits. Here every lane takes the same
//! steps with masks; the group runs until its last lane has hit (a few more cells than the
//! average), which is still far fewer instructions per column.
//!
//! Bit-identical to [`ray::trace`] (the reference; the scalar row pass and the tests use
//! it): the same float operations in the same order, the same priority of the hit cases
//! (solid cell, back-slab end faces, then the nearer of the slabs ahead). Cell coordinates
//! are i32 lanes, so [`usable`] leaves cameras far outside any map (or non-finite) to
//! the scalar caster.

#![cfg(all(target_arch = "x86_64", target_feature = "avx2"))]

use super::ray::{Facing, Hit, EAST, NORTH, SOLID_CELL, SOUTH, WEST};
use super::{Renderer, View, CELL_SIZE, WALL_THICKNESS};
use std::arch::x86_64::*;

/// Whether the 8-lane caster is exact for this eye: finite and within ±10⁶ units (cell
/// coordinates then fit i32 and convert to f32 exactly, as the reference's i64 do).
pub(super) fn usable(x: f32, y: f32) -> bool {
    x.abs() < 1e6 && y.abs() < 1e6
}

impl Renderer {
    /// Traces columns c..c + 8 (c + 8 ≤ W) and records their hits for the AVX2 strips, as
    /// [`Renderer::record_hit`] would (decal strips, in the few lanes whose face has a
    /// picture, with its scalar code).
    ///
    /// # Safety
    /// The CPU must have AVX2 and the eye must be [`usable`].
    pub(super) unsafe fn trace_group(&mut self, view: &View, c: usize) {
        let cells = &self.cells;
        let grid = Grid8 {
            sides: &cells.sides,
            shift: cells.shift,
            max_steps: 2 * (1usize << cells.shift) + 4,
        };
        let n = 1usize << (2 * grid.shift);
        assert!(c + 8 <= self.col_slope.len() && grid.sides.len() >= n + 3);
        assert!(cells.walls.len() >= n + 3 && cells.decal.len() >= 4 * n + 3);
        // SAFETY: columns c..c + 8 (asserted).
        let s = _mm256_loadu_ps(self.col_slope.as_ptr().add(c));
        let (fwd, right) = (view.fwd, view.right);
        // As the scalar ray: fwd + s · right.
        let rx = _mm256_add_ps(
            _mm256_set1_ps(fwd.0),
            _mm256_mul_ps(s, _mm256_set1_ps(right.0)),
        );
        let ry = _mm256_add_ps(
            _mm256_set1_ps(fwd.1),
            _mm256_mul_ps(s, _mm256_set1_ps(right.1)),
        );
        let origin = (view.camera.x, view.camera.y);
        let found = walk(&grid, origin, rx, ry);
        let pictures = self.record8(c, &found, origin, rx, ry);
        // No decal rows (d0 = d1 = 0), except where the face has a picture.
        let cols = &mut self.columns;
        cols.d0[c..c + 8].fill(0);
        cols.d1[c..c + 8].fill(0);
        for (k, &picture) in pictures.iter().enumerate() {
            if picture == super::NO_DECAL as i32 {
                continue;
            }
            let hit = found
                .hit(k, origin, rx, ry)
                .expect("pictures only where hit");
            let s = self.col_slope[c + k];
            let ray = (fwd.0 + s * right.0, fwd.1 + s * right.1);
            let mut strip = super::Strip::default();
            let face = self.cells.face(&hit);
            self.decal_strip(&mut strip, &hit, ray, face, view.camera.z);
            self.columns.set_decal(c + k, &strip);
        }
    }

    /// Stores 8 hits into `hits` (columns c..c + 8) as [`super::strips::Hits::record`] /
    /// `record_none` do, and returns the picture on each hit face (NO_DECAL elsewhere).
    #[inline(always)]
    unsafe fn record8(
        &mut self,
        c: usize,
        found: &Found,
        (ox, oy): (f32, f32),
        rx: __m256,
        ry: __m256,
    ) -> [i32; 8] {
        let seti = _mm256_set1_epi32;
        let cells = &self.cells;
        let f = found.facing;
        let across_x = _mm256_cmpgt_epi32(seti(2), f); // East or West
        let mirrored = _mm256_or_si256(
            _mm256_cmpeq_epi32(f, seti(F_WEST)),
            _mm256_cmpeq_epi32(f, seti(F_NORTH)),
        );
        let along = pickf(
            across_x,
            _mm256_add_ps(_mm256_set1_ps(oy), _mm256_mul_ps(found.t, ry)),
            _mm256_add_ps(_mm256_set1_ps(ox), _mm256_mul_ps(found.t, rx)),
        );
        let normal = pickf(across_x, rx, ry);
        let mask = seti((1i32 << cells.shift) - 1);
        let cell = _mm256_or_si256(
            _mm256_sll_epi32(
                _mm256_and_si256(found.cy, mask),
                _mm_cvtsi32_si128(cells.shift as i32),
            ),
            _mm256_and_si256(found.cx, mask),
        );
        // side_index(side_of(facing)) per facing code E, W, N, S: W, E, S, N = 3, 1, 2, 0.
        let side = _mm256_permutevar8x32_epi32(_mm256_setr_epi32(3, 1, 2, 0, 0, 0, 0, 0), f);
        let face = _mm256_add_epi32(_mm256_slli_epi32::<2>(cell), side);
        let hit = found.hit;
        let byte = |table: &[u8], idx: __m256i| {
            // SAFETY: idx indexes `table`, which has 3 spare bytes after its last entry.
            let v = _mm256_mask_i32gather_epi32::<1>(
                _mm256_setzero_si256(),
                table.as_ptr() as *const i32,
                idx,
                hit,
            );
            _mm256_and_si256(v, seti(0xFF))
        };
        let wall = _mm256_mullo_epi32(byte(&cells.walls, cell), seti(super::TEX_STRIDE as i32));
        let picture = pick(hit, byte(&cells.decal, face), seti(super::NO_DECAL as i32));
        let light = _mm256_mullo_epi32(face, seti(super::WALL_SAMPLES as i32));
        let hits = &mut self.hits;
        // None lanes: `record_none`'s harmless values.
        let t = pickf(hit, found.t, _mm256_set1_ps(1.0));
        let along = pickf(hit, along, _mm256_setzero_ps());
        let normal = pickf(hit, normal, _mm256_set1_ps(1.0));
        hits.store8(
            c,
            [t, along, normal],
            [mirrored, wall, light, hit].map(|v| _mm256_and_si256(v, hit)),
        );
        let mut out = [0i32; 8];
        _mm256_storeu_si256(out.as_mut_ptr() as *mut __m256i, picture);
        out
    }
}

/// [`Facing`] as a lane value.
const F_EAST: i32 = 0;
const F_WEST: i32 = 1;
const F_NORTH: i32 = 2;
const F_SOUTH: i32 = 3;

/// Lane `code` ([`F_EAST`]…) as a [`Facing`].
fn facing(code: i32) -> Facing {
    match code {
        F_EAST => Facing::East,
        F_WEST => Facing::West,
        F_NORTH => Facing::North,
        _ => Facing::South,
    }
}

/// The cell grid the rays walk: `sides` bits ([`ray::sides_of`]), S·S bytes plus 3 spare
/// (the lanes read 4 bytes each), index (cy & (S − 1)) << shift | (cx & (S − 1)).
pub(super) struct Grid8<'a> {
    pub sides: &'a [u8],
    pub shift: u32,
    pub max_steps: usize,
}

/// The 8 rays' hits, per lane: ray parameter, facing code, cell.
struct Found {
    t: __m256,
    facing: __m256i,
    cx: __m256i,
    cy: __m256i,
    /// −1 where the lane found a face.
    hit: __m256i,
}

/// The first face along each of 8 rays from `(ox, oy)` in directions `(rx, ry)` (max_t
/// = ∞), as [`ray::trace`] finds it; None for lanes it would return None for.
///
/// # Safety
/// `grid.sides` must hold S·S + 3 bytes, S = 1 << shift; the eye must be [`usable`].
#[cfg(test)]
pub(super) unsafe fn trace8(
    grid: &Grid8,
    origin: (f32, f32),
    rx: __m256,
    ry: __m256,
) -> [Option<Hit>; 8] {
    let found = walk(grid, origin, rx, ry);
    std::array::from_fn(|k| found.hit(k, origin, rx, ry))
}

impl Found {
    /// Lane k's hit as [`ray::trace`] returns it (rays `rx`, `ry` from `(ox, oy)`).
    #[inline(always)]
    unsafe fn hit(&self, k: usize, (ox, oy): (f32, f32), rx: __m256, ry: __m256) -> Option<Hit> {
        let lane_f = |v: __m256| {
            let mut a = [0f32; 8];
            _mm256_storeu_ps(a.as_mut_ptr(), v);
            a[k]
        };
        let lane_i = |v: __m256i| {
            let mut a = [0i32; 8];
            _mm256_storeu_si256(a.as_mut_ptr() as *mut __m256i, v);
            a[k]
        };
        if lane_i(self.hit) == 0 {
            return None;
        }
        let (t, facing) = (lane_f(self.t), facing(lane_i(self.facing)));
        // As `trace`'s `hit`: the coordinate along the face.
        let along = match facing {
            Facing::East | Facing::West => oy + t * lane_f(ry),
            Facing::North | Facing::South => ox + t * lane_f(rx),
        };
        Some(Hit {
            t,
            facing,
            cell: (lane_i(self.cx) as i64, lane_i(self.cy) as i64),
            along,
        })
    }
}

/// Per axis: (t of the next cell boundary, t per cell, slab thickness in t), as `trace`'s
/// `axis` (∞, 0, 0 where the ray's component is 0); `edge_pos` / `edge_neg` the distance
/// from the eye to its cell's far / near boundary.
#[inline(always)]
unsafe fn axis(r: __m256, edge_pos: f32, edge_neg: f32) -> (__m256, __m256, __m256) {
    let zero = _mm256_setzero_ps();
    let abs = _mm256_and_ps(r, _mm256_castsi256_ps(_mm256_set1_epi32(i32::MAX)));
    let inv = _mm256_div_ps(_mm256_set1_ps(1.0), abs);
    let positive = _mm256_cmp_ps::<_CMP_GT_OQ>(r, zero);
    let to_edge = _mm256_blendv_ps(_mm256_set1_ps(edge_neg), _mm256_set1_ps(edge_pos), positive);
    let still = _mm256_cmp_ps::<_CMP_EQ_OQ>(r, zero);
    let tmax = _mm256_blendv_ps(
        _mm256_mul_ps(to_edge, inv),
        _mm256_set1_ps(f32::INFINITY),
        still,
    );
    let cell = _mm256_blendv_ps(_mm256_mul_ps(_mm256_set1_ps(CELL_SIZE), inv), zero, still);
    let slab = _mm256_blendv_ps(
        _mm256_mul_ps(_mm256_set1_ps(WALL_THICKNESS), inv),
        zero,
        still,
    );
    (tmax, cell, slab)
}

/// `a` where `m`, else `b` (integer lanes).
#[inline(always)]
unsafe fn pick(m: __m256i, a: __m256i, b: __m256i) -> __m256i {
    _mm256_blendv_epi8(b, a, m)
}

/// `a` where `m`, else `b` (float lanes).
#[inline(always)]
unsafe fn pickf(m: __m256i, a: __m256, b: __m256) -> __m256 {
    _mm256_blendv_ps(b, a, _mm256_castsi256_ps(m))
}

/// Lanes where `bits & v` is non-zero.
#[inline(always)]
unsafe fn any(v: __m256i, bits: __m256i) -> __m256i {
    let none = _mm256_cmpeq_epi32(_mm256_and_si256(v, bits), _mm256_setzero_si256());
    _mm256_xor_si256(none, _mm256_set1_epi32(-1))
}

/// The DDA itself (see [`trace8`]).
#[inline(always)]
unsafe fn walk(grid: &Grid8, (ox, oy): (f32, f32), rx: __m256, ry: __m256) -> Found {
    let seti = _mm256_set1_epi32;
    let (cx0, cy0) = (
        (ox / CELL_SIZE).floor() as i64,
        (oy / CELL_SIZE).floor() as i64,
    );
    let edges = |o: f32, c: i64| ((c + 1) as f32 * CELL_SIZE - o, o - c as f32 * CELL_SIZE);
    let ((xp, xn), (yp, yn)) = (edges(ox, cx0), edges(oy, cy0));
    let (mut tmax_x, tdx, slab_x) = axis(rx, xp, xn);
    let (mut tmax_y, tdy, slab_y) = axis(ry, yp, yn);
    let zero = _mm256_setzero_ps();
    // Per lane: direction signs (rx ≥ 0, as `trace`), faces and slab bits.
    let px = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(rx, zero));
    let py = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(ry, zero));
    let (sx, sy) = (pick(px, seti(1), seti(-1)), pick(py, seti(1), seti(-1)));
    let x_face = pick(px, seti(F_WEST), seti(F_EAST));
    let y_face = pick(py, seti(F_SOUTH), seti(F_NORTH));
    let (ahead_x, behind_x) = (
        pick(px, seti(EAST as i32), seti(WEST as i32)),
        pick(px, seti(WEST as i32), seti(EAST as i32)),
    );
    let (ahead_y, behind_y) = (
        pick(py, seti(NORTH as i32), seti(SOUTH as i32)),
        pick(py, seti(SOUTH as i32), seti(NORTH as i32)),
    );
    let (mut cx, mut cy) = (seti(cx0 as i32), seti(cy0 as i32));
    let mut t_enter = zero;
    // Entered across x / across y (neither in the start cell).
    let (mut across_x, mut across_y) = (_mm256_setzero_si256(), _mm256_setzero_si256());
    let mut active = seti(-1);
    let mut out = Found {
        t: zero,
        facing: _mm256_setzero_si256(),
        cx,
        cy,
        hit: _mm256_setzero_si256(),
    };
    let mask = seti((1i32 << grid.shift) - 1);
    let shift = _mm_cvtsi32_si128(grid.shift as i32);
    let (oxv, oyv) = (_mm256_set1_ps(ox), _mm256_set1_ps(oy));
    let one = _mm256_set1_ps(WALL_THICKNESS);
    for _ in 0..grid.max_steps {
        let idx = _mm256_or_si256(
            _mm256_sll_epi32(_mm256_and_si256(cy, mask), shift),
            _mm256_and_si256(cx, mask),
        );
        // SAFETY: idx < S·S and `sides` has 3 bytes after the last cell.
        let bytes = _mm256_i32gather_epi32::<1>(grid.sides.as_ptr() as *const i32, idx);
        let here = _mm256_and_si256(bytes, seti(0xFF));
        let solid = any(here, seti(SOLID_CELL as i32));
        // Back slabs: met only at the entry point (their end face).
        let in_back = |p: __m256, c: __m256i, positive: __m256i| {
            let near = _mm256_sub_ps(
                p,
                _mm256_mul_ps(_mm256_cvtepi32_ps(c), _mm256_set1_ps(CELL_SIZE)),
            );
            let far_edge = _mm256_mul_ps(
                _mm256_cvtepi32_ps(_mm256_add_epi32(c, seti(1))),
                _mm256_set1_ps(CELL_SIZE),
            );
            let depth = pickf(positive, near, _mm256_sub_ps(far_edge, p));
            _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(depth, one))
        };
        let back_x = _mm256_and_si256(
            _mm256_andnot_si256(across_x, any(here, behind_x)),
            in_back(_mm256_add_ps(oxv, _mm256_mul_ps(t_enter, rx)), cx, px),
        );
        let back_y = _mm256_and_si256(
            _mm256_andnot_si256(across_y, any(here, behind_y)),
            in_back(_mm256_add_ps(oyv, _mm256_mul_ps(t_enter, ry)), cy, py),
        );
        let t_exit = _mm256_min_ps(tmax_x, tmax_y);
        // Slabs ahead: the nearer one within the cell (x first; y only if strictly nearer).
        let plane_x = _mm256_sub_ps(tmax_x, slab_x);
        let tx = _mm256_max_ps(t_enter, plane_x);
        let hit_x = _mm256_and_si256(
            any(here, ahead_x),
            _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(tx, t_exit)),
        );
        let head_on_x = _mm256_or_si256(
            _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(plane_x, t_enter)),
            _mm256_xor_si256(across_y, seti(-1)),
        );
        let face_x = pick(head_on_x, x_face, y_face);
        let plane_y = _mm256_sub_ps(tmax_y, slab_y);
        let ty = _mm256_max_ps(t_enter, plane_y);
        let nearer = _mm256_or_si256(
            _mm256_xor_si256(hit_x, seti(-1)),
            _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(ty, tx)),
        );
        let hit_y = _mm256_and_si256(
            _mm256_and_si256(any(here, ahead_y), nearer),
            _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(ty, t_exit)),
        );
        let head_on_y = _mm256_or_si256(
            _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(plane_y, t_enter)),
            _mm256_xor_si256(across_x, seti(-1)),
        );
        let face_y = pick(head_on_y, y_face, x_face);
        // This cell's result, in `trace`'s order of tests.
        let (mut t, mut face) = (pickf(hit_y, ty, tx), pick(hit_y, face_y, face_x));
        let ahead = _mm256_or_si256(hit_x, hit_y);
        t = pickf(
            _mm256_or_si256(back_y, _mm256_or_si256(back_x, solid)),
            t_enter,
            t,
        );
        face = pick(back_y, x_face, face);
        face = pick(back_x, y_face, face);
        face = pick(solid, x_face, face);
        let done = _mm256_and_si256(
            active,
            _mm256_or_si256(
                _mm256_or_si256(solid, back_x),
                _mm256_or_si256(back_y, ahead),
            ),
        );
        // `(t <= max_t)` with max_t = ∞: every hit but a NaN one.
        let finite = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(
            t,
            _mm256_set1_ps(f32::INFINITY),
        ));
        out.t = pickf(done, t, out.t);
        out.facing = pick(done, face, out.facing);
        out.cx = pick(done, cx, out.cx);
        out.cy = pick(done, cy, out.cy);
        out.hit = _mm256_or_si256(out.hit, _mm256_and_si256(done, finite));
        // Also stops on NaN (`t_exit > max_t` never holds for max_t = ∞).
        let nan = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_UNORD_Q>(t_exit, t_exit));
        active = _mm256_andnot_si256(_mm256_or_si256(done, nan), active);
        if _mm256_testz_si256(active, active) != 0 {
            break;
        }
        // Step the active lanes into the next cell.
        let step_x = _mm256_and_si256(
            active,
            _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(tmax_x, tmax_y)),
        );
        let step_y = _mm256_andnot_si256(step_x, active);
        cx = _mm256_add_epi32(cx, _mm256_and_si256(step_x, sx));
        cy = _mm256_add_epi32(cy, _mm256_and_si256(step_y, sy));
        t_enter = pickf(step_x, tmax_x, pickf(step_y, tmax_y, t_enter));
        tmax_x = pickf(step_x, _mm256_add_ps(tmax_x, tdx), tmax_x);
        tmax_y = pickf(step_y, _mm256_add_ps(tmax_y, tdy), tmax_y);
        across_x = pick(active, step_x, across_x);
        across_y = pick(active, step_y, across_y);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Grid;
    use crate::render::ray::{sides_of, trace};
    use rand::{Rng, SeedableRng};

    /// The renderer's `sides` table for `grid` (S·S + 3 bytes) and its shift.
    fn table(grid: &Grid) -> (Vec<u8>, u32) {
        let side = (grid.height.max(grid.width) + 1).next_power_of_two();
        let h = grid.height as i64;
        let solid = |cx: i64, cy: i64| !grid.is_open(h - 1 - cy, cx);
        let mut sides: Vec<u8> = (0..side * side)
            .map(|i| sides_of(solid, (i % side) as i64, (i / side) as i64))
            .collect();
        sides.extend([0; 3]);
        (sides, side.trailing_zeros())
    }

    #[test]
    fn eight_lanes_find_the_same_faces_as_the_scalar_caster() {
        let maze = maze::generate(&maze::MazeParams {
            random_seed: 11,
            ..Default::default()
        })
        .unwrap();
        let grids = [
            Grid::from_maze(&maze),
            Grid::from_rows(&["****", "** *", "*  *", "****"]),
        ];
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        for grid in &grids {
            let (sides, shift) = table(grid);
            let g8 = Grid8 {
                sides: &sides,
                shift,
                max_steps: 2 * (1usize << shift) + 4,
            };
            let mask = (1i64 << shift) - 1;
            let lookup = |x: i64, y: i64| sides[(((y & mask) << shift) | (x & mask)) as usize];
            let (wx, wy) = (grid.width as f32 * 100.0, grid.height as f32 * 100.0);
            for i in 0..3000 {
                // Anywhere on or just outside the map, some on cell boundaries and slab faces.
                let mut o = (
                    rng.gen_range(-50.0..wx + 50.0),
                    rng.gen_range(-50.0..wy + 50.0),
                );
                if i % 5 == 0 {
                    o.0 = (o.0 / 100.0).round() * 100.0 + [0.0, 1.0, -1.0, 99.0][i % 4];
                }
                let mut dirs: [(f32, f32); 8] = std::array::from_fn(|_| {
                    let a: f32 = rng.gen_range(0.0..std::f32::consts::TAU);
                    (a.cos(), a.sin())
                });
                if i % 3 == 0 {
                    dirs[..4].copy_from_slice(&[(1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0)]);
                }
                let (rx, ry) = (dirs.map(|d| d.0), dirs.map(|d| d.1));
                // SAFETY: the test runs where the build targets AVX2; `sides` has 3 spare bytes.
                let got = unsafe {
                    trace8(
                        &g8,
                        o,
                        _mm256_loadu_ps(rx.as_ptr()),
                        _mm256_loadu_ps(ry.as_ptr()),
                    )
                };
                for (k, d) in dirs.iter().enumerate() {
                    let want = trace(lookup, o, *d, f32::INFINITY, g8.max_steps);
                    let bits = |h: &Option<Hit>| {
                        h.map(|h| (h.t.to_bits(), h.along.to_bits(), h.facing, h.cell))
                    };
                    assert_eq!(bits(&got[k]), bits(&want), "origin {o:?}, ray {d:?}");
                }
            }
        }
    }
}
