//! The AVX2 row pass: 8 pixels per step, 8-lane texel fetches ([`gather8`]) for wall, decal,
//! floor and sky texels; the same integer operations (and bytes) as [`Renderer::compose_scalar`].
//!
//! One loop per row kind — sky rows above the horizon, floor rows below — so the 8-pixel
//! step tests neither the row kind nor, in whole groups, the end of the row; the wall
//! overlay ([`Tables::wall8`]) is shared by both. Each group of 8 columns knows the rows
//! where all, some or none of its columns show wall ([`Group`], which also holds a copy of
//! its strips, read from one pointer): all-wall steps skip the sky or floor, no-wall steps
//! the wall lanes' mask. Whole groups are stored as 32 bytes (the 8 past the group's 24 are
//! rewritten by the next group or row), all but the row's last.

#![cfg(all(target_arch = "x86_64", target_feature = "avx2"))]

use super::strips::{mip_level8, sat_i32};
use super::{
    FloorRow, Group, Renderer, View, FIXED, FLOOR_STRIDE_LOG2, FLOOR_Z, LANES, TEXELS_PER_UNIT,
};
use std::arch::x86_64::*;

/// The floor of one row, 8 columns at a time: the 16.16 cell coordinates of the current 8
/// columns, their step per group, and the row's mip addressing.
struct Floor8 {
    fx: __m256i,
    fy: __m256i,
    dfx: __m256i,
    dfy: __m256i,
    ushift: __m128i,
    umask: __m256i,
    vshift: __m128i,
    off: __m256i,
}

/// The tables the row pass samples, as raw pointers held in locals: loads through
/// `&Renderer` would be repeated after every store to the frame (it might alias them).
#[derive(Clone, Copy)]
struct Tables {
    walls: *const i32,
    decals: *const i32,
    floors: *const i32,
    sky: *const i32,
    /// The floor quads ([`super::CellTable::quads`]) and the cell table's shift.
    quads: *const i32,
    shift: i32,
}

/// One kind of row, group by group: [`RowKind::group`] gives the 8 pixels of columns
/// c..c + 8, called for c = 0, 8, 16, … in order.
trait RowKind {
    unsafe fn group(&mut self, c: usize, rows: &Group) -> __m256i;
}

/// A row above the horizon: sky, overlaid by wall.
struct SkyRow {
    tables: Tables,
    /// The row in every lane.
    rv: __m256i,
    /// The row's panorama rows, per column.
    sky_row: *const i32,
}

impl RowKind for SkyRow {
    #[inline(always)]
    unsafe fn group(&mut self, c: usize, rows: &Group) -> __m256i {
        let me = &self.tables;
        if Group::has(rows.all_wall, _mm256_cvtsi256_si32(self.rv)) {
            let all = _mm256_set1_epi32(-1);
            return me.wall8(rows, self.rv, all, _mm256_setzero_si256());
        }
        // SAFETY: the padded tables hold W rounded up to 8 entries per row.
        let az = lanes(&rows.az);
        let idx = _mm256_or_si256(load(self.sky_row.add(c)), az);
        // SAFETY: row < rows and az < P, so idx < rows · P = texels.len().
        let px = gather8(me.sky, idx);
        me.some_wall8(rows, self.rv, px)
    }
}

/// A row below the horizon: floor, overlaid by wall.
struct FloorRow8 {
    tables: Tables,
    /// The row in every lane.
    rv: __m256i,
    floor: Floor8,
}

impl RowKind for FloorRow8 {
    #[inline(always)]
    unsafe fn group(&mut self, _c: usize, rows: &Group) -> __m256i {
        let me = &self.tables;
        let floor = &mut self.floor;
        let all_wall = Group::has(rows.all_wall, _mm256_cvtsi256_si32(self.rv));
        let px = if all_wall {
            _mm256_setzero_si256()
        } else {
            me.floor8(floor)
        };
        floor.fx = _mm256_add_epi32(floor.fx, floor.dfx);
        floor.fy = _mm256_add_epi32(floor.fy, floor.dfy);
        if all_wall {
            return me.wall8(rows, self.rv, _mm256_set1_epi32(-1), px);
        }
        me.some_wall8(rows, self.rv, px)
    }
}

