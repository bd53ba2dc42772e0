//! The first-person view (ENV_SPEC §10): a grid raycaster that turns the maze, the
//! themes and the apples into the agent's RGB observation, fast enough to render
//! tens of thousands of 96 × 72 frames per second on one core.
//!
//! Per frame: (1) the sky rows are copied from a precomputed gradient, (2) the floor
//! (z = 1) is cast row by row with 16.16 fixed-point texture coordinates, (3) each
//! column casts one exact ray against the 1-unit wall slabs ([`cast_ray`]'s caster)
//! and draws its textured, shaded wall strip over sky and floor, recording its depth,
//! (4) apples are drawn far-to-near as camera-facing alpha-masked sprites, depth-tested
//! per column. Pinhole camera: 90° horizontal FOV, square pixels, so the focal length
//! is f = W/2 pixels and fov_y = 2·atan(H/W) (73.74° at 96 × 72).

mod ray;

pub use ray::{cast_ray, WALL_THICKNESS};

use crate::geometry::{Grid, Themes, CELL_SIZE, FLOOR_Z, WALL_HEIGHT};
use crate::textures::{self, APPLE_SIZE, MIP_LEVELS, MIP_OFFSETS, OPAQUE, TEX_LOG2, TEX_SIZE, TEX_STRIDE};
use ray::{trace, Facing};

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

/// Sprites closer than this (along the view axis) are not drawn.
const NEAR: f32 = 1.0;
/// World → 16.16 fixed-point cell units.
const FIXED: f32 = 65536.0 / CELL_SIZE;
/// Texels per world unit on a face (one 64-texel tile spans 100 units, ENV_SPEC §4).
const TEXELS_PER_UNIT: f32 = TEX_SIZE as f32 / CELL_SIZE;
/// Cell-table entry flag of a solid cell; the low bits hold the floor texture index.
const SOLID: u8 = 0x80;

/// Brightness of a face by its orientation, /256: a fixed "sun" so that the four
/// directions differ and walls read as a 3-D scene.
fn facing_shade(facing: Facing) -> u32 {
    match facing {
        Facing::East => 256,
        Facing::North => 230,
        Facing::West => 200,
        Facing::South => 176,
    }
}

/// Per-cell light, /256: DMLab puts a point light in every cell with x+y even
/// (ENV_SPEC §3 lights); lit cells are brighter, with a small hashed variation.
fn cell_light(cx: i64, cy: i64) -> u32 {
    let h = (cx as u32).wrapping_mul(0x9E37_79B1) ^ (cy as u32).wrapping_mul(0x85EB_CA77);
    let h = (h ^ (h >> 15)).wrapping_mul(0x2C1B_3C6D);
    let jitter = (h >> 24) % 16;
    if (cx + cy) % 2 == 0 {
        240 + jitter
    } else {
        218 + jitter
    }
}

/// Scales the three 8-bit channels of a packed texel by `s / 256` (s ≤ 256: no
/// channel overflows into its neighbour).
#[inline(always)]
fn shade(texel: u32, s: u32) -> u32 {
    let rb = ((texel & 0x00FF_00FF) * s >> 8) & 0x00FF_00FF;
    let g = ((texel & 0x0000_FF00) * s >> 8) & 0x0000_FF00;
    rb | g
}

/// Per-level cell lookup table, rebuilt only when the grid or the themes change.
#[derive(Default)]
struct CellTable {
    /// The grid and themes the table was built from (compared each frame: a memcmp).
    source: Option<(Grid, Themes)>,
    /// log2 of the table side S (a power of two > max(H, W), so that the ring of cells
    /// just outside the map, −1 included after masking, is marked solid).
    shift: u32,
    /// S·S entries, index (cy << shift) | cx, y-up cell coordinates: `SOLID` or the floor texture.
    cells: Vec<u8>,
    /// S·S wall texture indices (of open cells).
    walls: Vec<u8>,
}

