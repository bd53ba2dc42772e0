//! The first-person view (ENV_SPEC §10): a grid raycaster that turns the maze, its themes,
//! decals and lights, the skybox and the apples into the agent's RGB observation, fast
//! enough to render tens of thousands of 96 × 72 frames per second on one core.
//!
//! Per frame: (1) each column casts one exact ray against the 1-unit wall slabs (the
//! caster behind [`cast_ray`]) and records its wall strip — rows, texture column, mip,
//! light, depth — and, where the face carries a decal, the decal's strip on its plane 2
//! units in front of the wall; (2) one row-major pass composes every pixel from the sky
//! panorama, the floor (z = 1, cast per row with 16.16 fixed-point coordinates) and the
//! wall strips, 8 pixels at a time with AVX2 where the build has it, a scalar loop with
//! the same integer arithmetic (and bytes) otherwise; (3) apples are drawn far-to-near as
//! camera-facing alpha-masked sprites, depth-tested per column, lit by the map's light.
//!
//! Pinhole camera: 90° horizontal FOV and square pixels, so the focal length is
//! f = W/2 pixels and fov_y = 2·atan(H/W) (73.74° at 96 × 72). Walls, 100 high, stand
//! 1 unit inside their open cell, where DMLab's slabs are (ENV_SPEC §3).
//!
//! **Light** ([`crate::lighting`]): no brightness by facing. The floor takes its light
//! bilinearly from 3 × 3 samples per cell of the point lights at z = 70; a wall column
//! takes it piecewise linearly from 5 samples along its face (at z = 50). **Sky**: the
//! skybox's cube faces ([`crate::textures::SkyFace`] for the face convention) are resampled
//! once per renderer into a panorama indexed by azimuth and tan(elevation); with no pitch,
//! a sky pixel's direction depends only on its column's azimuth and row/column slope.
//! Theme texture indices are taken modulo 20.

mod dda_avx2;
mod ray;
mod rows_avx2;
mod strips;

pub use ray::{cast_ray, WALL_THICKNESS};

use crate::decals::{Decal, Side, DECAL_CENTRE_Z, DECAL_OFFSET, DECAL_PICTURES, DECAL_SIZE_UNITS};
use crate::geometry::{Grid, Themes, CELL_SIZE, FLOOR_Z, WALL_HEIGHT};
use crate::lighting::{self, Light, WALL_SAMPLES};
use crate::textures::{
    self, TextureSet, APPLE_SIZE, DECAL_MIP_LEVELS, DECAL_MIP_OFFSETS, DECAL_SIZE, DECAL_STRIDE,
    FLOOR_STRIDE_LOG2, MIP_LEVELS, MIP_OFFSETS, OPAQUE, TEX_LOG2, TEX_SIZE, TEX_STRIDE,
};
use ray::{sides_of, trace, Facing};

/// The viewpoint: eye position and heading (ENV_SPEC §3 yaw convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// East, world units.
    pub x: f32,
    /// North, world units.
    pub y: f32,
    /// Eye height in world units (≈ 51 standing: origin ≈ 25 + 26, ENV_SPEC §10).
    pub z: f32,
    /// Heading in degrees: 0 = east (+x), 90 = north (+y, towards row 0), counter-clockwise.
    pub yaw_deg: f32,
}

/// A camera-facing billboard standing on its bottom centre (an apple).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sprite {
    /// Centre x, world units.
    pub x: f32,
    /// Centre y, world units.
    pub y: f32,
    /// Bottom of the sprite, world units.
    pub z: f32,
    /// Width in world units (apples ≈ 25, ENV_SPEC §5).
    pub width: f32,
    /// Height in world units (apples ≈ 30).
    pub height: f32,
}

/// What one level looks like: the maze, its themes, decals and lights. The renderer
/// rebuilds its cell tables only when this changes (compared each frame).
#[derive(Clone, Copy, Debug)]
pub struct Scene<'a> {
    /// Open and solid cells.
    pub grid: &'a Grid,
    /// Floor and wall texture per theme.
    pub themes: &'a Themes,
    /// Wall pictures ([`crate::decals::place`]).
    pub decals: &'a [Decal],
    /// Point lights ([`crate::lighting::place`]).
    pub lights: &'a [Light],
}

/// Sprites closer than this (along the view axis) are not drawn.
const NEAR: f32 = 1.0;
/// World → 16.16 fixed-point cell units.
const FIXED: f32 = 65536.0 / CELL_SIZE;
/// Texels per world unit on a face (one 64-texel tile spans 100 units, ENV_SPEC §4).
const TEXELS_PER_UNIT: f32 = TEX_SIZE as f32 / CELL_SIZE;
/// Texels per world unit on a decal (32 texels over 32 units).
const DECAL_TEXELS_PER_UNIT: f32 = DECAL_SIZE as f32 / DECAL_SIZE_UNITS;
/// Pixels composed per AVX2 step.
const LANES: usize = 8;
/// Per-column arrays are padded to a multiple of this (the AVX-512 step).
const PAD: usize = 16;

/// Which row pass composes the pixels (all give the same bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RowPass {
    /// The fastest the CPU runs: AVX-512 (F, BW, VBMI) if present at run time, else AVX2
    /// if the build targets it, else scalar.
    Best,
    /// 8 pixels per step (builds targeting AVX2).
    #[allow(dead_code)]
    Avx2,
    /// The reference loop.
    Scalar,
}

/// Whether this CPU has the AVX-512 subsets the 16-lane row pass uses (cached by std).
#[cfg(target_arch = "x86_64")]
fn has_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512vbmi")
}
/// Marks a face without a decal in [`CellTable::decal`].
const NO_DECAL: u8 = u8::MAX;

/// Scales the three 8-bit channels of a packed texel by `s / 256` (s ≤ 256: no
/// channel overflows into its neighbour).
#[inline(always)]
fn shade(texel: u32, s: u32) -> u32 {
    let rb = ((texel & 0x00FF_00FF).wrapping_mul(s) >> 8) & 0x00FF_00FF;
    let g = ((texel & 0x0000_FF00).wrapping_mul(s) >> 8) & 0x0000_FF00;
    rb | g
}

/// A floor quad entry: the light at its corners [SW, SE, NW, NE] as 6-bit values (light / 4)
/// in bits 0..24 and its cell's floor texture index in bits 24..32.
#[inline]
fn pack_quad(corners: [u32; 4], floor: u32) -> u32 {
    let q = |l: u32| (l.min(255) + 2).min(255) >> 2;
    q(corners[0]) | q(corners[1]) << 6 | q(corners[2]) << 12 | q(corners[3]) << 18 | floor << 24
}

/// Bilinear light (0..=252) inside a floor quad entry `e` ([`pack_quad`]); `fu`, `fv` ∈
/// 0..256 are the position east and north inside the quad.
#[inline(always)]
fn bilinear(e: u32, fu: i32, fv: i32) -> u32 {
    let (a, b) = ((e & 0x3F) as i32, ((e >> 6) & 0x3F) as i32);
    let (c, d) = (((e >> 12) & 0x3F) as i32, ((e >> 18) & 0x3F) as i32);
    let bottom = (a << 8) + (b - a) * fu;
    let top = (c << 8) + (d - c) * fu;
    (((bottom << 8) + (top - bottom) * fv) >> 14) as u32
}

/// Index of a side in the per-cell arrays (the `Side` enum order: N, E, S, W).
#[inline(always)]
fn side_index(side: Side) -> usize {
    side as usize
}

/// The cell side whose wall a face with this outward normal belongs to.
#[inline(always)]
fn side_of(facing: Facing) -> Side {
    match facing {
        Facing::East => Side::West,
        Facing::West => Side::East,
        Facing::North => Side::South,
        Facing::South => Side::North,
    }
}

/// A hit face's axes: the ray's components (normal, along) across and along the face.
#[inline(always)]
fn face_axes(facing: Facing, ray: (f32, f32)) -> (f32, f32) {
    match facing {
        Facing::East | Facing::West => (ray.0, ray.1),
        Facing::North | Facing::South => (ray.1, ray.0),
    }
}

/// Whether a face's texture u runs against its world coordinate (left-to-right on screen
/// is increasing u on every face).
#[inline(always)]
fn mirrored(facing: Facing) -> bool {
    matches!(facing, Facing::West | Facing::North)
}

/// The level the cell tables were built from (compared each frame: a few memcmps).
#[derive(PartialEq)]
struct SceneKey {
    grid: Grid,
    themes: Themes,
    decals: Vec<Decal>,
    lights: Vec<Light>,
}

/// Per-level cell tables, rebuilt only when the scene changes.
#[derive(Default)]
struct CellTable {
    source: Option<SceneKey>,
    /// log2 of the table side S, a power of two > max(H, W): after masking a cell
    /// coordinate to S − 1, the ring just outside the map (−1 included) is solid.
    shift: u32,
    /// S·S entries, index (cy << shift) | cx (y-up cell coordinates): the `ray::EAST`…
    /// bits of the cell, for the column caster; then 3 spare bytes.
    sides: Vec<u8>,
    /// (2S)² half-cell quads, index (qy << (shift + 1)) | qx: the light at the quad's four
    /// corners and its floor texture ([`pack_quad`]; 0 in solid cells, whose floor is never
    /// seen: light 0, so a floor sample from one would be black).
    quads: Vec<u32>,
    /// S·S entries: wall texture index of an open cell; then 3 spare bytes.
    walls: Vec<u8>,
    /// 4·S·S entries (cell · 4 + side): light along that side's face, west→east or
    /// south→north, at [`WALL_SAMPLES`] points; plus one spare entry, so that the AVX2
    /// strips may read 4 bytes from any sample of any face ([`strips`]).
    wall_light: Vec<[u8; WALL_SAMPLES]>,
    /// 4·S·S entries: the picture on that face, or [`NO_DECAL`]; then 3 spare bytes.
    decal: Vec<u8>,
}

impl CellTable {
    fn update(&mut self, scene: &Scene) {
        if let Some(key) = &self.source {
            if key.grid == *scene.grid
                && key.themes == *scene.themes
                && key.decals == scene.decals
                && key.lights == scene.lights
            {
                return;
            }
        }
        let grid = scene.grid;
        let side = (grid.height.max(grid.width) + 1).next_power_of_two();
        self.shift = side.trailing_zeros();
        self.build_cells(scene, side);
        self.build_light(scene, side);
        self.decal.clear();
        self.decal.resize(4 * side * side + 3, NO_DECAL);
        let h = grid.height as i64;
        for d in scene.decals {
            let (cx, cy) = (d.face.col as i64, h - 1 - d.face.row as i64);
            let i = self.index(cx, cy) * 4 + side_index(d.face.side);
            self.decal[i] = d.picture % DECAL_PICTURES as u8;
        }
        self.source = Some(SceneKey {
            grid: grid.clone(),
            themes: scene.themes.clone(),
            decals: scene.decals.to_vec(),
            lights: scene.lights.to_vec(),
        });
    }

    /// Solidity bits, floor texture and wall texture of every cell.
    fn build_cells(&mut self, scene: &Scene, side: usize) {
        let grid = scene.grid;
        let h = grid.height as i64;
        let solid = |cx: i64, cy: i64| !grid.is_open(h - 1 - cy, cx);
        self.sides.clear();
        self.walls.clear();
        for i in 0..side * side {
            let (cx, cy) = ((i % side) as i64, (i / side) as i64);
            self.sides.push(sides_of(solid, cx, cy));
            let theme = scene.themes.get(grid.theme(h - 1 - cy, cx));
            self.walls
                .push(theme.wall % textures::WALL_NAMES.len() as u8);
        }
        // Spare bytes for the 8-lane caster's 4-byte reads ([`dda_avx2`]).
        self.sides.extend([0; 3]);
        self.walls.extend([0; 3]);
    }

