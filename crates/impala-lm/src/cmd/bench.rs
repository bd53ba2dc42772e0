//! `impala-lm bench …`: speed measurements whose figures go into docs/PERFORMANCE.md.
//! `bench lab` times the world alone (physics + rendering at the task's 96 × 72)
//! with random actions, and checks over every frame that no player ends inside a wall.
//!
//! CPU time is the whole process's, from `getrusage(RUSAGE_SELF)`: user + system time of
//! every thread, including threads that have exited (the summed `/proc/self/task/*/schedstat`
//! used before missed exited threads and system time). Frames per CPU-second is the cost of
//! the work; frames per wall second is what a user gets, hand-offs and waiting included.

use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use lab::{Action, VecLab, World};
use rand::{Rng, SeedableRng};

/// The `bench` subcommands.
#[derive(clap::Subcommand)]
pub enum BenchCommand {
    /// Frames per second of the lab: rendered (observed) frames and environment
    /// frames (action_repeat per agent step), for each thread count.
    Lab(LabBenchArgs),
    /// End-to-end training frames per second (actors, inference, learner) over a fixed wall time.
    Train(Box<super::train::BenchTrainArgs>),
    /// kill -9 soak: SIGKILL a tiny training run at random moments N times, resume each time,
    /// and check nothing beyond one checkpoint interval is lost (docs/RELIABILITY.md).
    Soak(super::soak::Args),
}

/// Flags of `bench lab`.
#[derive(clap::Args)]
pub struct LabBenchArgs {
    /// A shipped task or a task file ending in `.toml`.
    #[arg(long, default_value = "stage1")]
    task: String,
    /// Seconds measured per thread count (after a short warm-up).
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Thread counts to measure, comma separated (default: 1 and all cores).
    #[arg(long, value_delimiter = ',')]
    threads: Vec<usize>,
    /// Worlds stepped per thread.
    #[arg(long, default_value_t = 8)]
    worlds_per_thread: usize,
    /// Seed of the worlds and of the random actions.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs one `bench` subcommand.
pub fn run(command: BenchCommand) -> anyhow::Result<()> {
    match command {
        BenchCommand::Lab(args) => bench_lab(args),
        BenchCommand::Train(args) => super::train::bench(*args),
        BenchCommand::Soak(args) => super::soak::run(args),
    }
}

#[derive(serde::Serialize)]
struct LabRun {
    threads: usize,
    worlds: usize,
    seconds: f64,
    agent_steps: u64,
    rendered_frames_per_s: f64,
    env_frames_per_s: f64,
    /// CPU time of the whole process during the run (`getrusage(RUSAGE_SELF)`, user + system,
    /// all threads): on a shared, busy machine frames per CPU-second is the per-core speed.
    cpu_seconds: Option<f64>,
    rendered_frames_per_cpu_s: Option<f64>,
    env_frames_per_cpu_s: Option<f64>,
    wall_violations: u64,
}

#[derive(serde::Serialize)]
struct PhysicsRun {
    seconds: f64,
    env_frames: u64,
    env_frames_per_s: f64,
    cpu_seconds: Option<f64>,
    env_frames_per_cpu_s: Option<f64>,
    wall_violations: u64,
}

/// User + system CPU seconds of the whole process so far: `getrusage(RUSAGE_SELF)` (all
/// threads, exited ones included); `None` if the call fails.
fn process_cpu_seconds() -> Option<f64> {
    // SAFETY: getrusage writes one `rusage` into the zeroed struct we own.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        (libc::getrusage(libc::RUSAGE_SELF, &mut u) == 0).then_some(u)?
    };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Some(tv(usage.ru_utime) + tv(usage.ru_stime))
}

#[derive(serde::Serialize)]
struct LabReport {
    task: String,
    width: usize,
    height: usize,
    action_repeat: u32,
    runs: Vec<LabRun>,
    /// One thread, no rendering: the physics/task share, and a long wall check.
    physics_only: PhysicsRun,
}

