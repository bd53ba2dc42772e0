//! The promises of docs/RELIABILITY.md, tried the way users break them, with the real binary:
//! `timeout` (double signal delivery), SIGKILL then `--resume`, a damaged newest checkpoint,
//! a size-limited disk, NaN losses, and a cross-origin page opening the play socket. Tiny
//! runs; every wait is for an event (a metrics line, a log line), never a fixed speed.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{bin, TINY_TRAIN as TINY};

/// A checkpoint after every update (time-based interval of 0.06 ms).
const EVERY_UPDATE: &[&str] = &["--checkpoint-minutes", "0.000001"];

/// Kills the child when the test ends, however it ends.
struct Guard(Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn checkpoints(out: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(out.join("checkpoints"))
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

fn ckpt_name(frames: u64) -> String {
    format!("ckpt-{frames:013}.safetensors")
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn learner_lines(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("metrics/learner.jsonl"))
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("torn line {l:?}: {e}")))
        .collect()
}

/// Learner lines are steps 0..n, 32 frames each: nothing torn, lost or duplicated.
fn assert_contiguous(out: &Path) -> usize {
    let lines = learner_lines(out);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["step"], i as u64, "line {i}: {l}");
        assert_eq!(l["frames"], 32 * (i as u64 + 1), "line {i}: {l}");
    }
    lines.len()
}

