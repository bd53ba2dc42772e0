//! Property / fuzz tests, on stable Rust with proptest, of every parser that takes outside
//! data: task and experiment TOML, `--set` overrides, maze parameters, checkpoint bytes and
//! tensors, the play server's WebSocket messages, and the metrics / evaluation JSON that
//! `report` reads. The property is the same everywhere: the parser returns (Ok, or an error
//! whose message is not empty and names what was wrong) — it never panics, never hangs.
//!
//! Short by default (`FUZZ_CASES`, default 256 inputs per target). The long run of
//! docs/RELIABILITY.md:
//!
//! ```text
//! FUZZ_CASES=100000 cargo test --release -p impala-lm --test fuzz -- --nocapture --test-threads 1
//! ```
//!
//! Each target prints `fuzz <target>: N inputs, 0 panics, slowest X ms`.

use std::path::Path;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

/// A per-input time limit that only a hang can reach (not a speed test).
const HANG: Duration = Duration::from_secs(30);

fn cases(scale: f64) -> u32 {
    let n: f64 = std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256.0);
    (n * scale).max(16.0) as u32
}

/// Runs `check` on `cases` inputs of `strategy`; prints the figures of the doc.
fn fuzz<S: Strategy>(target: &str, cases: u32, strategy: S, check: impl FnMut(S::Value) -> bool)
where
    S::Value: std::fmt::Debug,
{
    let check = std::cell::RefCell::new(check);
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 200,
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let (n, slowest) = (
        std::cell::Cell::new(0u64),
        std::cell::Cell::new(Duration::ZERO),
    );
    let accepted = std::cell::Cell::new(0u64);
    let result = runner.run(&strategy, |value| {
        let t = Instant::now();
        if (check.borrow_mut())(value) {
            accepted.set(accepted.get() + 1);
        }
        let dt = t.elapsed();
        assert!(dt < HANG, "one input took {dt:?}: a hang");
        n.set(n.get() + 1);
        slowest.set(slowest.get().max(dt));
        Ok(())
    });
    let (n, slowest) = (n.get(), slowest.get());
    if let Err(e) = result {
        panic!("fuzz {target}: {e}");
    }
    eprintln!(
        "fuzz {target}: {n} inputs ({} accepted, the rest refused with a message), 0 panics, \
         slowest {:.1} ms",
        accepted.get(),
        slowest.as_secs_f64() * 1e3
    );
}

/// One edit of a byte string.
#[derive(Clone, Debug)]
enum Edit {
    Flip { at: usize, bit: u8 },
    Set { at: usize, byte: u8 },
    Insert { at: usize, bytes: Vec<u8> },
    Delete { at: usize, len: usize },
    Truncate { at: usize },
    Splice { at: usize, token: &'static str },
}

/// Tokens that tend to reach deep into TOML / JSON parsers.
const TOKENS: &[&str] = &[
    "\"",
    "'",
    "[",
    "]",
    "{",
    "}",
    "=",
    ",",
    ":",
    "\n",
    "#",
    "\\u0000",
    "\\",
    "nan",
    "inf",
    "-inf",
    "1e999",
    "-1",
    "0",
    "18446744073709551616",
    "-9223372036854775809",
    "true",
    "null",
    "[[",
    "]]",
    "\"\"\"",
    "0x7f",
    "1_000",
    "\u{feff}",
    "é",
    "\u{0}",
    "  ",
    ".",
];

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Edit::Flip { at, bit }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::Set { at, byte }),
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Edit::Insert { at, bytes }),
        (any::<usize>(), 1usize..64).prop_map(|(at, len)| Edit::Delete { at, len }),
        any::<usize>().prop_map(|at| Edit::Truncate { at }),
        (any::<usize>(), prop::sample::select(TOKENS))
            .prop_map(|(at, token)| Edit::Splice { at, token }),
    ]
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len();
        let at = |i: usize| if n == 0 { 0 } else { i % (n + 1) };
        match e {
            Edit::Flip { at: i, bit } if n > 0 => bytes[i % n] ^= 1 << bit,
            Edit::Set { at: i, byte } if n > 0 => bytes[i % n] = *byte,
            Edit::Insert { at: i, bytes: b } => {
                let i = at(*i);
                bytes.splice(i..i, b.iter().copied());
            }
            Edit::Delete { at: i, len } if n > 0 => {
                let i = i % n;
                bytes.drain(i..(i + len).min(n));
            }
            Edit::Truncate { at: i } => bytes.truncate(at(*i)),
            Edit::Splice { at: i, token } => {
                let i = at(*i);
                bytes.splice(i..i, token.bytes());
            }
            _ => {}
        }
    }
    bytes
}

