//! `impala-lm maze` through the real binary: a golden labmaze maze, and bad flags
//! that must exit with code 2 and say what is wrong.

use std::process::{Command, Output};

const GOLDEN: &str = include_str!("../../maze/tests/golden/labmaze_1.0.6.jsonl");

fn maze(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_impala-lm"))
        .arg("maze")
        .args(args)
        .output()
        .unwrap()
}

/// Pulls `"key": value` out of one golden JSON line (values here are plain scalars).
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    let start = line
        .find(&format!("\"{key}\": "))
        .unwrap_or_else(|| panic!("{key}"))
        + key.len()
        + 4;
    let rest = &line[start..];
    rest[..rest.find([',', '}']).unwrap()].trim_matches('"')
}

/// Decodes a JSON string literal holding only ASCII, `\n` escapes included.
fn layer(line: &str, key: &str) -> String {
    let start = line.find(&format!("\"{key}\": \"")).unwrap() + key.len() + 5;
    let rest = &line[start..];
    rest[..rest.find('"').unwrap()].replace("\\n", "\n")
}

/// Runs one golden line through the binary with every parameter spelled out.
fn check_golden_line(line: &str) {
    let mut args = vec![
        "--height",
        field(line, "height"),
        "--width",
        field(line, "width"),
        "--max-rooms",
        field(line, "max_rooms"),
        "--room-min",
        field(line, "room_min_size"),
        "--room-max",
        field(line, "room_max_size"),
        "--extra-connection-probability",
        field(line, "extra_connection_probability"),
        "--max-variations",
        field(line, "max_variations"),
        "--spawns-per-room",
        field(line, "spawns_per_room"),
        "--objects-per-room",
        field(line, "objects_per_room"),
        "--retry-count",
        field(line, "retry_count"),
        "--spawn-token",
        field(line, "spawn_token"),
        "--object-token",
        field(line, "object_token"),
        "--seed",
        field(line, "random_seed"),
    ];
    if field(line, "has_doors") == "true" {
        args.push("--doors");
    }
    if field(line, "simplify") == "false" {
        args.push("--no-simplify");
    }
    let out = maze(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want = format!("{}\n{}", layer(line, "entity"), layer(line, "variations"));
    assert_eq!(String::from_utf8(out.stdout).unwrap(), want, "{args:?}");
}

#[test]
fn prints_golden_mazes_byte_for_byte() {
    let find = |pats: &[&str]| {
        GOLDEN
            .lines()
            .find(|l| pats.iter().all(|p| l.contains(p)))
            .unwrap_or_else(|| panic!("{pats:?}"))
    };
    // DeepMind Lab small at 15x15 with doors and extra connections.
    check_golden_line(find(&[
        "\"has_doors\": true",
        "\"extra_connection_probability\": 0.3",
        "\"height\": 15",
        "\"max_rooms\": 4,",
    ]));
    // DeepMind Lab large at 17x17 with a negative labmaze seed (a large u64 seed here).
    check_golden_line(find(&[
        "\"random_seed\": -",
        "\"height\": 17",
        "\"max_rooms\": 9,",
        "\"spawns_per_room\": 5",
    ]));
    // Not simplified, custom tokens.
    check_golden_line(find(&["\"simplify\": false"]));
    check_golden_line(find(&["\"spawn_token\": \"@\""]));
}

#[test]
fn defaults_are_labmazes() {
    // labmaze RandomMaze(random_seed=1) with every other argument defaulted.
    let line = GOLDEN
        .lines()
        .find(|l| {
            l.contains("\"random_seed\": 1,")
                && l.contains("\"max_variations\": 26")
                && l.contains("\"spawns_per_room\": 0")
                && l.contains("\"object_token\": \"G\"")
                && l.contains("\"height\": 11")
                && l.contains("\"max_rooms\": 4")
                && l.contains("\"room_max_size\": 5")
                && l.contains("\"retry_count\": 1000")
                && l.contains("\"has_doors\": false")
                && l.contains("\"simplify\": true")
                && l.contains("\"extra_connection_probability\": 0.0")
        })
        .expect("golden set has RandomMaze(random_seed=1)");
    let out = maze(&["--seed", "1"]);
    assert!(out.status.success());
    let want = format!("{}\n{}", layer(line, "entity"), layer(line, "variations"));
    assert_eq!(String::from_utf8(out.stdout).unwrap(), want);
}

#[test]
fn bad_flags_exit_2_with_a_helpful_message() {
    for (args, needles) in [
        (
            vec!["--height", "10", "--seed", "1"],
            vec!["--height", "10", "odd"],
        ),
        (
            vec!["--width", "0", "--seed", "1"],
            vec!["--width", "0", "3..=127"],
        ),
        (
            vec!["--room-min", "7", "--room-max", "5", "--seed", "1"],
            vec!["--room-min", "7", "room_max_size"],
        ),
        (
            vec!["--room-max", "13", "--seed", "1"],
            vec!["--room-max", "13", "3..=10"],
        ),
        (
            vec!["--max-variations", "0", "--seed", "1"],
            vec!["--max-variations", "0", "1..=26"],
        ),
        (
            vec!["--extra-connection-probability", "2", "--seed", "1"],
            vec!["--extra-connection-probability", "2", "[0, 1]"],
        ),
        (
            vec!["--spawn-token", "é", "--seed", "1"],
            vec!["--spawn-token", "printable ASCII"],
        ),
        (
            vec!["--object-token", "*", "--seed", "1"],
            vec!["--object-token", "'*'"],
        ),
        (vec!["--seed", "abc"], vec!["--seed", "abc"]),
        (vec!["--height", "-3", "--seed", "1"], vec!["-3"]),
        (vec![], vec!["--seed"]),
    ] {
        let out = maze(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: {err:?} lacks {n:?}");
        }
    }
}
