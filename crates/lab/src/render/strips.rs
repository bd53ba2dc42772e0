//! The column pass's wall strips, 8 columns at a time (AVX2).
//!
//! Why: after the ray is traced, a column's strip (rows, mip, texture column, light,
//! texture row and step) is ≈ 40 float operations and 6 saturating float → int casts and
//! clamps, branch-free; column by column that was about half of the column pass. Here the
//! DDA stays scalar (it branches per cell) and records each hit in [`Hits`]; then
//! [`Renderer::strips`] computes the strips of 8 columns in one go.
//!
//! Bit-identical to [`Renderer::wall_strip`] (the scalar reference, which the tests
//! compare against): the same IEEE operations in the same order (no FMA), `floor`/`ceil`
//! as rounding instructions, and each `(x as i32).clamp(0, hi)` as a float clamp to
//! [0, hi] then a truncation — equal for every x, NaN included (max_ps returns its second
//! operand, 0, for NaN; Rust's cast gives 0 too); unclamped casts saturate like Rust's
//! ([`sat_i32`]). Decal strips stay scalar (few columns show one).

use super::{face_axes, mirrored, ray, CellTable, Renderer, RowPass, View, PAD, TEX_STRIDE};
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
use super::{
    CELL_SIZE, FLOOR_Z, LANES, MIP_LEVELS, MIP_OFFSETS, TEXELS_PER_UNIT, TEX_SIZE, WALL_HEIGHT,
    WALL_SAMPLES,
};

/// Whether `pass` computes the strips with AVX2 (builds targeting it, unless scalar).
pub(super) fn available(pass: RowPass) -> bool {
    cfg!(all(target_arch = "x86_64", target_feature = "avx2")) && pass != RowPass::Scalar
}

/// Per column (structure of arrays, padded like `Columns`): what the strip needs of its
/// ray's hit. Columns without a hit (non-finite cameras) hold harmless values and
/// `valid` 0, and get the empty strip.
pub(super) struct Hits {
    /// The hit's ray parameter (view-axis depth before the 1e-3 floor).
    t: Vec<f32>,
    /// World coordinate along the face.
    along: Vec<f32>,
    /// The ray's component across the face.
    normal: Vec<f32>,
    /// −1 where the face's u is mirrored, else 0.
    mirrored: Vec<i32>,
    /// Start of the face's wall texture in `TextureSet::walls`.
    wall: Vec<i32>,
    /// Byte offset of the face's light samples in `CellTable::wall_light`.
    light: Vec<i32>,
    /// −1 where the column hit a face, else 0.
    valid: Vec<i32>,
}

impl Hits {
    pub(super) fn new(width: usize) -> Hits {
        let n = width.div_ceil(PAD) * PAD;
        Hits {
            t: vec![1.0; n],
            along: vec![0.0; n],
            normal: vec![1.0; n],
            mirrored: vec![0; n],
            wall: vec![0; n],
            light: vec![0; n],
            valid: vec![0; n],
        }
    }

    /// Records column `c`'s hit.
    #[inline(always)]
    pub(super) fn record(&mut self, c: usize, hit: &ray::Hit, ray: (f32, f32), cells: &CellTable) {
        let cell = cells.index(hit.cell.0, hit.cell.1);
        let wall = cells.walls[cell] as usize;
        let face = cells.face(hit);
        let floats = (hit.t, hit.along, face_axes(hit.facing, ray).0);
        let mirrored = -(mirrored(hit.facing) as i32);
        let light = (face * std::mem::size_of::<[u8; super::WALL_SAMPLES]>()) as i32;
        self.put(c, floats, [mirrored, (wall * TEX_STRIDE) as i32, light, -1]);
    }

    /// Records that column `c`'s ray found no face: harmless inputs, no strip.
    pub(super) fn record_none(&mut self, c: usize) {
        self.put(c, (1.0, 0.0, 1.0), [0; 4]);
    }