/// Waits until the run in `out` has logged `n` updates (generous limit: no speed assumption).
fn wait_for_updates(child: &mut Child, out: &Path, n: usize) {
    let learner = out.join("metrics/learner.jsonl");
    let deadline = Instant::now() + Duration::from_secs(300);
    while std::fs::read_to_string(&learner).map_or(true, |s| s.lines().count() < n) {
        assert!(Instant::now() < deadline, "no {n} updates within 300 s");
        assert!(child.try_wait().unwrap().is_none(), "training exited early");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn endless_train(out: &Path, group: bool) -> Child {
    let mut cmd = bin();
    cmd.arg("train")
        .args(TINY)
        .args(EVERY_UPDATE)
        .args(["--frames", "1e9", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if group {
        // Its own process group, as under `timeout`, Slurm or a process manager.
        cmd.process_group(0);
    }
    cmd.spawn().unwrap()
}

fn kill(sig: &str, target: &str) {
    let status = Command::new("kill")
        .args([sig, "--", target])
        .status()
        .unwrap();
    assert!(status.success(), "kill {sig} {target}");
}

fn assert_clean_stop(o: &Output, out: &Path) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("interrupted") && err.contains("--resume"),
        "{err}"
    );
    assert!(
        !err.contains('\u{1b}'),
        "ANSI escape in a piped log: {err:?}"
    );
    let s = summary(out);
    let frames = s["frames"].as_u64().unwrap();
    assert_eq!(s["finished"], false);
    assert_eq!(
        checkpoints(out).last(),
        Some(&ckpt_name(frames)),
        "the final checkpoint is at the summary's frames"
    );
}

/// `train --resume --frames FRAMES --out OUT`: its output and its stderr as text.
fn resume(out: &Path, frames: &str) -> (Output, String) {
    let o = bin()
        .args([
            "train",
            "--resume",
            "--no-progress",
            "--frames",
            frames,
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    (o, err)
}

#[test]
fn timeout_sigint_with_double_delivery_writes_the_final_checkpoint_and_exits_0() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // The real `timeout`, its alarm fired by hand once the run is training: GNU timeout
    // handles SIGALRM as its time running out, sends SIGINT to the command and then to the
    // whole process group — two copies microseconds apart.
    let mut cmd = Command::new("timeout");
    cmd.args(["--preserve-status", "-s", "INT", "1h"])
        .arg(env!("CARGO_BIN_EXE_impala-lm"))
        .arg("train")
        .args(TINY)
        .args(EVERY_UPDATE)
        .args(["--frames", "1e9", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().unwrap();
    wait_for_updates(&mut child, &out, 1);
    kill("-ALRM", &child.id().to_string());
    let o = child.wait_with_output().unwrap();
    assert_clean_stop(&o, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("stopping cleanly").count(), 1, "{err}");
}

#[test]
fn sigint_to_the_process_and_its_group_is_one_request() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut child = endless_train(&out, true);
    wait_for_updates(&mut child, &out, 1);
    let pid = child.id().to_string();
    // `kill -INT PID; kill -INT -PGID`, back to back.
    kill("-INT", &pid);
    kill("-INT", &format!("-{pid}"));
    let o = child.wait_with_output().unwrap();
    assert_clean_stop(&o, &out);
}

#[test]
fn sigkill_then_resume_continues_from_the_newest_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut child = endless_train(&out, false);
    wait_for_updates(&mut child, &out, 3);
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let logged = learner_lines(&out)
        .iter()
        .filter_map(|l| l["frames"].as_u64())
        .max()
        .unwrap();
    let newest: u64 = checkpoints(&out)
        .iter()
        .filter_map(|n| {
            n.strip_prefix("ckpt-")?
                .strip_suffix(".safetensors")?
                .parse()
                .ok()
        })
        .max()
        .unwrap();
    assert!(
        logged - newest <= 32,
        "at most one interval behind: {logged} vs {newest}"
    );
    let budget = logged + 64;
    let o = bin()
        .args(["train", "--resume", "--no-progress", "--frames"])
        .arg(budget.to_string())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!("{} at {newest} frames", ckpt_name(newest))),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(
        (s["frames"].as_u64(), s["finished"].as_bool()),
        (Some(budget), Some(true))
    );
    assert_eq!(assert_contiguous(&out) as u64, budget / 32);
}

/// A finished 64-frame run with checkpoints at 32 and 64, the newest then damaged.
fn run_with_damaged_newest(out: &Path) -> PathBuf {
    let o = bin()
        .arg("train")
        .args(TINY)
        .args(EVERY_UPDATE)
        .args(["--frames", "64", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(checkpoints(out), vec![ckpt_name(32), ckpt_name(64)]);
    let newest = out.join("checkpoints").join(ckpt_name(64));
    let mut bytes = std::fs::read(&newest).unwrap();
    let n = bytes.len();
    for b in &mut bytes[n / 2..n / 2 + 16] {
        *b ^= 0x5a; // tensor data: only the checksum notices
    }
    std::fs::write(&newest, &bytes).unwrap();
    newest
}

#[test]
fn a_damaged_newest_checkpoint_is_skipped_by_train_resume() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    run_with_damaged_newest(&out);
    let (o, err) = resume(&out, "96");
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("refusing checkpoint")
            && err.contains(&ckpt_name(64))
            && err.contains("checksum"),
        "a warning naming the damaged file: {err}"
    );
    assert!(
        err.contains(&format!("{} at 32 frames", ckpt_name(32))),
        "{err}"
    );
    assert_eq!(summary(&out)["frames"], 96);
    assert_eq!(assert_contiguous(&out), 3);
}

/// `eval --task smoke --runs 1 --episodes 1 --checkpoint CHECKPOINT`, not yet run.
fn eval_one_episode(checkpoint: &Path) -> Command {
    let mut c = bin();
    c.args(["eval", "--task", "smoke", "--runs", "1", "--episodes", "1"])
        .arg("--checkpoint")
        .arg(checkpoint);
    c
}

#[test]
fn a_damaged_newest_checkpoint_is_skipped_by_eval_of_the_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    run_with_damaged_newest(&out);
    let file = dir.path().join("eval.json");
    let o = eval_one_episode(&out)
        .arg("--out")
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("skipping checkpoint") && err.contains(&ckpt_name(64)),
        "a warning naming the damaged file: {err}"
    );
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert!(
        eval["checkpoint"]
            .as_str()
            .unwrap()
            .ends_with(&ckpt_name(32)),
        "{eval}"
    );
    // A damaged file named directly is refused, with its name.
    let o = eval_one_episode(&out.join("checkpoints").join(ckpt_name(64)))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&ckpt_name(64)) && err.contains("corrupt"),
        "{err}"
    );
}

