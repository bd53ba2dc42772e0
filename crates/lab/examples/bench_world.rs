//! The loop of `impala-lm bench lab` with one thread, in the lab crate alone (no libtorch
//! to build): a `VecLab` of 8 worlds of a task stepped with random actions, observing
//! every world's 96 × 72 frame and local map. Prints rendered frames per second of wall
//! time and per second of process CPU time (`getrusage(RUSAGE_SELF)`: user + system of
//! every thread, exited ones included), so an old and a new build can be run alternately.
//! `cargo run --release -p lab --example bench_world -- [task] [seconds]`

use lab::{TaskConfig, VecLab};
use rand::{Rng, SeedableRng};
use std::time::{Duration, Instant};

/// User + system CPU seconds of the whole process so far.
fn process_cpu_seconds() -> f64 {
    // SAFETY: getrusage writes one `rusage` into the zeroed struct we own.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut u);
        u
    };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(usage.ru_utime) + tv(usage.ru_stime)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let task = TaskConfig::named(&args.next().unwrap_or_else(|| "stage1".into()))?;
    let seconds: f64 = args.next().map_or(Ok(5.0), |s| s.parse())?;
    let worlds = 8;
    let mut lab = VecLab::new(&task, 0, worlds, 1)?;
    let mut buf = lab.buffers();
    lab.observe(&mut buf)?;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
    let mut actions = vec![0i64; worlds];
    let mut step = |lab: &mut VecLab| -> Result<(), lab::LabError> {
        actions
            .iter_mut()
            .for_each(|a| *a = rng.gen_range(0..lab::NUM_ACTIONS as i64));
        lab.step(&actions, &mut buf)
    };
    // `BENCH_WORLD_STEPS=n`: exactly n steps, no warm-up (for callgrind's instruction counts).
    let fixed: Option<u64> = std::env::var("BENCH_WORLD_STEPS")
        .ok()
        .and_then(|v| v.parse().ok());
    let warm = Instant::now();
    while fixed.is_none() && warm.elapsed() < Duration::from_millis(500) {
        step(&mut lab)?;
    }
    let (start, cpu0, mut steps) = (Instant::now(), process_cpu_seconds(), 0u64);
    while fixed.map_or(start.elapsed().as_secs_f64() < seconds, |n| steps < n) {
        step(&mut lab)?;
        steps += 1;
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = process_cpu_seconds() - cpu0;
    let frames = steps * worlds as u64;
    println!(
        "bench_world {}: {frames} rendered frames, {wall:.2} s wall = {:.0} frames/s, \
         {cpu:.2} s process CPU = {:.0} frames/CPU-s, 1 thread, {worlds} worlds",
        task.name,
        frames as f64 / wall,
        frames as f64 / cpu
    );
    Ok(())
}