    /// Samples the level's light on every open cell's floor and along its walls.
    fn build_light(&mut self, scene: &Scene, side: usize) {
        let (grid, lights) = (scene.grid, scene.lights);
        let h = grid.height as i64;
        self.quads.clear();
        self.quads.resize(4 * side * side, 0);
        self.wall_light.clear();
        self.wall_light
            .resize(4 * side * side + 1, [0; WALL_SAMPLES]);
        let q = 2 * side;
        for row in 0..grid.height {
            for col in 0..grid.width {
                if !grid.is_open(row as i64, col as i64) {
                    continue;
                }
                let (cx, cy) = (col, (h - 1) as usize - row);
                let (x0, y0) = (cx as f32 * CELL_SIZE, cy as f32 * CELL_SIZE);
                let mut s = [[0u32; 3]; 3];
                for (i, column) in s.iter_mut().enumerate() {
                    for (j, v) in column.iter_mut().enumerate() {
                        let (x, y) = lighting::floor_sample(x0, y0, i, j);
                        *v = self.light([x, y, FLOOR_Z], [0.0, 0.0, 1.0], lights) as u32;
                    }
                }
                let theme = scene.themes.get(grid.theme(row as i64, col as i64));
                let floor = (theme.floor as usize % textures::FLOOR_NAMES.len()) as u32;
                for (qi, qj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let corners = [s[qi][qj], s[qi + 1][qj], s[qi][qj + 1], s[qi + 1][qj + 1]];
                    self.quads[(2 * cy + qj) * q + 2 * cx + qi] = pack_quad(corners, floor);
                }
                let cell = self.index(cx as i64, cy as i64);
                for side in Side::ALL {
                    let (dr, dc) = side.step();
                    // Sides without a wall are only seen as a slab's 1-unit end face: the
                    // cell's centre light does for them.
                    self.wall_light[cell * 4 + side_index(side)] =
                        if grid.is_open(row as i64 + dr, col as i64 + dc) {
                            [s[1][1].min(255) as u8; WALL_SAMPLES]
                        } else {
                            self.wall_samples(lights, x0, y0, side)
                        };
                }
            }
        }
    }

    /// [`lighting::light_with`], tracing this table's cells for the wall test (after
    /// `build_cells`).
    fn light(&self, p: [f32; 3], n: [f32; 3], lights: &[Light]) -> u8 {
        let steps = 2 * (1usize << self.shift) + 4;
        // SAFETY: `index` masks both coordinates to S − 1, so it is < S·S = sides.len().
        let sides = |x, y| unsafe { *self.sides.get_unchecked(self.index(x, y)) };
        lighting::light_with(lights, p, n, |(lx, ly), _| {
            // The ray's parameter is 1 at the light: a face before that blocks it.
            let ray = (lx - p[0], ly - p[1]);
            trace(sides, (p[0], p[1]), ray, 1.0, steps).is_none_or(|hit| hit.t >= 1.0 - 1e-4)
        })
    }

    /// Light along the face on `side` of the cell with south-west corner (x0, y0), at z = 50,
    /// [`WALL_SAMPLES`] points from its west (south) end, 1.5 units off the wall slab.
    fn wall_samples(&self, lights: &[Light], x0: f32, y0: f32, side: Side) -> [u8; WALL_SAMPLES] {
        let off = WALL_THICKNESS + 0.5;
        let z = WALL_HEIGHT / 2.0;
        std::array::from_fn(|k| {
            let a = (k as f32 / (WALL_SAMPLES - 1) as f32 * CELL_SIZE).clamp(off, CELL_SIZE - off);
            let (p, n) = match side {
                Side::North => ([x0 + a, y0 + CELL_SIZE - off, z], [0.0, -1.0, 0.0]),
                Side::South => ([x0 + a, y0 + off, z], [0.0, 1.0, 0.0]),
                Side::East => ([x0 + CELL_SIZE - off, y0 + a, z], [-1.0, 0.0, 0.0]),
                Side::West => ([x0 + off, y0 + a, z], [1.0, 0.0, 0.0]),
            };
            self.light(p, n, lights)
        })
    }

    /// Index of a hit's face in the per-face arrays (cell · 4 + side).
    #[inline(always)]
    fn face(&self, hit: &ray::Hit) -> usize {
        self.index(hit.cell.0, hit.cell.1) * 4 + side_index(side_of(hit.facing))
    }

    #[inline(always)]
    fn index(&self, cx: i64, cy: i64) -> usize {
        let mask = (1i64 << self.shift) - 1;
        (((cy & mask) << self.shift) | (cx & mask)) as usize
    }
}

/// The wall strip of every column (structure of arrays, padded to a multiple of
/// [`LANES`]; padding columns have an empty strip). Filled by the column pass, read
/// by the row pass (which advances `v` row by row) and by the sprites (`depth`).
#[derive(Default)]
struct Columns {
    /// First wall row.
    r0: Vec<i32>,
    /// One past the last wall row.
    r1: Vec<i32>,
    /// Texture row at row 0's centre, 16.16 fixed point (at the column's mip); row r's is
    /// `v + r · dv` (wrapping), computed only where the row shows wall.
    v: Vec<i32>,
    /// Increment of `v` per screen row.
    dv: Vec<i32>,
    /// Start of the column's texels in `TextureSet::walls` (texture, mip and u).
    base: Vec<i32>,
    /// Mip side − 1.
    vmask: Vec<i32>,
    /// Light of the column (0..=255, /256).
    shade: Vec<i32>,
    /// First and one-past-last decal row (equal where the column shows no decal).
    d0: Vec<i32>,
    d1: Vec<i32>,
    /// Decal texture row at row 0's centre, 16.16, and its increment per row.
    dvv: Vec<i32>,
    ddv: Vec<i32>,
    /// Start of the column's texels in `TextureSet::decals`.
    dbase: Vec<i32>,
    /// Decal mip side − 1.
    dmask: Vec<i32>,
    /// Panorama column of the column's azimuth (this frame).
    az: Vec<i32>,
    /// View-axis depth of the wall (∞ where no face was found).
    depth: Vec<f32>,
    /// Per group of [`LANES`] columns: the rows in which the row pass must look at their
    /// strips, and a copy of the strips the AVX2 row pass reads ([`Columns::find_group_rows`]).
    groups: Vec<Group>,
}

/// One group of [`LANES`] columns: their strips side by side (so the AVX2 row pass reads
/// every field from one pointer at fixed offsets, and keeps its registers for the pixels),
/// and the rows in which they show wall or decal, each as rows [first, end) (empty where
/// first ≥ end), so the row pass tests lanes only where needed.
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, Default)]
struct Group {
    /// The [`Columns`] fields of the group's columns.
    r0: [i32; LANES],
    r1: [i32; LANES],
    v: [i32; LANES],
    dv: [i32; LANES],
    base: [i32; LANES],
    vmask: [i32; LANES],
    shade: [i32; LANES],
    d0: [i32; LANES],
    d1: [i32; LANES],
    dvv: [i32; LANES],
    ddv: [i32; LANES],
    dbase: [i32; LANES],
    dmask: [i32; LANES],
    az: [i32; LANES],
    /// Some column may show wall: (min r0, max r1).
    any_wall: (i32, i32),
    /// Every column shows wall: (max r0, min r1).
    all_wall: (i32, i32),
    /// Some column shows a decal (i32::MAX, i32::MIN where none does).
    decal: (i32, i32),
}

impl Group {
    /// Whether row r lies in `rows` = [first, end).
    #[inline(always)]
    fn has((first, end): (i32, i32), r: i32) -> bool {
        first <= r && r < end
    }
}

impl Columns {
    fn new(width: usize) -> Columns {
        let n = width.div_ceil(PAD) * PAD;
        let z = || vec![0; n];
        Columns {
            r0: z(),
            r1: z(),
            v: z(),
            dv: z(),
            base: z(),
            vmask: z(),
            shade: z(),
            d0: z(),
            d1: z(),
            dvv: z(),
            ddv: z(),
            dbase: z(),
            dmask: z(),
            az: z(),
            depth: vec![f32::INFINITY; n],
            groups: vec![Group::default(); n / LANES],
        }
    }

    /// Fills `groups` from the wall and decal strips.
    fn find_group_rows(&mut self) {
        for (g, rows) in self.groups.iter_mut().enumerate() {
            let lanes = g * LANES..(g + 1) * LANES;
            let copy =
                |to: &mut [i32; LANES], from: &[i32]| to.copy_from_slice(&from[lanes.clone()]);
            copy(&mut rows.r0, &self.r0);
            copy(&mut rows.r1, &self.r1);
            copy(&mut rows.v, &self.v);
            copy(&mut rows.dv, &self.dv);
            copy(&mut rows.base, &self.base);
            copy(&mut rows.vmask, &self.vmask);
            copy(&mut rows.shade, &self.shade);
            copy(&mut rows.d0, &self.d0);
            copy(&mut rows.d1, &self.d1);
            copy(&mut rows.dvv, &self.dvv);
            copy(&mut rows.ddv, &self.ddv);
            copy(&mut rows.dbase, &self.dbase);
            copy(&mut rows.dmask, &self.dmask);
            copy(&mut rows.az, &self.az);
            let (r0, r1) = (&self.r0[lanes.clone()], &self.r1[lanes.clone()]);
            let (d0, d1) = (&self.d0[lanes.clone()], &self.d1[lanes]);
            let min = |a: &[i32]| a.iter().copied().fold(i32::MAX, i32::min);
            let max = |a: &[i32]| a.iter().copied().fold(i32::MIN, i32::max);
            rows.any_wall = (min(r0), max(r1));
            rows.all_wall = (max(r0), min(r1));
            let shown = (0..LANES).filter(|&i| d0[i] < d1[i]);
            rows.decal = shown.fold((i32::MAX, i32::MIN), |(first, end), i| {
                (first.min(d0[i]), end.max(d1[i]))
            });
        }
    }

    /// Whether any column of lane group `g` (of [`LANES`]) shows a decal in row `r`.
    #[inline(always)]
    fn decal_in_row(&self, g: usize, r: i32) -> bool {
        Group::has(self.groups[g].decal, r)
    }

    /// Stores column `c`'s strip.
    #[inline(always)]
    fn set(&mut self, c: usize, s: &Strip) {
        assert!(c < self.depth.len());
        self.depth[c] = s.depth;
        // SAFETY: every array has depth.len() entries (`Columns::new`, never resized).
        let put = |a: &mut Vec<i32>, x: i32| unsafe { *a.get_unchecked_mut(c) = x };
        put(&mut self.r0, s.r0);
        put(&mut self.r1, s.r1);
        put(&mut self.v, s.v);
        put(&mut self.dv, s.dv);
        put(&mut self.base, s.base);
        put(&mut self.vmask, s.vmask);
        put(&mut self.shade, s.shade);
        put(&mut self.d0, s.d0);
        put(&mut self.d1, s.d1);
        put(&mut self.dvv, s.dvv);
        put(&mut self.ddv, s.ddv);
        put(&mut self.dbase, s.dbase);
        put(&mut self.dmask, s.dmask);
        put(&mut self.az, s.az);
    }

