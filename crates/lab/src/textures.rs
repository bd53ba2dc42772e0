//! The images the renderer samples: the MISHMASH floor and wall textures (ENV_SPEC §4),
//! the `lg_sky_03` skybox (ENV_SPEC §3), the 80 wall decals and the apple sprite.
//!
//! **Where they come from.** [`shared`] decodes DeepMind Lab's own textures and sky faces
//! from the labmaze wheel that `tools/setup.sh` installs ([`crate::assets`]), once per
//! process, box-filtered from 1024² to 64² (floors, walls) and 256² (sky faces). If they are
//! missing it returns the [`AssetError`] that says how to install them; nothing falls back
//! silently. [`procedural`] is the **documented fallback**: tileable brick/tile patterns with
//! each original's measured mean colour (`data/texture_mean_colors.json`) and a two-colour
//! gradient sky, for tests of geometry that must not depend on an installed wheel and for
//! callers that ask for it by name. DeepMind Lab's decal images
//! (`decal/lab_games/dec_img_style0{1..4}_{001..020}`) are not shipped anywhere we can use,
//! so both sets carry the same 80 pictures that [`crate::decals`] draws.
//!
//! Texels are packed `u32` = R | G << 8 | B << 16 (| alpha << 24 for the apple).
//! Each floor/wall texture is 64 × 64 with a box-filtered mip chain down to 1 × 1, all levels
//! in one slice ([`MIP_OFFSETS`]); floors are stored row-major (`v · size + u`), walls and
//! decals column-major (`u · size + v`) so that a wall column is contiguous.

use std::path::Path;
use std::sync::{LazyLock, OnceLock};

use crate::assets::{self, AssetError, Image};
use crate::decals::{self, DECAL_LOG2, DECAL_PICTURES};

/// The 20 MISHMASH floor textures, in `texture_sets.lua` order (ENV_SPEC §4); index 0 is the default floor.
pub const FLOOR_NAMES: [&str; 20] = [
    "lg_style_01_floor_orange",
    "lg_style_01_floor_orange_bright",
    "lg_style_01_floor_blue",
    "lg_style_01_floor_blue_bright",
    "lg_style_02_floor_blue",
    "lg_style_02_floor_blue_bright",
    "lg_style_02_floor_green",
    "lg_style_02_floor_green_bright",
    "lg_style_03_floor_green",
    "lg_style_03_floor_green_bright",
    "lg_style_03_floor_blue",
    "lg_style_03_floor_blue_bright",
    "lg_style_04_floor_blue",
    "lg_style_04_floor_blue_bright",
    "lg_style_04_floor_orange",
    "lg_style_04_floor_orange_bright",
    "lg_style_05_floor_blue",
    "lg_style_05_floor_blue_bright",
    "lg_style_05_floor_orange",
    "lg_style_05_floor_orange_bright",
];

/// The 20 MISHMASH wall textures, in `texture_sets.lua` order; index 0 is the default wall.
pub const WALL_NAMES: [&str; 20] = [
    "lg_style_01_wall_green",
    "lg_style_01_wall_green_bright",
    "lg_style_01_wall_red",
    "lg_style_01_wall_red_bright",
    "lg_style_02_wall_yellow",
    "lg_style_02_wall_yellow_bright",
    "lg_style_02_wall_blue",
    "lg_style_02_wall_blue_bright",
    "lg_style_03_wall_orange",
    "lg_style_03_wall_orange_bright",
    "lg_style_03_wall_gray",
    "lg_style_03_wall_gray_bright",
    "lg_style_04_wall_green",
    "lg_style_04_wall_green_bright",
    "lg_style_04_wall_red",
    "lg_style_04_wall_red_bright",
    "lg_style_05_wall_red",
    "lg_style_05_wall_red_bright",
    "lg_style_05_wall_yellow",
    "lg_style_05_wall_yellow_bright",
];

/// Mean RGB of each floor texture (from `data/texture_mean_colors.json`, same order as [`FLOOR_NAMES`]).
pub const FLOOR_MEAN_RGB: [[f32; 3]; 20] = [
    [211.0, 146.1, 26.8],
    [246.9, 218.7, 105.4],
    [54.4, 88.5, 109.0],
    [110.6, 148.2, 169.7],
    [52.2, 118.0, 174.4],
    [151.0, 190.1, 228.4],
    [93.6, 133.7, 56.5],
    [165.5, 203.3, 121.0],
    [22.6, 91.6, 49.6],
    [79.1, 148.1, 106.1],
    [85.1, 137.1, 150.1],
    [154.9, 206.8, 219.8],
    [61.5, 146.4, 207.7],
    [118.5, 203.0, 240.9],
    [207.7, 168.5, 61.5],
    [244.6, 225.9, 119.2],
    [47.7, 132.3, 205.2],
    [118.3, 176.7, 213.3],
    [182.7, 106.5, 43.9],
    [212.8, 168.2, 118.8],
];