impl Floor8 {
    /// Row `fr`'s floor at columns 0..8.
    #[inline(always)]
    unsafe fn new(fr: &FloorRow) -> Floor8 {
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let start = |f: i32, df: i32| {
            _mm256_add_epi32(
                _mm256_set1_epi32(f),
                _mm256_mullo_epi32(lane, _mm256_set1_epi32(df)),
            )
        };
        Floor8 {
            fx: start(fr.fx, fr.dfx),
            fy: start(fr.fy, fr.dfy),
            dfx: _mm256_set1_epi32(fr.dfx.wrapping_mul(LANES as i32)),
            dfy: _mm256_set1_epi32(fr.dfy.wrapping_mul(LANES as i32)),
            ushift: _mm_cvtsi32_si128(fr.ushift),
            umask: _mm256_set1_epi32(fr.umask),
            vshift: _mm_cvtsi32_si128(fr.vshift),
            off: _mm256_set1_epi32(fr.off),
        }
    }
}

impl Renderer {
    /// The AVX2 row pass (see the module doc).
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    pub(super) unsafe fn compose_avx2(&self, view: &View, out: &mut [u8]) {
        let (w, groups) = (self.width, &self.columns.groups[..]);
        assert!(out.len() >= w * self.height * 3);
        let mut floors = [FloorRow::new([0; 4], 0); LANES];
        let tex = self.textures;
        let tables = Tables {
            walls: tex.walls.as_ptr() as *const i32,
            decals: tex.decals.as_ptr() as *const i32,
            floors: tex.floors.as_ptr() as *const i32,
            sky: self.sky.texels.as_ptr() as *const i32,
            quads: self.cells.quads.as_ptr() as *const i32,
            shift: self.cells.shift as i32,
        };
        for r in 0..self.height {
            // SAFETY: row r < H of `out` (asserted above).
            let row = out.as_mut_ptr().add(r * w * 3);
            let rv = _mm256_set1_epi32(r as i32);
            if r < self.sky_rows {
                // SAFETY: row r < sky_rows of the padded table.
                let sky_row = self.sky_row.as_ptr().add(r * self.columns.az.len());
                let mut kind = SkyRow {
                    tables,
                    rv,
                    sky_row,
                };
                for_groups(w, groups, row, &mut kind);
            } else {
                let i = r - self.sky_rows;
                if i.is_multiple_of(LANES) {
                    floors = self.floor_rows8(view, i);
                }
                let floor = Floor8::new(&floors[i % LANES]);
                let mut kind = FloorRow8 { tables, rv, floor };
                for_groups(w, groups, row, &mut kind);
            }
        }
    }

    /// The floors of rows sky_rows + i .. + 8 ([`Renderer::floor_row`], the reference: the
    /// same float operations in the same order; rows past H are padding).
    #[inline(always)]
    unsafe fn floor_rows8(&self, view: &View, i: usize) -> [FloorRow; LANES] {
        let set = _mm256_set1_ps;
        let (f, cam) = (self.focal, &view.camera);
        let eye = (cam.z - FLOOR_Z).max(1e-3);
        assert!(i + LANES <= self.row_scale.len());
        // SAFETY: rows i..i + 8 of row_scale (asserted).
        let dist = _mm256_mul_ps(set(eye), _mm256_loadu_ps(self.row_scale.as_ptr().add(i)));
        let s0 = self.col_slope[0];
        let (kx, ky) = (
            view.fwd.0 + s0 * view.right.0,
            view.fwd.1 + s0 * view.right.1,
        );
        let x0 = _mm256_add_ps(set(cam.x), _mm256_mul_ps(dist, set(kx)));
        let y0 = _mm256_add_ps(set(cam.y), _mm256_mul_ps(dist, set(ky)));
        let dist_f = _mm256_div_ps(dist, set(f));
        let (dx, dy) = (
            _mm256_mul_ps(dist_f, set(view.right.0)),
            _mm256_mul_ps(dist_f, set(view.right.1)),
        );
        let across = _mm256_mul_ps(dist_f, set(TEXELS_PER_UNIT));
        let along = _mm256_mul_ps(
            _mm256_div_ps(_mm256_mul_ps(dist, dist), set(f * eye)),
            set(TEXELS_PER_UNIT),
        );
        let level = mip_level8(_mm256_sqrt_ps(_mm256_mul_ps(across, along)));
        let lanes = |v: __m256i| {
            let mut a = [0i32; LANES];
            _mm256_storeu_si256(a.as_mut_ptr() as *mut __m256i, v);
            a
        };
        let fixed = |v: __m256| lanes(sat_i32(_mm256_mul_ps(v, set(FIXED))));
        let (fx, fy, dfx, dfy) = (fixed(x0), fixed(y0), fixed(dx), fixed(dy));
        let level = lanes(level);
        std::array::from_fn(|k| FloorRow::new([fx[k], fy[k], dfx[k], dfy[k]], level[k] as usize))
    }
}