    /// Stores column `c`'s decal rows (and, where it shows a decal, its decal texels); the
    /// row pass reads the other decal fields only in rows d0..d1.
    #[inline(always)]
    fn set_decal(&mut self, c: usize, s: &Strip) {
        assert!(c < self.depth.len());
        // SAFETY: every array has depth.len() entries (`Columns::new`, never resized).
        let put = |a: &mut Vec<i32>, x: i32| unsafe { *a.get_unchecked_mut(c) = x };
        put(&mut self.d0, s.d0);
        put(&mut self.d1, s.d1);
        if s.d0 < s.d1 {
            put(&mut self.dvv, s.dvv);
            put(&mut self.ddv, s.ddv);
            put(&mut self.dbase, s.dbase);
            put(&mut self.dmask, s.dmask);
        }
    }
}

/// One column of [`Columns`], built in registers and stored at once (one bounds check).
#[derive(Clone, Copy, Default)]
struct Strip {
    depth: f32,
    r0: i32,
    r1: i32,
    v: i32,
    dv: i32,
    base: i32,
    vmask: i32,
    shade: i32,
    d0: i32,
    d1: i32,
    dvv: i32,
    ddv: i32,
    dbase: i32,
    dmask: i32,
    az: i32,
}

/// The sky as seen from a level eye: colour by azimuth (column) and tan(elevation) (row).
struct Panorama {
    /// log2 of the number of azimuth columns P (a power of two ≥ 4 W: ≤ one pixel each).
    log2: u32,
    /// Rows: row j covers tan(elevation) ∈ [j/f, (j + 1)/f).
    rows: usize,
    /// rows × P texels, row-major.
    texels: Vec<u32>,
}

/// Panoramas built so far, by (texture set address, width, height): worlds of one size
/// share one, which keeps N worlds' sky in one cache footprint and builds it once.
type PanoramaKey = (usize, usize, usize);
static PANORAMAS: std::sync::Mutex<Vec<(PanoramaKey, std::sync::Arc<Panorama>)>> =
    std::sync::Mutex::new(Vec::new());

impl Panorama {
    /// The panorama for `textures` at this frame size, built on first use.
    fn shared(
        textures: &'static TextureSet,
        width: usize,
        height: usize,
        focal: f32,
    ) -> std::sync::Arc<Panorama> {
        let key = (textures as *const TextureSet as usize, width, height);
        // A poisoned lock only means another thread panicked while building: rebuild here.
        let mut cache = PANORAMAS.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, p)) = cache.iter().find(|(k, _)| *k == key) {
            return p.clone();
        }
        let p = std::sync::Arc::new(Panorama::new(&textures.sky, width, height, focal));
        cache.push((key, p.clone()));
        p
    }

    fn new(sky: &textures::SkyBox, width: usize, height: usize, focal: f32) -> Panorama {
        let log2 = (4 * width.max(1)).next_power_of_two().trailing_zeros();
        let p = 1usize << log2;
        let rows = height.div_ceil(2) + 1;
        let spread = (std::f32::consts::PI / p as f32).max(0.5 / focal);
        let mut texels = Vec::with_capacity(rows * p);
        for j in 0..rows {
            let tan = (j as f32 + 0.5) / focal;
            for i in 0..p {
                let az = (i as f32 + 0.5) / p as f32 * std::f32::consts::TAU;
                let rgb = sky.sample([az.cos(), az.sin(), tan], spread, 3);
                let c = |k: usize| rgb[k].round().clamp(0.0, 255.0) as u8;
                texels.push(textures::pack(c(0), c(1), c(2)));
            }
        }
        Panorama { log2, rows, texels }
    }
}

/// The floor under one screen row: 16.16 cell coordinates of column 0 and their
/// step per column, and the mip level's texel addressing.
#[derive(Clone, Copy)]
struct FloorRow {
    fx: i32,
    fy: i32,
    dfx: i32,
    dfy: i32,
    /// Mip offset inside a texture.
    off: i32,
    /// Right shift from 16.16 cell units to texels of the mip.
    ushift: i32,
    /// Mip side − 1.
    umask: i32,
    /// log2 of the mip side (row stride shift).
    vshift: i32,
}

impl FloorRow {
    /// The row whose column 0 is at [fx, fy] (16.16 cell units), stepping [dfx, dfy] per
    /// column, at mip `level`.
    #[inline(always)]
    fn new([fx, fy, dfx, dfy]: [i32; 4], level: usize) -> FloorRow {
        FloorRow {
            fx,
            fy,
            dfx,
            dfy,
            off: MIP_OFFSETS[level] as i32,
            ushift: 16 - TEX_LOG2 as i32 + level as i32,
            umask: (TEX_SIZE as i32 >> level) - 1,
            vshift: TEX_LOG2 as i32 - level as i32,
        }
    }
}

/// Renders first-person RGB frames of one fixed size. Owns every scratch buffer, so
/// [`Renderer::render`] allocates nothing (the cell tables are rebuilt, reusing their
/// memory, only when a new level arrives; the sprite order grows only past its
/// largest sprite count so far).
pub struct Renderer {
    width: usize,
    height: usize,
    /// Focal length in pixels: (W/2) / tan(90°/2) (ENV_SPEC §10).
    focal: f32,
    /// Per column c: camera-space slope ((c + ½) − W/2) / f of its ray.
    col_slope: Vec<f32>,
    /// Per column c: atan(slope) in degrees (azimuth of the column left of the view axis, negated).
    col_angle: Vec<f32>,
    /// Per sky row r and column c (padded to a multiple of 8, index r · padded + c): the
    /// panorama row of pixel (r, c), shifted to its start: ⌊(H/2 − r − ½) / √(1 + slope_c²)⌋
    /// = ⌊f · tan(elevation)⌋ (no pitch, so constant), capped at the last row.
    sky_row: Vec<i32>,
    /// Rows whose centre is at or above the horizon H/2: sky (or wall).
    sky_rows: usize,
    /// Per floor row r ≥ sky_rows: f / (r + ½ − H/2), so that distance = (eye − 1) · this
    /// (padded with 1s to a multiple of 8 rows, for the AVX2 floor rows).
    row_scale: Vec<f32>,
    /// Shared by every renderer of this size and texture set ([`Panorama::shared`]).
    sky: std::sync::Arc<Panorama>,
    textures: &'static TextureSet,
    columns: Columns,
    /// The column pass's ray hits, for the AVX2 strips.
    hits: strips::Hits,
    cells: CellTable,
    /// Sprite (depth, index) pairs sorted far-to-near.
    order: Vec<(f32, u32)>,
}

impl Renderer {
    /// A renderer for `width` × `height` frames (any size; 96 × 72 for the agent) that samples
    /// `textures` ([`textures::shared`] for DeepMind Lab's, [`textures::procedural`] for the fallback).
    pub fn new(width: usize, height: usize, textures: &'static TextureSet) -> Renderer {
        let focal = (width as f32 / 2.0).max(0.5); // (W/2) / tan(45°)
        let half_w = width as f32 / 2.0;
        let half_h = height as f32 / 2.0;
        let col_slope: Vec<f32> = (0..width)
            .map(|c| (c as f32 + 0.5 - half_w) / focal)
            .collect();
        let col_angle = col_slope.iter().map(|s| s.atan().to_degrees()).collect();
        let sky_rows = height.div_ceil(2);
        let sky = Panorama::shared(textures, width, height, focal);
        let padded = width.div_ceil(PAD) * PAD;
        let sky_row = (0..sky_rows * padded)
            .map(|i| {
                let (r, c) = (i / padded, i % padded);
                let s = col_slope.get(c).copied().unwrap_or(0.0);
                let up = half_h - r as f32 - 0.5;
                let row = ((up / (1.0 + s * s).sqrt()) as i32).clamp(0, sky.rows as i32 - 1);
                row << sky.log2
            })
            .collect();
        let floor_rows = height - sky_rows;
        let row_scale = (sky_rows..sky_rows + floor_rows.div_ceil(LANES) * LANES)
            .map(|r| {
                if r < height {
                    focal / (r as f32 + 0.5 - half_h)
                } else {
                    1.0
                }
            })
            .collect();
        Renderer {
            width,
            height,
            focal,
            col_slope,
            col_angle,
            sky_row,
            sky_rows,
            row_scale,
            sky,
            textures,
            columns: Columns::new(width),
            hits: strips::Hits::new(width),
            cells: CellTable::default(),
            order: Vec::with_capacity(64),
        }
    }

    /// Frame width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Frame height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Renders the view from `camera` into `out`: row-major H × W × 3 RGB u8.
    ///
    /// # Panics
    /// If `out.len() != width · height · 3` (a caller bug, not a data error).
    pub fn render(&mut self, scene: &Scene, camera: &Camera, sprites: &[Sprite], out: &mut [u8]) {
        self.render_with(scene, camera, sprites, out, RowPass::Best);
    }

    /// [`Renderer::render`], optionally forcing the scalar row pass (to test it against SIMD).
    fn render_with(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        sprites: &[Sprite],
        out: &mut [u8],
        pass: RowPass,
    ) {
        let (w, h) = (self.width, self.height);
        assert_eq!(
            out.len(),
            w * h * 3,
            "render: the output buffer holds {} bytes but a {w}×{h} RGB frame needs {}",
            out.len(),
            w * h * 3
        );
        if w == 0 || h == 0 {
            return;
        }
        self.cells.update(scene);
        let (sin, cos) = camera.yaw_deg.to_radians().sin_cos();
        let view = View {
            fwd: (cos, sin),
            right: (sin, -cos),
            camera: *camera,
        };
        self.cast_columns(&view, pass);
        self.compose(&view, out, pass);
        self.sprites(&view, sprites, out);
    }

    /// One ray per column: the wall strip's rows, texture column, mip and light, the decal
    /// strip where the face has one, and the column's sky azimuth. The rays are traced one
    /// by one (the DDA branches per cell); with AVX2 the strips of 8 columns are then
    /// computed at once from the recorded hits ([`strips`]), else column by column.
    #[inline(never)]
    fn cast_columns(&mut self, view: &View, pass: RowPass) {
        let eye = view.camera.z;
        let steps = 2 * (1usize << self.cells.shift) + 4;
        let origin = (view.camera.x, view.camera.y);
        // Columns recorded for the AVX2 strips: whole groups of 8.
        let simd_end = if strips::available(pass) {
            self.width / LANES * LANES
        } else {
            0
        };
        // Columns whose rays were traced 8 at a time (AVX2).
        #[allow(unused_mut)]
        let mut traced = 0;
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        if simd_end > 0 && dda_avx2::usable(origin.0, origin.1) {
            while traced < simd_end {
                // SAFETY: the build targets AVX2; traced + 8 ≤ W.
                unsafe { self.trace_group(view, traced) };
                traced += LANES;
            }
        }
        for c in traced..self.width {
            let s = self.col_slope[c];
            let ray = (view.fwd.0 + s * view.right.0, view.fwd.1 + s * view.right.1);
            let cells = &self.cells;
            // SAFETY: `index` masks both coordinates to S − 1, so it is < S·S = sides.len().
            let sides = |x, y| unsafe { *cells.sides.get_unchecked(cells.index(x, y)) };
            // The map is enclosed by solid cells (the ring outside it included), so a face
            // is always found; None only for non-finite cameras.
            let hit = trace(sides, origin, ray, f32::INFINITY, steps);
            if c < simd_end {
                self.record_hit(c, hit.as_ref(), ray, eye);
            } else {
                let strip = match &hit {
                    Some(hit) => self.wall_strip(hit, ray, eye),
                    None => Strip {
                        depth: f32::INFINITY,
                        ..Strip::default()
                    },
                };
                let az = self.azimuth(view.camera.yaw_deg, c);
                self.columns.set(c, &Strip { az, ..strip });
            }
        }
        if simd_end > 0 {
            self.strips(view);
        }
        self.columns.find_group_rows();
    }

