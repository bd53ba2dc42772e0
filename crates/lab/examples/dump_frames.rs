//! Dumps first-person frames with their ground truth, for offline probes of what the frames
//! carry (tools/frame_probe.py: can a plain CNN read the heading or the position from one
//! frame?). Random actions from N worlds of a task:
//! `cargo run -p lab --release --example dump_frames -- stage1 20000 /tmp/frames`
//! writes `frames.u8` ([n, 72, 96, 3]) and `truth.csv` (yaw_bin, x, y, world).

use lab::{TaskConfig, VecLab};
use rand::{Rng, SeedableRng};
use std::io::Write;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let task_name = args.get(1).map_or("stage1", String::as_str);
    let frames: usize = args.get(2).map_or(Ok(20_000), |s| s.parse())?;
    let dir = std::path::PathBuf::from(args.get(3).map_or("/tmp/frames", String::as_str));
    std::fs::create_dir_all(&dir)?;
    let task = TaskConfig::named(task_name)?;
    let worlds = 16;
    let mut lab = VecLab::new(&task, 1, worlds, 0)?;
    let mut buf = lab.buffers();
    lab.observe(&mut buf)?;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let mut obs = std::io::BufWriter::new(std::fs::File::create(dir.join("frames.u8"))?);
    let mut truth = std::io::BufWriter::new(std::fs::File::create(dir.join("truth.csv"))?);
    writeln!(truth, "yaw_bin,x,y,world")?;
    let mut actions = vec![0i64; worlds];
    let mut written = 0;
    while written < frames {
        for a in actions.iter_mut() {
            *a = rng.gen_range(0..lab::NUM_ACTIONS as i64);
        }
        lab.step(&actions, &mut buf)?;
        for i in 0..worlds.min(frames - written) {
            obs.write_all(buf.observation(i))?;
            let p = &buf.positions[3 * i..3 * i + 3];
            writeln!(truth, "{},{},{},{}", buf.yaw_bins[i], p[0], p[1], i)?;
            written += 1;
        }
    }
    println!("{written} frames of {task_name} in {}", dir.display());
    Ok(())
}