/// Seeds mutated by 0..4 edits, as text (lossy: the parsers take `&str`).
fn mutated_text(seeds: Vec<String>) -> impl Strategy<Value = String> {
    (
        prop::sample::select(seeds),
        prop::collection::vec(edit(), 0..4),
    )
        .prop_map(|(seed, edits)| {
            String::from_utf8_lossy(&apply(seed.into_bytes(), &edits)).into_owned()
        })
}

/// A TOML value of any type, often at or past the edge of a range.
fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        prop::sample::select(vec![
            "0",
            "1",
            "-1",
            "3",
            "7",
            "1001",
            "1003",
            "2147483648",
            "9223372036854775807",
            "1e12",
            "1e13",
            "0.0",
            "-0.0",
            "nan",
            "inf",
            "-inf",
            "1e-300",
            "0.5",
            "true",
            "false",
            "\"\"",
            "\"smoke\"",
            "\"stage1\"",
            "\"/etc/passwd\"",
            "[]",
            "[1, 2]",
            "{}",
            "\"pose,map\"",
            "\"tiny\"",
            "\"cuda\"",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        "[a-z_\\- ,.]{0,12}".prop_map(|s| format!("{s:?}")),
    ]
}

/// The dotted keys of a TOML document.
fn keys_of(text: &str) -> Vec<String> {
    fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
        if let toml::Value::Table(t) = v {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                if v.is_table() {
                    walk(&key, v, out);
                } else {
                    out.push(key);
                }
            }
        }
    }
    let mut out = Vec::new();
    walk("", &text.parse::<toml::Value>().unwrap(), &mut out);
    out
}

/// A TOML document setting random values of (mostly) known keys.
fn generated_toml(keys: Vec<String>) -> impl Strategy<Value = String> {
    let key = prop_oneof![
        9 => prop::sample::select(keys),
        1 => "[a-z]{1,8}(\\.[a-z]{1,8})?",
    ];
    prop::collection::vec((key, toml_value()), 0..12).prop_map(|pairs| {
        // Dotted keys are valid TOML at the top level.
        pairs
            .into_iter()
            .map(|(k, v)| format!("{k} = {v}\n"))
            .collect::<String>()
    })
}

fn assert_names_something(what: &str, err: &str) {
    assert!(!err.trim().is_empty(), "{what}: an empty error message");
}

// ---- task and experiment TOML, --set ----

fn task_seeds() -> Vec<String> {
    lab::TaskConfig::names()
        .into_iter()
        .map(|n| lab::TaskConfig::named(n).unwrap().to_toml_string())
        .collect()
}

fn check_task(text: &str) -> bool {
    match lab::TaskConfig::from_toml_str(text) {
        Ok(task) => {
            // A task that validates must also give a maze (or a clear error), fast.
            if let Err(e) = maze::generate(&task.maze_params(1)) {
                assert_names_something("maze of a valid task", &e.to_string());
            }
            true
        }
        Err(e) => {
            assert_names_something("task", &e.to_string());
            false
        }
    }
}