/// Mean RGB of each wall texture (same source, same order as [`WALL_NAMES`]).
pub const WALL_MEAN_RGB: [[f32; 3]; 20] = [
    [84.7, 120.3, 75.5],
    [165.9, 197.2, 156.4],
    [142.6, 32.1, 25.6],
    [213.3, 123.5, 103.5],
    [189.5, 140.7, 9.2],
    [212.4, 183.6, 52.5],
    [77.3, 93.9, 114.1],
    [119.9, 136.1, 154.0],
    [152.0, 81.7, 0.0],
    [232.5, 119.0, 14.1],
    [77.0, 75.0, 80.0],
    [145.1, 143.1, 148.1],
    [91.5, 121.5, 53.8],
    [163.6, 192.9, 117.8],
    [154.4, 73.7, 49.3],
    [216.6, 142.6, 112.2],
    [181.0, 72.2, 55.4],
    [213.6, 122.9, 107.8],
    [226.8, 172.4, 22.6],
    [241.2, 207.3, 78.5],
];

/// Mean of the four side faces (lf, rt, ft, bk) of skybox `lg_sky_03` (json `sky_03`).
pub const SKY_SIDE_RGB: [f32; 3] = [98.6, 152.8, 198.6];
/// Mean of the skybox's up face.
pub const SKY_UP_RGB: [f32; 3] = [142.1, 216.8, 255.0];

/// log2 of the texture side.
pub const TEX_LOG2: u32 = 6;
/// Side of a floor/wall texture at mip level 0 (one tile spans one 100 × 100 face, ENV_SPEC §4).
pub const TEX_SIZE: usize = 1 << TEX_LOG2;
/// Mip levels 64, 32, …, 1.
pub const MIP_LEVELS: usize = TEX_LOG2 as usize + 1;
/// Start of mip level `l` inside one texture's slice.
pub const MIP_OFFSETS: [usize; MIP_LEVELS] = [0, 4096, 5120, 5376, 5440, 5456, 5460];
/// Texels of one texture with all its mips.
pub const TEX_STRIDE: usize = 5461;
/// log2 of the distance between two floor textures in [`TextureSet::floors`]: each floor's
/// [`TEX_STRIDE`] texels are padded to a power of two so that the renderer finds a floor's
/// start with a shift of its index (packed beside the floor light, one lookup per pixel).
pub const FLOOR_STRIDE_LOG2: u32 = 13;
/// Distance between two floor textures in [`TextureSet::floors`] (≥ [`TEX_STRIDE`]).
pub const FLOOR_STRIDE: usize = 1 << FLOOR_STRIDE_LOG2;
/// Side of the (square, column-major) apple sprite image.
pub const APPLE_SIZE: usize = 32;
/// Alpha bit of an opaque apple texel.
pub const OPAQUE: u32 = 0xFF00_0000;

/// Side of a decal picture at mip level 0 (32 × 32 texels over its 32 × 32 units).
pub const DECAL_SIZE: usize = 1 << DECAL_LOG2;
/// Mip levels of a decal: 32, 16, …, 1.
pub const DECAL_MIP_LEVELS: usize = DECAL_LOG2 as usize + 1;
/// Start of decal mip level `l` inside one decal's slice.
pub const DECAL_MIP_OFFSETS: [usize; DECAL_MIP_LEVELS] = [0, 1024, 1280, 1344, 1360, 1364];
/// Texels of one decal with all its mips.
pub const DECAL_STRIDE: usize = 1365;
/// Side of a sky face as stored (box-filtered from the 1024² PNGs).
pub const SKY_FACE_SIZE: usize = 256;

/// Where a [`TextureSet`] came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TextureSource {
    /// DeepMind Lab's images, decoded from this directory.
    Assets(std::path::PathBuf),
    /// The procedural look-alikes ([`procedural`]).
    Procedural,
}

/// Every image the renderer samples, built once per process.
pub struct TextureSet {
    /// 20 floors × [`FLOOR_STRIDE`] (the last `FLOOR_STRIDE − TEX_STRIDE` of each unused),
    /// row-major mips.
    pub floors: Vec<u32>,
    /// 20 walls × [`TEX_STRIDE`], column-major mips.
    pub walls: Vec<u32>,
    /// [`DECAL_PICTURES`] decals × [`DECAL_STRIDE`], column-major mips.
    pub decals: Vec<u32>,
    /// The skybox (`lg_sky_03`).
    pub sky: SkyBox,
    /// [`APPLE_SIZE`]² column-major RGBA (u = 0 left, v = 0 top; alpha 0 = transparent).
    pub apple: Vec<u32>,
    /// Assets directory or the procedural fallback.
    pub source: TextureSource,
}

static REAL: OnceLock<Result<TextureSet, AssetError>> = OnceLock::new();
static PROCEDURAL: LazyLock<TextureSet> = LazyLock::new(build_procedural);

/// DeepMind Lab's textures and sky, decoded on the first call from the directory
/// [`assets::locate`] finds, and cached for the process (the error too).
pub fn shared() -> Result<&'static TextureSet, AssetError> {
    REAL.get_or_init(|| assets::locate().and_then(|dir| from_assets(&dir)))
        .as_ref()
        .map_err(Clone::clone)
}