impl Tables {
    /// `px` with the wall texels of group `rows` in the lanes that show wall in row `rv`
    /// (r0 ≤ r < r1), for a group not all wall.
    #[inline(always)]
    unsafe fn some_wall8(&self, rows: &Group, rv: __m256i, px: __m256i) -> __m256i {
        if !Group::has(rows.any_wall, _mm256_cvtsi256_si32(rv)) {
            return px;
        }
        let (r0, r1) = (lanes(&rows.r0), lanes(&rows.r1));
        let wall = _mm256_andnot_si256(_mm256_cmpgt_epi32(r0, rv), _mm256_cmpgt_epi32(r1, rv));
        if _mm256_testz_si256(wall, wall) != 0 {
            return px;
        }
        self.wall8(rows, rv, wall, px)
    }

    /// Floor texels of 8 columns, lit by the quads' bilinear light.
    #[inline(always)]
    unsafe fn floor8(&self, f: &Floor8) -> __m256i {
        let shift = self.shift;
        let qmask = _mm256_set1_epi32((2i32 << shift) - 1);
        let (qy, qx) = (_mm256_srai_epi32::<15>(f.fy), _mm256_srai_epi32::<15>(f.fx));
        let quad = _mm256_or_si256(
            _mm256_sll_epi32(_mm256_and_si256(qy, qmask), _mm_cvtsi32_si128(shift + 1)),
            _mm256_and_si256(qx, qmask),
        );
        // SAFETY: quad < 4·S·S = quads.len() (both coordinates masked).
        let corners = fetch(self.quads, quad);
        let base =
            _mm256_slli_epi32::<{ FLOOR_STRIDE_LOG2 as i32 }>(_mm256_srli_epi32::<24>(corners));
        let byte = _mm256_set1_epi32(0xFF);
        let fu = _mm256_and_si256(_mm256_srai_epi32::<7>(f.fx), byte);
        let fv = _mm256_and_si256(_mm256_srai_epi32::<7>(f.fy), byte);
        let light = bilinear8(corners, fu, fv);
        let u = _mm256_and_si256(_mm256_sra_epi32(f.fx, f.ushift), f.umask);
        let tv = _mm256_and_si256(_mm256_sra_epi32(f.fy, f.ushift), f.umask);
        let t = _mm256_add_epi32(
            _mm256_add_epi32(base, f.off),
            _mm256_or_si256(_mm256_sll_epi32(tv, f.vshift), u),
        );
        // SAFETY: base is a floor texture's start and the offset lies inside its mip.
        shade8(gather8(self.floors, t), light)
    }

