//! CLI tests of `impala-lm train` and `impala-lm curriculum` at tiny sizes (smoke task, tiny
//! network); none depends on machine speed.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{bin, TINY_TRAIN as TINY};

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

#[test]
fn invalid_values_are_rejected_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let cases: [(&[&str], &[&str]); 4] = [
        (
            &["--set", "hyper.discount=1.5"],
            &["hyper.discount", "0 <= x <= 1"],
        ),
        (&["--set", "actors=0"], &["actors", "1 ..= 1024"]),
        (&["--weights", "sometimes"], &["weights", "sometimes"]),
        (
            &["--set", "hyper.lr=3"],
            &["unknown config field", "hyper.learning_rate"],
        ),
    ];
    for (flags, needles) in cases {
        let o = bin()
            .arg("train")
            .args(TINY)
            .arg("--out")
            .arg(&out)
            .args(flags)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{flags:?}: `{n}` missing in: {err}");
        }
        assert!(
            !out.exists(),
            "{flags:?}: nothing may be created for an invalid config"
        );
    }
}

#[test]
fn an_unknown_task_names_the_known_ones() {
    let dir = tempfile::tempdir().unwrap();
    let o = bin()
        .args(["train", "--task", "stage9", "--no-progress", "--out"])
        .arg(dir.path().join("r"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("stage9") && err.contains("stage1"), "{err}");
}

#[test]
fn train_then_resume_continues_the_frame_count() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = bin()
        .arg("train")
        .args(TINY)
        .args(["--frames", "64", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(checkpoints(&out), vec!["ckpt-0000000000064.safetensors"]);
    // Resume with only --out and a larger budget: config.toml of the run is the base.
    let o = bin()
        .args([
            "train",
            "--resume",
            "--no-progress",
            "--frames",
            "96",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["frames"], 96);
    assert_eq!(summary["steps"], 3);
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(
        config.contains("task = \"smoke\"") && config.contains("total_frames = 96"),
        "{config}"
    );
}

#[test]
fn sigint_writes_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut child = bin()
        .arg("train")
        .args(TINY)
        .args(["--frames", "1e9", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run has done at least one update (generous: no speed assumption).
    let learner = out.join("metrics").join("learner.jsonl");
    let deadline = Instant::now() + Duration::from_secs(300);
    while std::fs::read_to_string(&learner).map_or(true, |s| s.lines().count() < 1) {
        assert!(Instant::now() < deadline, "no learner step within 300 s");
        assert!(child.try_wait().unwrap().is_none(), "training exited early");
        std::thread::sleep(Duration::from_millis(100));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("interrupted") && err.contains("--resume"),
        "{err}"
    );
    let ckpts = checkpoints(&out);
    assert_eq!(ckpts.len(), 1, "{ckpts:?}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let frames = summary["frames"].as_u64().unwrap();
    assert!(frames >= 32 && frames.is_multiple_of(32), "{summary}");
    assert_eq!(ckpts[0], format!("ckpt-{frames:013}.safetensors"));
    assert_eq!(summary["finished"], false);
}

#[test]
fn curriculum_runs_four_stages_each_from_the_previous_network() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cur");
    // Scale so that every stage gets exactly one update of 32 frames (the minimum).
    let mut flags: Vec<&str> = TINY
        .iter()
        .copied()
        .filter(|f| *f != "--task" && *f != "smoke")
        .collect();
    flags.extend(["--frames-scale", "1e-9"]);
    let curriculum = || {
        bin()
            .arg("curriculum")
            .args(&flags)
            .arg("--out")
            .arg(&root)
            .output()
            .unwrap()
    };
    let o = curriculum();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    for k in 1..=4 {
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(root.join(format!("stage{k}/summary.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(s["frames"], 32, "stage {k}");
        let cfg = std::fs::read_to_string(root.join(format!("stage{k}/config.toml"))).unwrap();
        assert!(cfg.contains(&format!("task = \"stage{k}\"")), "{cfg}");
    }
    assert!(err.contains("starting from the network of"), "{err}");
    let exp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("experiment.json")).unwrap())
            .unwrap();
    assert_eq!(exp["runs"].as_array().unwrap().len(), 4);
    // Again: every stage is already finished.
    let o = curriculum();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches(": already finished").count(), 4, "{err}");
}

/// The process's environment as libgomp sees it (Linux `/proc/<pid>/environ`).
fn environ(pid: u32) -> String {
    std::fs::read(format!("/proc/{pid}/environ"))
        .map(|b| String::from_utf8_lossy(&b).replace('\0', "\n"))
        .unwrap_or_default()
}

#[test]
fn openmp_waits_passively_unless_the_user_chose_a_policy() {
    let dir = tempfile::tempdir().unwrap();
    for (preset, want) in [
        (None, "OMP_WAIT_POLICY=PASSIVE"),
        (Some("ACTIVE"), "OMP_WAIT_POLICY=ACTIVE"),
    ] {
        let out = dir.path().join(format!("run-{}", preset.unwrap_or("none")));
        let mut cmd = bin();
        cmd.args(["train", "--frames", "2e5", "--out"])
            .arg(&out)
            .args(TINY)
            .env_remove("OMP_WAIT_POLICY")
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        if let Some(p) = preset {
            cmd.env("OMP_WAIT_POLICY", p);
        }
        let mut child = cmd.spawn().unwrap();
        // The re-exec happens before any work; poll until the new image's environment shows.
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut seen = String::new();
        while Instant::now() < deadline {
            seen = environ(child.id());
            if seen.lines().any(|l| l.starts_with("OMP_WAIT_POLICY=")) {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = child.kill();
        let _ = child.wait();
        assert!(seen.lines().any(|l| l == want), "{preset:?}: {seen}");
    }
}