    /// Records column c's hit for the AVX2 strips, and stores its decal strip.
    #[inline(always)]
    fn record_hit(&mut self, c: usize, hit: Option<&ray::Hit>, ray: (f32, f32), eye: f32) {
        let mut strip = Strip::default();
        if let Some(hit) = hit {
            self.hits.record(c, hit, ray, &self.cells);
            let face = self.cells.face(hit);
            self.decal_strip(&mut strip, hit, ray, face, eye);
        } else {
            self.hits.record_none(c);
        }
        self.columns.set_decal(c, &strip);
    }

    /// Panorama column of column c's azimuth at heading `yaw_deg` (non-finite: 0).
    #[inline(always)]
    fn azimuth(&self, yaw_deg: f32, c: usize) -> i32 {
        let p = 1usize << self.sky.log2;
        let yaw = if yaw_deg.is_finite() { yaw_deg } else { 0.0 };
        // Azimuth in turns, wrapped to [0, 1) without fmod.
        let turns = (yaw - self.col_angle[c]) * (1.0 / 360.0);
        let az = (turns - turns.floor()) * p as f32;
        (az as i32).clamp(0, p as i32 - 1)
    }

    /// A column's wall strip (and decal strip) from its ray's hit (`az` left 0); the
    /// reference for the AVX2 strips ([`strips`]: same float operations in the same order).
    #[inline(always)]
    fn wall_strip(&self, hit: &ray::Hit, ray: (f32, f32), eye: f32) -> Strip {
        let (h, f) = (self.height, self.focal);
        let half_h = h as f32 / 2.0;
        let cells = &self.cells;
        let mut s = Strip::default();
        // The ray's forward component is 1, so t is the view-axis depth.
        let t = hit.t.max(1e-3);
        s.depth = t;
        let inv = f / t;
        let y_top = half_h - (WALL_HEIGHT - eye) * inv;
        let y_bot = half_h + (eye - FLOOR_Z) * inv;
        // Rows whose centre r + ½ lies in [y_top, y_bot).
        s.r0 = pixel_row(y_top, h);
        s.r1 = pixel_row(y_bot, h);
        // Texture rows per screen row, and the mip level that matches it.
        let dv = t / f * TEXELS_PER_UNIT;
        // Across the face a column step moves t / (f·|r_n|) units, r_n the ray's component
        // along the face normal (the ray's forward component is 1); the mip follows the
        // geometric mean of both footprints, as on the floor.
        let (normal, _) = face_axes(hit.facing, ray);
        let level = mip_level((dv * dv / normal.abs()).sqrt());
        let size = TEX_SIZE >> level;
        let cells_along = hit.along / CELL_SIZE;
        let raw = cells_along - cells_along.floor();
        // Left-to-right on screen = increasing u on every face.
        let frac = if mirrored(hit.facing) { 1.0 - raw } else { raw };
        let u = ((frac * size as f32) as i32).clamp(0, size as i32 - 1) as usize;
        let wall = cells.walls[cells.index(hit.cell.0, hit.cell.1)] as usize;
        s.base = (wall * TEX_STRIDE + MIP_OFFSETS[level] + u * size) as i32;
        s.vmask = size as i32 - 1;
        let face = cells.face(hit);
        s.shade = face_light(&cells.wall_light[face], raw) as i32;
        // v (texels down from the top of the 100-high face) at row 0's centre, 16.16.
        let v0 = (WALL_HEIGHT - eye + (0.5 - half_h) / inv) * TEXELS_PER_UNIT;
        let scale = (65536u32 >> level) as f32; // 65536 / 2^level, exactly
        s.v = (v0 * scale) as i32;
        s.dv = (dv * scale) as i32;
        self.decal_strip(&mut s, hit, ray, face, eye);
        s
    }

    /// Writes the decal strip of a hit on face `face` into `s`, if the face has a picture
    /// and the ray meets it (else leaves `s`'s decal fields as they are).
    #[inline(always)]
    fn decal_strip(&self, s: &mut Strip, hit: &ray::Hit, ray: (f32, f32), face: usize, eye: f32) {
        let picture = self.cells.decal[face];
        if picture == NO_DECAL {
            return;
        }
        let t = hit.t.max(1e-3);
        let (normal, along_dir) = face_axes(hit.facing, ray);
        let cell_start = (hit.along / CELL_SIZE).floor() * CELL_SIZE;
        let strip = DecalStrip::new(
            t,
            hit.along - cell_start,
            normal,
            along_dir,
            mirrored(hit.facing),
        );
        if let Some(strip) = strip {
            strip.write(s, picture as usize, eye, self.focal, self.height);
        }
    }

    /// The floor under row r (r ≥ sky_rows).
    fn floor_row(&self, view: &View, r: usize) -> FloorRow {
        let f = self.focal;
        let eye = (view.camera.z - FLOOR_Z).max(1e-3);
        // View-axis distance of the row's floor.
        let dist = eye * self.row_scale[r - self.sky_rows];
        // World point under column c: camera + dist·(fwd + slope_c·right), linear in c.
        let s0 = self.col_slope[0];
        let x0 = view.camera.x + dist * (view.fwd.0 + s0 * view.right.0);
        let y0 = view.camera.y + dist * (view.fwd.1 + s0 * view.right.1);
        let (dx, dy) = (dist / f * view.right.0, dist / f * view.right.1);
        // Mip level from the texel footprint: across (dist/f) and along (dist²/(f·eye)).
        let across = dist / f * TEXELS_PER_UNIT;
        let along = dist * dist / (f * eye) * TEXELS_PER_UNIT;
        let level = mip_level((across * along).sqrt());
        let fixed = |v: f32| (v * FIXED) as i32;
        FloorRow::new([fixed(x0), fixed(y0), fixed(dx), fixed(dy)], level)
    }

    /// The row pass: every pixel from sky or floor, overlaid by the wall strips.
    fn compose(&mut self, view: &View, out: &mut [u8], pass: RowPass) {
        #[cfg(target_arch = "x86_64")]
        if pass == RowPass::Best && has_avx512() {
            // SAFETY: the CPU has AVX-512 F, BW and VBMI (checked at run time).
            return unsafe { self.compose_avx512(view, out) };
        }
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        if pass != RowPass::Scalar {
            // SAFETY: the build targets AVX2 (cfg above).
            return unsafe { self.compose_avx2(view, out) };
        }
        self.compose_scalar(view, out);
    }

    /// Sky texel of pixel (r, c), r < sky_rows: panorama row from the pixel's
    /// tan(elevation) · f = (H/2 − r − ½) / |horizontal ray|.
    #[inline(always)]
    fn sky_texel(&self, r: usize, c: usize) -> u32 {
        let row = self.sky_row[r * self.columns.az.len() + c];
        self.sky.texels[(row | self.columns.az[c]) as usize]
    }

    /// Scalar row pass; the reference for [`Renderer::compose_avx2`] (same integer ops).
    fn compose_scalar(&mut self, view: &View, out: &mut [u8]) {
        let w = self.width;
        let tex = self.textures;
        let shift = self.cells.shift as i32;
        let qmask = (2i32 << self.cells.shift) - 1;
        for r in 0..self.height {
            let floor = (r >= self.sky_rows).then(|| self.floor_row(view, r));
            let ri = r as i32;
            for c in 0..w {
                let cols = &self.columns;
                let px = if cols.r0[c] <= ri && ri < cols.r1[c] {
                    let texel = if cols.d0[c] <= ri && ri < cols.d1[c] {
                        let v = cols.dvv[c].wrapping_add(ri.wrapping_mul(cols.ddv[c]));
                        tex.decals[(cols.dbase[c] + ((v >> 16) & cols.dmask[c])) as usize]
                    } else {
                        let v = cols.v[c].wrapping_add(ri.wrapping_mul(cols.dv[c]));
                        tex.walls[(cols.base[c] + ((v >> 16) & cols.vmask[c])) as usize]
                    };
                    shade(texel, cols.shade[c] as u32)
                } else if let Some(fr) = &floor {
                    let fx = fr.fx.wrapping_add((c as i32).wrapping_mul(fr.dfx));
                    let fy = fr.fy.wrapping_add((c as i32).wrapping_mul(fr.dfy));
                    let quad = (((fy >> 15) & qmask) << (shift + 1)) | ((fx >> 15) & qmask);
                    let entry = self.cells.quads[quad as usize];
                    let u = (fx >> fr.ushift) & fr.umask;
                    let v = (fy >> fr.ushift) & fr.umask;
                    let base = ((entry >> 24) << FLOOR_STRIDE_LOG2) as i32;
                    let t = base + fr.off + ((v << fr.vshift) | u);
                    let light = bilinear(entry, (fx >> 7) & 0xFF, (fy >> 7) & 0xFF);
                    shade(tex.floors[t as usize], light)
                } else {
                    self.sky_texel(r, c)
                };
                out[(r * w + c) * 3..][..3].copy_from_slice(&textures::unpack(px));
            }
        }
    }