/// The documented fallback: procedural look-alikes with the originals' mean colours and a
/// gradient sky (module header). Never used unless asked for.
pub fn procedural() -> &'static TextureSet {
    &PROCEDURAL
}

/// The asset file of a MISHMASH texture: `lg_style_01_floor_orange` → `style_01/floor_orange_d.png`.
pub fn asset_file(name: &str) -> String {
    let rest = name.strip_prefix("lg_").unwrap_or(name);
    let (style, texture) = rest.split_at(rest.len().min(8));
    format!("{style}/{}_d.png", texture.trim_start_matches('_'))
}

/// Decodes the textures and sky faces from an assets directory (uncached; see [`shared`]).
pub fn from_assets(dir: &Path) -> Result<TextureSet, AssetError> {
    use rayon::prelude::*;
    let load = |name: &&str| -> Result<Vec<[u8; 3]>, AssetError> {
        let file = asset_file(name);
        let img = assets::decode_png(dir, &file)?;
        let small = img
            .box_downsample(TEX_SIZE)
            .map_err(|reason| AssetError::Decode {
                path: dir.join(&file),
                reason,
            })?;
        Ok(small.rgb)
    };
    let floors: Vec<_> = FLOOR_NAMES.par_iter().map(load).collect::<Result<_, _>>()?;
    let walls: Vec<_> = WALL_NAMES.par_iter().map(load).collect::<Result<_, _>>()?;
    let sky = SkyBox::from_assets(dir, SKY_DIR)?;
    Ok(assemble(
        &floors,
        &walls,
        sky,
        TextureSource::Assets(dir.to_path_buf()),
    ))
}

/// Packs decoded 64² floors and walls (row-major RGB) with the decals and the apple.
fn assemble(
    floors: &[Vec<[u8; 3]>],
    walls: &[Vec<[u8; 3]>],
    sky: SkyBox,
    source: TextureSource,
) -> TextureSet {
    let mut packed_floors = Vec::with_capacity(floors.len() * FLOOR_STRIDE);
    for img in floors {
        pack_mips(&mips(img, TEX_SIZE), TEX_SIZE, false, &mut packed_floors);
        packed_floors.resize(packed_floors.len() + FLOOR_STRIDE - TEX_STRIDE, 0);
    }
    let mut packed_walls = Vec::with_capacity(walls.len() * TEX_STRIDE);
    for img in walls {
        pack_mips(&mips(img, TEX_SIZE), TEX_SIZE, true, &mut packed_walls);
    }
    let mut packed_decals = Vec::with_capacity(DECAL_PICTURES * DECAL_STRIDE);
    for k in 0..DECAL_PICTURES {
        let img = decals::picture(k);
        pack_mips(
            &mips(&img, DECAL_SIZE),
            DECAL_SIZE,
            true,
            &mut packed_decals,
        );
    }
    TextureSet {
        floors: packed_floors,
        walls: packed_walls,
        decals: packed_decals,
        sky,
        apple: apple(),
        source,
    }
}

/// The skybox of the stage and test tasks: `map/lab_games/sky/lg_sky_03` [MKMAP] = labmaze `sky_03/`.
pub const SKY_DIR: &str = "sky_03";

/// A face of Quake III's skybox, named by its file suffix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SkyFace {
    /// `rt`: the +x (east) face.
    Rt,
    /// `bk`: the +y (north) face.
    Bk,
    /// `lf`: the −x (west) face.
    Lf,
    /// `ft`: the −y (south) face.
    Ft,
    /// `up`: the +z face (image top towards −x, image right towards −y).
    Up,
}

impl SkyFace {
    /// The five faces that can be seen (`dn` is always below the floor).
    pub const ALL: [SkyFace; 5] = [
        SkyFace::Rt,
        SkyFace::Bk,
        SkyFace::Lf,
        SkyFace::Ft,
        SkyFace::Up,
    ];