/// A 64-frame run in `out`; returns its checkpoint's bytes (large enough that each limit
/// below refuses the next checkpoint).
fn run_to_64_frames(out: &Path) -> Vec<u8> {
    let o = bin()
        .arg("train")
        .args(TINY)
        .args(["--frames", "64", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = std::fs::read(out.join("checkpoints").join(ckpt_name(64))).unwrap();
    assert!(
        before.len() > 256 * 1024,
        "the limits below must refuse a checkpoint"
    );
    before
}

/// `train --resume` to 128 frames from a bash `setup` that sets a limit first, the binary
/// started through `launcher` (empty, or e.g. `setpriv …`).
fn resume_under(setup: &str, launcher: &str, out: &Path) -> Output {
    let script = format!(
        "{setup}; exec {launcher} \"$0\" train --resume --no-progress {} --frames 128 --out \"$1\"",
        EVERY_UPDATE.join(" ")
    );
    Command::new("bash")
        .args(["-c", &script, env!("CARGO_BIN_EXE_impala-lm")])
        .arg(out)
        .output()
        .unwrap()
}

/// The promise of a refused checkpoint write (RELIABILITY.md "Full disk"): exit 2, one error
/// naming the file and `cause`, nothing half-written under a final name, no temp file, the
/// previous checkpoint byte-identical, and a summary of the frames reached.
fn assert_refused_checkpoint_write(o: &Output, out: &Path, before: &[u8], cause: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("ckpt-0000000000096") && err.contains(cause),
        "the error names the file and the cause ({cause}): {err}"
    );
    assert_eq!(err.matches(cause).count(), 1, "said once: {err}");
    assert!(
        !err.contains("Os {"),
        "the OS error as text, not Debug: {err}"
    );
    assert_eq!(checkpoints(out), vec![ckpt_name(64)]);
    assert_eq!(
        std::fs::read(out.join("checkpoints").join(ckpt_name(64))).unwrap(),
        before
    );
    let s = summary(out);
    assert_eq!(
        (s["frames"].as_u64(), s["finished"].as_bool()),
        (Some(96), Some(false))
    );
}

#[test]
fn a_full_disk_names_the_file_keeps_the_previous_checkpoint_and_stops_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let before = run_to_64_frames(&out);
    // RLIMIT_FSIZE of 256 KiB: metrics and config fit, a checkpoint (≈ 0.5 MB) does not.
    // SIGXFSZ ignored, so the write fails with EFBIG, as ENOSPC would on a full disk.
    let o = resume_under("trap '' XFSZ; ulimit -f 256", "", &out);
    assert_refused_checkpoint_write(&o, &out, &before, "File too large");
    // With space again, the run resumes from the intact checkpoint.
    let (o, err) = resume(&out, "128");
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!("{} at 64 frames", ckpt_name(64))),
        "{err}"
    );
    assert_eq!(assert_contiguous(&out), 4);
}

/// Unmounts the tmpfs when the test ends, however it ends.
struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Bytes of the files under `dir`, each rounded up to whole 4 KiB pages (tmpfs's unit).
fn paged_size(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let m = e.metadata().unwrap();
            if m.is_dir() {
                paged_size(&e.path())
            } else {
                m.len().div_ceil(4096) * 4096
            }
        })
        .sum()
}

#[test]
fn a_real_full_tmpfs_gives_enospc_with_the_same_promise() {
    let disk = tempfile::tempdir().unwrap();
    let before = run_to_64_frames(&disk.path().join("run"));
    let mnt = tempfile::tempdir().unwrap();
    // The run plus 256 KiB: a metrics line fits, the next checkpoint (≈ 0.5 MB) does not.
    let size = paged_size(disk.path()) + 256 * 1024;
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
        .arg(mnt.path())
        .output()
        .unwrap();
    if !mounted.status.success() {
        // Mounting needs CAP_SYS_ADMIN; the RLIMIT_FSIZE test above covers the logic there.
        eprintln!(
            "SKIPPED (cannot mount a tmpfs here): {}",
            String::from_utf8_lossy(&mounted.stderr)
        );
        return;
    }
    let _mount = Mount(mnt.path().to_path_buf());
    let copied = Command::new("cp")
        .arg("-a")
        .arg(disk.path().join("run"))
        .arg(mnt.path())
        .status()
        .unwrap();
    assert!(copied.success());
    let out = mnt.path().join("run");
    let o = resume_under("true", "", &out);
    assert_refused_checkpoint_write(&o, &out, &before, "No space left on device");
}