    /// AVX-512 row pass: [`Renderer::compose_avx2`] with 16 pixels per step, mask registers
    /// for the wall and decal lanes, and one byte permute (VBMI) to pack 16 RGB pixels.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
    unsafe fn compose_avx512(&mut self, view: &View, out: &mut [u8]) {
        use std::arch::x86_64::*;
        const L: usize = 16;
        let w = self.width;
        let tex = self.textures;
        let (walls, floors, decals) = (
            tex.walls.as_ptr() as *const i32,
            tex.floors.as_ptr() as *const i32,
            tex.decals.as_ptr() as *const i32,
        );
        let sky_texels = self.sky.texels.as_ptr() as *const i32;
        let (sky_row, pw) = (self.sky_row.as_ptr(), self.columns.az.len());
        let quads = self.cells.quads.as_ptr() as *const i32;
        let cols = &self.columns;
        let qshift = _mm_cvtsi32_si128(self.cells.shift as i32 + 1);
        let qmask = _mm512_set1_epi32((2i32 << self.cells.shift) - 1);
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let byte = _mm512_set1_epi32(0xFF);
        let six = _mm512_set1_epi32(0x3F);
        let shade16 = |texel: __m512i, s: __m512i| {
            let rb_mask = _mm512_set1_epi32(0x00FF_00FF);
            let g_mask = _mm512_set1_epi32(0x0000_FF00);
            let rb =
                _mm512_srli_epi32::<8>(_mm512_mullo_epi32(_mm512_and_si512(texel, rb_mask), s));
            let g = _mm512_srli_epi32::<8>(_mm512_mullo_epi32(_mm512_and_si512(texel, g_mask), s));
            _mm512_or_si512(_mm512_and_si512(rb, rb_mask), _mm512_and_si512(g, g_mask))
        };
        let bilinear16 = |e: __m512i, fu: __m512i, fv: __m512i| {
            let a = _mm512_and_si512(e, six);
            let b = _mm512_and_si512(_mm512_srli_epi32::<6>(e), six);
            let c = _mm512_and_si512(_mm512_srli_epi32::<12>(e), six);
            let d = _mm512_and_si512(_mm512_srli_epi32::<18>(e), six);
            let bottom = _mm512_add_epi32(
                _mm512_slli_epi32::<8>(a),
                _mm512_mullo_epi32(_mm512_sub_epi32(b, a), fu),
            );
            let top = _mm512_add_epi32(
                _mm512_slli_epi32::<8>(c),
                _mm512_mullo_epi32(_mm512_sub_epi32(d, c), fu),
            );
            _mm512_srai_epi32::<14>(_mm512_add_epi32(
                _mm512_slli_epi32::<8>(bottom),
                _mm512_mullo_epi32(_mm512_sub_epi32(top, bottom), fv),
            ))
        };
        // One load when the first and last lane share an index (monotone in c), else a gather.
        let fetch = |base: *const i32, idx: __m512i| {
            let first = _mm_cvtsi128_si32(_mm512_castsi512_si128(idx));
            let last = _mm_extract_epi32::<3>(_mm512_extracti32x4_epi32::<3>(idx));
            if first == last {
                _mm512_set1_epi32(*base.add(first as usize))
            } else {
                _mm512_i32gather_epi32::<4>(idx, base)
            }
        };
        // Byte j < 48 of the packed row: channel j % 3 of pixel j / 3.
        let pack: [u8; 64] = std::array::from_fn(|j| {
            if j < 48 {
                (4 * (j / 3) + j % 3) as u8
            } else {
                0
            }
        });
        let pack = _mm512_loadu_si512(pack.as_ptr() as *const _);
        for r in 0..self.height {
            let floor = (r >= self.sky_rows).then(|| self.floor_row(view, r));
            let rv = _mm512_set1_epi32(r as i32);
            let (mut fx, mut fy, dfx16, dfy16) = match &floor {
                Some(fr) => (
                    _mm512_add_epi32(
                        _mm512_set1_epi32(fr.fx),
                        _mm512_mullo_epi32(lane, _mm512_set1_epi32(fr.dfx)),
                    ),
                    _mm512_add_epi32(
                        _mm512_set1_epi32(fr.fy),
                        _mm512_mullo_epi32(lane, _mm512_set1_epi32(fr.dfy)),
                    ),
                    _mm512_set1_epi32(fr.dfx.wrapping_mul(L as i32)),
                    _mm512_set1_epi32(fr.dfy.wrapping_mul(L as i32)),
                ),
                None => {
                    let z = _mm512_setzero_si512();
                    (z, z, z, z)
                }
            };
            let row = out.as_mut_ptr().add(r * w * 3);
            for c in (0..w.div_ceil(L)).map(|i| i * L) {
                // SAFETY (all loads below): the column arrays hold w rounded up to 16 entries.
                let ld = |v: &Vec<i32>| _mm512_loadu_si512(v.as_ptr().add(c) as *const _);
                let wall: __mmask16 = _mm512_cmple_epi32_mask(ld(&cols.r0), rv)
                    & _mm512_cmpgt_epi32_mask(ld(&cols.r1), rv);
                let mut px = _mm512_setzero_si512();
                if let Some(fr) = &floor {
                    if wall != 0xFFFF {
                        let quad = _mm512_or_si512(
                            _mm512_sll_epi32(
                                _mm512_and_si512(_mm512_srai_epi32::<15>(fy), qmask),
                                qshift,
                            ),
                            _mm512_and_si512(_mm512_srai_epi32::<15>(fx), qmask),
                        );
                        // SAFETY: quad < 4·S·S = quads.len() (both coordinates masked).
                        let corners = fetch(quads, quad);
                        let base =
                            _mm512_slli_epi32::<{ FLOOR_STRIDE_LOG2 }>(_mm512_srli_epi32::<24>(
                                corners,
                            ));
                        let fu = _mm512_and_si512(_mm512_srai_epi32::<7>(fx), byte);
                        let fv = _mm512_and_si512(_mm512_srai_epi32::<7>(fy), byte);
                        let light = bilinear16(corners, fu, fv);
                        let ushift = _mm_cvtsi32_si128(fr.ushift);
                        let umask = _mm512_set1_epi32(fr.umask);
                        let u = _mm512_and_si512(_mm512_sra_epi32(fx, ushift), umask);
                        let tv = _mm512_and_si512(_mm512_sra_epi32(fy, ushift), umask);
                        let t = _mm512_add_epi32(
                            _mm512_add_epi32(base, _mm512_set1_epi32(fr.off)),
                            _mm512_or_si512(_mm512_sll_epi32(tv, _mm_cvtsi32_si128(fr.vshift)), u),
                        );
                        // SAFETY: base is a floor texture's start and the offset lies inside its mip.
                        px = shade16(_mm512_i32gather_epi32::<4>(t, floors), light);
                    }
                    fx = _mm512_add_epi32(fx, dfx16);
                    fy = _mm512_add_epi32(fy, dfy16);
                } else if wall != 0xFFFF {
                    // SAFETY: row r < sky_rows of the padded table; idx < rows · P.
                    let sky = _mm512_loadu_si512(sky_row.add(r * pw + c) as *const _);
                    let idx = _mm512_or_si512(sky, ld(&cols.az));
                    px = _mm512_i32gather_epi32::<4>(idx, sky_texels);
                }
                if wall != 0 {
                    let v = _mm512_add_epi32(ld(&cols.v), _mm512_mullo_epi32(rv, ld(&cols.dv)));
                    let t = _mm512_add_epi32(
                        ld(&cols.base),
                        _mm512_and_si512(_mm512_srai_epi32::<16>(v), ld(&cols.vmask)),
                    );
                    // SAFETY: for wall lanes, base + (v & vmask) lies inside the column's mip;
                    // other lanes are not loaded (mask).
                    let mut texel = _mm512_mask_i32gather_epi32::<4>(px, wall, t, walls);
                    let g = c / LANES;
                    if cols.decal_in_row(g, r as i32) || cols.decal_in_row(g + 1, r as i32) {
                        let decal = wall
                            & _mm512_cmple_epi32_mask(ld(&cols.d0), rv)
                            & _mm512_cmpgt_epi32_mask(ld(&cols.d1), rv);
                        let dv =
                            _mm512_add_epi32(ld(&cols.dvv), _mm512_mullo_epi32(rv, ld(&cols.ddv)));
                        let dt = _mm512_add_epi32(
                            ld(&cols.dbase),
                            _mm512_and_si512(_mm512_srai_epi32::<16>(dv), ld(&cols.dmask)),
                        );
                        // SAFETY: for decal lanes, dbase + (dv & dmask) lies inside the
                        // column's decal mip; other lanes are not loaded.
                        texel = _mm512_mask_i32gather_epi32::<4>(texel, decal, dt, decals);
                    }
                    px = _mm512_mask_blend_epi32(wall, px, shade16(texel, ld(&cols.shade)));
                }
                let bytes = _mm512_permutexvar_epi8(pack, px);
                let n = 3 * (w - c).min(L);
                // SAFETY: the row's pixels c..c + n/3: n bytes inside `out` (masked store).
                _mm512_mask_storeu_epi8(row.add(3 * c) as *mut i8, (1u64 << n) - 1, bytes);
            }
        }
    }

    /// Light (0..=255) of the floor at world (x, y), bilinear like the row pass.
    fn floor_light(&self, x: f32, y: f32) -> u32 {
        if !(x.is_finite() && y.is_finite()) {
            return 255;
        }
        let (fx, fy) = ((x * FIXED) as i32, (y * FIXED) as i32);
        let qmask = (2i32 << self.cells.shift) - 1;
        let quad = (((fy >> 15) & qmask) << (self.cells.shift + 1)) | ((fx >> 15) & qmask);
        bilinear(
            self.cells.quads[quad as usize],
            (fx >> 7) & 0xFF,
            (fy >> 7) & 0xFF,
        )
    }

    /// Apples as camera-facing billboards, far to near, hidden behind nearer walls, lit by
    /// the floor light under them (Quake III lights item models from the map's light grid).
    #[inline(never)]
    fn sprites(&mut self, view: &View, sprites: &[Sprite], out: &mut [u8]) {
        let (w, h, f) = (self.width, self.height, self.focal);
        let (half_w, half_h) = (w as f32 / 2.0, h as f32 / 2.0);
        let cam = &view.camera;
        self.order.clear();
        for (i, s) in sprites.iter().enumerate() {
            let depth = (s.x - cam.x) * view.fwd.0 + (s.y - cam.y) * view.fwd.1;
            if depth >= NEAR {
                self.order.push((depth, i as u32));
            }
        }
        self.order
            .sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let apple = &self.textures.apple;
        let n = APPLE_SIZE;
        for &(depth, i) in &self.order {
            let s = &sprites[i as usize];
            let light = self.floor_light(s.x, s.y);
            let lateral = (s.x - cam.x) * view.right.0 + (s.y - cam.y) * view.right.1;
            let inv = f / depth;
            let x0 = half_w + (lateral - 0.5 * s.width) * inv;
            let x1 = half_w + (lateral + 0.5 * s.width) * inv;
            let y0 = half_h - (s.z + s.height - cam.z) * inv;
            let y1 = half_h - (s.z - cam.z) * inv;
            let (c0, c1) = (pixel_row(x0, w) as usize, pixel_row(x1, w) as usize);
            let (r0, r1) = (pixel_row(y0, h) as usize, pixel_row(y1, h) as usize);
            let (du, dv) = (n as f32 / (x1 - x0), n as f32 / (y1 - y0));
            for c in c0..c1 {
                if depth >= self.columns.depth[c] {
                    continue;
                }
                let u = (((c as f32 + 0.5 - x0) * du) as i32).clamp(0, n as i32 - 1) as usize;
                let column = &apple[u * n..(u + 1) * n];
                for r in r0..r1 {
                    let v = (((r as f32 + 0.5 - y0) * dv) as i32).clamp(0, n as i32 - 1) as usize;
                    let px = column[v];
                    if px & OPAQUE != 0 {
                        let lit = shade(px & !OPAQUE, light);
                        out[(r * w + c) * 3..][..3].copy_from_slice(&textures::unpack(lit));
                    }
                }
            }
        }
    }
}

/// The first pixel row (or column) whose centre lies at or below screen coordinate `y`,
/// clamped to 0..=n: rows [pixel_row(a), pixel_row(b)) have centres in [a, b).
#[inline(always)]
fn pixel_row(y: f32, n: usize) -> i32 {
    // `as i32` saturates (NaN → 0) and is one conversion; `as usize` is a branchy sequence.
    ((y - 0.5).ceil() as i32).clamp(0, n as i32)
}

/// Light of a wall column at fraction `along` ∈ [0, 1) of its face (west→east or
/// south→north), piecewise linear between the face's samples (8.8 fixed point, rounded).
#[inline(always)]
fn face_light(samples: &[u8; WALL_SAMPLES], along: f32) -> u32 {
    let pos = ((along * ((WALL_SAMPLES - 1) * 256) as f32) as i32)
        .clamp(0, (WALL_SAMPLES - 1) as i32 * 256);
    let i = ((pos >> 8) as usize).min(WALL_SAMPLES - 2);
    let t = pos - ((i as i32) << 8);
    let (a, b) = (samples[i] as i32, samples[i + 1] as i32);
    (((a << 8) + (b - a) * t + 128) >> 8) as u32
}