    /// Stores columns c..c + 8's (t, along, normal) and [mirrored, wall, light, valid]
    /// (c + 8 ≤ W).
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[inline(always)]
    pub(super) unsafe fn store8(
        &mut self,
        c: usize,
        floats: [std::arch::x86_64::__m256; 3],
        ints: [std::arch::x86_64::__m256i; 4],
    ) {
        use std::arch::x86_64::*;
        assert!(c + 8 <= self.t.len());
        // SAFETY: every array has t.len() entries (asserted).
        for (a, v) in [&mut self.t, &mut self.along, &mut self.normal]
            .into_iter()
            .zip(floats)
        {
            _mm256_storeu_ps(a.as_mut_ptr().add(c), v);
        }
        let ints_to = [
            &mut self.mirrored,
            &mut self.wall,
            &mut self.light,
            &mut self.valid,
        ];
        for (a, v) in ints_to.into_iter().zip(ints) {
            _mm256_storeu_si256(a.as_mut_ptr().add(c) as *mut __m256i, v);
        }
    }

    /// Stores column `c`'s (t, along, normal) and [mirrored, wall, light, valid], one
    /// bounds check for all.
    #[inline(always)]
    fn put(&mut self, c: usize, (t, along, normal): (f32, f32, f32), ints: [i32; 4]) {
        assert!(c < self.t.len());
        // SAFETY: every array has t.len() entries (`Hits::new`, never resized).
        unsafe {
            *self.t.get_unchecked_mut(c) = t;
            *self.along.get_unchecked_mut(c) = along;
            *self.normal.get_unchecked_mut(c) = normal;
            *self.mirrored.get_unchecked_mut(c) = ints[0];
            *self.wall.get_unchecked_mut(c) = ints[1];
            *self.light.get_unchecked_mut(c) = ints[2];
            *self.valid.get_unchecked_mut(c) = ints[3];
        }
    }
}

