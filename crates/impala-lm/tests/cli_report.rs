//! `impala-lm report DIR` end to end on the report crate's fixtures: files, tables, exit codes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn impala_lm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_impala-lm"))
        .args(args)
        .output()
        .expect("run impala-lm")
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../report/tests/fixtures")
        .join(name)
}

#[test]
fn report_draws_figures_and_prints_tables() {
    let out = tempfile::tempdir().unwrap();
    let dir = fixture("ablation");
    let args = [
        "report",
        dir.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
        "--threshold",
        "6",
        "--band",
        "std",
    ];
    let run = impala_lm(&args);
    let stdout = String::from_utf8(run.stdout).unwrap();
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("band ±1 std") && stdout.contains("frames to 6"),
        "{stdout}"
    );
    assert!(
        // 6 curve files, and a diagnostics png + svg for each of the fixture's 12 runs.
        stdout.contains("note: ") && stdout.contains("wrote 30 files"),
        "{stdout}"
    );
    for stem in ["learning_curves", "seeds", "frames_to_threshold"] {
        for ext in ["png", "svg"] {
            assert!(
                out.path().join(format!("{stem}.{ext}")).is_file(),
                "{stem}.{ext}"
            );
        }
    }
}

#[test]
fn report_errors_exit_2() {
    let run = impala_lm(&["report", "/nonexistent/experiment"]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("/nonexistent/experiment does not exist"));
    let run = impala_lm(&[
        "report",
        fixture("ablation").to_str().unwrap(),
        "--band",
        "wide",
    ]);
    assert_eq!(run.status.code(), Some(2), "clap rejects an unknown band");
    assert!(String::from_utf8_lossy(&run.stderr).contains("minmax"));
}
