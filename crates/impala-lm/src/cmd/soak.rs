//! `impala-lm bench soak`: kill -9 anywhere. Runs real (tiny) training with a checkpoint after
//! every update, kills it with SIGKILL at random moments — so some kills land inside checkpoint
//! writes and JSONL appends — and resumes, N times; every few kills it also damages the newest
//! checkpoint on disk and leaves a torn line, as a power cut could. After each resume it checks
//! the promises of docs/RELIABILITY.md:
//!
//! * the resume succeeds, from the newest good checkpoint (a damaged one is skipped with a
//!   warning naming it);
//! * the learner's frame counter goes back by at most one checkpoint interval (two when the
//!   newest checkpoint was damaged on purpose);
//! * `metrics/learner.jsonl` is exactly steps 0, 1, 2, … with frames = (step + 1) × frames per
//!   update (no torn, lost or duplicated line), and `metrics/episodes.jsonl` has no torn or
//!   duplicated line.
//!
//! Finally the run is resumed to a frame budget and must finish with exit status 0.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, ensure, Context};
use rand::{Rng, SeedableRng};

/// Flags of `bench soak`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run directory (must not exist yet).
    #[arg(long)]
    out: PathBuf,
    /// SIGKILLs to deliver.
    #[arg(long, default_value_t = 50)]
    kills: u32,
    /// Every K-th kill also truncates the newest checkpoint and appends a torn metrics line
    /// (0: never).
    #[arg(long, default_value_t = 5)]
    damage_every: u32,
    /// Kill at a uniformly random moment up to this many milliseconds after the resumed run's
    /// first update (so the kill falls among updates, checkpoint writes and metrics appends).
    #[arg(long, default_value_t = 1500)]
    max_delay_ms: u64,
    /// Seed of the kill moments.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seconds a (re)started run may take to make its first update before the soak fails.
    #[arg(long, default_value_t = 300)]
    startup_timeout_s: u64,
}

/// Frames per update of the soak's run: 2 actors … B = 2, T = 4, action repeat 4.
const FRAMES_PER_UPDATE: u64 = 32;

/// The `train` flags of the soaked run (tiny, a checkpoint after every update).
const RUN: &[&str] = &[
    "--task",
    "smoke",
    "--actors",
    "2",
    "--actor-groups",
    "1",
    "--env-threads",
    "1",
    "--learner-threads",
    "1",
    "--inference-threads",
    "1",
    "--checkpoint-minutes",
    "0.000001",
    "--keep-checkpoints",
    "3",
    "--set",
    "net.size=tiny",
    "--set",
    "hyper.batch_size=2",
    "--set",
    "hyper.unroll_length=4",
    "--no-progress",
];

/// One kill and what the resume after it showed (a line of `soak.jsonl`).
#[derive(serde::Serialize, Debug, Default)]
struct KillRecord {
    kill: u32,
    /// What the kill aimed at.
    aim: Aim,
    /// The random delay drawn (the kill came then, or earlier when its aim was seen).
    delay_ms: u64,
    /// Largest learner frame count in the metrics at the kill.
    frames_logged: u64,
    /// Temp files of a checkpoint write found right after the kill (it landed mid-write).
    mid_checkpoint_write: bool,
    /// A metrics file ended without a newline right after the kill (it landed mid-append).
    mid_jsonl_append: bool,
    /// The newest checkpoint was damaged on purpose after this kill.
    damaged: Option<String>,
    /// Frame count the next run resumed from.
    resumed_frames: Option<u64>,
    /// `frames_logged - resumed_frames`.
    frames_lost: Option<u64>,
    /// The resume met every promise.
    survived: bool,
    /// Why not.
    problem: Option<String>,
}

/// When a kill is delivered.
#[derive(serde::Serialize, Debug, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum Aim {
    /// After a random delay.
    #[default]
    Random,
    /// As soon as a checkpoint temp file exists (or after the random delay).
    CheckpointWrite,
    /// As soon as `learner.jsonl` grows (or after the random delay).
    MetricsAppend,
}

/// The summary printed at the end (also the last line of `soak.jsonl`).
#[derive(serde::Serialize, Debug)]
struct SoakSummary {
    kills_tried: u32,
    kills_survived: u32,
    mid_checkpoint_write: u32,
    mid_jsonl_append: u32,
    damaged_checkpoints: u32,
    damaged_skipped_with_warning: u32,
    max_frames_lost_undamaged: u64,
    max_frames_lost_damaged: u64,
    final_frames: u64,
    final_exit_ok: bool,
    seconds: f64,
}

