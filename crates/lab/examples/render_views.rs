//! Writes a few first-person views of a generated maze as PNGs, to look at the
//! renderer with one's own eyes: `cargo run -p lab --release --example render_views -- /tmp`.

use lab::geometry::{Grid, Theme, Themes};
use lab::render::{Camera, Renderer, Scene, Sprite};
use lab::{decals, lighting, textures};
use maze::{generate, MazeParams};
use rand::SeedableRng;
use std::{fs::File, io::BufWriter, path::Path};

fn write_png(
    path: &Path,
    w: usize,
    h: usize,
    rgb: &[u8],
) -> Result<(), Box<dyn std::error::Error>> {
    let mut enc = png::Encoder::new(BufWriter::new(File::create(path)?), w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()?.write_image_data(rgb)?;
    Ok(())
}

/// Nearest-neighbour upscale by `k`, so 96 × 72 frames are big enough to look at.
fn upscale(w: usize, h: usize, rgb: &[u8], k: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(w * h * 3 * k * k);
    for r in 0..h * k {
        for c in 0..w * k {
            let i = ((r / k) * w + c / k) * 3;
            out.extend_from_slice(&rgb[i..i + 3]);
        }
    }
    out
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "/tmp".into());
    // explore_object_locations_small-like parameters (ENV_SPEC §1), several themes.
    let params = MazeParams {
        height: 11,
        width: 11,
        max_rooms: 4,
        room_min_size: 3,
        room_max_size: 5,
        max_variations: 5,
        spawns_per_room: 5,
        spawn_token: b'P',
        objects_per_room: 4,
        object_token: b'A',
        random_seed: 7,
        ..MazeParams::default()
    };
    let maze = generate(&params)?;
    println!("{}\n{}", maze.entity_layer(), maze.variations_layer());
    let grid = Grid::from_maze(&maze);
    let mut themes = Themes::all_default();
    for (i, t) in themes.0.iter_mut().enumerate().skip(1) {
        *t = Theme {
            floor: (i * 7 % 20) as u8,
            wall: (i * 3 % 20) as u8,
        };
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let decals = decals::place(&grid, &mut rng);
    let lights = lighting::place(&grid, &mut rng);
    let scene = Scene {
        grid: &grid,
        themes: &themes,
        decals: &decals,
        lights: &lights,
    };
    let set = textures::shared()?;
    let mut apples = Vec::new();
    for row in 0..maze.height {
        for col in 0..maze.width {
            if maze.at(row, col) == b'A' {
                let (x, y) = grid.cell_centre(row, col);
                apples.push(Sprite {
                    x,
                    y,
                    z: 1.0,
                    width: 25.0,
                    height: 30.0,
                });
            }
        }
    }
    // (row, col, yaw): down the corridor, through rooms, at a doorway.
    let views = [
        (5, 3, 0.0f32),
        (1, 1, -90.0),
        (9, 4, 90.0),
        (7, 8, 180.0),
        (5, 7, 30.0),
    ];
    for (w, h, k) in [(384, 288, 1), (96, 72, 4)] {
        let mut r = Renderer::new(w, h, set);
        let mut frame = vec![0u8; w * h * 3];
        for (i, &(row, col, yaw)) in views.iter().enumerate() {
            if !grid.is_open(row, col) {
                continue;
            }
            let (x, y) = grid.cell_centre(row as usize, col as usize);
            r.render(
                &scene,
                &Camera {
                    x,
                    y,
                    z: 51.0,
                    yaw_deg: yaw,
                },
                &apples,
                &mut frame,
            );
            let path = Path::new(&dir).join(format!("render_{w}x{h}_view{i}.png"));
            write_png(&path, w * k, h * k, &upscale(w, h, &frame, k))?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}