impl CellTable {
    fn update(&mut self, grid: &Grid, themes: &Themes) {
        if let Some((g, t)) = &self.source {
            if g == grid && t == themes {
                return;
            }
        }
        let side = (grid.height.max(grid.width) + 1).next_power_of_two();
        self.shift = side.trailing_zeros();
        self.cells.clear();
        self.cells.resize(side * side, SOLID);
        self.walls.clear();
        self.walls.resize(side * side, 0);
        for row in 0..grid.height {
            let cy = grid.height - 1 - row;
            for col in 0..grid.width {
                if grid.is_open(row as i64, col as i64) {
                    let theme = themes.get(grid.theme(row as i64, col as i64));
                    let i = (cy << self.shift) | col;
                    self.cells[i] = theme.floor % textures::FLOOR_NAMES.len() as u8;
                    self.walls[i] = theme.wall % textures::WALL_NAMES.len() as u8;
                }
            }
        }
        self.source = Some((grid.clone(), themes.clone()));
    }

    #[inline(always)]
    fn index(&self, cx: i64, cy: i64) -> usize {
        let mask = (1i64 << self.shift) - 1;
        (((cy & mask) << self.shift) | (cx & mask)) as usize
    }

    #[inline(always)]
    fn solid(&self, cx: i64, cy: i64) -> bool {
        self.cells[self.index(cx, cy)] & SOLID != 0
    }
}

/// Renders first-person RGB frames of one fixed size. Owns every scratch buffer, so
/// [`Renderer::render`] allocates nothing (the cell table is rebuilt, reusing its
/// memory, only when a new level arrives; the sprite order grows only past its
/// largest sprite count so far).
pub struct Renderer {
    width: usize,
    height: usize,
    /// Focal length in pixels: (W/2) / tan(90°/2) (ENV_SPEC §10).
    focal: f32,
    /// Per column c: camera-space slope ((c + ½) − W/2) / f of its ray.
    col_slope: Vec<f32>,
    /// Rows whose centre is at or above the horizon H/2: sky (or wall).
    sky_rows: usize,
    /// The sky for rows 0..sky_rows, row-major RGB (a vertical gradient, no pitch).
    sky: Vec<u8>,
    /// Per floor row r ≥ sky_rows: f / (r + ½ − H/2), so that distance = (eye − 1) · this.
    row_scale: Vec<f32>,
    /// Per column: view-axis depth of the wall, written by the wall pass, read by sprites.
    depth: Vec<f32>,
    cells: CellTable,
    /// Sprite (depth, index) pairs sorted far-to-near.
    order: Vec<(f32, u32)>,
}