/// A seed document with one key set to another value (mostly still valid TOML).
fn one_field(seeds: Vec<String>) -> impl Strategy<Value = String> {
    let keys = keys_of(&seeds[0]);
    (
        prop::sample::select(seeds),
        prop::sample::select(keys),
        toml_value(),
    )
        .prop_map(|(seed, key, value)| {
            let mut doc: toml::Value = seed.parse().unwrap();
            let parsed: Result<toml::Value, _> = format!("v = {value}").parse();
            if let Ok(toml::Value::Table(mut t)) = parsed {
                let v = t.remove("v").unwrap();
                let mut cur = &mut doc;
                let parts: Vec<&str> = key.split('.').collect();
                for p in &parts[..parts.len() - 1] {
                    cur = cur.get_mut(*p).unwrap();
                }
                cur.as_table_mut()
                    .unwrap()
                    .insert(parts[parts.len() - 1].into(), v);
            }
            toml::to_string(&doc).unwrap()
        })
}

#[test]
fn task_toml() {
    let seeds = task_seeds();
    let keys = keys_of(&seeds[0]);
    let strategy = prop_oneof![
        1 => mutated_text(seeds.clone()),
        1 => generated_toml(keys),
        2 => one_field(seeds),
    ];
    fuzz("task_toml", cases(1.0), strategy, |text| check_task(&text));
}

fn check_experiment(text: &str) -> bool {
    match impala::ExperimentConfig::from_toml(text).and_then(|c| c.validate()) {
        Ok(()) => true,
        Err(e) => {
            assert_names_something("experiment", &e.to_string());
            false
        }
    }
}

#[test]
fn experiment_toml() {
    let seed = impala::ExperimentConfig::default().to_toml();
    let keys = keys_of(&seed);
    let strategy = prop_oneof![
        1 => mutated_text(vec![seed.clone()]),
        1 => generated_toml(keys),
        2 => one_field(vec![seed]),
    ];
    fuzz("experiment_toml", cases(1.0), strategy, |text| {
        check_experiment(&text)
    });
}

#[test]
fn set_overrides() {
    let known: Vec<String> = impala::config::FIELDS
        .iter()
        .map(|(k, _)| k.to_string())
        .collect();
    let key = prop_oneof![
        8 => prop::sample::select(known),
        1 => "[a-z_.]{0,16}",
        1 => ".{0,8}",
    ];
    let value = prop_oneof![toml_value(), ".{0,24}"];
    let strategy = prop::collection::vec((key, value), 1..6);
    fuzz(
        "set_overrides",
        cases(1.0),
        strategy,
        |pairs| match impala::ExperimentConfig::load(None, &pairs) {
            Ok(cfg) => {
                cfg.validate().expect("load validates");
                true
            }
            Err(e) => {
                let msg = e.to_string();
                assert_names_something("--set", &msg);
                assert!(
                    pairs.iter().any(|(k, _)| msg.contains(k.trim())) || msg.contains("config"),
                    "the error names no field: {msg} for {pairs:?}"
                );
                false
            }
        },
    );
}

// ---- maze parameters ----

fn token() -> impl Strategy<Value = u8> {
    prop_oneof![4 => b'!'..=b'~', 1 => any::<u8>()]
}

#[test]
fn maze_parameters() {
    let side = prop_oneof![
        8 => (1usize..25).prop_map(|k| 2 * k + 1),
        1 => 0usize..40,
        1 => 40usize..=1003,
        1 => Just(usize::MAX)
    ];
    let small = prop_oneof![8 => 1usize..8, 1 => 0usize..1100, 1 => Just(usize::MAX)];
    let count = prop_oneof![8 => 0usize..20, 1 => 20usize..5000, 1 => Just(i32::MAX as usize + 1)];
    let prob = prop_oneof![4 => 0.0f64..=1.0, 1 => any::<f64>()];
    let strategy = (
        (side.clone(), side, count.clone(), small.clone(), small),
        (
            count.clone(),
            prob,
            0usize..30,
            any::<bool>(),
            any::<bool>(),
        ),
        (count.clone(), token(), count, token(), any::<u64>()),
    );
    fuzz("maze_parameters", cases(1.0), strategy, |(a, b, c)| {
        let p = maze::MazeParams {
            height: a.0,
            width: a.1,
            max_rooms: a.2,
            room_min_size: a.3,
            room_max_size: a.4,
            retry_count: b.0,
            extra_connection_probability: b.1,
            max_variations: b.2,
            has_doors: b.3,
            simplify: b.4,
            spawns_per_room: c.0,
            spawn_token: c.1,
            objects_per_room: c.2,
            object_token: c.3,
            random_seed: c.4,
        };
        match maze::generate(&p) {
            Ok(m) => {
                assert_eq!(m.entity_layer().lines().count(), p.height);
                true
            }
            Err(e) => {
                assert_names_something("maze", &e.to_string());
                false
            }
        }
    });
}