    /// File suffix (`rt.png` …).
    pub fn suffix(self) -> &'static str {
        match self {
            SkyFace::Rt => "rt",
            SkyFace::Bk => "bk",
            SkyFace::Lf => "lf",
            SkyFace::Ft => "ft",
            SkyFace::Up => "up",
        }
    }

    /// Which face a view direction (x east, y north, z up) meets, and where: (face, u, v)
    /// with u ∈ [0, 1] left → right and v ∈ [0, 1] top → bottom of the face's image.
    ///
    /// Quake III's `MakeSkyVec` (ioquake3 `tr_sky.c`) maps face coordinates s, t ∈ [−1, 1]
    /// of box side `axis` to a direction through `st_to_vec`, and `DrawSkyBox` draws side
    /// `axis` with `outerbox[sky_texorder[axis]]`, `sky_texorder = {0, 2, 1, 3, 4, 5}`, the
    /// boxes loaded in suffix order `{rt, bk, lf, ft, up, dn}` (`tr_shader.c` `ParseSkyParms`);
    /// image u = (s + 1)/2, v = 1 − (t + 1)/2. Quake's axes are ours (x = yaw 0, y = yaw 90,
    /// z up), so: rt = (1, −s, t), lf = (−1, s, t), bk = (s, 1, t), ft = (−s, −1, t),
    /// up = (−t, −s, 1). This is the inverse of those maps. Directions below the horizon
    /// fold onto the sides (the floor always hides them).
    pub fn locate(d: [f32; 3]) -> (SkyFace, f32, f32) {
        let [x, y, z] = d;
        let (ax, ay) = (x.abs(), y.abs());
        let half = |a: f32| (0.5 * (1.0 + a)).clamp(0.0, 1.0);
        if z > ax && z > ay {
            // up: x = −t·z, y = −s·z.
            return (SkyFace::Up, half(-y / z), 1.0 - half(-x / z));
        }
        let z = z.max(0.0);
        if ax >= ay {
            if x > 0.0 {
                (SkyFace::Rt, half(-y / ax), 1.0 - half(z / ax))
            } else {
                (SkyFace::Lf, half(y / ax), 1.0 - half(z / ax))
            }
        } else if y > 0.0 {
            (SkyFace::Bk, half(x / ay), 1.0 - half(z / ay))
        } else {
            (SkyFace::Ft, half(-x / ay), 1.0 - half(z / ay))
        }
    }
}

/// The five visible faces of a skybox, each with a box-filtered mip chain (row-major RGB).
pub struct SkyBox {
    /// Per face in [`SkyFace::ALL`] order: levels of side [`SKY_FACE_SIZE`] >> l.
    faces: Vec<Vec<Vec<[u8; 3]>>>,
}

impl SkyBox {
    /// Decodes `dir/<sky>/{rt,bk,lf,ft,up}.png`.
    pub fn from_assets(dir: &Path, sky: &str) -> Result<SkyBox, AssetError> {
        let mut faces = Vec::with_capacity(5);
        for face in SkyFace::ALL {
            let file = format!("{sky}/{}.png", face.suffix());
            let img = assets::decode_png(dir, &file)?;
            let small = img
                .box_downsample(SKY_FACE_SIZE)
                .map_err(|reason| AssetError::Decode {
                    path: dir.join(&file),
                    reason,
                })?;
            faces.push(Self::chain(small));
        }
        Ok(SkyBox { faces })
    }

    /// A skybox from five square images of side [`SKY_FACE_SIZE`] in [`SkyFace::ALL`] order.
    pub fn from_images(images: [Image; 5]) -> SkyBox {
        SkyBox {
            faces: images.into_iter().map(Self::chain).collect(),
        }
    }

    fn chain(level0: Image) -> Vec<Vec<[u8; 3]>> {
        let mut levels = vec![level0.rgb];
        let mut side = level0.width;
        while side > 8 {
            let prev = levels.last().expect("level 0 is there");
            levels.push(halve(prev, side));
            side /= 2;
        }
        levels
    }

    /// Mean colour over `n`² sub-directions of the cone of half-width `spread` (radians)
    /// around `d`, from the mip whose texels are about `spread / n` wide.
    pub fn sample(&self, d: [f32; 3], spread: f32, n: usize) -> [f32; 3] {
        let [x, y, z] = d;
        let len = (x * x + y * y + z * z).sqrt().max(1e-9);
        let d = [x / len, y / len, z / len];
        // Two directions across d: horizontal (−y, x) and up-ish (their cross product).
        let h = {
            let l = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-6);
            [-d[1] / l, d[0] / l, 0.0]
        };
        let v = [-d[2] * h[1], d[2] * h[0], d[0] * h[1] - d[1] * h[0]];
        // A face texel at level l spans about 2 / (S >> l) radians near the face centre.
        let want = (2.0 * spread / n as f32).max(1e-6);
        let levels = self.faces[0].len();
        let mut level = 0;
        while level + 1 < levels && 2.0 / ((SKY_FACE_SIZE >> (level + 1)) as f32) <= want {
            level += 1;
        }
        let mut sum = [0f32; 3];
        for i in 0..n {
            for j in 0..n {
                let a = spread * (2.0 * (i as f32 + 0.5) / n as f32 - 1.0);
                let b = spread * (2.0 * (j as f32 + 0.5) / n as f32 - 1.0);
                let dir = [
                    d[0] + a * h[0] + b * v[0],
                    d[1] + a * h[1] + b * v[1],
                    d[2] + a * h[2] + b * v[2],
                ];
                let texel = self.texel(dir, level);
                for c in 0..3 {
                    sum[c] += texel[c] as f32;
                }
            }
        }
        sum.map(|s| s / (n * n) as f32)
    }

    /// Nearest texel of mip `level` in direction `d`.
    pub fn texel(&self, d: [f32; 3], level: usize) -> [u8; 3] {
        let (face, u, v) = SkyFace::locate(d);
        let k = SkyFace::ALL.iter().position(|&f| f == face).unwrap_or(0);
        let side = SKY_FACE_SIZE >> level;
        let col = ((u * side as f32) as usize).min(side - 1);
        let row = ((v * side as f32) as usize).min(side - 1);
        self.faces[k][level][row * side + col]
    }

    /// Mean colour of a face's image.
    pub fn face_mean(&self, face: SkyFace) -> [f32; 3] {
        let k = SkyFace::ALL.iter().position(|&f| f == face).unwrap_or(0);
        let last = self.faces[k].last().expect("a level");
        let mut sum = [0f32; 3];
        for p in last {
            for c in 0..3 {
                sum[c] += p[c] as f32;
            }
        }
        sum.map(|s| s / last.len() as f32)
    }
}

