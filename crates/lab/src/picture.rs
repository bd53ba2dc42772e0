//! Pictures for people: a top-down map of a world's current level (walls, themes
//! as texture mean colours, apples, the agent and its heading) and PNG output of
//! RGB buffers, used by `impala-lm lab render` and the docs' figures.

use std::path::Path;

use crate::error::LabError;
use crate::geometry::CELL_SIZE;
use crate::textures::{FLOOR_MEAN_RGB, WALL_MEAN_RGB};
use crate::world::World;

/// An RGB image, row-major, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Picture {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// `height · width · 3` bytes.
    pub rgb: Vec<u8>,
}

const SOLID: [u8; 3] = [28, 28, 32];
const APPLE: [u8; 3] = [220, 30, 30];
const FOUND: [u8; 3] = [120, 120, 120];
const AGENT: [u8; 3] = [255, 255, 255];
const OUTLINE: [u8; 3] = [0, 0, 0];

impl Picture {
    /// A `width × height` picture of one colour.
    pub fn filled(width: usize, height: usize, colour: [u8; 3]) -> Picture {
        Picture {
            width,
            height,
            rgb: colour.repeat(width * height),
        }
    }

    fn put(&mut self, x: i64, y: i64, colour: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = (y as usize * self.width + x as usize) * 3;
            self.rgb[i..i + 3].copy_from_slice(&colour);
        }
    }

    fn disc(&mut self, cx: f32, cy: f32, radius: f32, colour: [u8; 3]) {
        let r = radius.ceil() as i64;
        for y in cy as i64 - r..=cy as i64 + r {
            for x in cx as i64 - r..=cx as i64 + r {
                let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
                if dx * dx + dy * dy <= radius * radius {
                    self.put(x, y, colour);
                }
            }
        }
    }

    fn line(&mut self, (x0, y0): (f32, f32), (x1, y1): (f32, f32), width: f32, colour: [u8; 3]) {
        let steps = ((x1 - x0).hypot(y1 - y0) * 2.0).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let t = i as f32 / steps as f32;
            self.disc(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, width / 2.0, colour);
        }
    }

    /// Writes the picture as an 8-bit RGB PNG.
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<(), LabError> {
        write_png(path, self.width, self.height, &self.rgb)
    }
}

/// Writes `rgb` (height × width × 3 bytes) as an 8-bit RGB PNG file.
pub fn write_png(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    rgb: &[u8],
) -> Result<(), LabError> {
    let path = path.as_ref();
    let fail = |reason: String| LabError::Image {
        path: path.to_path_buf(),
        reason,
    };
    if rgb.len() != width * height * 3 {
        return Err(fail(format!(
            "{} bytes for a {width}×{height} RGB image",
            rgb.len()
        )));
    }
    let file = std::fs::File::create(path).map_err(|e| fail(e.to_string()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| fail(e.to_string()))?;
    writer
        .write_image_data(rgb)
        .map_err(|e| fail(e.to_string()))?;
    writer.finish().map_err(|e| fail(e.to_string()))
}

/// The current level seen from above, north up, `pixels_per_cell` pixels per cell:
/// `*` cells dark; open cells in their theme's floor mean colour with a band of the
/// theme's wall colour along sides that face a `*` cell; apples red (found: small
/// grey dots); the agent a white disc with a heading arrow.
pub fn top_down_map(world: &World, pixels_per_cell: usize) -> Picture {
    let grid = world.grid();
    let themes = world.themes();
    let ppc = pixels_per_cell.max(4);
    let mut pic = Picture::filled(grid.width * ppc, grid.height * ppc, SOLID);
    let band = (ppc / 8).max(1);
    let to_u8 = |c: [f32; 3]| [c[0].round() as u8, c[1].round() as u8, c[2].round() as u8];
    for row in 0..grid.height as i64 {
        for col in 0..grid.width as i64 {
            if !grid.is_open(row, col) {
                continue;
            }
            let theme = themes.get(grid.theme(row, col));
            let floor = to_u8(FLOOR_MEAN_RGB[theme.floor as usize]);
            let wall = to_u8(WALL_MEAN_RGB[theme.wall as usize]);
            let (north, south) = (!grid.is_open(row - 1, col), !grid.is_open(row + 1, col));
            let (west, east) = (!grid.is_open(row, col - 1), !grid.is_open(row, col + 1));
            for py in 0..ppc {
                for px in 0..ppc {
                    let edge = (north && py < band)
                        || (south && py >= ppc - band)
                        || (west && px < band)
                        || (east && px >= ppc - band);
                    let x = col * ppc as i64 + px as i64;
                    let y = row * ppc as i64 + py as i64;
                    pic.put(x, y, if edge { wall } else { floor });
                }
            }
        }
    }
    let scale = ppc as f32 / CELL_SIZE;
    let (_, extent_y) = grid.extent();
    let to_px = |x: f32, y: f32| (x * scale, (extent_y - y) * scale);
    for apple in world.apples() {
        let (x, y) = to_px(apple.x, apple.y);
        if apple.found {
            pic.disc(x, y, ppc as f32 * 0.08, FOUND);
        } else {
            pic.disc(x, y, ppc as f32 * 0.2 + 1.0, OUTLINE);
            pic.disc(x, y, ppc as f32 * 0.2, APPLE);
        }
    }
    let truth = world.ground_truth();
    let (ax, ay) = to_px(truth.x, truth.y);
    let yaw = truth.yaw_deg.to_radians();
    let len = ppc as f32 * 0.5;
    let tip = (ax + yaw.cos() * len, ay - yaw.sin() * len);
    let side = |a: f32| {
        (
            tip.0 - (yaw + a).cos() * len * 0.35,
            tip.1 + (yaw + a).sin() * len * 0.35,
        )
    };
    let width = (ppc as f32 / 16.0).max(1.5);
    pic.disc(ax, ay, ppc as f32 * 0.17 + 1.0, OUTLINE);
    pic.disc(ax, ay, ppc as f32 * 0.17, AGENT);
    pic.line((ax, ay), tip, width, OUTLINE);
    pic.line(tip, side(0.5), width, OUTLINE);
    pic.line(tip, side(-0.5), width, OUTLINE);
    pic
}