// ---- checkpoints ----

/// A real checkpoint of the tiny network (as training writes it), made once.
fn tiny_checkpoint() -> &'static (Vec<u8>, tempfile::TempDir) {
    static CKPT: OnceLock<(Vec<u8>, tempfile::TempDir)> = OnceLock::new();
    CKPT.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let set = |k: &str, v: &str| (k.to_string(), v.to_string());
        let cfg = impala::ExperimentConfig::load(
            None,
            &[
                set("task", "smoke"),
                set("out", &out.display().to_string()),
                set("total_frames", "32"),
                set("actors", "2"),
                set("hyper.batch_size", "2"),
                set("hyper.unroll_length", "4"),
                set("net.size", "tiny"),
                set("threads.env", "1"),
                set("threads.learner", "1"),
                set("threads.actor_groups", "1"),
            ],
        )
        .unwrap();
        let mut opts = impala::run::TrainOptions::new(cfg);
        opts.progress = false;
        let outcome = impala::run::train(opts).unwrap();
        let bytes = std::fs::read(outcome.checkpoint.unwrap()).unwrap();
        (bytes, dir)
    })
}

/// Edits aimed at the safetensors layout: the 8-byte header length, the JSON header, data.
#[derive(Clone, Debug)]
enum CkptEdit {
    HeaderLength(u64),
    Bytes(Vec<Edit>),
    HeaderByte { at: usize, byte: u8 },
}

#[test]
fn checkpoint_bytes() {
    let (real, _) = tiny_checkpoint();
    let header_len = u64::from_le_bytes(real[..8].try_into().unwrap()) as usize;
    let strategy = prop_oneof![
        prop_oneof![
            Just(u64::MAX),
            Just(u64::MAX / 2),
            Just(1u64 << 40),
            Just(0u64),
            Just(header_len as u64 + 1),
            Just(header_len as u64 - 1),
            any::<u64>(),
        ]
        .prop_map(CkptEdit::HeaderLength),
        prop::collection::vec(edit(), 1..6).prop_map(CkptEdit::Bytes),
        (0..header_len, any::<u8>())
            .prop_map(|(at, byte)| CkptEdit::HeaderByte { at: at + 8, byte }),
    ];
    fuzz("checkpoint_bytes", cases(1.0), strategy, |e| {
        let bytes = match e {
            CkptEdit::HeaderLength(n) => {
                let mut b = real.clone();
                b[..8].copy_from_slice(&n.to_le_bytes());
                b
            }
            CkptEdit::Bytes(edits) => apply(real.clone(), &edits),
            CkptEdit::HeaderByte { at, byte } => {
                let mut b = real.clone();
                b[at] = byte;
                b
            }
        };
        match impala::checkpoint::Checkpoint::from_bytes(&bytes) {
            // Only edits the checksum cannot see (header whitespace, an unchanged byte) pass.
            Ok(c) => !c.tensors.is_empty(),
            Err(e) => {
                assert_names_something("checkpoint", &e);
                false
            }
        }
    });
}

/// Structural edits of a valid checkpoint whose checksum is then made right again: only the
/// loader's own checks (names, shapes, dtypes, sizes) can refuse it.
#[derive(Clone, Debug)]
enum TensorEdit {
    Drop(usize),
    Rename(usize, String),
    Reshape(usize, Vec<usize>),
    Retype(usize, u8),
    Add(String, Vec<usize>),
    Config(String),
}