#[test]
fn a_read_only_checkpoint_directory_gives_eacces_with_the_same_promise() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let before = run_to_64_frames(&out);
    // The run directory stays writable, its checkpoints directory is read-only. Root ignores
    // permission bits through CAP_DAC_OVERRIDE, so as root the resume runs without it (and
    // without CAP_DAC_READ_SEARCH): still root, owner of every file, but bound by the modes.
    let ckpts = out.join("checkpoints");
    std::fs::set_permissions(&ckpts, std::fs::Permissions::from_mode(0o555)).unwrap();
    let launcher = if unsafe { libc::geteuid() } == 0 {
        "setpriv --bounding-set=-dac_override,-dac_read_search"
    } else {
        ""
    };
    let o = resume_under("true", launcher, &out);
    std::fs::set_permissions(&ckpts, std::fs::Permissions::from_mode(0o755)).unwrap();
    assert_refused_checkpoint_write(&o, &out, &before, "Permission denied");
}

/// A run whose updates turn non-finite from update 2 on (`fault`: the hidden flag that does
/// it): each is skipped and counted, the third in a row stops the run with exit 2 and the
/// newest checkpoint is the last good one, from which `--resume` continues.
fn non_finite_updates_stop_the_run(fault: &str, what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = bin()
        .arg("train")
        .args(TINY)
        .args(EVERY_UPDATE)
        .args([fault, "2", "--set", "max_bad_updates=3"])
        .args(["--frames", "1e9", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(
        err.matches(&format!("skipped update 2: non-finite {what}"))
            .count(),
        3,
        "{err}"
    );
    assert!(
        err.contains("3 consecutive updates had a NaN/inf")
            && err.contains("last good checkpoint is kept"),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(
        (
            s["steps"].as_u64(),
            s["frames"].as_u64(),
            s["skipped_updates"].as_u64()
        ),
        (Some(2), Some(64), Some(3))
    );
    assert_eq!(checkpoints(&out).last(), Some(&ckpt_name(64)));
    impala::checkpoint::CheckpointDir::load(&out.join("checkpoints").join(ckpt_name(64)))
        .expect("the last good checkpoint loads");
    // And it resumes (without the fault) from there: the state before the bad updates.
    let (o, err) = resume(&out, "96");
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!("{} at 64 frames, step 2", ckpt_name(64))),
        "{err}"
    );
    assert_eq!(summary(&out)["skipped_updates"], 0);
    assert_eq!(assert_contiguous(&out), 3);
}

#[test]
fn nan_losses_are_skipped_counted_and_stop_the_run_keeping_the_last_good_checkpoint() {
    non_finite_updates_stop_the_run("--fault-nan-after", "total loss");
}

#[test]
fn nan_gradients_of_finite_losses_are_skipped_and_stop_the_run_the_same_way() {
    non_finite_updates_stop_the_run("--fault-nan-grad-after", "gradient norm");
}

#[test]
fn the_soak_survives_kills_and_a_damaged_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("soak");
    let o = bin()
        .args([
            "bench",
            "soak",
            "--kills",
            "4",
            "--damage-every",
            "2",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (s["kills_tried"].as_u64(), s["kills_survived"].as_u64()),
        (Some(4), Some(4))
    );
    assert_eq!(s["damaged_skipped_with_warning"], 2, "{s}");
    assert!(
        s["max_frames_lost_undamaged"].as_u64().unwrap() <= 32,
        "{s}"
    );
}

// ---- the play server ----

/// `impala-lm play` on a free port; returns the server and its address.
fn play_server(
    dir: &Path,
    extra: &[&str],
) -> (Guard, String, BufReader<std::process::ChildStderr>) {
    let mut child = bin()
        .args([
            "play", "--task", "smoke", "--port", "0", "--seed", "1", "--view", "96x72",
        ])
        .args(extra)
        .arg("--results")
        .arg(dir.join("human.jsonl"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("http://")
        .nth(1)
        .and_then(|s| s.split('/').next())
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_string();
    let stderr = BufReader::new(child.stderr.take().unwrap());
    (Guard(child), addr, stderr)
}

/// Sends a WebSocket handshake with `origin` and returns the stream and the status line.
fn handshake(addr: &str, host: &str, origin: Option<&str>) -> (TcpStream, String) {
    let mut tcp = TcpStream::connect(addr).unwrap();
    tcp.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let origin = origin.map_or(String::new(), |o| format!("Origin: {o}\r\n"));
    write!(
        tcp,
        "GET /ws HTTP/1.1\r\nHost: {host}\r\n{origin}Upgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
    )
    .unwrap();
    // Read the response head byte by byte (frames may follow it).
    let mut head = Vec::new();
    let mut byte = [0u8];
    while !head.ends_with(b"\r\n\r\n") {
        if tcp.read(&mut byte).unwrap() == 0 {
            break;
        }
        head.push(byte[0]);
    }
    let head = String::from_utf8_lossy(&head).into_owned();
    (tcp, head)
}

/// The payload of the next text frame (server frames are unmasked).
fn next_text(tcp: &mut TcpStream) -> String {
    loop {
        let mut h = [0u8; 2];
        tcp.read_exact(&mut h).unwrap();
        let len = match h[1] & 0x7f {
            126 => {
                let mut l = [0u8; 2];
                tcp.read_exact(&mut l).unwrap();
                u16::from_be_bytes(l) as usize
            }
            127 => {
                let mut l = [0u8; 8];
                tcp.read_exact(&mut l).unwrap();
                u64::from_be_bytes(l) as usize
            }
            n => n as usize,
        };
        let mut payload = vec![0u8; len];
        tcp.read_exact(&mut payload).unwrap();
        if h[0] & 0x0f == 1 {
            return String::from_utf8(payload).unwrap();
        }
    }
}

#[test]
fn a_cross_origin_websocket_is_refused_and_the_page_own_origin_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let (_server, addr, _err) = play_server(dir.path(), &[]);
    let port = addr.rsplit(':').next().unwrap();
    // Another web site the user visits.
    let (_, head) = handshake(&addr, &addr, Some("http://evil.example"));
    assert!(head.starts_with("HTTP/1.1 403"), "{head}");
    // DNS rebinding: the page's origin and Host agree, but the name is not loopback.
    let rebound = format!("evil.example:{port}");
    let (_, head) = handshake(&addr, &rebound, Some(&format!("http://{rebound}")));
    assert!(head.starts_with("HTTP/1.1 403"), "{head}");
    // The page itself (and `localhost`, its other name).
    let (mut ws, head) = handshake(&addr, &addr, Some(&format!("http://{addr}")));
    assert!(head.starts_with("HTTP/1.1 101"), "{head}");
    assert!(next_text(&mut ws).contains("\"hello\""));
    let local = format!("localhost:{port}");
    let (_, head) = handshake(&addr, &local, Some(&format!("http://{local}")));
    assert!(head.starts_with("HTTP/1.1 101"), "{head}");
}

#[test]
fn sessions_beyond_the_cap_are_refused_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let (_server, addr, _err) = play_server(dir.path(), &["--max-sessions", "1"]);
    let own = format!("http://{addr}");
    let (mut first, head) = handshake(&addr, &addr, Some(&own));
    assert!(head.starts_with("HTTP/1.1 101"), "{head}");
    assert!(next_text(&mut first).contains("\"hello\""));
    let (mut second, head) = handshake(&addr, &addr, Some(&own));
    assert!(head.starts_with("HTTP/1.1 101"), "{head}");
    let refusal = next_text(&mut second);
    assert!(
        refusal.contains("\"error\"") && refusal.contains("1 game sessions are already open"),
        "{refusal}"
    );
    // Closing the first frees the slot.
    drop(first);
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let (mut again, _) = handshake(&addr, &addr, Some(&own));
        if next_text(&mut again).contains("\"hello\"") {
            break;
        }
        assert!(Instant::now() < deadline, "the slot was never freed");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn play_binds_loopback_by_default_and_warns_loudly_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let (_server, addr, _) = play_server(dir.path(), &[]);
    assert!(addr.starts_with("127.0.0.1:"), "{addr}");
    let (_server, addr, mut err) = play_server(dir.path(), &["--host", "0.0.0.0"]);
    assert!(addr.starts_with("0.0.0.0:"), "{addr}");
    let mut text = String::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    while !text.contains("WARNING") {
        assert!(Instant::now() < deadline, "no warning: {text}");
        let mut line = String::new();
        if err.read_line(&mut line).unwrap() == 0 {
            break;
        }
        text.push_str(&line);
    }
    assert!(
        text.contains("WARNING: --host 0.0.0.0") && text.contains("no authentication"),
        "{text}"
    );
}

#[test]
fn play_stops_cleanly_on_sigint_with_a_page_open_and_ignores_the_group_copy() {
    let dir = tempfile::tempdir().unwrap();
    let (mut server, addr, _err) = play_server(dir.path(), &[]);
    let (mut ws, _) = handshake(&addr, &addr, Some(&format!("http://{addr}")));
    assert!(next_text(&mut ws).contains("\"hello\""));
    let pid = server.0.id().to_string();
    kill("-INT", &pid);
    kill("-INT", &pid);
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = server.0.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "play did not stop");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(0));
}