fn bench_lab(args: LabBenchArgs) -> anyhow::Result<()> {
    let task = super::lab::load_task(&args.task)?;
    if !(args.seconds > 0.0 && args.seconds <= 3600.0) {
        bail!("--seconds {}: must be in (0, 3600]", args.seconds);
    }
    if args.worlds_per_thread == 0 {
        bail!("--worlds-per-thread must be at least 1");
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut threads = args.threads.clone();
    if threads.is_empty() {
        threads = if cores > 1 { vec![1, cores] } else { vec![1] };
    }
    if let Some(&bad) = threads.iter().find(|&&t| t == 0 || t > 1024) {
        bail!("--threads {bad}: each thread count must be in 1..=1024");
    }
    let budget = Duration::from_secs_f64(args.seconds);
    let mut runs = vec![];
    for &t in &threads {
        let worlds = t * args.worlds_per_thread;
        let mut lab = VecLab::new(&task, args.seed, worlds, t)
            .with_context(|| format!("building {worlds} worlds of task {}", task.name))?;
        let mut buf = lab.buffers();
        lab.observe(&mut buf)?;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(args.seed);
        let mut actions = vec![0i64; worlds];
        let mut step = |lab: &mut VecLab, buf: &mut lab::VecBuffers| -> anyhow::Result<()> {
            actions
                .iter_mut()
                .for_each(|a| *a = rng.gen_range(0..lab::NUM_ACTIONS as i64));
            Ok(lab.step(&actions, buf)?)
        };
        // Warm-up: caches, thread start, first levels.
        let warm = Instant::now();
        while warm.elapsed() < budget.mul_f64(0.1).min(Duration::from_secs(1)) {
            step(&mut lab, &mut buf)?;
        }
        let (start, cpu0, mut steps) = (Instant::now(), process_cpu_seconds(), 0u64);
        while start.elapsed() < budget {
            step(&mut lab, &mut buf)?;
            steps += 1;
        }
        let seconds = start.elapsed().as_secs_f64();
        let cpu_seconds = cpu0.zip(process_cpu_seconds()).map(|(a, b)| b - a);
        let rendered = steps * worlds as u64;
        let env = rendered * task.action_repeat as u64;
        runs.push(LabRun {
            threads: lab.threads(),
            worlds,
            seconds,
            agent_steps: rendered,
            rendered_frames_per_s: rendered as f64 / seconds,
            env_frames_per_s: env as f64 / seconds,
            cpu_seconds,
            rendered_frames_per_cpu_s: cpu_seconds.map(|c| rendered as f64 / c),
            env_frames_per_cpu_s: cpu_seconds.map(|c| env as f64 / c),
            wall_violations: lab.wall_violations(),
        });
    }
    let physics_only = physics_only(&task, args.seed, budget)?;
    let report = LabReport {
        task: task.name.clone(),
        width: task.observation.width,
        height: task.observation.height,
        action_repeat: task.action_repeat,
        runs,
        physics_only,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "lab `{}` at {}×{}, action repeat {}, random actions",
            report.task, report.width, report.height, report.action_repeat
        );
        let per_cpu = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.0}"));
        for r in &report.runs {
            println!(
                "threads {:>3} ({:>3} worlds): {:>8.0} rendered frames/s, {:>8.0} env frames/s \
                 (per CPU-second: {} rendered, {} env), wall violations {}",
                r.threads,
                r.worlds,
                r.rendered_frames_per_s,
                r.env_frames_per_s,
                per_cpu(r.rendered_frames_per_cpu_s),
                per_cpu(r.env_frames_per_cpu_s),
                r.wall_violations
            );
        }
        let p = &report.physics_only;
        println!(
            "physics only, 1 thread, no rendering: {:.0} env frames/s (per CPU-second: {}) \
             over {} frames, wall violations {}",
            p.env_frames_per_s,
            per_cpu(p.env_frames_per_cpu_s),
            p.env_frames,
            p.wall_violations
        );
    }
    let violations: u64 = report.runs.iter().map(|r| r.wall_violations).sum::<u64>()
        + report.physics_only.wall_violations;
    if violations > 0 {
        bail!("{violations} frames ended with the player inside a wall: a physics bug");
    }
    Ok(())
}

/// Steps 16 worlds round-robin on this thread without rendering.
fn physics_only(task: &lab::TaskConfig, seed: u64, budget: Duration) -> anyhow::Result<PhysicsRun> {
    let mut worlds = (0..16)
        .map(|i| World::new(task, lab::vec_env::world_seed(seed, i)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let (start, cpu0, mut frames) = (Instant::now(), process_cpu_seconds(), 0u64);
    while start.elapsed() < budget {
        for _ in 0..64 {
            for w in &mut worlds {
                frames += w
                    .step(Action::ALL[rng.gen_range(0..lab::NUM_ACTIONS)])
                    .frames as u64;
            }
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let cpu_seconds = cpu0.zip(process_cpu_seconds()).map(|(a, b)| b - a);
    Ok(PhysicsRun {
        seconds,
        env_frames: frames,
        env_frames_per_s: frames as f64 / seconds,
        cpu_seconds,
        env_frames_per_cpu_s: cpu_seconds.map(|c| frames as f64 / c),
        wall_violations: worlds.iter().map(World::wall_violations).sum(),
    })
}