fn spawn(out: &Path, log: &Path, frames: &str) -> anyhow::Result<Child> {
    let exe = std::env::current_exe().context("finding this program's path")?;
    let log_file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .with_context(|| format!("opening {}", log.display()))?;
    Command::new(exe)
        .arg("train")
        .arg("--resume")
        .args(RUN)
        .args(["--frames", frames, "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log_file)
        .spawn()
        .context("starting `impala-lm train`")
}

/// Complete (newline-terminated) lines of a file, and whether it ends in a torn line.
fn complete_lines(path: &Path) -> anyhow::Result<(Vec<String>, bool)> {
    let text = match std::fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((vec![], false)),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let torn = !text.is_empty() && !text.ends_with(b"\n");
    let text = String::from_utf8_lossy(&text);
    let mut lines: Vec<String> = text.split_inclusive('\n').map(str::to_string).collect();
    if torn {
        lines.pop();
    }
    Ok((
        lines
            .into_iter()
            .map(|l| l.trim_end_matches('\n').to_string())
            .collect(),
        torn,
    ))
}

/// Checks `learner.jsonl` is steps 0..n with the frame count of each; returns the last frames.
fn check_learner(path: &Path) -> anyhow::Result<u64> {
    let (lines, _) = complete_lines(path)?;
    let mut last = 0;
    for (i, line) in lines.iter().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).with_context(|| {
            format!("{}: line {} is not JSON: {line:.80}", path.display(), i + 1)
        })?;
        let step = v["step"].as_u64();
        let frames = v["frames"].as_u64();
        ensure!(
            step == Some(i as u64) && frames == Some((i as u64 + 1) * FRAMES_PER_UPDATE),
            "{}: line {} has step {step:?}, frames {frames:?}; expected step {i}, frames {} \
             (a lost or duplicated line)",
            path.display(),
            i + 1,
            (i as u64 + 1) * FRAMES_PER_UPDATE
        );
        last = frames.unwrap_or(0);
    }
    Ok(last)
}

/// Checks every complete line of `episodes.jsonl` parses and none repeats.
fn check_episodes(path: &Path) -> anyhow::Result<usize> {
    let (lines, _) = complete_lines(path)?;
    let mut seen = std::collections::HashSet::new();
    for (i, line) in lines.iter().enumerate() {
        serde_json::from_str::<impala::output::EpisodeRecord>(line).with_context(|| {
            format!(
                "{}: line {} is not an episode: {line:.80}",
                path.display(),
                i + 1
            )
        })?;
        ensure!(
            seen.insert(line.clone()),
            "{}: line {} duplicates an earlier one: {line:.80}",
            path.display(),
            i + 1
        );
    }
    Ok(lines.len())
}

fn has_temp_files(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            impala::checkpoint::CheckpointDir::is_temp_name(&e.file_name().to_string_lossy())
        })
    })
}