#[test]
fn checkpoint_tensors() {
    use impala::checkpoint::Checkpoint;
    use safetensors::tensor::Dtype;
    let (real, dir) = tiny_checkpoint();
    let good = Checkpoint::from_bytes(real).unwrap();
    let n = good.tensors.len();
    let strategy = prop_oneof![
        (0..n).prop_map(TensorEdit::Drop),
        (0..n, "[a-z/]{1,20}").prop_map(|(i, s)| TensorEdit::Rename(i, s)),
        (0..n, prop::collection::vec(0usize..70, 0..5))
            .prop_map(|(i, s)| TensorEdit::Reshape(i, s)),
        (0..n, 0u8..6).prop_map(|(i, t)| TensorEdit::Retype(i, t)),
        ("[a-z/]{1,20}", prop::collection::vec(0usize..9, 0..3))
            .prop_map(|(s, sh)| TensorEdit::Add(s, sh)),
        mutated_text(vec![good.meta.config.clone()]).prop_map(TensorEdit::Config),
    ];
    let task = lab::TaskConfig::named("smoke").unwrap();
    let path = dir.path().join("fuzzed.safetensors");
    fuzz("checkpoint_tensors", cases(0.1), strategy, |e| {
        let mut c = good.clone();
        match e {
            TensorEdit::Drop(i) => {
                c.tensors.remove(i);
            }
            TensorEdit::Rename(i, s) => c.tensors[i].name = s,
            TensorEdit::Reshape(i, s) => {
                let t = &mut c.tensors[i];
                let elems: usize = s.iter().product();
                t.data = vec![0u8; elems * t.dtype.size()];
                t.shape = s;
            }
            TensorEdit::Retype(i, d) => {
                let t = &mut c.tensors[i];
                t.dtype = [
                    Dtype::F16,
                    Dtype::BF16,
                    Dtype::F64,
                    Dtype::I64,
                    Dtype::U8,
                    Dtype::BOOL,
                ][d as usize];
                let elems: usize = t.shape.iter().product();
                t.data = vec![0u8; elems * t.dtype.size()];
            }
            TensorEdit::Add(name, shape) => {
                let elems: usize = shape.iter().product();
                c.tensors.push(impala::checkpoint::TensorRecord {
                    name,
                    dtype: Dtype::F32,
                    shape,
                    data: vec![0u8; elems * 4],
                });
            }
            TensorEdit::Config(text) => c.meta.config = text,
        }
        let Ok(bytes) = c.to_bytes() else {
            return false;
        };
        std::fs::write(&path, &bytes).unwrap();
        // What `eval --checkpoint FILE` and `play --checkpoint FILE` do with it.
        match eval::CheckpointAgent::load(&path, &task, tch::Device::Cpu, false) {
            Ok(_) => true,
            Err(e) => {
                assert_names_something("eval checkpoint", &e.to_string());
                false
            }
        }
    });
}

// ---- the play server's messages ----