impl Renderer {
    /// The strips (and azimuths) of the columns recorded in `hits`: columns 0..W rounded
    /// down to 8 (the caller does the rest with [`Renderer::wall_strip`]).
    pub(super) fn strips(&mut self, view: &View) {
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        for c in (0..self.width / LANES).map(|g| g * LANES) {
            // SAFETY: the build targets AVX2 (cfg above); c + 8 ≤ W.
            unsafe { self.strips_avx2(view, c) };
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
        let _ = view;
    }

    /// Strips and azimuths of columns c..c + 8 (c + 8 ≤ W), from `hits`.
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[target_feature(enable = "avx2")]
    unsafe fn strips_avx2(&mut self, view: &View, c: usize) {
        use std::arch::x86_64::*;
        let (h, f, eye) = (self.height, self.focal, view.camera.z);
        let half_h = h as f32 / 2.0;
        let set = _mm256_set1_ps;
        let seti = _mm256_set1_epi32;
        let hits = &self.hits;
        // SAFETY (loads and stores): every array holds ≥ W entries and c + 8 ≤ W.
        let ld = |v: &Vec<f32>| _mm256_loadu_ps(v.as_ptr().add(c));
        let ldi = |v: &Vec<i32>| _mm256_loadu_si256(v.as_ptr().add(c) as *const __m256i);
        let valid = ldi(&hits.valid);
        let t = _mm256_max_ps(ld(&hits.t), set(1e-3));
        let inv = _mm256_div_ps(set(f), t);
        let y_top = _mm256_sub_ps(set(half_h), _mm256_mul_ps(set(WALL_HEIGHT - eye), inv));
        let y_bot = _mm256_add_ps(set(half_h), _mm256_mul_ps(set(eye - FLOOR_Z), inv));
        let r0 = pixel_row8(y_top, h);
        let r1 = pixel_row8(y_bot, h);
        let dv = _mm256_mul_ps(_mm256_div_ps(t, set(f)), set(TEXELS_PER_UNIT));
        let abs = _mm256_castsi256_ps(seti(i32::MAX));
        let normal = _mm256_and_ps(ld(&hits.normal), abs);
        let level = mip_level8(_mm256_sqrt_ps(_mm256_div_ps(_mm256_mul_ps(dv, dv), normal)));
        let size = _mm256_srlv_epi32(seti(TEX_SIZE as i32), level);
        let cells_along = _mm256_div_ps(ld(&hits.along), set(CELL_SIZE));
        let raw = _mm256_sub_ps(cells_along, _mm256_floor_ps(cells_along));
        let mirrored = _mm256_castsi256_ps(ldi(&hits.mirrored));
        let frac = _mm256_blendv_ps(raw, _mm256_sub_ps(set(1.0), raw), mirrored);
        let vmask = _mm256_sub_epi32(size, seti(1));
        let u = clamp_cast8(
            _mm256_mul_ps(frac, _mm256_cvtepi32_ps(size)),
            _mm256_cvtepi32_ps(vmask),
        );
        let mut offsets = [0i32; 8];
        for (o, &m) in offsets.iter_mut().zip(MIP_OFFSETS.iter()) {
            *o = m as i32;
        }
        let mip_offset = _mm256_permutevar8x32_epi32(
            _mm256_loadu_si256(offsets.as_ptr() as *const __m256i),
            level,
        );
        let base = _mm256_add_epi32(
            _mm256_add_epi32(ldi(&hits.wall), mip_offset),
            _mm256_mullo_epi32(u, size),
        );
        let shade = self.face_light8(ldi(&hits.light), raw);
        let v0 = _mm256_mul_ps(
            _mm256_add_ps(
                set(WALL_HEIGHT - eye),
                _mm256_div_ps(set(0.5 - half_h), inv),
            ),
            set(TEXELS_PER_UNIT),
        );
        // 65536 / 2^level, exactly.
        let scale = _mm256_cvtepi32_ps(_mm256_srlv_epi32(seti(65536), level));
        let v = sat_i32(_mm256_mul_ps(v0, scale));
        let dvi = sat_i32(_mm256_mul_ps(dv, scale));
        let depth = _mm256_blendv_ps(set(f32::INFINITY), t, _mm256_castsi256_ps(valid));
        let cols = &mut self.columns;
        _mm256_storeu_ps(cols.depth.as_mut_ptr().add(c), depth);
        let st = |a: &mut Vec<i32>, x: __m256i| {
            _mm256_storeu_si256(
                a.as_mut_ptr().add(c) as *mut __m256i,
                _mm256_and_si256(x, valid),
            )
        };
        st(&mut cols.r0, r0);
        st(&mut cols.r1, r1);
        st(&mut cols.v, v);
        st(&mut cols.dv, dvi);
        st(&mut cols.base, base);
        st(&mut cols.vmask, vmask);
        st(&mut cols.shade, shade);
        let az = self.azimuth8(view.camera.yaw_deg, c);
        _mm256_storeu_si256(self.columns.az.as_mut_ptr().add(c) as *mut __m256i, az);
    }

    /// [`super::face_light`] of 8 columns: `light` the byte offsets of their faces' samples
    /// in `wall_light`, `along` ∈ [0, 1) the position along each face.
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[target_feature(enable = "avx2")]
    unsafe fn face_light8(
        &self,
        light: std::arch::x86_64::__m256i,
        along: std::arch::x86_64::__m256,
    ) -> std::arch::x86_64::__m256i {
        use std::arch::x86_64::*;
        let last = (WALL_SAMPLES - 1) as i32;
        let pos = clamp_cast8(
            _mm256_mul_ps(along, _mm256_set1_ps((last * 256) as f32)),
            _mm256_set1_ps((last * 256) as f32),
        );
        let i = _mm256_min_epi32(_mm256_srli_epi32::<8>(pos), _mm256_set1_epi32(last - 1));
        let t = _mm256_sub_epi32(pos, _mm256_slli_epi32::<8>(i));
        // SAFETY: samples i and i + 1 (i ≤ 3) of a face, and two bytes past them: inside
        // `wall_light`, which has a spare entry after the last face.
        let bytes = self.cells.wall_light.as_ptr() as *const i32;
        let pair = _mm256_i32gather_epi32::<1>(bytes, _mm256_add_epi32(light, i));
        let a = _mm256_and_si256(pair, _mm256_set1_epi32(0xFF));
        let b = _mm256_and_si256(_mm256_srli_epi32::<8>(pair), _mm256_set1_epi32(0xFF));
        let lerp = _mm256_add_epi32(
            _mm256_slli_epi32::<8>(a),
            _mm256_mullo_epi32(_mm256_sub_epi32(b, a), t),
        );
        _mm256_srai_epi32::<8>(_mm256_add_epi32(lerp, _mm256_set1_epi32(128)))
    }

    /// [`Renderer::azimuth`] of columns c..c + 8.
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[target_feature(enable = "avx2")]
    unsafe fn azimuth8(&self, yaw_deg: f32, c: usize) -> std::arch::x86_64::__m256i {
        use std::arch::x86_64::*;
        let p = 1usize << self.sky.log2;
        let yaw = if yaw_deg.is_finite() { yaw_deg } else { 0.0 };
        // SAFETY: col_angle has W entries and c + 8 ≤ W.
        let angle = _mm256_loadu_ps(self.col_angle.as_ptr().add(c));
        let turns = _mm256_mul_ps(
            _mm256_sub_ps(_mm256_set1_ps(yaw), angle),
            _mm256_set1_ps(1.0 / 360.0),
        );
        let az = _mm256_mul_ps(
            _mm256_sub_ps(turns, _mm256_floor_ps(turns)),
            _mm256_set1_ps(p as f32),
        );
        clamp_cast8(az, _mm256_set1_ps((p - 1) as f32))
    }
}

/// `(x as i32).clamp(0, hi)` per lane, `hi` ≥ 0 an integer (as f32): clamping first in
/// float is the same for every x (truncation is monotone and keeps integers), and
/// max_ps(NaN, 0) gives 0 as Rust's cast does.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[target_feature(enable = "avx2")]
unsafe fn clamp_cast8(
    x: std::arch::x86_64::__m256,
    hi: std::arch::x86_64::__m256,
) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    _mm256_cvttps_epi32(_mm256_min_ps(_mm256_max_ps(x, _mm256_setzero_ps()), hi))
}

