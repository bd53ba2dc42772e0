//! Wall pictures (decals, ENV_SPEC §4): in DeepMind Lab they are the landmarks that tell
//! one corridor from another, so each level gets floor(min(0.5 + 0.1 × #faces, 80)) distinct
//! pictures on randomly chosen wall faces, each a 32 × 32-unit square centred on its face
//! at height 50, 2 units in front of the wall [THEMES][DECALS][TLE].
//!
//! **Faces.** A face is one side of an open cell that borders a solid cell (or the map
//! edge): exactly the 100 × 100 wall faces the renderer draws. They are enumerated in
//! row-major cell order, sides north, east, south, west, then shuffled; the first `count`
//! get a decal. **Pictures.** DeepMind Lab's own 80 images
//! (`decal/lab_games/dec_img_style0{1..4}_{001..020}`) are not available to this project,
//! so [`picture`] draws 80 distinct, recognisable icons of its own, deterministically
//! (20 shapes × 4 colour styles, the same layout of 4 × 20 as DeepMind Lab's set).
//! **Randomness.** [`place`] draws from the RNG it is given; the world gives it a stream
//! derived from the episode seed and the level index, so decals never shift the maze,
//! spawn or apple draws.

use rand::seq::SliceRandom;
use rand::Rng;

use crate::geometry::Grid;

/// log2 of a picture's side in texels.
pub const DECAL_LOG2: u32 = 5;
/// Number of distinct pictures (DeepMind Lab's set has 80 too).
pub const DECAL_PICTURES: usize = 80;
/// Side of a decal in world units (1 DMLab "world unit" = 32 game units, ENV_SPEC §4).
pub const DECAL_SIZE_UNITS: f32 = 32.0;
/// Height of the decal's centre above z = 0.
pub const DECAL_CENTRE_Z: f32 = 50.0;
/// Distance of the decal in front of its wall face.
pub const DECAL_OFFSET: f32 = 2.0;
/// Decals per face, before rounding (`decalFrequency` of [THEMES]).
pub const DECAL_FREQUENCY: f64 = 0.1;

/// Which side of its open cell a wall face is on (the face looks the other way).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    /// Towards row − 1 (+y); the face's normal points south.
    North,
    /// Towards col + 1 (+x); normal west.
    East,
    /// Towards row + 1 (−y); normal north.
    South,
    /// Towards col − 1 (−x); normal east.
    West,
}

impl Side {
    /// All sides in enumeration order.
    pub const ALL: [Side; 4] = [Side::North, Side::East, Side::South, Side::West];

    /// (Δrow, Δcol) of the neighbour across this side.
    pub fn step(self) -> (i64, i64) {
        match self {
            Side::North => (-1, 0),
            Side::East => (0, 1),
            Side::South => (1, 0),
            Side::West => (0, -1),
        }
    }
}

/// One wall face: the open cell it belongs to and the side it is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Face {
    /// Maze row of the open cell.
    pub row: usize,
    /// Maze column of the open cell.
    pub col: usize,
    /// Side of the cell the wall is on.
    pub side: Side,
}

/// A picture on a face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Decal {
    /// Where.
    pub face: Face,
    /// Which picture, in 0..[`DECAL_PICTURES`].
    pub picture: u8,
}

/// Every wall face of `grid`, in row-major cell order, sides N, E, S, W.
pub fn faces(grid: &Grid) -> Vec<Face> {
    let mut out = vec![];
    for row in 0..grid.height {
        for col in 0..grid.width {
            if !grid.is_open(row as i64, col as i64) {
                continue;
            }
            for side in Side::ALL {
                let (dr, dc) = side.step();
                if !grid.is_open(row as i64 + dr, col as i64 + dc) {
                    out.push(Face { row, col, side });
                }
            }
        }
    }
    out
}

/// floor(min(0.5 + 0.1 × faces, 80)) [THEMES].
pub fn decal_count(faces: usize) -> usize {
    (0.5 + DECAL_FREQUENCY * faces as f64).min(DECAL_PICTURES as f64) as usize
}

/// The level's decals: [`decal_count`] shuffled faces, each with a distinct picture.
pub fn place(grid: &Grid, rng: &mut impl Rng) -> Vec<Decal> {
    let mut all = faces(grid);
    let count = decal_count(all.len());
    all.shuffle(rng);
    let mut pictures: Vec<u8> = (0..DECAL_PICTURES as u8).collect();
    pictures.shuffle(rng);
    all.iter()
        .zip(&pictures)
        .take(count)
        .map(|(&face, &picture)| Decal { face, picture })
        .collect()
}

