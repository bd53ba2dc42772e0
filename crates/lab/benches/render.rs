//! Renderer throughput, single thread: a fixed walk of views through a generated
//! 11 × 11 maze (explore_object_locations_small parameters) with its apples, at
//! 96 × 72 (the agent's view) and 384 × 288 (for people). Prints frames/s of wall time and
//! of process CPU time (getrusage).
//! `cargo bench -p lab --bench render`

use lab::geometry::{Grid, Theme, Themes};
use lab::render::{Camera, Renderer, Scene, Sprite};
use lab::{decals, lighting, textures};
use maze::{generate, MazeParams};
use rand::SeedableRng;
use std::hint::black_box;
use std::time::Instant;

/// User + system CPU seconds of the whole process so far (`getrusage(RUSAGE_SELF)`): unlike
/// wall time it does not count waiting while other processes hold the (shared) machine.
fn process_cpu_seconds() -> Option<f64> {
    // SAFETY: getrusage writes one `rusage` into the zeroed struct we own.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        (libc::getrusage(libc::RUSAGE_SELF, &mut u) == 0).then_some(u)?
    };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Some(tv(usage.ru_utime) + tv(usage.ru_stime))
}

/// Frames per size: `RENDER_BENCH_FRAMES` (for callgrind: e.g. 2000) scales both rows.
fn frames_for(default: usize) -> usize {
    std::env::var("RENDER_BENCH_FRAMES")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .map_or(default, |f| f.max(1) * default / 200_000)
        .max(1)
}

fn main() {
    let params = MazeParams {
        max_variations: 5,
        spawns_per_room: 5,
        spawn_token: b'P',
        objects_per_room: 4,
        object_token: b'A',
        random_seed: 7,
        ..MazeParams::default()
    };
    let maze = generate(&params).expect("maze parameters are valid");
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
    let set = textures::shared().expect("DeepMind Lab's textures (run `bash tools/setup.sh`)");
    let mut cells = Vec::new();
    let mut apples = Vec::new();
    for row in 0..maze.height {
        for col in 0..maze.width {
            let (x, y) = grid.cell_centre(row, col);
            match maze.at(row, col) {
                b'*' => {}
                b'A' => {
                    apples.push(Sprite {
                        x,
                        y,
                        z: 1.0,
                        width: 25.0,
                        height: 30.0,
                    });
                    cells.push((x, y));
                }
                _ => cells.push((x, y)),
            }
        }
    }
    apples.truncate(apples.len().div_ceil(2)); // half the A cells hold apples (ENV_SPEC §5)
                                               // 1024 views: every open cell, offset inside it, at yaws 37° apart.
    let views: Vec<Camera> = (0..1024)
        .map(|i| {
            let (x, y) = cells[i * 7 % cells.len()];
            let off = (i % 5) as f32 * 8.0 - 16.0;
            Camera {
                x: x + off,
                y: y - off,
                z: 51.0,
                yaw_deg: (i * 37 % 360) as f32 - 180.0,
            }
        })
        .collect();
    // `RENDER_BENCH_WIDTH=96` (or 384) runs one size only.
    let only: Option<usize> = std::env::var("RENDER_BENCH_WIDTH")
        .ok()
        .and_then(|v| v.parse().ok());
    for (w, h, frames) in [
        (96, 72, frames_for(200_000)),
        (384, 288, frames_for(20_000)),
    ] {
        if only.is_some_and(|o| o != w) {
            continue;
        }
        let mut r = Renderer::new(w, h, set);
        let mut out = vec![0u8; w * h * 3];
        for v in &views {
            r.render(&scene, v, &apples, &mut out); // warm-up
        }
        let (start, cpu_start) = (Instant::now(), process_cpu_seconds());
        for i in 0..frames {
            r.render(
                &scene,
                &views[i % views.len()],
                black_box(&apples),
                &mut out,
            );
            black_box(&out);
        }
        let s = start.elapsed().as_secs_f64();
        let cpu = process_cpu_seconds().zip(cpu_start).map(|(b, a)| b - a);
        println!(
            "render {w}x{h}: {frames} frames in {s:.3} s wall = {:.0} frames/s ({:.2} µs/frame), {} apples, 1 thread",
            frames as f64 / s,
            s / frames as f64 * 1e6,
            apples.len()
        );
        if let Some(cpu) = cpu {
            println!(
                "render {w}x{h}: {cpu:.3} s process CPU time = {:.0} frames/s ({:.2} µs/frame)",
                frames as f64 / cpu,
                cpu / frames as f64 * 1e6
            );
        }
    }
}
