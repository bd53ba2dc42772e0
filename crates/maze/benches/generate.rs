//! Mazes per second for the two DeepMind Lab parameter sets (ENV_SPEC §1):
//! `cargo bench -p maze --bench generate`. Reports wall-clock rate and, on Linux,
//! the rate per second of CPU time actually given to the thread (from
//! `/proc/thread-self/schedstat`), which stays meaningful on a shared, loaded machine.

use std::hint::black_box;
use std::time::{Duration, Instant};

use maze::{generate, MazeParams};

/// Nanoseconds this thread has run on a CPU, if the kernel reports it.
fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn bench(name: &str, base: MazeParams) {
    // Warm up, then run for at least 2 s on fresh seeds.
    for seed in 0..200 {
        black_box(
            generate(&MazeParams {
                random_seed: seed,
                ..base.clone()
            })
            .unwrap(),
        );
    }
    let (start, cpu0) = (Instant::now(), cpu_ns());
    let mut n = 0u64;
    while start.elapsed() < Duration::from_secs(2) {
        for _ in 0..100 {
            let p = MazeParams {
                random_seed: 1_000 + n,
                ..base.clone()
            };
            black_box(generate(black_box(&p)).unwrap());
            n += 1;
        }
    }
    let s = start.elapsed().as_secs_f64();
    let cpu = match (cpu0, cpu_ns()) {
        (Some(a), Some(b)) => {
            let c = (b - a) as f64 * 1e-9;
            format!(
                "; per CPU second {:.0} mazes/s ({:.1} µs/maze)",
                n as f64 / c,
                1e6 * c / n as f64
            )
        }
        _ => String::new(),
    };
    println!(
        "{name}: {n} mazes in {s:.2} s = {:.0} mazes/s wall{cpu}",
        n as f64 / s
    );
}

fn main() {
    let dmlab = MazeParams {
        max_variations: 1,
        spawns_per_room: 5,
        objects_per_room: 4,
        object_token: b'A',
        ..MazeParams::default()
    };
    bench(
        "small 11x11 (max_rooms 4, rooms 3-5)",
        MazeParams {
            height: 11,
            width: 11,
            ..dmlab.clone()
        },
    );
    bench(
        "large 17x17 (max_rooms 9, rooms 3-3)",
        MazeParams {
            height: 17,
            width: 17,
            max_rooms: 9,
            room_max_size: 3,
            ..dmlab
        },
    );
}