/// Where a column's ray meets the decal square, 2 units in front of its wall.
struct DecalStrip {
    /// View-axis depth of the decal plane.
    t: f32,
    /// Position across the picture, 0 = its left edge on screen.
    u: f32,
    /// |ray component along the face normal| (the forward component is 1).
    normal: f32,
}

impl DecalStrip {
    /// The strip for a wall hit at depth `t`, `along` units into its 100-wide face, or None
    /// where the ray passes beside the picture. `normal` / `along_dir` are the ray's
    /// components across / along the face; `mirrored` as for the wall's u.
    fn new(t: f32, along: f32, normal: f32, along_dir: f32, mirrored: bool) -> Option<DecalStrip> {
        let n = normal.abs();
        if n < 1e-4 {
            return None;
        }
        let back = DECAL_OFFSET / n;
        let td = t - back;
        let a = along - back * along_dir;
        let x = (a - (CELL_SIZE - DECAL_SIZE_UNITS) / 2.0) / DECAL_SIZE_UNITS;
        if td < NEAR || !(0.0..1.0).contains(&x) {
            return None;
        }
        let u = if mirrored { 1.0 - x } else { x };
        Some(DecalStrip {
            t: td,
            u,
            normal: n,
        })
    }

    /// Writes picture `picture`'s strip into a column's strip.
    fn write(&self, s: &mut Strip, picture: usize, eye: f32, f: f32, h: usize) {
        let half_h = h as f32 / 2.0;
        let inv = f / self.t;
        let top = DECAL_CENTRE_Z + DECAL_SIZE_UNITS / 2.0;
        let bottom = DECAL_CENTRE_Z - DECAL_SIZE_UNITS / 2.0;
        s.d0 = pixel_row(half_h - (top - eye) * inv, h);
        s.d1 = pixel_row(half_h - (bottom - eye) * inv, h);
        let dv = self.t / f * DECAL_TEXELS_PER_UNIT;
        let level = mip_level((dv * dv / self.normal).sqrt()).min(DECAL_MIP_LEVELS - 1);
        let size = DECAL_SIZE >> level;
        let u = ((self.u * size as f32) as i32).clamp(0, size as i32 - 1) as usize;
        s.dbase = (picture * DECAL_STRIDE + DECAL_MIP_OFFSETS[level] + u * size) as i32;
        s.dmask = size as i32 - 1;
        let v0 = (top - eye + (0.5 - half_h) / inv) * DECAL_TEXELS_PER_UNIT;
        let scale = (65536u32 >> level) as f32; // 65536 / 2^level, exactly
        s.dvv = (v0 * scale) as i32;
        s.ddv = (dv * scale) as i32;
    }
}

/// The frame's camera basis.
struct View {
    /// Unit view direction (cos yaw, sin yaw).
    fwd: (f32, f32),
    /// Unit screen-right direction (sin yaw, −cos yaw).
    right: (f32, f32),
    camera: Camera,
}