    /// `px` with the wall (and decal) texels of the columns of group `rows` in the lanes
    /// of `wall` (`rv` = the row in every lane).
    #[inline(always)]
    unsafe fn wall8(&self, rows: &Group, rv: __m256i, wall: __m256i, px: __m256i) -> __m256i {
        let (cols, ld) = (rows, |v: &[i32; LANES]| lanes(v));
        let v = _mm256_add_epi32(ld(&cols.v), _mm256_mullo_epi32(rv, ld(&cols.dv)));
        let t = _mm256_add_epi32(
            ld(&cols.base),
            _mm256_and_si256(_mm256_srai_epi32::<16>(v), ld(&cols.vmask)),
        );
        // SAFETY: for wall lanes, base + (v & vmask) lies inside the column's mip; other
        // lanes are masked to index 0, the walls' first texel.
        let mut texel = gather8(self.walls, _mm256_and_si256(t, wall));
        if Group::has(rows.decal, _mm256_cvtsi256_si32(rv)) {
            let (d0, d1) = (ld(&cols.d0), ld(&cols.d1));
            let shown = _mm256_andnot_si256(_mm256_cmpgt_epi32(d0, rv), _mm256_cmpgt_epi32(d1, rv));
            let decal = _mm256_and_si256(wall, shown);
            let dv = _mm256_add_epi32(ld(&cols.dvv), _mm256_mullo_epi32(rv, ld(&cols.ddv)));
            let dt = _mm256_add_epi32(
                ld(&cols.dbase),
                _mm256_and_si256(_mm256_srai_epi32::<16>(dv), ld(&cols.dmask)),
            );
            // SAFETY: for decal lanes, dbase + (dv & dmask) lies inside the column's decal
            // mip; other lanes are masked to index 0, the decals' first texel.
            let d = gather8(self.decals, _mm256_and_si256(dt, decal));
            texel = _mm256_blendv_epi8(texel, d, decal);
        }
        _mm256_blendv_epi8(px, shade8(texel, ld(&cols.shade)), wall)
    }
}

/// A group field's 8 lanes.
#[inline(always)]
unsafe fn lanes(v: &[i32; LANES]) -> __m256i {
    _mm256_loadu_si256(v.as_ptr() as *const __m256i)
}

/// 8 i32 from `p` (unaligned).
#[inline(always)]
unsafe fn load(p: *const i32) -> __m256i {
    _mm256_loadu_si256(p as *const __m256i)
}

/// [`super::shade`] on 8 texels (same integer operations).
#[inline(always)]
unsafe fn shade8(texel: __m256i, s: __m256i) -> __m256i {
    let rb_mask = _mm256_set1_epi32(0x00FF_00FF);
    let g_mask = _mm256_set1_epi32(0x0000_FF00);
    let rb = _mm256_srli_epi32::<8>(_mm256_mullo_epi32(_mm256_and_si256(texel, rb_mask), s));
    let g = _mm256_srli_epi32::<8>(_mm256_mullo_epi32(_mm256_and_si256(texel, g_mask), s));
    _mm256_or_si256(_mm256_and_si256(rb, rb_mask), _mm256_and_si256(g, g_mask))
}

/// [`super::bilinear`] on 8 quad entries (same integer operations).
#[inline(always)]
unsafe fn bilinear8(e: __m256i, fu: __m256i, fv: __m256i) -> __m256i {
    let six = _mm256_set1_epi32(0x3F);
    let a = _mm256_and_si256(e, six);
    let b = _mm256_and_si256(_mm256_srli_epi32::<6>(e), six);
    let c = _mm256_and_si256(_mm256_srli_epi32::<12>(e), six);
    let d = _mm256_and_si256(_mm256_srli_epi32::<18>(e), six);
    let bottom = _mm256_add_epi32(
        _mm256_slli_epi32::<8>(a),
        _mm256_mullo_epi32(_mm256_sub_epi32(b, a), fu),
    );
    let top = _mm256_add_epi32(
        _mm256_slli_epi32::<8>(c),
        _mm256_mullo_epi32(_mm256_sub_epi32(d, c), fu),
    );
    _mm256_srai_epi32::<14>(_mm256_add_epi32(
        _mm256_slli_epi32::<8>(bottom),
        _mm256_mullo_epi32(_mm256_sub_epi32(top, bottom), fv),
    ))
}