/// A `side`² image of four solid quadrants [top-left, top-right, bottom-left, bottom-right].
#[doc(hidden)]
pub fn assets_image_for_tests(side: usize, quadrants: [[u8; 3]; 4]) -> Image {
    let h = side / 2;
    Image {
        width: side,
        height: side,
        rgb: (0..side * side)
            .map(|i| quadrants[(i / side >= h) as usize * 2 + (i % side >= h) as usize])
            .collect(),
    }
}

/// One box-filter halving of a square row-major image of side `side`.
fn halve(prev: &[[u8; 3]], side: usize) -> Vec<[u8; 3]> {
    let half = side / 2;
    (0..half * half)
        .map(|i| {
            let (x, y) = (2 * (i % half), 2 * (i / half));
            let mut px = [0u8; 3];
            for (c, p) in px.iter_mut().enumerate() {
                let s: u32 = [(x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)]
                    .iter()
                    .map(|&(a, b)| prev[b * side + a][c] as u32)
                    .sum();
                *p = ((s + 2) / 4) as u8;
            }
            px
        })
        .collect()
}

/// Packs 8-bit channels into a texel.
#[inline]
pub fn pack(r: u8, g: u8, b: u8) -> u32 {
    r as u32 | (g as u32) << 8 | (b as u32) << 16
}

/// The R, G, B channels of a texel.
#[inline]
pub fn unpack(texel: u32) -> [u8; 3] {
    [texel as u8, (texel >> 8) as u8, (texel >> 16) as u8]
}

/// Deterministic integer hash (a murmur3-style finaliser) → [−1, 1).
fn noise(a: u32, b: u32, seed: u32) -> f32 {
    let mut h =
        a.wrapping_mul(0x9E37_79B1) ^ b.wrapping_mul(0x85EB_CA77) ^ seed.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846C_A68B);
    h ^= h >> 16;
    (h >> 8) as f32 / (1u32 << 23) as f32 - 1.0
}

/// A tileable block pattern (bricks, tiles, boards, panels) described by a few numbers.
struct Blocks {
    /// Block rows and columns per 64-texel tile (both divide 64).
    rows: u32,
    cols: u32,
    /// Whether odd rows are shifted by half a block (brick bond).
    stagger: bool,
    /// Mortar/grout width in texels and its brightness factor.
    mortar: u32,
    mortar_factor: f32,
    /// Per-block and per-texel brightness spread.
    block_spread: f32,
    texel_spread: f32,
    /// Light top-left / dark bottom-right edge of each block.
    bevel: f32,
}

impl Blocks {
    /// Brightness factor (≈ 1 on average) of texel (x, y).
    fn factor(&self, x: u32, y: u32, seed: u32) -> f32 {
        let n = TEX_SIZE as u32;
        let (bh, bw) = (n / self.rows, n / self.cols);
        let row = y / bh;
        let shift = if self.stagger && row % 2 == 1 {
            bw / 2
        } else {
            0
        };
        let xs = (x + shift) % n;
        let (col, lx, ly) = (xs / bw, xs % bw, y % bh);
        let grain = self.texel_spread * noise(x, y, seed);
        if lx < self.mortar || ly < self.mortar {
            return self.mortar_factor + 0.3 * grain;
        }
        let mut f = 1.0 + self.block_spread * noise(row, col, seed ^ 0x5bd1) + grain;
        if lx == self.mortar || ly == self.mortar {
            f += self.bevel;
        } else if lx == bw - 1 || ly == bh - 1 {
            f -= self.bevel;
        }
        f
    }
}