/// Mip level for a footprint of `texels` texels per pixel: round(log2(texels)) clamped
/// to the chain, i.e. the binary exponent of texels·√2 (no libm call; NaN → 0).
#[inline]
fn mip_level(texels: f32) -> usize {
    // Also catches NaN.
    if texels.is_nan() || texels <= 1.0 {
        return 0;
    }
    let exponent = ((texels * std::f32::consts::SQRT_2).to_bits() >> 23) as i32 - 127;
    exponent.clamp(0, MIP_LEVELS as i32 - 1) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Theme;
    use crate::textures::TextureSource;
    use rand::SeedableRng;

    /// A renderer on the procedural fallback textures: these tests check geometry and must
    /// not depend on an installed labmaze wheel (the asset-backed tests are below).
    fn renderer(w: usize, h: usize) -> Renderer {
        Renderer::new(w, h, textures::procedural())
    }

    /// The lights DeepMind Lab would place in `grid` (fixed intensities seed).
    fn lights(grid: &Grid) -> Vec<Light> {
        lighting::place(grid, &mut rand_pcg::Pcg64::seed_from_u64(0))
    }

    /// A scene with the grid's lights and no decals.
    fn scene<'a>(grid: &'a Grid, themes: &'a Themes, lights: &'a [Light]) -> Scene<'a> {
        Scene {
            grid,
            themes,
            decals: &[],
            lights,
        }
    }

    const EYE: f32 = 51.0;

    fn corridor() -> Grid {
        // Open row 1, columns 1..=5: x ∈ [100, 600], y ∈ [100, 200].
        Grid::from_rows(&["*******", "*     *", "*******"])
    }

    fn open_room() -> Grid {
        Grid::from_rows(&[
            "*********",
            "*       *",
            "*       *",
            "*       *",
            "*       *",
            "*       *",
            "*       *",
            "*       *",
            "*********",
        ])
    }

    fn frame(grid: &Grid, w: usize, h: usize, cam: Camera, sprites: &[Sprite]) -> Vec<u8> {
        let mut r = renderer(w, h);
        let mut out = vec![0u8; w * h * 3];
        let (themes, lights) = (Themes::all_default(), lights(grid));
        r.render(&scene(grid, &themes, &lights), &cam, sprites, &mut out);
        out
    }

    fn px(img: &[u8], w: usize, r: usize, c: usize) -> [u8; 3] {
        let i = (r * w + c) * 3;
        [img[i], img[i + 1], img[i + 2]]
    }

    fn is_sky(p: [u8; 3]) -> bool {
        p[2] > 180 && p[1] > 140 && p[0] < 140
    }

    /// Default wall (green, mean (85, 120, 76)) shaded down by at most ~0.6.
    fn is_default_wall(p: [u8; 3]) -> bool {
        p[1] > p[0] && p[1] > p[2] && p[2] < 150
    }

    /// Default floor (orange, mean (211, 146, 27)).
    fn is_default_floor(p: [u8; 3]) -> bool {
        p[0] > p[1] && p[1] > p[2] && p[0] > 100
    }

    /// Reference "is pixel (r, c) a wall", straight from the pinhole model: the ray
    /// through the pixel centre, (fwd + a·right + b·up) with a = (c + ½ − W/2)/f,
    /// b = (H/2 − r − ½)/f, meets the face plane x = x_face at depth d = x_face − x_cam;
    /// it is a wall there iff 1 ≤ eye + b·d ≤ 100.
    fn literal_wall_rows(w: usize, h: usize, d: f32) -> usize {
        let f = w as f64 / 2.0;
        (0..h)
            .filter(|&r| {
                let b = (h as f64 / 2.0 - r as f64 - 0.5) / f;
                let z = EYE as f64 + b * d as f64;
                (FLOOR_Z as f64..=WALL_HEIGHT as f64).contains(&z)
            })
            .count()
    }

    #[test]
    fn wall_straight_ahead_fills_the_middle_columns() {
        let (w, h) = (96, 72);
        let img = frame(
            &corridor(),
            w,
            h,
            Camera {
                x: 350.0,
                y: 150.0,
                z: EYE,
                yaw_deg: 0.0,
            },
            &[],
        );
        for c in 40..56 {
            assert!(
                is_default_wall(px(&img, w, h / 2, c)),
                "column {c}: {:?}",
                px(&img, w, h / 2, c)
            );
        }
        assert!(is_sky(px(&img, w, 0, 48)), "top: {:?}", px(&img, w, 0, 48));
        assert!(
            is_default_floor(px(&img, w, h - 1, 48)),
            "bottom: {:?}",
            px(&img, w, h - 1, 48)
        );
    }

    #[test]
    fn projected_wall_height_matches_the_pinhole_formula() {
        for (w, h) in [(96, 72), (384, 288), (17, 13)] {
            for x in [180.0f32, 250.0, 330.0, 410.0, 500.0, 560.0] {
                let img = frame(
                    &corridor(),
                    w,
                    h,
                    Camera {
                        x,
                        y: 150.0,
                        z: EYE,
                        yaw_deg: 0.0,
                    },
                    &[],
                );
                // The east wall's face is 1 unit inside the last open cell: x = 599.
                let expected = literal_wall_rows(w, h, 599.0 - x);
                let c = w / 2;
                let got = (0..h)
                    .filter(|&r| is_default_wall(px(&img, w, r, c)))
                    .count();
                assert!(
                    (got as i64 - expected as i64).abs() <= 1,
                    "{w}×{h}, camera x {x}: {got} wall rows, pinhole says {expected}"
                );
            }
        }
    }

    #[test]
    fn apple_ahead_is_visible_and_hidden_behind_a_wall() {
        let (w, h) = (96, 72);
        let apple = |x: f32, y: f32| Sprite {
            x,
            y,
            z: 1.0,
            width: 25.0,
            height: 30.0,
        };
        let red = |img: &[u8]| {
            (h / 2..h)
                .flat_map(|r| (40..56).map(move |c| (r, c)))
                .filter(|&(r, c)| {
                    let p = px(img, w, r, c);
                    p[0] > 120 && p[0] as u32 > 3 * p[1] as u32
                })
                .count()
        };
        let grid = open_room();
        let cam = Camera {
            x: 150.0,
            y: 450.0,
            z: EYE,
            yaw_deg: 0.0,
        };
        let img = frame(&grid, w, h, cam, &[apple(300.0, 450.0)]);
        assert!(red(&img) > 20, "red pixels ahead: {}", red(&img));
        assert_eq!(red(&frame(&grid, w, h, cam, &[])), 0, "no apple, no red");
        // Behind the wall: the same apple beyond the east wall of the corridor.
        let img = frame(
            &corridor(),
            w,
            h,
            Camera {
                x: 350.0,
                y: 150.0,
                z: EYE,
                yaw_deg: 0.0,
            },
            &[apple(650.0, 150.0)],
        );
        assert_eq!(red(&img), 0);
        // Behind the camera: nothing.
        assert_eq!(red(&frame(&grid, w, h, cam, &[apple(50.0, 450.0)])), 0);
    }

    #[test]
    fn yaw_90_looks_north_towards_row_0() {
        // A north–south corridor (column 1, rows 1..=7); row 1 is a one-cell room `A`.
        let rows = [
            "***", "* *", "* *", "* *", "* *", "* *", "* *", "* *", "***",
        ];
        let vars = [
            "...", ".A.", "...", "...", "...", "...", "...", "...", "...",
        ];
        let maze = maze::Maze {
            height: 9,
            width: 3,
            entity: rows.concat().into_bytes(),
            variations: vars.concat().into_bytes(),
        };
        let grid = Grid::from_maze(&maze);
        assert!(grid.is_open(1, 1) && grid.is_open(7, 1) && !grid.is_open(0, 1));
        let mut themes = Themes::all_default();
        themes.0[1] = Theme { floor: 0, wall: 2 }; // lg_style_01_wall_red
        let (w, h) = (96, 72);
        // Camera in row 5: north (row 1, red) is 4 cells away, south (row 7, green) 2.
        let (x, y) = grid.cell_centre(5, 1);
        let mut r = renderer(w, h);
        let mut img = vec![0u8; w * h * 3];
        r.render(
            &scene(&grid, &themes, &lights(&grid)),
            &Camera {
                x,
                y,
                z: EYE,
                yaw_deg: 90.0,
            },
            &[],
            &mut img,
        );
        let p = px(&img, w, h / 2, w / 2);
        assert!(
            p[0] as u32 > 2 * p[1] as u32,
            "yaw 90 must see the red north end: {p:?}"
        );
        let is_red = |p: [u8; 3]| p[0] as u32 > 2 * p[1] as u32;
        let north_rows = (0..h).filter(|&r| is_red(px(&img, w, r, w / 2))).count();
        r.render(
            &scene(&grid, &themes, &lights(&grid)),
            &Camera {
                x,
                y,
                z: EYE,
                yaw_deg: -90.0,
            },
            &[],
            &mut img,
        );
        let p = px(&img, w, h / 2, w / 2);
        assert!(
            is_default_wall(p),
            "yaw −90 must see the green south end: {p:?}"
        );
        let south_rows = (0..h)
            .filter(|&r| is_default_wall(px(&img, w, r, w / 2)))
            .count();
        assert!(
            south_rows > north_rows,
            "the south end is nearer: {south_rows} vs {north_rows}"
        );
    }

    #[test]
    fn same_inputs_give_identical_bytes() {
        let grid = open_room();
        let sprites = [Sprite {
            x: 420.0,
            y: 380.0,
            z: 1.0,
            width: 25.0,
            height: 30.0,
        }];
        let cam = Camera {
            x: 230.0,
            y: 310.0,
            z: EYE,
            yaw_deg: 17.0,
        };
        let a = frame(&grid, 96, 72, cam, &sprites);
        let mut r = renderer(96, 72);
        let mut b = vec![0u8; a.len()];
        r.render(
            &scene(&grid, &Themes::all_default(), &lights(&grid)),
            &cam,
            &sprites,
            &mut b,
        );
        r.render(
            &scene(&grid, &Themes::all_default(), &lights(&grid)),
            &Camera {
                yaw_deg: 200.0,
                ..cam
            },
            &[],
            &mut b,
        );
        r.render(
            &scene(&grid, &Themes::all_default(), &lights(&grid)),
            &cam,
            &sprites,
            &mut b,
        );
        assert!(a == b, "re-rendering the same view changed the bytes");
    }

    #[test]
    fn avx512_avx2_and_scalar_row_passes_give_identical_bytes() {
        let grid = open_room();
        let mut themes = Themes::all_default();
        themes.0[0] = Theme { floor: 5, wall: 9 };
        let sprites = [Sprite {
            x: 420.0,
            y: 380.0,
            z: 1.0,
            width: 25.0,
            height: 30.0,
        }];
        for (w, h) in [(96, 72), (17, 13), (384, 288), (9, 7)] {
            let mut r = renderer(w, h);
            let (mut a, mut b) = (vec![0u8; w * h * 3], vec![1u8; w * h * 3]);
            let mut c = vec![2u8; w * h * 3];
            for i in 0..12 {
                let cam = Camera {
                    x: 130.0 + 53.0 * i as f32,
                    y: 170.0 + 41.0 * i as f32,
                    z: EYE,
                    yaw_deg: 31.0 * i as f32,
                };
                r.render_with(
                    &scene(&grid, &themes, &lights(&grid)),
                    &cam,
                    &sprites,
                    &mut a,
                    RowPass::Best,
                );
                r.render_with(
                    &scene(&grid, &themes, &lights(&grid)),
                    &cam,
                    &sprites,
                    &mut b,
                    RowPass::Scalar,
                );
                r.render_with(
                    &scene(&grid, &themes, &lights(&grid)),
                    &cam,
                    &sprites,
                    &mut c,
                    RowPass::Avx2,
                );
                assert!(
                    a == b,
                    "{w}×{h} view {i}: the best row pass and scalar differ"
                );
                assert!(c == b, "{w}×{h} view {i}: AVX2 and scalar differ");
            }
        }
    }

    #[test]
    fn the_floor_never_shows_a_solid_cell() {
        // Solid cells' floor entries have light 0, so a floor sample from one would be
        // pure black; no texture or light produces (0, 0, 0) otherwise.
        let params = maze::MazeParams {
            random_seed: 3,
            max_variations: 5,
            ..Default::default()
        };
        let m = maze::generate(&params).unwrap();
        let grid = Grid::from_maze(&m);
        let mut themes = Themes::all_default();
        for (i, t) in themes.0.iter_mut().enumerate() {
            *t = Theme {
                floor: (i * 7 % 20) as u8,
                wall: (i * 3 % 20) as u8,
            };
        }
        let (w, h) = (96, 72);
        let mut r = renderer(w, h);
        let mut img = vec![0u8; w * h * 3];
        let open: Vec<(usize, usize)> = (0..m.height)
            .flat_map(|row| (0..m.width).map(move |col| (row, col)))
            .filter(|&(row, col)| grid.is_open(row as i64, col as i64))
            .collect();
        for (i, &(row, col)) in open.iter().enumerate() {
            let (x, y) = grid.cell_centre(row, col);
            let off = (i % 7) as f32 * 10.0 - 30.0;
            let cam = Camera {
                x: x + off,
                y: y - off,
                z: EYE,
                yaw_deg: i as f32 * 47.0,
            };
            r.render(&scene(&grid, &themes, &lights(&grid)), &cam, &[], &mut img);
            assert!(
                img.chunks(3).all(|p| p != [0, 0, 0]),
                "black pixel from cell ({row}, {col})"
            );
        }
    }

    #[test]
    fn mip_level_rounds_log2() {
        for (texels, level) in [
            (0.1, 0),
            (1.0, 0),
            (1.41, 0),
            (1.42, 1),
            (2.0, 1),
            (2.8, 1),
            (2.9, 2),
            (40.0, 5),
            (1e9, 6),
        ] {
            assert_eq!(mip_level(texels), level, "{texels}");
            let reference = (texels.log2() + 0.5)
                .floor()
                .clamp(0.0, (MIP_LEVELS - 1) as f32) as usize;
            assert_eq!(level, reference, "{texels}");
        }
        assert_eq!(mip_level(f32::NAN), 0);
        assert_eq!(mip_level(-3.0), 0);
        assert_eq!(mip_level(f32::INFINITY), MIP_LEVELS - 1);
    }

    #[test]
    fn cast_ray_matches_hand_computed_distances() {
        let g = corridor();
        // Faces at x = 101 and 599, y = 101 and 199.
        assert!((cast_ray(&g, 150.0, 150.0, 0.0, 1e4) - 449.0).abs() < 1e-3);
        assert!((cast_ray(&g, 150.0, 150.0, 180.0, 1e4) - 49.0).abs() < 1e-3);
        assert!((cast_ray(&g, 150.0, 150.0, 90.0, 1e4) - 49.0).abs() < 1e-3);
        assert!((cast_ray(&g, 150.0, 150.0, -90.0, 1e4) - 49.0).abs() < 1e-3);
        assert!((cast_ray(&g, 150.0, 150.0, 45.0, 1e4) - 49.0 * 2f32.sqrt()).abs() < 1e-3);
        assert_eq!(
            cast_ray(&g, 150.0, 150.0, 0.0, 100.0),
            100.0,
            "capped at max_dist"
        );
        assert_eq!(
            cast_ray(&g, 50.0, 50.0, 0.0, 100.0),
            0.0,
            "inside a solid cell"
        );
        // An L: open cells A = row 2 col 1 (x 100–200, y 100–200), B = row 2 col 2
        // (x 200–300, y 100–200), C = row 1 col 2 (x 200–300, y 200–300). Slabs: A west,
        // south, north (y 199–200); B east, south; C west (x 200–201), east, north.
        let l = Grid::from_rows(&["****", "** *", "*  *", "****"]);
        let near = |got: f32, want: f32| assert!((got - want).abs() < 1e-2, "{got} vs {want}");
        let (sin20, sin60, sin70) = (
            20f32.to_radians().sin(),
            60f32.to_radians().sin(),
            70f32.to_radians().sin(),
        );
        // East from A through B to B's east face x = 299.
        near(cast_ray(&l, 150.0, 150.0, 0.0, 1e4), 149.0);
        // North from B through C to C's north face y = 299.
        near(cast_ray(&l, 250.0, 150.0, 90.0, 1e4), 149.0);
        // 60° from A: y = 199 at x = 150 + 49/tan 60° = 178.3, still in A.
        near(cast_ray(&l, 150.0, 150.0, 60.0, 1e4), 49.0 / sin60);
        // 160° from B: into A at x = 200 (y = 168.2), then A's north face y = 199 at x = 115.4.
        near(cast_ray(&l, 250.0, 150.0, 160.0, 1e4), 49.0 / sin20);
        // 250° from C: C's west face x = 201 would be at y = 115 (outside C), so the ray
        // leaves C southwards (x = 231.8), crosses B, enters A at x = 200 (y = 112.6) and
        // meets A's south face y = 101 at x = 195.8.
        near(cast_ray(&l, 250.0, 250.0, 250.0, 1e4), 149.0 / sin70);
        // North at x = 200.5 from B: B has no west slab (A is open), but entering C at
        // y = 200 puts the ray inside C's west slab (x ≤ 201): its end face, t = 50.
        near(cast_ray(&l, 200.5, 150.0, 90.0, 1e4), 50.0);
        // The same a hair east of north (the slab is then behind the ray's x motion).
        near(
            cast_ray(&l, 200.5, 150.0, 89.9, 1e4),
            50.0 / 89.9f32.to_radians().sin(),
        );
        // And a ray that clears the slab: x at y = 200 is 200.5 + 50/tan 80° = 209.3.
        near(
            cast_ray(&l, 200.5, 150.0, 80.0, 1e4),
            149.0 / 80f32.to_radians().sin(),
        );
    }

    #[test]
    fn any_resolution_fills_every_pixel() {
        let grid = open_room();
        let sprites = [Sprite {
            x: 420.0,
            y: 380.0,
            z: 1.0,
            width: 25.0,
            height: 30.0,
        }];
        for (w, h) in [(17, 13), (384, 288), (1, 1), (2, 3), (96, 72)] {
            for yaw in [0.0, 33.0, 90.0, 181.0, -45.0] {
                let cam = Camera {
                    x: 230.0,
                    y: 310.0,
                    z: EYE,
                    yaw_deg: yaw,
                };
                let mut r = renderer(w, h);
                // Two sentinel fills: a pixel the renderer skipped keeps its sentinel.
                let mut a = vec![0u8; w * h * 3];
                let mut b = vec![255u8; w * h * 3];
                r.render(
                    &scene(&grid, &Themes::all_default(), &lights(&grid)),
                    &cam,
                    &sprites,
                    &mut a,
                );
                r.render(
                    &scene(&grid, &Themes::all_default(), &lights(&grid)),
                    &cam,
                    &sprites,
                    &mut b,
                );
                assert!(a == b, "{w}×{h} yaw {yaw}: some pixel was not written");
            }
        }
        // Degenerate sizes and cameras do not panic.
        let mut r = renderer(0, 0);
        r.render(
            &scene(&grid, &Themes::all_default(), &lights(&grid)),
            &Camera {
                x: 0.0,
                y: 0.0,
                z: EYE,
                yaw_deg: 0.0,
            },
            &[],
            &mut [],
        );
        let mut out = vec![0u8; 17 * 13 * 3];
        let mut r = renderer(17, 13);
        for cam in [
            Camera {
                x: -500.0,
                y: 1e6,
                z: EYE,
                yaw_deg: 10.0,
            },
            Camera {
                x: f32::NAN,
                y: 150.0,
                z: f32::NAN,
                yaw_deg: f32::NAN,
            },
            Camera {
                x: 150.0,
                y: 150.0,
                z: 500.0,
                yaw_deg: 1e9,
            },
        ] {
            r.render(
                &scene(&grid, &Themes::all_default(), &lights(&grid)),
                &cam,
                &sprites,
                &mut out,
            );
        }
    }

    /// A texture set with the procedural floors and walls and a synthetic sky whose every
    /// face has four distinct solid quadrants, to tell faces and their orientation apart.
    fn quadrant_sky_set() -> &'static TextureSet {
        let base = textures::procedural();
        let n = textures::SKY_FACE_SIZE;
        // Per face: top-left, top-right, bottom-left, bottom-right.
        let colours = |k: u8| -> [[u8; 3]; 4] {
            [
                [200, k * 40, 0],
                [0, k * 40, 200],
                [100, 100, k * 40],
                [k * 40, 255, 255],
            ]
        };
        let images =
            std::array::from_fn(|k| textures::assets_image_for_tests(n, colours(k as u8 + 1)));
        Box::leak(Box::new(TextureSet {
            floors: base.floors.clone(),
            walls: base.walls.clone(),
            decals: base.decals.clone(),
            sky: textures::SkyBox::from_images(images),
            apple: base.apple.clone(),
            source: TextureSource::Procedural,
        }))
    }

    #[test]
    fn sky_faces_follow_quake_iiis_convention() {
        use crate::textures::SkyFace;
        // Straight at each side face, a little above the horizon: the face's centre column.
        for (d, face) in [
            ([1.0, 0.0, 0.1], SkyFace::Rt),
            ([0.0, 1.0, 0.1], SkyFace::Bk),
            ([-1.0, 0.0, 0.1], SkyFace::Lf),
            ([0.0, -1.0, 0.1], SkyFace::Ft),
            ([0.1, 0.2, 1.0], SkyFace::Up),
        ] {
            let (f, u, v) = SkyFace::locate(d);
            assert_eq!(f, face, "{d:?}");
            if face != SkyFace::Up {
                assert!(
                    (u - 0.5).abs() < 1e-6 && (v - 0.45).abs() < 1e-6,
                    "{face:?}: {u} {v}"
                );
            }
        }
        // Facing east, screen right is south (−y): u grows; up is the image's top: v shrinks.
        let (_, u, v) = SkyFace::locate([1.0, -0.5, 0.5]);
        assert!(
            (u - 0.75).abs() < 1e-6 && (v - 0.25).abs() < 1e-6,
            "{u} {v}"
        );
        // Facing north, screen right is east (+x).
        let (_, u, _) = SkyFace::locate([0.5, 1.0, 0.0]);
        assert!((u - 0.75).abs() < 1e-6, "{u}");
        // Up face: MakeSkyVec's (−t, −s, 1): image top (t = 1) towards −x, image right towards −y.
        let (_, u, v) = SkyFace::locate([-0.5, -0.5, 1.0]);
        assert!(
            (u - 0.75).abs() < 1e-6 && (v - 0.25).abs() < 1e-6,
            "{u} {v}"
        );
    }

    #[test]
    fn looking_east_north_west_south_shows_rt_bk_lf_ft() {
        let set = quadrant_sky_set();
        let (w, h) = (96, 72);
        let grid = open_room();
        let themes = Themes::all_default();
        let lights = lights(&grid);
        let mut r = Renderer::new(w, h, set);
        let mut img = vec![0u8; w * h * 3];
        // SkyFace::ALL order is rt, bk, lf, ft: face k + 1 in `quadrant_sky_set`'s colours.
        for (k, yaw) in [0.0f32, 90.0, 180.0, 270.0].into_iter().enumerate() {
            let cam = Camera {
                x: 450.0,
                y: 450.0,
                z: EYE,
                yaw_deg: yaw,
            };
            r.render(&scene(&grid, &themes, &lights), &cam, &[], &mut img);
            let g = (k as u8 + 1) * 40;
            // Top row, left and right of the centre: the face's upper-left and upper-right quadrants.
            assert_eq!(px(&img, w, 0, w / 2 - 10), [200, g, 0], "yaw {yaw}: left");
            assert_eq!(px(&img, w, 0, w / 2 + 10), [0, g, 200], "yaw {yaw}: right");
            // Never the lower half of a side face, which is below the horizon.
            let lower = [[100, 100, g], [g, 255, 255]];
            assert!(
                (0..w).all(|c| !lower.contains(&px(&img, w, 0, c))),
                "yaw {yaw}: a lower quadrant above the horizon"
            );
        }
    }

    #[test]
    fn the_real_sky_differs_by_heading() {
        let set = textures::shared().expect("DeepMind Lab's textures: run `bash tools/setup.sh`");
        let (w, h) = (96, 72);
        let grid = open_room();
        let themes = Themes::all_default();
        let lights = lights(&grid);
        let mut r = Renderer::new(w, h, set);
        let mut img = vec![0u8; w * h * 3];
        let mut skies = vec![];
        for yaw in [0.0f32, 90.0, 180.0, 270.0] {
            let cam = Camera {
                x: 450.0,
                y: 450.0,
                z: EYE,
                yaw_deg: yaw,
            };
            r.render(&scene(&grid, &themes, &lights), &cam, &[], &mut img);
            // The top 26 rows are sky above the walls, 349 units away (their top is row 29).
            skies.push(img[..26 * w * 3].to_vec());
        }
        for i in 0..4 {
            for j in i + 1..4 {
                let diff: u64 = skies[i]
                    .iter()
                    .zip(&skies[j])
                    .map(|(a, b)| a.abs_diff(*b) as u64)
                    .sum();
                let mean = diff as f64 / skies[i].len() as f64;
                // Measured 11.5–17.2 with sky_03; one face rendered for all would give 0.
                assert!(
                    mean > 6.0,
                    "headings {i} and {j} show nearly the same sky ({mean:.2})"
                );
            }
        }
        // Rendered sky colours come from the face the convention names.
        let centre = |k: usize| {
            let i = (5 * w + w / 2) * 3;
            [skies[k][i], skies[k][i + 1], skies[k][i + 2]]
        };
        let tan = (h as f32 / 2.0 - 5.5) / (w as f32 / 2.0);
        for (k, d) in [
            [1.0, 0.0, tan],
            [0.0, 1.0, tan],
            [-1.0, 0.0, tan],
            [0.0, -1.0, tan],
        ]
        .into_iter()
        .enumerate()
        {
            let want = set.sky.sample(d, 0.03, 3);
            let got = centre(k);
            for c in 0..3 {
                assert!(
                    (got[c] as f32 - want[c]).abs() < 40.0,
                    "heading {k}: {got:?} vs the face's {want:?}"
                );
            }
        }
    }

    #[test]
    fn walls_are_equally_bright_whichever_way_they_face() {
        // A 3 × 3 room lit at its centre and corners with equal lights: rotating the view by
        // 90° about the centre must leave every wall pixel as it was.
        let grid = Grid::from_rows(&["*****", "*   *", "*   *", "*   *", "*****"]);
        let themes = Themes::all_default();
        let lights: Vec<Light> = lights(&grid)
            .into_iter()
            .map(|l| Light {
                intensity: 75.0,
                ..l
            })
            .collect();
        assert_eq!(lights.len(), 5);
        let (w, h) = (96, 72);
        let mut r = Renderer::new(w, h, textures::shared().expect("run `bash tools/setup.sh`"));
        let mut views = vec![];
        for yaw in [0.0f32, 90.0, 180.0, 270.0] {
            let mut img = vec![0u8; w * h * 3];
            let cam = Camera {
                x: 250.0,
                y: 250.0,
                z: EYE,
                yaw_deg: yaw,
            };
            r.render(&scene(&grid, &themes, &lights), &cam, &[], &mut img);
            views.push(img);
        }
        // The wall band at the centre columns: rows 24..48 are wall at distance 149.
        let band = |img: &[u8]| -> Vec<u8> {
            (24..48)
                .flat_map(|r| (8..88).flat_map(move |c| px(img, w, r, c)))
                .collect()
        };
        let reference = band(&views[0]);
        let mean = |b: &[u8]| b.iter().map(|&v| v as f64).sum::<f64>() / b.len() as f64;
        for (k, v) in views.iter().enumerate().skip(1) {
            let b = band(v);
            let worst = b
                .iter()
                .zip(&reference)
                .map(|(a, c)| a.abs_diff(*c))
                .max()
                .unwrap();
            assert!(worst <= 2, "view {k}: a wall pixel differs by {worst}");
            assert!(
                (mean(&b) - mean(&reference)).abs() < 0.25,
                "view {k}: mean {} vs {}",
                mean(&b),
                mean(&reference)
            );
        }
    }

    #[test]
    fn a_decal_shows_on_its_face_at_the_specified_size() {
        // Corridor: the east wall of the last cell (row 1, col 5) carries picture 0 (a disc on
        // dark blue); seen head-on from x = 350 it spans 32 of the face's 100 units.
        let grid = corridor();
        let themes = Themes::all_default();
        let lights = lights(&grid);
        let decals = [Decal {
            face: crate::decals::Face {
                row: 1,
                col: 5,
                side: Side::East,
            },
            picture: 0,
        }];
        let with = Scene {
            grid: &grid,
            themes: &themes,
            decals: &decals,
            lights: &lights,
        };
        let (w, h) = (384, 288);
        let mut r = renderer(w, h);
        let cam = Camera {
            x: 350.0,
            y: 150.0,
            z: EYE,
            yaw_deg: 0.0,
        };
        let mut a = vec![0u8; w * h * 3];
        let mut b = vec![0u8; w * h * 3];
        r.render(&with, &cam, &[], &mut a);
        r.render(&scene(&grid, &themes, &lights), &cam, &[], &mut b);
        let changed: Vec<(usize, usize)> = (0..h)
            .flat_map(|row| (0..w).map(move |c| (row, c)))
            .filter(|&(row, c)| px(&a, w, row, c) != px(&b, w, row, c))
            .collect();
        let rows = changed.iter().map(|p| p.0);
        let cols = changed.iter().map(|p| p.1);
        let (r0, r1) = (rows.clone().min().unwrap(), rows.max().unwrap() + 1);
        let (c0, c1) = (cols.clone().min().unwrap(), cols.max().unwrap() + 1);
        // Decal plane at x = 597: 32 units at depth 247 → 32 · 192 / 247 = 24.9 pixels.
        let side = 32.0 * (w as f32 / 2.0) / 247.0;
        assert!(
            ((c1 - c0) as f32 - side).abs() <= 1.5,
            "width {} vs {side}",
            c1 - c0
        );
        assert!(
            ((r1 - r0) as f32 - side).abs() <= 1.5,
            "height {} vs {side}",
            r1 - r0
        );
        // Centred on the face horizontally and at z = 50 (1 unit below the eye).
        let mid = |a: usize, b: usize| (a + b) as f32 / 2.0;
        assert!((mid(c0, c1) - w as f32 / 2.0).abs() <= 1.0);
        let z50 = h as f32 / 2.0 + (EYE - 50.0) * (w as f32 / 2.0) / 247.0;
        assert!((mid(r0, r1) - z50).abs() <= 1.0, "{} vs {z50}", mid(r0, r1));
    }
}