/// `base[idx]` per lane: one load when the first and last lane share an index (the
/// indices are monotone in c, so then all do), a gather otherwise.
#[inline(always)]
unsafe fn fetch(base: *const i32, idx: __m256i) -> __m256i {
    let first = _mm256_cvtsi256_si32(idx);
    if first == _mm256_extract_epi32::<7>(idx) {
        _mm256_set1_epi32(*base.add(first as usize))
    } else {
        gather8(base, idx)
    }
}

/// `base[idx]` per lane by 8 scalar loads: on this project's AMD Zen 3 VM ≈ 5 % more frames/s
/// than `vpgatherdd` (docs/PERFORMANCE.md); every index must lie inside `base`'s buffer.
#[inline(always)]
unsafe fn gather8(base: *const i32, idx: __m256i) -> __m256i {
    let mut i = [0i32; LANES];
    _mm256_storeu_si256(i.as_mut_ptr() as *mut __m256i, idx);
    let at = |k: usize| *base.add(i[k] as usize);
    _mm256_setr_epi32(at(0), at(1), at(2), at(3), at(4), at(5), at(6), at(7))
}

/// Packs 8 texels to 24 RGB bytes (then 8 undefined ones): per 128-bit lane, bytes R, G, B
/// of its 4 pixels first (then 4 spare: any byte, not zeros, which would cost a blend),
/// and a permute joins the two lanes' 12 bytes.
#[inline(always)]
unsafe fn pack8(px: __m256i) -> __m256i {
    let pack3 = _mm256_setr_epi8(
        0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, 15, 15, 15, 15, 0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13,
        14, 15, 15, 15, 15,
    );
    let join = _mm256_setr_epi32(0, 1, 2, 4, 5, 6, 3, 7);
    _mm256_permutevar8x32_epi32(_mm256_shuffle_epi8(px, pack3), join)
}

/// Runs `kind.group(c, rows)` for every group of 8 columns of a W-pixel row and stores the 8
/// pixels it returns at `row` (3 W bytes, followed by at least 8 more unless it is the last
/// group of the last row: only the row's last whole group is stored without them).
#[inline(always)]
unsafe fn for_groups(w: usize, groups: &[Group], row: *mut u8, kind: &mut impl RowKind) {
    let full = w / LANES;
    assert!(groups.len() >= w.div_ceil(LANES));
    for (g, rows) in groups[..full.saturating_sub(1)].iter().enumerate() {
        store32(row, g * LANES, kind.group(g * LANES, rows));
    }
    if full > 0 {
        let c = (full - 1) * LANES;
        store8(row, c, kind.group(c, &groups[full - 1]));
    }
    if full * LANES < w {
        let c = full * LANES;
        store_tail(row, c, w, kind.group(c, &groups[full]));
    }
}

/// Stores pixels c..c + 8 of a row as 32 bytes: the 8 past them must be inside the frame
/// (rewritten later).
#[inline(always)]
unsafe fn store32(row: *mut u8, c: usize, px: __m256i) {
    // SAFETY: the caller's (24 bytes of pixels c..c + 8, then 8 spare).
    _mm256_storeu_si256(row.add(3 * c) as *mut __m256i, pack8(px));
}

/// Stores pixels c..c + 8 of a row (all inside it).
#[inline(always)]
unsafe fn store8(row: *mut u8, c: usize, px: __m256i) {
    let bytes = pack8(px);
    let dst = row.add(3 * c);
    // SAFETY: pixels c..c + 8 of the row: 24 bytes inside `out` (caller).
    _mm_storeu_si128(dst as *mut __m128i, _mm256_castsi256_si128(bytes));
    _mm_storel_epi64(
        dst.add(16) as *mut __m128i,
        _mm256_extracti128_si256::<1>(bytes),
    );
}

/// Stores pixels c..w of a row (fewer than 8).
#[inline(always)]
unsafe fn store_tail(row: *mut u8, c: usize, w: usize, px: __m256i) {
    let mut tmp = [0u8; 32];
    _mm256_storeu_si256(tmp.as_mut_ptr() as *mut __m256i, pack8(px));
    // SAFETY: the row's last w − c pixels (caller).
    std::ptr::copy_nonoverlapping(tmp.as_ptr(), row.add(3 * c), 3 * (w - c));
}