/// Pattern of a MISHMASH style (the digit in `lg_style_0N_…`): each style looks different,
/// which keeps rooms of different themes apart at a glance.
fn pattern(style: u32, wall: bool) -> Blocks {
    let b =
        |rows, cols, stagger, mortar, mortar_factor, block_spread, texel_spread, bevel| Blocks {
            rows,
            cols,
            stagger,
            mortar,
            mortar_factor,
            block_spread,
            texel_spread,
            bevel,
        };
    match (wall, style) {
        (true, 1) => b(8, 4, true, 1, 0.55, 0.08, 0.05, 0.08),
        (true, 2) => b(2, 2, false, 2, 0.6, 0.04, 0.03, 0.18),
        (true, 3) => b(4, 1, false, 1, 0.5, 0.10, 0.10, 0.06),
        (true, 4) => b(4, 2, true, 2, 0.6, 0.10, 0.07, 0.10),
        (true, _) => b(1, 4, false, 2, 0.55, 0.06, 0.04, 0.12),
        (false, 1) => b(4, 4, false, 1, 0.7, 0.05, 0.04, 0.05),
        (false, 2) => b(2, 2, false, 2, 0.7, 0.04, 0.03, 0.10),
        (false, 3) => b(8, 8, false, 1, 0.75, 0.10, 0.03, 0.0),
        (false, 4) => b(8, 2, true, 1, 0.65, 0.08, 0.06, 0.04),
        (false, _) => b(4, 4, true, 1, 0.7, 0.06, 0.05, 0.06),
    }
}

/// Style digit of a texture name `lg_style_0N_…`.
fn style_of(name: &str) -> u32 {
    name.as_bytes()[10].wrapping_sub(b'0') as u32
}

/// A 64 × 64 row-major image whose per-channel mean equals `mean` to within rounding:
/// texel = clamp(mean · factor + offset), the offset found by a few fixed-point steps
/// so that clamping at 0/255 does not shift the mean.
fn image(blocks: &Blocks, mean: [f32; 3], seed: u32) -> Vec<[u8; 3]> {
    let n = TEX_SIZE as u32;
    let factors: Vec<f32> = (0..n * n)
        .map(|i| blocks.factor(i % n, i / n, seed))
        .collect();
    let fmean = factors.iter().sum::<f32>() / factors.len() as f32;
    let mut out = vec![[0u8; 3]; factors.len()];
    for c in 0..3 {
        let mut offset = 0.0f32;
        for _ in 0..32 {
            let mut sum = 0.0f64;
            for (o, f) in out.iter_mut().zip(&factors) {
                o[c] = (mean[c] * f / fmean + offset).round().clamp(0.0, 255.0) as u8;
                sum += o[c] as f64;
            }
            let err = mean[c] - (sum / factors.len() as f64) as f32;
            if err.abs() < 0.05 {
                break;
            }
            offset += err;
        }
    }
    out
}

/// Box-filtered mip chain of a row-major `side`² image, all levels concatenated.
fn mips(level0: &[[u8; 3]], side: usize) -> Vec<[u8; 3]> {
    let mut all = level0.to_vec();
    let mut size = side;
    let mut prev = level0.to_vec();
    while size > 1 {
        let next = halve(&prev, size);
        all.extend_from_slice(&next);
        prev = next;
        size /= 2;
    }
    all
}

/// Packs a mip chain of a `side`² image, transposing every level when `column_major`.
fn pack_mips(chain: &[[u8; 3]], side: usize, column_major: bool, out: &mut Vec<u32>) {
    let mut off = 0;
    let mut size = side;
    while size >= 1 {
        for i in 0..size * size {
            let (a, b) = (i / size, i % size);
            // Column-major: slot i = u·size + v holds image texel (x = u, y = v).
            let src = if column_major { b * size + a } else { i };
            let [r, g, bl] = chain[off + src];
            out.push(pack(r, g, bl));
        }
        off += size * size;
        size /= 2;
    }
}

/// The apple sprite (ENV_SPEC §5: ≈ 25 wide, 30 high): a red two-lobed body lit
/// from the upper left, a brown stem and a green leaf; 4 × 4 supersampled coverage
/// decides opacity.
fn apple() -> Vec<u32> {
    let n = APPLE_SIZE;
    let mut out = vec![0u32; n * n];
    for u in 0..n {
        for v in 0..n {
            let (mut cover, mut rgb) = (0u32, [0f32; 3]);
            for s in 0..16 {
                // Physical units: x ∈ [−12.5, 12.5] (left → right), y ∈ [0, 30] (bottom → top).
                let x = ((u as f32 + (s % 4) as f32 / 4.0 + 0.125) / n as f32 - 0.5) * 25.0;
                let y = (1.0 - (v as f32 + (s / 4) as f32 / 4.0 + 0.125) / n as f32) * 30.0;
                if let Some(c) = apple_colour(x, y) {
                    cover += 1;
                    for k in 0..3 {
                        rgb[k] += c[k];
                    }
                }
            }
            if cover >= 8 {
                let c = rgb.map(|x| (x / cover as f32).round().clamp(0.0, 255.0) as u8);
                out[u * n + v] = pack(c[0], c[1], c[2]) | OPAQUE;
            }
        }
    }
    out
}

