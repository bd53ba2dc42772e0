//! Watching a real checkpoint: a tiny network is trained for a few updates by the real
//! trainer (impala::run::train), restored by [`play::CheckpointPilot`], and watched frame by
//! frame through a [`play::Session`], predictions and all.

use impala::run::{train, TrainOptions};
use impala::ExperimentConfig;
use play::{CheckpointPilot, ClientMessage, Mode, PlayConfig, Session, Shared};

fn tiny_run(out: &std::path::Path) {
    let set = |k: &str, v: &str| (k.to_string(), v.to_string());
    let config = ExperimentConfig::load(
        None,
        &[
            set("task", "smoke"),
            set("out", &out.display().to_string()),
            set("total_frames", "40"),
            set("actors", "2"),
            set("hyper.batch_size", "2"),
            set("hyper.unroll_length", "5"),
            set("net.size", "tiny"),
            set("threads.env", "1"),
            set("threads.learner", "1"),
            set("threads.actor_groups", "1"),
            set("aux", "pose,map,consistency,reward"),
        ],
    )
    .unwrap();
    let mut opts = TrainOptions::new(config);
    opts.progress = false;
    train(opts).unwrap();
}

/// Watches `frames` frames with a fresh server of base seed 9; returns the statuses' JSON.
fn watch(run: &std::path::Path, results: &std::path::Path, frames: usize) -> Vec<String> {
    let task = lab::TaskConfig::named("smoke").unwrap();
    let pilots = CheckpointPilot::factory(run, &task).unwrap();
    let mut config = PlayConfig::new(task);
    config.view_width = 192;
    config.view_height = 144;
    config.seed = 9;
    config.results = results.to_path_buf();
    let shared = Shared::new(config, Some(pilots)).unwrap();
    assert!(shared.can_watch());
    let mut session = Session::new(shared).unwrap();
    session.handle(ClientMessage::Watch).unwrap();
    assert_eq!(session.mode(), Mode::Watching);
    (0..frames)
        .map(|_| {
            assert!(session.tick().unwrap().show);
            serde_json::to_string(&session.status(60.0)).unwrap()
        })
        .collect()
}

#[test]
fn a_trained_checkpoint_plays_with_its_predictions_beside_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    tiny_run(&run);
    let results = dir.path().join("human.jsonl");
    let statuses = watch(&run, &results, 80);
    let last: serde_json::Value = serde_json::from_str(statuses.last().unwrap()).unwrap();
    assert_eq!(last["mode"], "watching");
    let (truth, predicted) = (&last["truth"], &last["predicted"]);
    assert_eq!(truth["size"], 20);
    assert_eq!(truth["map"].as_array().unwrap().len(), 400);
    let map = predicted["map"].as_array().unwrap();
    assert_eq!(map.len(), 400, "the map head predicts 20×20");
    assert!(
        map.iter()
            .all(|v| (0.0..=1.0).contains(&v.as_f64().unwrap())),
        "sigmoid probabilities"
    );
    assert!(
        predicted["position"].as_array().unwrap().len() == 2,
        "position head"
    );
    let yaw = predicted["yaw_deg"].as_f64().unwrap();
    assert!(
        (-180.0..180.0).contains(&yaw) && ((yaw + 165.0) / 30.0).fract().abs() < 1e-6,
        "a bin centre: {yaw}"
    );
    // Same seed, same checkpoint → the same episode, frame by frame (sampling is seeded).
    assert_eq!(watch(&run, &results, 80), statuses);
    // Watching records nothing as human play.
    assert!(!results.exists());
}

#[test]
fn a_missing_checkpoint_fails_at_start_up_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let task = lab::TaskConfig::named("smoke").unwrap();
    let err = CheckpointPilot::factory(&dir.path().join("missing-run"), &task)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("missing-run"), "{err}");
}