impl Renderer {
    /// A renderer for `width` × `height` frames (any size; 96 × 72 for the agent).
    pub fn new(width: usize, height: usize) -> Renderer {
        let focal = width as f32 / 2.0; // (W/2) / tan(45°)
        let half_w = width as f32 / 2.0;
        let half_h = height as f32 / 2.0;
        let col_slope = (0..width).map(|c| (c as f32 + 0.5 - half_w) / focal).collect();
        let sky_rows = height.div_ceil(2);
        let mut sky = Vec::with_capacity(sky_rows * width * 3);
        for r in 0..sky_rows {
            // Elevation of the row's centre; the up face of the skybox starts at 45°.
            let elevation = ((half_h - r as f32 - 0.5) / focal).atan().to_degrees();
            let a = (elevation / 45.0).clamp(0.0, 1.0) * 0.6;
            let c = |k: usize| {
                (textures::SKY_SIDE_RGB[k] * (1.0 - a) + textures::SKY_UP_RGB[k] * a).round() as u8
            };
            for _ in 0..width {
                sky.extend_from_slice(&[c(0), c(1), c(2)]);
            }
        }
        let row_scale = (sky_rows..height).map(|r| focal / (r as f32 + 0.5 - half_h)).collect();
        Renderer {
            width,
            height,
            focal,
            col_slope,
            sky_rows,
            sky,
            row_scale,
            depth: vec![0.0; width],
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
    pub fn render(&mut self, grid: &Grid, themes: &Themes, camera: &Camera, sprites: &[Sprite], out: &mut [u8]) {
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
        self.cells.update(grid, themes);
        out[..self.sky.len()].copy_from_slice(&self.sky);
        let (sin, cos) = camera.yaw_deg.to_radians().sin_cos();
        let view = View { fwd: (cos, sin), right: (sin, -cos), camera: *camera };
        self.floor(&view, out);
        self.walls(&view, out);
        self.sprites(&view, sprites, out);
    }

    /// Floor casting, one row at a time (overdrawn by walls where they are nearer).
    fn floor(&self, view: &View, out: &mut [u8]) {
        let (w, f) = (self.width, self.focal);
        let eye = (view.camera.z - FLOOR_Z).max(1e-3);
        let tex = &textures::textures().floors;
        let table = &self.cells.cells;
        let (shift, mask) = (self.cells.shift, (1i32 << self.cells.shift) - 1);
        let s0 = self.col_slope[0];
        for (i, &scale) in self.row_scale.iter().enumerate() {
            let r = self.sky_rows + i;
            let dist = eye * scale; // view-axis distance of the row's floor points
            // World point under column c: camera + dist·(fwd + slope_c·right), linear in c.
            let x0 = view.camera.x + dist * (view.fwd.0 + s0 * view.right.0);
            let y0 = view.camera.y + dist * (view.fwd.1 + s0 * view.right.1);
            let (dx, dy) = (dist / f * view.right.0, dist / f * view.right.1);
            // Mip level from the texel footprint: across (dist/f) and along (dist²/(f·eye)).
            let across = dist / f * TEXELS_PER_UNIT;
            let along = dist * dist / (f * eye) * TEXELS_PER_UNIT;
            let level = mip_level(0.5 * (across * along).log2());
            let ushift = 16 - TEX_LOG2 + level as u32;
            let umask = (TEX_SIZE as i32 >> level) - 1;
            let vshift = TEX_LOG2 - level as u32;
            let off = MIP_OFFSETS[level];
            let (mut fx, mut fy) = ((x0 * FIXED) as i32, (y0 * FIXED) as i32);
            let (dfx, dfy) = ((dx * FIXED) as i32, (dy * FIXED) as i32);
            let row = &mut out[r * w * 3..(r + 1) * w * 3];
            let texel_at = |fx: i32, fy: i32| -> u32 {
                let cell = (((fy >> 16) & mask) << shift | ((fx >> 16) & mask)) as usize;
                // SAFETY: cell < S·S = table.len() (both coordinates masked to S − 1).
                let id = (unsafe { *table.get_unchecked(cell) } & !SOLID) as usize;
                let t = id * TEX_STRIDE + off + ((((fy >> ushift) & umask) << vshift) | ((fx >> ushift) & umask)) as usize;
                debug_assert!(id < textures::FLOOR_NAMES.len() && t < tex.len());
                // SAFETY: id < 20 (the table holds floor indices taken modulo 20, or SOLID
                // with index 0) and the texel offset lies inside mip `level` of that texture.
                unsafe { *tex.get_unchecked(t) }
            };
            let ptr = row.as_mut_ptr();
            for c in 0..w - 1 {
                let px = texel_at(fx, fy);
                // SAFETY: c ≤ w − 2, so bytes 3c..3c+4 lie inside the row; the fourth byte is
                // the next pixel's red, rewritten in the next iteration.
                unsafe { (ptr.add(3 * c) as *mut u32).write_unaligned(px.to_le()) };
                fx = fx.wrapping_add(dfx);
                fy = fy.wrapping_add(dfy);
            }
            row[3 * (w - 1)..].copy_from_slice(&textures::unpack(texel_at(fx, fy)));
        }
    }

    /// One ray per column: wall strip over sky and floor, depth recorded for sprites.
    fn walls(&mut self, view: &View, out: &mut [u8]) {
        let (w, h, f) = (self.width, self.height, self.focal);
        let half_h = h as f32 / 2.0;
        let eye = view.camera.z;
        let tex = &textures::textures().walls;
        let cells = &self.cells;
        let steps = 2 * (1usize << cells.shift) + 4;
        let origin = (view.camera.x, view.camera.y);
        for c in 0..w {
            let s = self.col_slope[c];
            let ray = (view.fwd.0 + s * view.right.0, view.fwd.1 + s * view.right.1);
            // The caster always finds a face: the map is enclosed by solid cells (the table
            // marks the ring outside it solid); None only for non-finite cameras.
            let hit = trace(|x, y| cells.solid(x, y), origin, ray, f32::INFINITY, steps);
            let Some(hit) = hit else {
                self.depth[c] = f32::INFINITY;
                continue;
            };
            // The ray's forward component is 1, so t is the view-axis depth.
            let t = hit.t.max(1e-3);
            self.depth[c] = t;
            let inv = f / t;
            let y_top = half_h - (WALL_HEIGHT - eye) * inv;
            let y_bot = half_h + (eye - FLOOR_Z) * inv;
            let r0 = ((y_top - 0.5).ceil().max(0.0) as usize).min(h);
            let r1 = ((y_bot - 0.5).ceil().max(0.0) as usize).min(h);
            if r0 >= r1 {
                continue;
            }
            // Texture rows per screen row, and the mip level that matches it.
            let dv = t / f * TEXELS_PER_UNIT;
            let level = mip_level(dv.log2());
            let size = TEX_SIZE >> level;
            let frac = (hit.along / CELL_SIZE).rem_euclid(1.0);
            // Left-to-right on screen = increasing u on every face.
            let frac = match hit.facing {
                Facing::East | Facing::South => frac,
                Facing::West | Facing::North => 1.0 - frac,
            };
            let u = ((frac * size as f32) as usize).min(size - 1);
            let wall = cells.walls[cells.index(hit.cell.0, hit.cell.1)] as usize;
            let column = &tex[wall * TEX_STRIDE + MIP_OFFSETS[level] + u * size..][..size];
            let light = facing_shade(hit.facing) * cell_light(hit.cell.0, hit.cell.1) >> 8;
            // v (texels from the top of the 100-high face) at row r0's centre, 16.16 fixed point.
            let v0 = (WALL_HEIGHT - eye + (r0 as f32 + 0.5 - half_h) / inv) * TEXELS_PER_UNIT;
            let scale = 65536.0 / (1u32 << level) as f32;
            let (mut v, step) = ((v0 * scale) as i32, (dv * scale) as i32);
            let vmask = size as i32 - 1;
            let base = out.as_mut_ptr();
            for r in r0..r1 {
                // SAFETY: index masked to size − 1 < column.len().
                let px = shade(unsafe { *column.get_unchecked(((v >> 16) & vmask) as usize) }, light);
                // SAFETY: r < h and c < w, so the 3 bytes of pixel (r, c) lie inside `out`.
                unsafe {
                    let p = base.add((r * w + c) * 3);
                    p.write(px as u8);
                    p.add(1).write((px >> 8) as u8);
                    p.add(2).write((px >> 16) as u8);
                }
                v = v.wrapping_add(step);
            }
        }
    }

    /// Apples as camera-facing billboards, far to near, hidden behind nearer walls.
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
        self.order.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let apple = &textures::textures().apple;
        let n = APPLE_SIZE;
        for &(depth, i) in &self.order {
            let s = &sprites[i as usize];
            let lateral = (s.x - cam.x) * view.right.0 + (s.y - cam.y) * view.right.1;
            let inv = f / depth;
            let x0 = half_w + (lateral - 0.5 * s.width) * inv;
            let x1 = half_w + (lateral + 0.5 * s.width) * inv;
            let y0 = half_h - (s.z + s.height - cam.z) * inv;
            let y1 = half_h - (s.z - cam.z) * inv;
            let c0 = ((x0 - 0.5).ceil().max(0.0) as usize).min(w);
            let c1 = ((x1 - 0.5).ceil().max(0.0) as usize).min(w);
            let r0 = ((y0 - 0.5).ceil().max(0.0) as usize).min(h);
            let r1 = ((y1 - 0.5).ceil().max(0.0) as usize).min(h);
            let (du, dv) = (n as f32 / (x1 - x0), n as f32 / (y1 - y0));
            for c in c0..c1 {
                if depth >= self.depth[c] {
                    continue;
                }
                let u = (((c as f32 + 0.5 - x0) * du) as usize).min(n - 1);
                let column = &apple[u * n..(u + 1) * n];
                for r in r0..r1 {
                    let v = (((r as f32 + 0.5 - y0) * dv) as usize).min(n - 1);
                    let px = column[v];
                    if px & OPAQUE != 0 {
                        out[(r * w + c) * 3..][..3].copy_from_slice(&textures::unpack(px));
                    }
                }
            }
        }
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

/// Mip level for a footprint of 2^`log2_texels` texels per pixel (NaN → 0).
#[inline]
fn mip_level(log2_texels: f32) -> usize {
    ((log2_texels + 0.5).max(0.0) as usize).min(MIP_LEVELS - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Theme;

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
        let mut r = Renderer::new(w, h);
        let mut out = vec![0u8; w * h * 3];
        r.render(grid, &Themes::all_default(), &cam, sprites, &mut out);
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
        let img = frame(&corridor(), w, h, Camera { x: 350.0, y: 150.0, z: EYE, yaw_deg: 0.0 }, &[]);
        for c in 40..56 {
            assert!(is_default_wall(px(&img, w, h / 2, c)), "column {c}: {:?}", px(&img, w, h / 2, c));
        }
        assert!(is_sky(px(&img, w, 0, 48)), "top: {:?}", px(&img, w, 0, 48));
        assert!(is_default_floor(px(&img, w, h - 1, 48)), "bottom: {:?}", px(&img, w, h - 1, 48));
    }

    #[test]
    fn projected_wall_height_matches_the_pinhole_formula() {
        for (w, h) in [(96, 72), (384, 288), (17, 13)] {
            for x in [180.0f32, 250.0, 330.0, 410.0, 500.0, 560.0] {
                let img = frame(&corridor(), w, h, Camera { x, y: 150.0, z: EYE, yaw_deg: 0.0 }, &[]);
                // The east wall's face is 1 unit inside the last open cell: x = 599.
                let expected = literal_wall_rows(w, h, 599.0 - x);
                let c = w / 2;
                let got = (0..h).filter(|&r| is_default_wall(px(&img, w, r, c))).count();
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
        let apple = |x: f32, y: f32| Sprite { x, y, z: 1.0, width: 25.0, height: 30.0 };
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
        let cam = Camera { x: 150.0, y: 450.0, z: EYE, yaw_deg: 0.0 };
        let img = frame(&grid, w, h, cam, &[apple(300.0, 450.0)]);
        assert!(red(&img) > 20, "red pixels ahead: {}", red(&img));
        assert_eq!(red(&frame(&grid, w, h, cam, &[])), 0, "no apple, no red");
        // Behind the wall: the same apple beyond the east wall of the corridor.
        let img = frame(&corridor(), w, h, Camera { x: 350.0, y: 150.0, z: EYE, yaw_deg: 0.0 }, &[apple(650.0, 150.0)]);
        assert_eq!(red(&img), 0);
        // Behind the camera: nothing.
        assert_eq!(red(&frame(&grid, w, h, cam, &[apple(50.0, 450.0)])), 0);
    }

    #[test]
    fn yaw_90_looks_north_towards_row_0() {
        // A north–south corridor (column 1, rows 1..=7); row 1 is a one-cell room `A`.
        let rows = ["***", "* *", "* *", "* *", "* *", "* *", "* *", "* *", "***"];
        let vars = ["...", ".A.", "...", "...", "...", "...", "...", "...", "..."];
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
        let mut r = Renderer::new(w, h);
        let mut img = vec![0u8; w * h * 3];
        r.render(&grid, &themes, &Camera { x, y, z: EYE, yaw_deg: 90.0 }, &[], &mut img);
        let p = px(&img, w, h / 2, w / 2);
        assert!(p[0] as u32 > 2 * p[1] as u32, "yaw 90 must see the red north end: {p:?}");
        let is_red = |p: [u8; 3]| p[0] as u32 > 2 * p[1] as u32;
        let north_rows = (0..h).filter(|&r| is_red(px(&img, w, r, w / 2))).count();
        r.render(&grid, &themes, &Camera { x, y, z: EYE, yaw_deg: -90.0 }, &[], &mut img);
        let p = px(&img, w, h / 2, w / 2);
        assert!(is_default_wall(p), "yaw −90 must see the green south end: {p:?}");
        let south_rows = (0..h).filter(|&r| is_default_wall(px(&img, w, r, w / 2))).count();
        assert!(south_rows > north_rows, "the south end is nearer: {south_rows} vs {north_rows}");
    }

    #[test]
    fn same_inputs_give_identical_bytes() {
        let grid = open_room();
        let sprites = [Sprite { x: 420.0, y: 380.0, z: 1.0, width: 25.0, height: 30.0 }];
        let cam = Camera { x: 230.0, y: 310.0, z: EYE, yaw_deg: 17.0 };
        let a = frame(&grid, 96, 72, cam, &sprites);
        let mut r = Renderer::new(96, 72);
        let mut b = vec![0u8; a.len()];
        r.render(&grid, &Themes::all_default(), &cam, &sprites, &mut b);
        r.render(&grid, &Themes::all_default(), &Camera { yaw_deg: 200.0, ..cam }, &[], &mut b);
        r.render(&grid, &Themes::all_default(), &cam, &sprites, &mut b);
        assert!(a == b, "re-rendering the same view changed the bytes");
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
        assert_eq!(cast_ray(&g, 150.0, 150.0, 0.0, 100.0), 100.0, "capped at max_dist");
        assert_eq!(cast_ray(&g, 50.0, 50.0, 0.0, 100.0), 0.0, "inside a solid cell");
        // An L: open cells A = row 2 col 1 (x 100–200, y 100–200), B = row 2 col 2
        // (x 200–300, y 100–200), C = row 1 col 2 (x 200–300, y 200–300). Slabs: A west,
        // south, north (y 199–200); B east, south; C west (x 200–201), east, north.
        let l = Grid::from_rows(&["****", "** *", "*  *", "****"]);
        let near = |got: f32, want: f32| assert!((got - want).abs() < 1e-2, "{got} vs {want}");
        let (sin20, sin60, sin70) = (20f32.to_radians().sin(), 60f32.to_radians().sin(), 70f32.to_radians().sin());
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
        near(cast_ray(&l, 200.5, 150.0, 89.9, 1e4), 50.0 / 89.9f32.to_radians().sin());
        // And a ray that clears the slab: x at y = 200 is 200.5 + 50/tan 80° = 209.3.
        near(cast_ray(&l, 200.5, 150.0, 80.0, 1e4), 149.0 / 80f32.to_radians().sin());
    }

    #[test]
    fn any_resolution_fills_every_pixel() {
        let grid = open_room();
        let sprites = [Sprite { x: 420.0, y: 380.0, z: 1.0, width: 25.0, height: 30.0 }];
        for (w, h) in [(17, 13), (384, 288), (1, 1), (2, 3), (96, 72)] {
            for yaw in [0.0, 33.0, 90.0, 181.0, -45.0] {
                let cam = Camera { x: 230.0, y: 310.0, z: EYE, yaw_deg: yaw };
                let mut r = Renderer::new(w, h);
                // Two sentinel fills: a pixel the renderer skipped keeps its sentinel.
                let mut a = vec![0u8; w * h * 3];
                let mut b = vec![255u8; w * h * 3];
                r.render(&grid, &Themes::all_default(), &cam, &sprites, &mut a);
                r.render(&grid, &Themes::all_default(), &cam, &sprites, &mut b);
                assert!(a == b, "{w}×{h} yaw {yaw}: some pixel was not written");
            }
        }
        // Degenerate sizes and cameras do not panic.
        let mut r = Renderer::new(0, 0);
        r.render(&grid, &Themes::all_default(), &Camera { x: 0.0, y: 0.0, z: EYE, yaw_deg: 0.0 }, &[], &mut []);
        let mut out = vec![0u8; 17 * 13 * 3];
        let mut r = Renderer::new(17, 13);
        for cam in [
            Camera { x: -500.0, y: 1e6, z: EYE, yaw_deg: 10.0 },
            Camera { x: f32::NAN, y: 150.0, z: f32::NAN, yaw_deg: f32::NAN },
            Camera { x: 150.0, y: 150.0, z: 500.0, yaw_deg: 1e9 },
        ] {
            r.render(&grid, &Themes::all_default(), &cam, &sprites, &mut out);
        }
    }
}