/// `x as i32` per lane, saturating like Rust: ≥ 2³¹ → i32::MAX, NaN → 0 (cvttps alone
/// gives i32::MIN for both; below −2³¹ it already gives i32::MIN).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn sat_i32(x: std::arch::x86_64::__m256) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let r = _mm256_cvttps_epi32(x);
    let big = _mm256_cmp_ps::<_CMP_GE_OQ>(x, _mm256_set1_ps(2147483648.0));
    let r = _mm256_blendv_epi8(r, _mm256_set1_epi32(i32::MAX), _mm256_castps_si256(big));
    let nan = _mm256_cmp_ps::<_CMP_UNORD_Q>(x, x);
    _mm256_andnot_si256(_mm256_castps_si256(nan), r)
}

/// [`super::pixel_row`] per lane.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[target_feature(enable = "avx2")]
unsafe fn pixel_row8(y: std::arch::x86_64::__m256, n: usize) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let up = _mm256_ceil_ps(_mm256_sub_ps(y, _mm256_set1_ps(0.5)));
    clamp_cast8(up, _mm256_set1_ps(n as f32))
}

/// [`super::mip_level`] per lane: 0 unless x > 1 (NaN: 0), else the binary exponent of
/// x·√2 clamped to the chain.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn mip_level8(x: std::arch::x86_64::__m256) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let above = _mm256_cmp_ps::<_CMP_GT_OQ>(x, _mm256_set1_ps(1.0));
    let bits = _mm256_castps_si256(_mm256_mul_ps(x, _mm256_set1_ps(std::f32::consts::SQRT_2)));
    let exponent = _mm256_sub_epi32(_mm256_srli_epi32::<23>(bits), _mm256_set1_epi32(127));
    let level = _mm256_min_epi32(
        _mm256_max_epi32(exponent, _mm256_setzero_si256()),
        _mm256_set1_epi32(MIP_LEVELS as i32 - 1),
    );
    _mm256_and_si256(level, _mm256_castps_si256(above))
}
