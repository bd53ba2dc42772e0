//! `impala-lm play` end to end in a real headless browser: the server starts on a free
//! port, Debian's chromium (driven by playwright-core, crates/play/browser-test) loads
//! the page, plays with the keyboard, and the finished episode must be one line of the
//! results file. Needs `tools/setup.sh` (chromium + `npm ci`); fails, never skips,
//! without them.
//!
//! `PLAY_SCREENSHOT=docs/images/play_screenshot.png PLAY_WATCH_SCREENSHOT=docs/images/play_watch.png
//! cargo test -p impala-lm --test cli_play` also keeps the screenshots.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;

const CHROMIUM: &str = "/usr/bin/chromium";

/// A corridor with the four apple cells straight ahead of the spawn (which faces east):
/// holding W finds apples, so the score must change within seconds.
const CORRIDOR: &str = r#"
name = "corridor"
targets = 4
episode_seconds = 10
layout = """
***********
*         *
*P A A A A*
*         *
***********"""

[maze]
height = 11
width = 11
max_rooms = 1
room_min_size = 3
room_max_size = 5
"#;

/// Kills the server when the test ends, however it ends.
struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn browser_test_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../play/browser-test")
}

fn require_tools(dir: &Path) {
    assert!(
        Path::new(CHROMIUM).exists(),
        "{CHROMIUM} is missing: run tools/setup.sh (it installs Debian's chromium)"
    );
    assert!(
        dir.join("node_modules/playwright-core").exists(),
        "{}/node_modules is missing: run tools/setup.sh (it runs npm ci there)",
        dir.display()
    );
    let node = Command::new("node").arg("--version").output();
    assert!(
        node.is_ok_and(|o| o.status.success()),
        "node is missing: run tools/setup.sh"
    );
}

/// Waits for `child` at most `limit`, killing it after that.
fn wait_with_limit(mut child: Child, limit: Duration) -> (bool, String, String) {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let (mut out, mut err) = (String::new(), String::new());
            child
                .stdout
                .take()
                .unwrap()
                .read_to_string(&mut out)
                .unwrap();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.success(), out, err);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the browser test ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Starts `impala-lm play --port 0 ARGS` and returns it with the URL it printed.
fn start_server(args: &[&std::ffi::OsStr]) -> (Server, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_impala-lm"))
        .args(["play", "--port", "0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let server = Server(child);
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://127.0.0.1:"))
        .unwrap_or_else(|| panic!("no URL in the server's first line {line:?}"))
        .to_string();
    (server, url)
}

/// Runs the browser test in `mode` against `url`; returns its JSON report.
fn browser(mode: &str, url: &str, screenshot: &Path) -> serde_json::Value {
    let dir = browser_test_dir();
    require_tools(&dir);
    let node = Command::new("node")
        .current_dir(&dir)
        .args(["play.test.mjs", mode, url])
        .arg(screenshot)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (ok, out, err) = wait_with_limit(node, Duration::from_secs(180));
    assert!(ok, "the browser test ({mode}) failed:\n{out}\n{err}");
    let report: serde_json::Value = serde_json::from_str(out.lines().last().unwrap_or("")).unwrap();
    println!("browser test ({mode}): {report}");
    let png = std::fs::read(screenshot).unwrap();
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000,
        "a real screenshot"
    );
    report
}

fn screenshot_path(var: &str, tmp: &Path) -> PathBuf {
    std::env::var_os(var)
        .map(PathBuf::from)
        .unwrap_or_else(|| tmp.join(format!("{var}.png")))
}

#[test]
fn a_person_plays_in_the_browser_and_the_episode_is_recorded() {
    require_tools(&browser_test_dir());
    let tmp = tempfile::tempdir().unwrap();
    let task = tmp.path().join("corridor.toml");
    std::fs::write(&task, CORRIDOR).unwrap();
    let results = tmp.path().join("human/corridor.jsonl");
    let (_server, url) = start_server(&[
        "--seed".as_ref(),
        "7".as_ref(),
        "--task".as_ref(),
        task.as_os_str(),
        "--results".as_ref(),
        results.as_os_str(),
    ]);
    let report = browser(
        "play",
        &url,
        &screenshot_path("PLAY_SCREENSHOT", tmp.path()),
    );
    assert_eq!(report["view"], serde_json::json!([480, 360]));
    assert!(report["server_fps"].as_f64().unwrap() > 0.0);
    assert!(report["page_fps"].as_f64().unwrap() > 0.0);

    // Exactly the one finished episode (the second socket's episode was abandoned).
    let text = std::fs::read_to_string(&results).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "{text}");
    let episode: report::HumanEpisode = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(
        (episode.task.as_str(), episode.seed, episode.frames),
        ("corridor", 7, 600)
    );
    assert_eq!(episode.ret, report["episode"]["return"].as_f64().unwrap());
    assert!(episode.ret >= 1.0, "walking the corridor finds apples");
    assert_eq!(episode.trajectory.len(), 600);
    assert_eq!(
        episode.targets.iter().filter(|t| t.found).count() as f64,
        episode.ret
    );
    assert!(
        episode.maze.starts_with("***********\n*         *\n*P"),
        "{}",
        episode.maze
    );
}

#[test]
fn a_checkpoint_plays_in_the_browser_beside_its_predictions() {
    require_tools(&browser_test_dir());
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let mut tiny = common::TINY_TRAIN.to_vec();
    tiny.extend(["--aux", "pose,map,consistency,reward", "--frames", "32"]);
    let o = common::bin()
        .arg("train")
        .args(&tiny)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "tiny training failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let results = tmp.path().join("human.jsonl");
    let (_server, url) = start_server(&[
        "--task".as_ref(),
        "smoke".as_ref(),
        "--checkpoint".as_ref(),
        run.as_os_str(),
        "--results".as_ref(),
        results.as_os_str(),
    ]);
    let report = browser(
        "watch",
        &url,
        &screenshot_path("PLAY_WATCH_SCREENSHOT", tmp.path()),
    );
    assert!(report["page_fps"].as_f64().unwrap() > 10.0);
    assert!(!results.exists(), "watching records no human episode");
}

#[test]
fn a_bad_checkpoint_stops_the_server_at_start_up() {
    let tmp = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_impala-lm"))
        .args(["play", "--port", "0", "--checkpoint"])
        .arg(tmp.path().join("no-such-run"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no-such-run") && err.contains("--checkpoint"),
        "{err}"
    );
}