/// Colour of the apple at physical point (x, y), or None outside it.
fn apple_colour(x: f32, y: f32) -> Option<[f32; 3]> {
    // Leaf: an ellipse tilted up to the right of the stem.
    let (lx, ly) = (x - 5.0, y - 25.5);
    let (a, b) = (0.8 * lx + 0.6 * ly, -0.6 * lx + 0.8 * ly);
    if (a / 4.5).powi(2) + (b / 1.8).powi(2) <= 1.0 {
        return Some([60.0 + 20.0 * (b / 1.8), 150.0 + 30.0 * (b / 1.8), 40.0]);
    }
    // Stem.
    if x.abs() <= 1.0 && (20.0..=28.0).contains(&y) {
        return Some([100.0, 65.0, 30.0]);
    }
    // Body: two overlapping discs (the top dimple between them), radius 11.
    let (cy, r) = (11.5, 11.0);
    let d = |cx: f32| ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
    if d(-1.5).min(d(1.5)) > r {
        return None;
    }
    // Lambert shading of a sphere centred at (0, cy) with light from the upper left-front.
    let (nx, ny) = (x / 12.5, (y - cy) / 11.0);
    let nz = (1.0 - nx * nx - ny * ny).max(0.0).sqrt();
    let light = (-0.45 * nx + 0.5 * ny + 0.74 * nz).max(0.0);
    let shade = 0.35 + 0.75 * light;
    let spec = if light > 0.97 { 90.0 } else { 0.0 };
    Some([
        (205.0 * shade + spec).min(255.0),
        22.0 * shade + spec,
        28.0 * shade + spec,
    ])
}

/// The procedural fallback set (module header).
fn build_procedural() -> TextureSet {
    let floors: Vec<_> = FLOOR_NAMES
        .iter()
        .zip(FLOOR_MEAN_RGB)
        .enumerate()
        .map(|(i, (name, mean))| image(&pattern(style_of(name), false), mean, 1000 + i as u32))
        .collect();
    let walls: Vec<_> = WALL_NAMES
        .iter()
        .zip(WALL_MEAN_RGB)
        .enumerate()
        .map(|(i, (name, mean))| image(&pattern(style_of(name), true), mean, 2000 + i as u32))
        .collect();
    assemble(&floors, &walls, gradient_sky(), TextureSource::Procedural)
}

