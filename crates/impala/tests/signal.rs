//! [`impala::signal::StopFlag::with_signals`] in a real process: this test binary re-runs
//! itself as a child that installs the handler and then never finishes its "graceful stop",
//! so what ends it can only be the deliberate second signal.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use impala::signal::{StopFlag, GRACE};

const CHILD: &str = "IMPALA_SIGNAL_TEST_CHILD";

/// The child: installs the handler, says so, reports the stop request, then hangs.
#[test]
fn child_process() {
    if std::env::var_os(CHILD).is_none() {
        return; // only meaningful as the child of the test below
    }
    let stop = StopFlag::with_signals().unwrap();
    println!("ready");
    while !stop.is_set() {
        std::thread::sleep(Duration::from_millis(5));
    }
    println!("stop requested");
    loop {
        std::thread::sleep(Duration::from_secs(1)); // a stop that never finishes
    }
}

fn kill(sig: &str, pid: u32) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
}

#[test]
fn copies_are_ignored_and_a_deliberate_second_signal_exits_at_once() {
    for sig in ["-INT", "-TERM"] {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "child_process",
                "--nocapture",
                "--test-threads",
                "1",
            ])
            .env(CHILD, "1")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        while !line.contains("ready") {
            line.clear();
            assert!(
                out.read_line(&mut line).unwrap() > 0,
                "the child ended early"
            );
        }
        // Three copies (the process, its group, a process manager): back to back, then spaced
        // so that each is surely delivered on its own, all well inside the grace window.
        kill(sig, child.id());
        kill(sig, child.id());
        std::thread::sleep(GRACE / 10);
        kill(sig, child.id());
        while !line.contains("stop requested") {
            line.clear();
            assert!(
                out.read_line(&mut line).unwrap() > 0,
                "the child ended early"
            );
        }
        // Well inside the grace window the copies changed nothing: still running.
        std::thread::sleep(GRACE / 3);
        assert!(
            child.try_wait().unwrap().is_none(),
            "{sig}: a copy within the grace window ended the process"
        );
        // A deliberate repeat after the window exits at once, 128 + signal.
        std::thread::sleep(GRACE);
        let sent = Instant::now();
        kill(sig, child.id());
        let status = child.wait().unwrap();
        assert!(sent.elapsed() < Duration::from_secs(60));
        let want = if sig == "-INT" { 130 } else { 143 };
        assert_eq!(status.code(), Some(want), "{sig}");
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert_eq!(err.matches("stopping cleanly").count(), 1, "{err}");
        assert!(err.contains("again: exiting at once"), "{err}");
    }
}
