//! CLI tests of `impala-lm eval` and `impala-lm experiment` at tiny sizes (smoke task, tiny
//! network, a few episodes).

use std::path::Path;
use std::process::Output;

use report::schema::{EvalFile, ExperimentFile};

mod common;
use common::{bin, TINY_SET as TINY};

fn read_eval(path: &Path) -> EvalFile {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `impala-lm experiment NAME` with one seed of 64 frames per run into `root`.
fn experiment(name: &str, root: &Path, extra: &[&str]) -> Output {
    bin()
        .args([
            "experiment",
            name,
            "--seeds",
            "1",
            "--frames",
            "64",
            "--out",
        ])
        .arg(root)
        .args(TINY)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn frontier_eval_writes_the_file_and_prints_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("e.json");
    let o = bin()
        .args([
            "eval",
            "--task",
            "smoke",
            "--agent",
            "frontier",
            "--runs",
            "2",
            "--episodes",
            "1",
            "--seed",
            "4",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("frontier on smoke (seed 4, sampled)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("over 2 runs of 1 episodes: mean"),
        "{stdout}"
    );
    let file = read_eval(&out);
    assert_eq!(
        (file.task.as_str(), file.agent.as_str(), file.seed),
        ("smoke", "frontier", 4)
    );
    assert_eq!(file.runs.len(), 2);
    assert_eq!(file.runs[1].mean_return, file.runs[1].episodes[0].ret);
}

#[test]
fn bad_eval_flags_are_explained() {
    let cases: [(&[&str], &str); 4] = [
        (
            &["--task", "smoke"],
            "--agent checkpoint needs --checkpoint PATH",
        ),
        (
            &["--task", "smoke", "--agent", "random", "--runs", "0"],
            "--runs = 0: must be at least 1",
        ),
        (&["--task", "test9", "--agent", "random"], "test9"),
        (
            &["--task", "smoke", "--checkpoint", "/nonexistent/x"],
            "no such file or directory",
        ),
    ];
    for (flags, needle) in cases {
        let o = bin().arg("eval").args(flags).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(
            err.contains(needle),
            "{flags:?}: `{needle}` missing in: {err}"
        );
    }
}

#[test]
fn experiment_trains_resumes_and_its_checkpoint_plays() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("exp");
    let run =
        |extra: &[&str]| experiment("weights", &root, &[&["--task", "smoke"], extra].concat());
    let o = run(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let file: ExperimentFile =
        serde_json::from_str(&std::fs::read_to_string(root.join("experiment.json")).unwrap())
            .unwrap();
    let dirs: Vec<&str> = file.runs.iter().map(|r| r.dir.as_str()).collect();
    assert_eq!(dirs, ["runs/learned-seed1", "runs/fixed-seed1"]);
    for d in &dirs {
        assert!(root.join(d).join("summary.json").is_file(), "{d}");
    }
    // Again: both finished, nothing trains.
    let o = run(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("already finished, skipped").count(), 2, "{err}");
    // The learned agent of one run plays an evaluation.
    let out = dir.path().join("ckpt.json");
    let o = bin()
        .args([
            "eval",
            "--task",
            "smoke",
            "--runs",
            "1",
            "--episodes",
            "1",
            "--greedy",
            "--checkpoint",
        ])
        .arg(root.join("runs/learned-seed1"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let file = read_eval(&out);
    assert_eq!(file.agent, "impala-lm");
    assert!(file.greedy);
    assert!(file
        .checkpoint
        .as_deref()
        .unwrap()
        .ends_with(".safetensors"));
    // Shared settings cannot override what the experiment sets per run.
    let o = run(&["--set", "weights=fixed"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("set by the experiment"));
}

#[test]
fn curriculum_experiment_runs_four_stages_per_seed() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cur");
    let run = |extra: &[&str]| experiment("curriculum", &root, extra);
    let o = run(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let file: ExperimentFile =
        serde_json::from_str(&std::fs::read_to_string(root.join("experiment.json")).unwrap())
            .unwrap();
    let stages: Vec<Option<u32>> = file.runs.iter().map(|r| r.stage).collect();
    assert_eq!(stages, [Some(1), Some(2), Some(3), Some(4)]);
    for r in &file.runs {
        assert!(
            root.join(&r.dir).join("summary.json").is_file(),
            "{}",
            r.dir
        );
    }
    let o = run(&[]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("already finished, skipped"));
    let o = run(&["--task", "smoke"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("the curriculum trains on stage1..stage4"));
}