/// Picture `k` (0..80) as a row-major 32 × 32 RGB image: shape k % 20 in colour style k / 20.
pub fn picture(k: usize) -> Vec<[u8; 3]> {
    let n = 1usize << DECAL_LOG2;
    let (shape, style) = (k % 20, (k / 20) % 4);
    let (bg, fg) = palette(shape, style);
    let mut out = Vec::with_capacity(n * n);
    for row in 0..n {
        for col in 0..n {
            // 4 × 4 samples per texel; x right, y up, both in [−1, 1].
            let mut cover = 0u32;
            for s in 0..16 {
                let x = ((col as f32 + (s % 4) as f32 / 4.0 + 0.125) / n as f32) * 2.0 - 1.0;
                let y = 1.0 - ((row as f32 + (s / 4) as f32 / 4.0 + 0.125) / n as f32) * 2.0;
                cover += inside(shape, x, y) as u32;
            }
            let a = cover as f32 / 16.0;
            let back = background(style, bg, col, row, n);
            out.push(std::array::from_fn(|c| {
                (fg[c] as f32 * a + back[c] as f32 * (1.0 - a)).round() as u8
            }));
        }
    }
    out
}

/// Background texel of a style: 0 plain dark, 1 plain light, 2 diagonal halves, 3 framed.
fn background(style: usize, bg: [u8; 3], col: usize, row: usize, n: usize) -> [u8; 3] {
    let dim = |c: [u8; 3]| c.map(|v| v / 2);
    match style {
        2 if col + row >= n => dim(bg),
        3 if col < 3 || row < 3 || col >= n - 3 || row >= n - 3 => [20, 20, 20],
        _ => bg,
    }
}

/// (background, foreground) colours of a shape in a style: a 20-hue wheel, walked with a
/// different stride per style so no two pictures share shape and colours.
fn palette(shape: usize, style: usize) -> ([u8; 3], [u8; 3]) {
    let hue = ((shape * [7, 3, 11, 9][style] + 5 * style) % 20) as f32 / 20.0;
    let vivid = hsv(hue, 0.85, 0.95);
    match style {
        0 => ([24, 28, 48], vivid),
        1 => ([235, 232, 220], hsv(hue, 0.9, 0.6)),
        2 => (hsv((hue + 0.5) % 1.0, 0.6, 0.85), [250, 250, 250]),
        _ => (vivid, [15, 15, 15]),
    }
}

