//! Byte-for-byte comparison with mazes written by the real labmaze 1.0.6 wheel
//! (`tools/labmaze_golden.py` → `tests/golden/labmaze_1.0.6.jsonl`).

use maze::{generate, MazeParams};
use serde_json::Value;

const GOLDEN: &str = include_str!("golden/labmaze_1.0.6.jsonl");

fn token(v: &Value) -> u8 {
    let s = v.as_str().expect("token is a string");
    assert_eq!(s.len(), 1, "token {s:?} is one ASCII byte");
    s.as_bytes()[0]
}

fn params(p: &Value) -> MazeParams {
    let u = |k: &str| p[k].as_u64().unwrap_or_else(|| panic!("{k} in {p}")) as usize;
    MazeParams {
        height: u("height"),
        width: u("width"),
        max_rooms: u("max_rooms"),
        room_min_size: u("room_min_size"),
        room_max_size: u("room_max_size"),
        retry_count: u("retry_count"),
        extra_connection_probability: p["extra_connection_probability"].as_f64().unwrap(),
        max_variations: u("max_variations"),
        has_doors: p["has_doors"].as_bool().unwrap(),
        simplify: p["simplify"].as_bool().unwrap(),
        spawns_per_room: u("spawns_per_room"),
        spawn_token: token(&p["spawn_token"]),
        objects_per_room: u("objects_per_room"),
        object_token: token(&p["object_token"]),
        random_seed: p["random_seed_u64"].as_u64().unwrap(),
    }
}

#[test]
fn every_golden_maze_is_byte_identical() {
    let mut count = 0;
    let mut failures = Vec::new();
    for (line_no, line) in GOLDEN.lines().enumerate() {
        let rec: Value = serde_json::from_str(line).unwrap();
        let p = params(&rec["params"]);
        let maze = generate(&p).unwrap_or_else(|e| panic!("line {}: {e}", line_no + 1));
        let (entity, variations) = (maze.entity_layer(), maze.variations_layer());
        if entity != rec["entity"].as_str().unwrap()
            || variations != rec["variations"].as_str().unwrap()
        {
            failures.push(format!(
                "line {}: {p:?}\nwant:\n{}{}got:\n{entity}{variations}",
                line_no + 1,
                rec["entity"].as_str().unwrap(),
                rec["variations"].as_str().unwrap()
            ));
        }
        count += 1;
    }
    assert!(count >= 300, "only {count} golden mazes");
    assert!(
        failures.is_empty(),
        "{} of {count} mazes differ; first:\n{}",
        failures.len(),
        failures[0]
    );
}

#[test]
fn golden_set_covers_the_required_parameters() {
    let recs: Vec<Value> = GOLDEN
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let has = |f: &dyn Fn(&Value) -> bool| recs.iter().any(|r| f(&r["params"]));
    for size in [7u64, 9, 11, 13, 15, 17, 19, 21] {
        assert!(has(&|p| p["height"] == size
            && p["max_rooms"] == 4
            && p["room_max_size"] == 5));
        assert!(has(&|p| p["height"] == size
            && p["max_rooms"] == 9
            && p["room_max_size"] == 3));
    }
    assert!(has(&|p| p["max_variations"] == 1));
    assert!(has(&|p| p["max_variations"] == 5));
    assert!(has(&|p| p["has_doors"] == true));
    assert!(has(&|p| p["extra_connection_probability"] == 0.3));
    assert!(has(&|p| p["max_rooms"] == 0));
    assert!(has(&|p| p["simplify"] == false));
    assert!(has(&|p| p["spawn_token"] != "P"));
    assert!(has(&|p| p["random_seed_u64"].as_u64().unwrap() > 1 << 63));
}