/// Waits until `learner.jsonl` holds more complete lines than `before` (the run made an update
/// after resuming), or the child exits, or the timeout passes.
fn wait_for_update(
    child: &mut Child,
    learner: &Path,
    before: usize,
    timeout: Duration,
) -> anyhow::Result<()> {
    let deadline = Instant::now() + timeout;
    loop {
        if complete_lines(learner)?.0.len() > before {
            return Ok(());
        }
        if let Some(status) = child.try_wait()? {
            bail!("the resumed run exited ({status}) before its first update");
        }
        ensure!(
            Instant::now() < deadline,
            "no update within {} s of the start",
            timeout.as_secs()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The frame count of the last "resuming from … at F frames" line of the log after `offset`,
/// and whether a "refusing checkpoint … NAME" warning came before it.
fn resumed_at(
    log: &Path,
    offset: u64,
    damaged: Option<&str>,
) -> anyhow::Result<(Option<u64>, bool)> {
    let f = std::fs::File::open(log)?;
    let mut r = BufReader::new(f);
    std::io::Seek::seek(&mut r, std::io::SeekFrom::Start(offset))?;
    let (mut frames, mut warned) = (None, false);
    for line in r.lines() {
        let line = line?;
        if let Some(name) = damaged {
            if line.contains("refusing checkpoint") && line.contains(name) {
                warned = true;
            }
        }
        if line.contains("no checkpoint in") && line.contains("starting fresh") {
            frames = Some(0);
        }
        // "resuming from PATH at F frames, step S" (PATH may contain anything).
        if let Some(rest) = line.split_once("resuming from ").map(|(_, r)| r) {
            frames = rest
                .rsplit_once(" frames, step")
                .and_then(|(head, _)| head.rsplit_once(" at "))
                .and_then(|(_, f)| f.parse().ok());
        }
    }
    Ok((frames, warned))
}

/// Runs `bench soak`.
pub fn run(args: Args) -> anyhow::Result<()> {
    ensure!(
        (1..=100_000).contains(&args.kills),
        "--kills {}: allowed 1 ..= 100000",
        args.kills
    );
    ensure!(
        !args.out.exists(),
        "--out {} exists; the soak starts a fresh run",
        args.out.display()
    );
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let run_dir = args.out.join("run");
    let log = args.out.join("train.log");
    let records_path = args.out.join("soak.jsonl");
    let mut records = impala::output::JsonlWriter::append(&records_path)
        .with_context(|| format!("opening {}", records_path.display()))?;
    let run = impala::output::RunDir::new(&run_dir);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(args.seed);
    let started = Instant::now();
    let timeout = Duration::from_secs(args.startup_timeout_s);
    let mut summary = SoakSummary {
        kills_tried: 0,
        kills_survived: 0,
        mid_checkpoint_write: 0,
        mid_jsonl_append: 0,
        damaged_checkpoints: 0,
        damaged_skipped_with_warning: 0,
        max_frames_lost_undamaged: 0,
        max_frames_lost_damaged: 0,
        final_frames: 0,
        final_exit_ok: false,
        seconds: 0.0,
    };
    // The record of the previous kill waits for the next run's resume to be judged.
    let mut pending: Option<KillRecord> = None;
    for kill in 1..=args.kills + 1 {
        let log_offset = std::fs::metadata(&log).map_or(0, |m| m.len());
        let lines_before = complete_lines(&run.learner())?.0.len();
        let last = kill == args.kills + 1;
        let frames = if last {
            // Finish: a budget a few updates past where the run stands.
            ((lines_before as u64) + 4) * FRAMES_PER_UPDATE
        } else {
            1_000_000_000
        };
        let mut child = spawn(&run_dir, &log, &frames.to_string())?;
        let progressed = wait_for_update(&mut child, &run.learner(), lines_before, timeout);
        // Judge the previous kill: did this run resume correctly?
        if let Some(mut rec) = pending.take() {
            let judged = (|| -> anyhow::Result<()> {
                progressed.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
                let (resumed, warned) = resumed_at(&log, log_offset, rec.damaged.as_deref())?;
                let resumed = resumed.context("the run did not log where it resumed from")?;
                rec.resumed_frames = Some(resumed);
                let lost = rec.frames_logged.saturating_sub(resumed);
                rec.frames_lost = Some(lost);
                let intervals = if rec.damaged.is_some() { 2 } else { 1 };
                ensure!(
                    lost <= intervals * FRAMES_PER_UPDATE,
                    "resumed at {resumed} frames, {lost} behind the metrics ({} allowed)",
                    intervals * FRAMES_PER_UPDATE
                );
                if let Some(name) = &rec.damaged {
                    ensure!(warned, "no warning naming the damaged checkpoint {name}");
                    summary.damaged_skipped_with_warning += 1;
                    summary.max_frames_lost_damaged = summary.max_frames_lost_damaged.max(lost);
                } else {
                    summary.max_frames_lost_undamaged = summary.max_frames_lost_undamaged.max(lost);
                }
                check_learner(&run.learner())?;
                check_episodes(&run.episodes())?;
                Ok(())
            })();
            match judged {
                Ok(()) => {
                    rec.survived = true;
                    summary.kills_survived += 1;
                }
                Err(e) => rec.problem = Some(format!("{e:#}")),
            }
            eprintln!(
                "kill {}/{}: {}",
                rec.kill,
                args.kills,
                match &rec.problem {
                    None => format!(
                        "resumed at {} frames ({} lost){}{}{}",
                        rec.resumed_frames.unwrap_or(0),
                        rec.frames_lost.unwrap_or(0),
                        if rec.mid_checkpoint_write {
                            ", killed mid-checkpoint-write"
                        } else {
                            ""
                        },
                        if rec.mid_jsonl_append {
                            ", killed mid-append"
                        } else {
                            ""
                        },
                        if rec.damaged.is_some() {
                            ", newest checkpoint damaged and skipped"
                        } else {
                            ""
                        },
                    ),
                    Some(p) => format!("FAILED: {p}"),
                }
            );
            records.write(&rec)?;
            records.flush()?;
        }
        if let Err(e) = progressed {
            let _ = child.kill();
            let _ = child.wait();
            return Err(e).context(format!("see {}", log.display()));
        }
        if last {
            let status = child.wait()?;
            summary.final_exit_ok = status.success();
            summary.final_frames = check_learner(&run.learner())?;
            check_episodes(&run.episodes())?;
            let s: impala::output::Summary = serde_json::from_str(
                &std::fs::read_to_string(run.summary()).context("reading summary.json")?,
            )?;
            ensure!(
                s.finished && s.frames == frames && summary.final_frames == frames,
                "the final run ended at {} frames (metrics {}), expected {frames}",
                s.frames,
                summary.final_frames
            );
            break;
        }
        // Kill: one in three as soon as a checkpoint temp file is seen (inside a checkpoint
        // write), one in three right as a metrics line lands (inside the append and the
        // checkpoint write that follows it), the rest at a random moment.
        let delay_ms = rng.gen_range(0..=args.max_delay_ms);
        let deadline = Instant::now() + Duration::from_millis(delay_ms);
        let aim = match kill % 3 {
            1 => Aim::CheckpointWrite,
            2 => Aim::MetricsAppend,
            _ => Aim::Random,
        };
        let learner_len = || std::fs::metadata(run.learner()).map_or(0, |m| m.len());
        let len0 = learner_len();
        while Instant::now() < deadline {
            let hit = match aim {
                Aim::CheckpointWrite => has_temp_files(&run.checkpoints()),
                Aim::MetricsAppend => learner_len() != len0,
                Aim::Random => false,
            };
            if hit {
                break;
            }
            if aim == Aim::Random {
                std::thread::sleep(deadline.saturating_duration_since(Instant::now()));
            } else {
                std::thread::yield_now();
            }
        }
        child.kill().context("SIGKILL")?;
        child.wait()?;
        summary.kills_tried += 1;
        let mut rec = KillRecord {
            kill,
            aim,
            delay_ms,
            ..KillRecord::default()
        };
        rec.mid_checkpoint_write = has_temp_files(&run.checkpoints());
        let torn_l = complete_lines(&run.learner())?.1;
        let torn_e = complete_lines(&run.episodes())?.1;
        rec.mid_jsonl_append = torn_l || torn_e;
        rec.frames_logged = complete_lines(&run.learner())?
            .0
            .last()
            .and_then(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .and_then(|v| v["frames"].as_u64())
            .unwrap_or(0);
        summary.mid_checkpoint_write += u32::from(rec.mid_checkpoint_write);
        summary.mid_jsonl_append += u32::from(rec.mid_jsonl_append);
        if args.damage_every > 0 && kill % args.damage_every == 0 {
            let list = impala::checkpoint::CheckpointDir::new(run.checkpoints(), 1).list()?;
            if list.len() >= 2 {
                let (_, newest) = list.last().unwrap();
                let bytes = std::fs::read(newest)?;
                std::fs::write(newest, &bytes[..bytes.len() / 2])?;
                let mut f = std::fs::OpenOptions::new()
                    .append(true)
                    .open(run.learner())?;
                std::io::Write::write_all(&mut f, b"{\"step\":99999,\"fra")?;
                rec.damaged = Some(
                    newest
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                );
                summary.damaged_checkpoints += 1;
            }
        }
        pending = Some(rec);
    }
    summary.seconds = started.elapsed().as_secs_f64();
    records.write(&summary)?;
    records.flush()?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    ensure!(
        summary.kills_survived == summary.kills_tried && summary.final_exit_ok,
        "{} of {} kills survived; see {}",
        summary.kills_survived,
        summary.kills_tried,
        records_path.display()
    );
    Ok(())
}