/// HSV (all in [0, 1]) → 8-bit RGB.
fn hsv(h: f32, s: f32, v: f32) -> [u8; 3] {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    let (r, g, b) = match i as i32 % 6 {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    [r, g, b].map(|c| (c * 255.0).round() as u8)
}

/// Whether (x, y) ∈ [−1, 1]² (y up) lies in shape `k` (0..20).
fn inside(k: usize, x: f32, y: f32) -> bool {
    let r = (x * x + y * y).sqrt();
    match k {
        0 => r < 0.7,                                                                // disc
        1 => x.abs() < 0.6 && y.abs() < 0.6,                                         // square
        2 => y > -0.6 && y < 0.7 && x.abs() < (0.7 - y) * 0.55,                      // triangle up
        3 => y < 0.6 && y > -0.7 && x.abs() < (0.7 + y) * 0.55, // triangle down
        4 => x.abs() + y.abs() < 0.8,                           // diamond
        5 => (x.abs() < 0.2 && y.abs() < 0.75) || (y.abs() < 0.2 && x.abs() < 0.75), // plus
        6 => ((x - y).abs() < 0.28 || (x + y).abs() < 0.28) && r < 0.9, // X
        7 => star(x, y),
        8 => heart(x, y),
        9 => (0.4..0.72).contains(&r), // ring
        10 => r < 0.7 && ((x - 0.3).powi(2) + (y - 0.15).powi(2)).sqrt() > 0.55, // crescent
        11 => {
            (x < 0.1 && x > -0.7 && y.abs() < 0.2)
                || ((0.1..0.75).contains(&x) && y.abs() < 0.75 - x)
        } // arrow →
        12 => {
            (y < 0.1 && y > -0.7 && x.abs() < 0.2)
                || ((0.1..0.75).contains(&y) && x.abs() < 0.75 - y)
        } // arrow ↑
        13 => y.abs() < 0.7 && x.abs() < y.abs() * 0.9 + 0.05, // hourglass
        14 => ((x + 0.4).powi(2) + y * y).sqrt() < 0.3 || ((x - 0.4).powi(2) + y * y).sqrt() < 0.3, // two dots
        15 => x.abs() < 0.7 && [-0.5f32, 0.0, 0.5].iter().any(|c| (y - c).abs() < 0.14), // three bars
        16 => y.abs() < 0.7 && [-0.5f32, 0.0, 0.5].iter().any(|c| (x - c).abs() < 0.14), // three columns
        17 => x.abs() < 0.7 && y.abs() < 0.7 && (x < 0.0) == (y > 0.0),                  // checker
        18 => r < 0.7 && y > -0.1, // half disc
        _ => {
            (x > -0.6 && x < -0.2 && y.abs() < 0.7) || (y > -0.7 && y < -0.3 && x > -0.6 && x < 0.6)
        } // L
    }
}

/// A five-pointed star of outer radius 0.8.
fn star(x: f32, y: f32) -> bool {
    let r = (x * x + y * y).sqrt();
    let a = y.atan2(x) - std::f32::consts::FRAC_PI_2;
    let sector = std::f32::consts::TAU / 5.0;
    let t = (a.rem_euclid(sector) / sector - 0.5).abs() * 2.0; // 0 at a point, 1 between points
    r < 0.8 - 0.45 * t
}

/// A heart about 1.4 wide.
fn heart(x: f32, y: f32) -> bool {
    let (x, y) = (x * 1.25, y * 1.25 + 0.2);
    let q = x * x + y * y - 1.0;
    q * q * q - x * x * y * y * y < 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    #[test]
    fn count_follows_the_themes_formula() {
        assert_eq!(decal_count(0), 0);
        assert_eq!(decal_count(4), 0); // 0.9
        assert_eq!(decal_count(5), 1); // 1.0
        assert_eq!(decal_count(14), 1); // 1.9
        assert_eq!(decal_count(15), 2);
        assert_eq!(decal_count(795), 80); // 80.0
        assert_eq!(decal_count(10_000), 80);
    }

    #[test]
    fn faces_of_a_corridor_are_its_wall_sides() {
        // One row of 3 open cells: 3 north + 3 south + 1 east + 1 west faces.
        let g = Grid::from_rows(&["*****", "*   *", "*****"]);
        let f = faces(&g);
        assert_eq!(f.len(), 8);
        assert_eq!(
            f[0],
            Face {
                row: 1,
                col: 1,
                side: Side::North
            }
        );
        assert!(f.contains(&Face {
            row: 1,
            col: 3,
            side: Side::East
        }));
        assert!(!f.contains(&Face {
            row: 1,
            col: 1,
            side: Side::East
        }));
    }

    #[test]
    fn placement_for_a_known_maze_and_seed() {
        let params = maze::MazeParams {
            random_seed: 3,
            max_variations: 5,
            ..Default::default()
        };
        let m = maze::generate(&params).unwrap();
        let grid = Grid::from_maze(&m);
        let all = faces(&grid);
        let decals = place(&grid, &mut Pcg64::seed_from_u64(11));
        assert_eq!(decals.len(), decal_count(all.len()));
        assert_eq!(
            decals.len(),
            ((0.5 + 0.1 * all.len() as f64).floor() as usize).min(80)
        );
        assert!(decals.len() >= 2, "{} faces", all.len());
        let mut seen_faces = std::collections::HashSet::new();
        let mut seen_pictures = std::collections::HashSet::new();
        for d in &decals {
            assert!(all.contains(&d.face), "{d:?} is not a wall face");
            let (dr, dc) = d.face.side.step();
            assert!(grid.is_open(d.face.row as i64, d.face.col as i64));
            assert!(!grid.is_open(d.face.row as i64 + dr, d.face.col as i64 + dc));
            assert!(seen_faces.insert(d.face), "face used twice");
            assert!(seen_pictures.insert(d.picture), "picture used twice");
            assert!((d.picture as usize) < DECAL_PICTURES);
        }
        // Same seed, same decals; another seed, others.
        assert_eq!(decals, place(&grid, &mut Pcg64::seed_from_u64(11)));
        assert_ne!(decals, place(&grid, &mut Pcg64::seed_from_u64(12)));
    }

    #[test]
    fn the_80_pictures_are_distinct_and_not_flat() {
        let pics: Vec<_> = (0..DECAL_PICTURES).map(picture).collect();
        for (i, p) in pics.iter().enumerate() {
            assert_eq!(p.len(), 32 * 32);
            let lum = |q: &[u8; 3]| q.iter().map(|&c| c as i32).sum::<i32>();
            let (lo, hi) = p.iter().fold((i32::MAX, 0), |(lo, hi), q| {
                (lo.min(lum(q)), hi.max(lum(q)))
            });
            assert!(
                hi - lo > 150,
                "picture {i} has too little contrast: {lo}..{hi}"
            );
            for (j, q) in pics.iter().enumerate().skip(i + 1) {
                let diff: i64 = p
                    .iter()
                    .zip(q)
                    .map(|(a, b)| {
                        (0..3)
                            .map(|c| (a[c] as i64 - b[c] as i64).abs())
                            .sum::<i64>()
                    })
                    .sum();
                // Mean absolute difference per channel ≥ 10 levels.
                assert!(
                    diff > 10 * 3 * 1024,
                    "pictures {i} and {j} are too alike: {diff}"
                );
            }
        }
    }
}
