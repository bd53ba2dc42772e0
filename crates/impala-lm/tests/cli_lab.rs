//! `impala-lm lab …` and `impala-lm bench lab` end to end: output formats, files and
//! exit codes.

use std::process::{Command, Output};

fn impala_lm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_impala-lm"))
        .args(args)
        .output()
        .expect("run impala-lm")
}

fn stdout(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8(out.stderr.clone()).unwrap()
}

const FIELDS: [&str; 11] = [
    "step",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "yaw",
    "reward",
    "targets_left",
    "level",
    "done",
];

#[test]
fn replay_prints_one_json_line_per_step() {
    let out = impala_lm(&[
        "lab",
        "replay",
        "--task",
        "smoke",
        "--seed",
        "3",
        "--actions",
        "0,0,4,4,0",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5);
    for (k, line) in lines.iter().enumerate() {
        for f in FIELDS {
            assert!(line.get(f).is_some(), "line {k} lacks {f}: {line}");
        }
        assert_eq!(line["step"], k + 1);
        assert_eq!(line["done"], false);
        assert_eq!(line["level"], 0);
        assert_eq!(line["targets_left"], 2);
    }
    // Two forward steps = 8 frames from rest (in the air at first): moving east, yaw 0.
    assert!(lines[1]["vx"].as_f64().unwrap() > 0.0);
    assert_eq!(lines[1]["yaw"], 0.0);
    // Two look-left steps: 8 frames × 2.112° ≈ 16.9°.
    let yaw = lines[3]["yaw"].as_f64().unwrap();
    assert!((yaw - 16.896).abs() < 0.02, "{yaw}");
    // The same replay twice gives the same bytes.
    let again = impala_lm(&[
        "lab",
        "replay",
        "--task",
        "smoke",
        "--seed",
        "3",
        "--actions",
        "0,0,4,4,0",
    ]);
    assert_eq!(out.stdout, again.stdout);
}

#[test]
fn replay_per_frame_prints_action_repeat_lines_per_step() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("actions.txt");
    std::fs::write(&file, "0 0\n4\n").unwrap();
    let out = impala_lm(&[
        "lab",
        "replay",
        "--task",
        "smoke",
        "--actions-file",
        file.to_str().unwrap(),
        "--per-frame",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 12);
    assert_eq!(lines[11]["frame"], 12);
    assert_eq!(lines[11]["step"], 3);
    // Every frame of the look-left step turns 2.112°.
    let (a, b) = (
        lines[9]["yaw"].as_f64().unwrap(),
        lines[10]["yaw"].as_f64().unwrap(),
    );
    assert!((b - a - 2.112).abs() < 0.01, "{a} {b}");
}

#[test]
fn replay_reaches_done_at_the_last_step_of_the_episode() {
    // smoke: 20 s = 1 200 frames = 300 steps.
    let actions = vec!["4"; 300].join(",");
    let out = impala_lm(&["lab", "replay", "--task", "smoke", "--actions", &actions]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let last: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(last["done"], true);
    assert_eq!(text.matches("\"done\":true").count(), 1);
}

#[test]
fn bad_task_is_exit_2_and_lists_the_known_tasks() {
    let out = impala_lm(&["lab", "replay", "--task", "stage9", "--actions", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("stage9") && err.contains("stage1") && err.contains("--task"),
        "{err}"
    );
}

#[test]
fn bad_action_and_missing_file_are_exit_2_with_a_hint() {
    let out = impala_lm(&["lab", "replay", "--task", "smoke", "--actions", "0,7"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("action 7") && stderr(&out).contains("0..=5"),
        "{}",
        stderr(&out)
    );
    let out = impala_lm(&[
        "lab",
        "replay",
        "--actions-file",
        "/nonexistent/actions.txt",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("/nonexistent/actions.txt"),
        "{}",
        stderr(&out)
    );
    let out = impala_lm(&[
        "lab",
        "replay",
        "--task",
        "/nonexistent/task.toml",
        "--actions",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("task.toml"), "{}", stderr(&out));
}

#[test]
fn task_files_are_accepted_and_their_errors_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mine.toml");
    std::fs::write(&file, "targets = 0\nepisode_seconds = 10\n[maze]\nheight = 7\nwidth = 7\nmax_rooms = 1\nroom_min_size = 3\nroom_max_size = 3\n").unwrap();
    let out = impala_lm(&[
        "lab",
        "replay",
        "--task",
        file.to_str().unwrap(),
        "--actions",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("targets = 0: must be in 1..=64"),
        "{}",
        stderr(&out)
    );
    std::fs::write(&file, "targets = 1\nepisode_seconds = 10\n[maze]\nheight = 7\nwidth = 7\nmax_rooms = 1\nroom_min_size = 3\nroom_max_size = 3\n").unwrap();
    let out = impala_lm(&[
        "lab",
        "replay",
        "--task",
        file.to_str().unwrap(),
        "--actions",
        "0",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn render_writes_a_view_and_a_map() {
    let dir = tempfile::tempdir().unwrap();
    let out = impala_lm(&[
        "lab",
        "render",
        "--task",
        "smoke",
        "--seed",
        "3",
        "--width",
        "64",
        "--height",
        "48",
        "--steps",
        "5",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    for name in ["smoke_view.png", "smoke_map.png"] {
        let bytes = std::fs::read(dir.path().join(name)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{name}");
        assert!(stdout(&out).contains(name));
    }
    // PNG header width/height of the view.
    let bytes = std::fs::read(dir.path().join("smoke_view.png")).unwrap();
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 64);
    assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 48);
}

#[test]
fn bench_lab_json_reports_each_thread_count() {
    let out = impala_lm(&[
        "bench",
        "lab",
        "--task",
        "smoke",
        "--seconds",
        "0.2",
        "--threads",
        "1,2",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let report: serde_json::Value = serde_json::from_str(stdout(&out).trim()).unwrap();
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for (run, threads) in runs.iter().zip([1, 2]) {
        assert_eq!(run["threads"], threads);
        let rendered = run["rendered_frames_per_s"].as_f64().unwrap();
        let env = run["env_frames_per_s"].as_f64().unwrap();
        assert!(
            rendered > 0.0 && (env / rendered - 4.0).abs() < 1e-9,
            "{run}"
        );
        assert_eq!(run["wall_violations"], 0);
    }
    assert_eq!(report["physics_only"]["wall_violations"], 0);
}