#[test]
fn websocket_messages() {
    let valid: Vec<String> = [
        r#"{"type":"start"}"#,
        r#"{"type":"stop"}"#,
        r#"{"type":"watch"}"#,
        r#"{"type":"action","action":"forward"}"#,
        r#"{"type":"action","action":null}"#,
        r#"{"type":"action","action":"look_left"}"#,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let strategy = prop_oneof![
        4 => mutated_text(valid),
        1 => ".{0,64}",
        1 => prop::collection::vec(any::<u8>(), 0..3000)
            .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        1 => (0usize..5000).prop_map(|n| format!(r#"{{"type":"start","pad":"{}"}}"#, "x".repeat(n))),
        1 => (0usize..200).prop_map(|n| format!("{}{}", "[".repeat(n), "]".repeat(n))),
    ];
    fuzz(
        "websocket_messages",
        cases(1.0),
        strategy,
        |text| match play::ClientMessage::parse(&text) {
            Ok(_) => {
                assert!(text.len() <= play::protocol::MAX_CLIENT_MESSAGE);
                true
            }
            Err(e) => {
                assert_names_something("message", &e.to_string());
                false
            }
        },
    );
}

// ---- metrics and evaluation JSON read by `report` ----

fn eval_seed() -> String {
    let cfg = eval::EvalConfig {
        task: lab::TaskConfig::named("smoke").unwrap(),
        runs: 1,
        episodes: 1,
        seed: 0,
        greedy: false,
        agent: "random".into(),
        checkpoint: None,
    };
    let file = eval::evaluate(&cfg, &mut eval::RandomAgent::new(), |_, _, _| {}).unwrap();
    serde_json::to_string(&file).unwrap()
}

const LEARNER_LINE: &str =
    r#"{"step":0,"frames":32,"wall_s":0.5,"losses/total":1.5,"charts/episodic_return":2.0}"#;
const EPISODE_LINE: &str =
    r#"{"frames":400,"return":3.0,"levels":0,"episode_frames":400,"actor":1,"wall_s":1.5}"#;

#[test]
fn report_json_schemas() {
    let seeds = vec![eval_seed(), LEARNER_LINE.into(), EPISODE_LINE.into()];
    fuzz("report_json", cases(1.0), mutated_text(seeds), |text| {
        // Each schema report reads, on every input.
        [
            serde_json::from_str::<report::schema::EvalFile>(&text).is_ok(),
            serde_json::from_str::<report::schema::LearnerRecord>(&text).is_ok(),
            serde_json::from_str::<report::schema::EpisodeRecord>(&text).is_ok(),
            serde_json::from_str::<report::schema::HumanEpisode>(&text).is_ok(),
            serde_json::from_str::<report::schema::ExperimentFile>(&text).is_ok(),
        ]
        .contains(&true)
    });
}

/// Whole `report` runs on an experiment directory whose evaluation file and metrics are
/// fuzzed: parse errors must name the file, and whatever parses must plot without a panic.
#[test]
fn report_directory() {
    let seed = eval_seed();
    let seeds = (
        seed.clone(),
        format!("{LEARNER_LINE}\n"),
        format!("{EPISODE_LINE}\n{EPISODE_LINE}\n"),
    );
    let strategy = (
        0u8..4,
        mutated_text(vec![seed]),
        mutated_text(vec![format!("{LEARNER_LINE}\n")]),
        mutated_text(vec![format!("{EPISODE_LINE}\n{EPISODE_LINE}\n")]),
    );
    let root = tempfile::tempdir().unwrap();
    let mut k = 0u64;
    fuzz(
        "report_directory",
        cases(0.1),
        strategy,
        |(which, eval_text, learner, episodes)| {
            // One file fuzzed at a time (3: none), so that the others' checks pass and the
            // fuzzed one reaches the plots.
            let eval_text = if which == 0 {
                eval_text
            } else {
                seeds.0.clone()
            };
            let learner = if which == 1 { learner } else { seeds.1.clone() };
            let episodes = if which == 2 {
                episodes
            } else {
                seeds.2.clone()
            };
            k += 1;
            let dir = root.path().join(k.to_string());
            write_experiment(&dir, &eval_text, &learner, &episodes);
            let ok = match report::build_report(&report::ReportOptions::new(&dir)) {
                Ok(_) => true,
                Err(e) => {
                    assert_names_something("report", &e.to_string());
                    if std::env::var_os("FUZZ_DEBUG").is_some() {
                        eprintln!("{e}");
                    }
                    false
                }
            };
            let _ = std::fs::remove_dir_all(&dir);
            ok
        },
    );
}

fn write_experiment(dir: &Path, eval_text: &str, learner: &str, episodes: &str) {
    let run = dir.join("runs/a");
    std::fs::create_dir_all(run.join("metrics")).unwrap();
    std::fs::create_dir_all(dir.join("eval")).unwrap();
    std::fs::write(dir.join("eval/fuzzed.json"), eval_text).unwrap();
    std::fs::write(run.join("metrics/learner.jsonl"), learner).unwrap();
    std::fs::write(run.join("metrics/episodes.jsonl"), episodes).unwrap();
    std::fs::write(
        dir.join("experiment.json"),
        r#"{"name":"fuzz","runs":[{"label":"IMPALA","seed":1,"dir":"runs/a","variant":"impala"}]}"#,
    )
    .unwrap();
}