/// Sends one masked client text frame (mask key 0, so the payload goes as is).
fn send_text(tcp: &mut TcpStream, payload: &[u8]) {
    let mut frame = vec![0x81u8];
    match payload.len() {
        n if n < 126 => frame.push(0x80 | n as u8),
        n if n <= 0xffff => {
            frame.push(0x80 | 126);
            frame.extend_from_slice(&(n as u16).to_be_bytes());
        }
        n => {
            frame.push(0x80 | 127);
            frame.extend_from_slice(&(n as u64).to_be_bytes());
        }
    }
    frame.extend_from_slice(&[0, 0, 0, 0]);
    frame.extend_from_slice(payload);
    let _ = tcp.write_all(&frame);
}

#[test]
fn oversized_messages_are_answered_or_cut_off_and_the_server_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let (_server, addr, _err) = play_server(dir.path(), &[]);
    let own = format!("http://{addr}");
    let (mut ws, _) = handshake(&addr, &addr, Some(&own));
    assert!(next_text(&mut ws).contains("\"hello\""));
    // Over the 1 KiB message limit but inside the frame limit: an error naming the limit.
    let pad = "x".repeat(2000);
    send_text(
        &mut ws,
        format!(r#"{{"type":"start","pad":"{pad}"}}"#).as_bytes(),
    );
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let t = next_text(&mut ws);
        if t.contains("\"error\"") {
            assert!(t.contains("longer than the 1024 allowed"), "{t}");
            break;
        }
        assert!(Instant::now() < deadline);
    }
    // A 1 MiB frame: the connection is closed, nothing is read into memory past the limit.
    send_text(&mut ws, &vec![b'x'; 1 << 20]);
    let mut buf = [0u8; 4096];
    let closed = loop {
        match ws.read(&mut buf) {
            Ok(0) => break true, // the server closed the connection
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => break true,
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => break true,
            Err(_) => break false, // the read timed out: still open
            Ok(_) => {}            // frames sent before the close
        }
        if Instant::now() > deadline {
            break false;
        }
    };
    assert!(closed, "the connection stayed open");
    // The server itself goes on.
    let (mut again, head) = handshake(&addr, &addr, Some(&own));
    assert!(head.starts_with("HTTP/1.1 101"), "{head}");
    assert!(next_text(&mut again).contains("\"hello\""));
}