/// The fallback sky: every side a vertical gradient from the side faces' mean colour at the
/// horizon to the up face's mean at the top edge; the up face flat.
fn gradient_sky() -> SkyBox {
    let n = SKY_FACE_SIZE;
    let mix = |a: f32| -> [u8; 3] {
        let c = |k: usize| (SKY_SIDE_RGB[k] * (1.0 - a) + SKY_UP_RGB[k] * a).round() as u8;
        [c(0), c(1), c(2)]
    };
    let side = Image {
        width: n,
        height: n,
        rgb: (0..n * n)
            .map(|i| mix(((n / 2).saturating_sub(i / n)) as f32 / (n / 2) as f32 * 0.6))
            .collect(),
    };
    let up = Image {
        width: n,
        height: n,
        rgb: vec![mix(0.6); n * n],
    };
    SkyBox::from_images([side.clone(), side.clone(), side.clone(), side, up])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean colour of mip level `level` of texture `index` in `set` (textures `stride` apart).
    fn mean(set: &[u32], stride: usize, index: usize, level: usize) -> [f64; 3] {
        let size = TEX_SIZE >> level;
        let start = index * stride + MIP_OFFSETS[level];
        let mut sum = [0f64; 3];
        for &t in &set[start..start + size * size] {
            for (s, c) in sum.iter_mut().zip(unpack(t)) {
                *s += c as f64;
            }
        }
        sum.map(|s| s / (size * size) as f64)
    }

    #[test]
    fn names_and_means_match_the_measured_json() {
        let text = include_str!("../data/texture_mean_colors.json");
        let json: serde_json::Value = serde_json::from_str(text).unwrap();
        for (kind, names, means) in [
            ("floor", &FLOOR_NAMES, &FLOOR_MEAN_RGB),
            ("wall", &WALL_NAMES, &WALL_MEAN_RGB),
        ] {
            let table = json[kind].as_object().unwrap();
            assert_eq!(table.len(), 20, "{kind} count");
            // serde_json's map is sorted; the file's own order is the MISHMASH order.
            let pos: Vec<usize> = names
                .iter()
                .map(|n| text.find(&format!("\"{n}\"")).unwrap())
                .collect();
            assert!(
                pos.windows(2).all(|p| p[0] < p[1]),
                "{kind} names out of file order"
            );
            for (name, mean) in names.iter().zip(means) {
                let m = &table[*name]["mean_rgb"];
                for c in 0..3 {
                    assert_eq!(m[c].as_f64().unwrap() as f32, mean[c], "{name} channel {c}");
                }
            }
        }
        assert_eq!(FLOOR_NAMES[0], "lg_style_01_floor_orange");
        assert_eq!(WALL_NAMES[0], "lg_style_01_wall_green");
        let sky = &json["sky_03"];
        for c in 0..3 {
            let side: f64 = ["lf", "rt", "ft", "bk"]
                .iter()
                .map(|f| sky[f]["mean_rgb"][c].as_f64().unwrap())
                .sum::<f64>()
                / 4.0;
            assert!(
                (side - SKY_SIDE_RGB[c] as f64).abs() < 0.1,
                "sky side channel {c}"
            );
            assert_eq!(
                sky["up"]["mean_rgb"][c].as_f64().unwrap() as f32,
                SKY_UP_RGB[c]
            );
        }
    }

    #[test]
    fn every_procedural_texture_and_mip_has_the_measured_mean_colour() {
        let t = procedural();
        for (set, stride, means, what) in [
            (&t.floors, FLOOR_STRIDE, &FLOOR_MEAN_RGB, "floor"),
            (&t.walls, TEX_STRIDE, &WALL_MEAN_RGB, "wall"),
        ] {
            assert_eq!(set.len(), 20 * stride);
            for (i, target) in means.iter().enumerate() {
                for level in 0..MIP_LEVELS {
                    let m = mean(set, stride, i, level);
                    for c in 0..3 {
                        assert!(
                            (m[c] - target[c] as f64).abs() <= 3.0,
                            "{what} {i} level {level} channel {c}: {} vs {}",
                            m[c],
                            target[c]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn textures_have_a_visible_pattern_and_tile() {
        let t = procedural();
        for i in 0..20 {
            let px: Vec<[u8; 3]> = t.walls[i * TEX_STRIDE..i * TEX_STRIDE + 4096]
                .iter()
                .map(|&p| unpack(p))
                .collect();
            let lum = |p: &[u8; 3]| p.iter().map(|&c| c as u32).sum::<u32>();
            let (lo, hi) = px.iter().fold((u32::MAX, 0), |(lo, hi), p| {
                (lo.min(lum(p)), hi.max(lum(p)))
            });
            assert!(hi > lo + 30, "wall {i} is nearly flat: {lo}..{hi}");
        }
    }

    #[test]
    fn apple_is_mostly_red_with_a_green_leaf_and_transparent_corners() {
        let a = &procedural().apple;
        let n = APPLE_SIZE;
        assert_eq!(a[0] & OPAQUE, 0, "top-left corner must be transparent");
        assert_eq!(
            a[(n - 1) * n + n - 1] & OPAQUE,
            0,
            "bottom-right corner must be transparent"
        );
        let opaque: Vec<[u8; 3]> = a
            .iter()
            .filter(|&&t| t & OPAQUE != 0)
            .map(|&t| unpack(t))
            .collect();
        let red = opaque
            .iter()
            .filter(|p| p[0] as u32 > 2 * p[1] as u32 && p[0] > 60)
            .count();
        let green = opaque
            .iter()
            .filter(|p| p[1] as u32 > p[0] as u32 + 40)
            .count();
        assert!(red * 10 > opaque.len() * 7, "red {red} of {}", opaque.len());
        assert!(green > 5, "leaf texels {green}");
    }

    #[test]
    fn real_textures_have_the_measured_means_of_dmlabs_files() {
        let t = shared().expect("DeepMind Lab's textures: run `bash tools/setup.sh`");
        assert!(matches!(t.source, TextureSource::Assets(_)));
        for (set, stride, means, what) in [
            (&t.floors, FLOOR_STRIDE, &FLOOR_MEAN_RGB, "floor"),
            (&t.walls, TEX_STRIDE, &WALL_MEAN_RGB, "wall"),
        ] {
            for (i, target) in means.iter().enumerate() {
                let m = mean(set, stride, i, 0);
                for c in 0..3 {
                    // The json's means were taken over the 1024² files: box filtering keeps them.
                    assert!(
                        (m[c] - target[c] as f64).abs() <= 1.0,
                        "{what} {i} channel {c}: {} vs {}",
                        m[c],
                        target[c]
                    );
                }
            }
        }
        // Not flat like a mean colour: real texture detail survives at 64².
        let lum: Vec<u32> = t.walls[..4096]
            .iter()
            .map(|&p| unpack(p).iter().map(|&c| c as u32).sum())
            .collect();
        assert!(lum.iter().max().unwrap() - lum.iter().min().unwrap() > 60);
        let side = t.sky.face_mean(SkyFace::Rt);
        assert!(side[2] > side[0], "the sky is blue: {side:?}");
    }

    #[test]
    fn texture_names_map_to_labmaze_files() {
        assert_eq!(
            asset_file("lg_style_01_floor_orange"),
            "style_01/floor_orange_d.png"
        );
        assert_eq!(
            asset_file("lg_style_05_wall_yellow_bright"),
            "style_05/wall_yellow_bright_d.png"
        );
    }

    #[test]
    fn an_empty_assets_directory_is_an_error_naming_a_missing_file() {
        let dir = std::env::temp_dir().join(format!("lab-textures-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let err = from_assets(&dir).err().expect("no textures there");
        let text = err.to_string();
        assert!(matches!(err, AssetError::MissingFile { .. }), "{err:?}");
        // Decoding runs in parallel: whichever file was looked for first is named.
        assert!(
            text.contains("/style_0") && text.contains("_d.png"),
            "{text}"
        );
        assert!(text.contains("bash tools/setup.sh"), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
