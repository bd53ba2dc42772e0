//! End-to-end tests of the training system at tiny sizes: the `smoke` task, a tiny network,
//! trajectories of a few steps. Nothing here depends on machine speed: runs end by frame budget.

use std::path::Path;

use impala::checkpoint::CheckpointDir;
use impala::output::{RunDir, Summary};
use impala::run::{train, TrainOptions};
use impala::{ExperimentConfig, TrainError};

/// A tiny experiment: 4 actors in 2 groups, B = 2, T = 5, action repeat 4 → 40 frames per update.
fn tiny(out: &Path, frames: u64) -> ExperimentConfig {
    let set = |k: &str, v: &str| (k.to_string(), v.to_string());
    ExperimentConfig::load(
        None,
        &[
            set("task", "smoke"),
            set("out", &out.display().to_string()),
            set("total_frames", &frames.to_string()),
            set("actors", "4"),
            set("hyper.batch_size", "2"),
            set("hyper.unroll_length", "5"),
            set("net.size", "tiny"),
            set("threads.env", "1"),
            set("threads.learner", "1"),
            set("threads.actor_groups", "2"),
            set("aux", "pose,map,consistency,reward"),
        ],
    )
    .unwrap()
}

fn quiet(config: ExperimentConfig) -> TrainOptions {
    let mut o = TrainOptions::new(config);
    o.progress = false;
    o
}

fn jsonl(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_tiny_run_writes_the_run_directory_contract() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let outcome = train(quiet(tiny(&out, 120))).unwrap();
    assert_eq!(outcome.summary.frames, 120);
    assert_eq!(outcome.summary.steps, 3);
    assert!(outcome.summary.finished && !outcome.interrupted);

    let run = RunDir::new(&out);
    // The resolved config round-trips.
    let cfg = ExperimentConfig::from_toml(&std::fs::read_to_string(run.config()).unwrap()).unwrap();
    assert_eq!(cfg.task, "smoke");
    // One learner line per update with the contract names.
    let lines = jsonl(&run.learner());
    assert_eq!(lines.len(), 3);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["step"], i as u64);
        assert_eq!(l["frames"], 40 * (i as u64 + 1));
        for key in [
            "wall_s",
            "losses/policy",
            "losses/baseline",
            "losses/entropy",
            "losses/position",
            "losses/yaw",
            "losses/map",
            "losses/consistency",
            "losses/reward",
            "losses/total",
            "weights/alpha",
            "weights/beta_map",
            "weights/map",
            "charts/learning_rate",
            "charts/entropy",
            "perf/fps",
            "perf/policy_lag",
            "perf/queue_fill",
            "perf/wait_s",
            "perf/batch_s",
            "perf/forward_s",
            "perf/backward_s",
            "perf/optimiser_s",
            "perf/publish_s",
            "perf/log_s",
        ] {
            assert!(
                l.get(key).is_some_and(|v| v.is_number()),
                "{key} missing in {l}"
            );
        }
    }
    // The phases of an update are measured inside it: batch + learner phases ≤ update time.
    for l in &lines {
        let get = |k: &str| l[k].as_f64().unwrap();
        let inside = ["batch", "forward", "diagnostics", "backward", "optimiser"]
            .iter()
            .map(|p| get(&format!("perf/{p}_s")))
            .sum::<f64>();
        assert!(
            get("perf/forward_s") > 0.0 && get("perf/backward_s") > 0.0,
            "{l}"
        );
        assert!(
            inside <= get("perf/update_s") + 1e-6,
            "phases {inside} > update {l}"
        );
    }
    let m = outcome.mean_phases;
    assert!(
        m.forward_s > 0.0 && m.backward_s > 0.0 && m.wait_s >= 0.0,
        "{m:?}"
    );
    // The learning rate anneals linearly to 0 over the run: lr at frames 0, 40, 80 of 120.
    let lrs: Vec<f64> = lines
        .iter()
        .map(|l| l["charts/learning_rate"].as_f64().unwrap())
        .collect();
    for (lr, f) in lrs.iter().zip([0.0, 40.0, 80.0]) {
        assert!((lr - 0.00048 * (1.0 - f / 120.0)).abs() < 1e-12, "{lrs:?}");
    }
    // TensorBoard: the version record plus one event per update, steps = frames.
    let tb: Vec<_> = std::fs::read_dir(run.tb())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(tb.len(), 1);
    let events = impala::tensorboard::read_events(&tb[0]).unwrap();
    assert_eq!(events.len(), 4);
    assert_eq!(events[3].step, 120);
    assert!(events[3].scalars.iter().any(|(t, _)| t == "losses/policy"));
    // Summary and a final checkpoint.
    let summary: Summary =
        serde_json::from_str(&std::fs::read_to_string(run.summary()).unwrap()).unwrap();
    assert_eq!(summary.frames, 120);
    let ckpts = CheckpointDir::new(run.checkpoints(), 3).list().unwrap();
    assert_eq!(ckpts.last().unwrap().0, 120);
    // Episodes (300 agent steps each on smoke) cannot finish in 3 × 2 × 5 steps per actor.
    assert_eq!(summary.episodes, 0);
}

#[test]
fn an_existing_run_is_not_overwritten_without_resume() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    train(quiet(tiny(&out, 40))).unwrap();
    match train(quiet(tiny(&out, 80))) {
        Err(TrainError::OutputExists { .. }) => {}
        other => panic!("expected OutputExists, got {other:?}"),
    }
}

#[test]
fn resume_continues_the_frame_counter_and_schedule() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    train(quiet(tiny(&out, 80))).unwrap();
    let mut opts = quiet(tiny(&out, 160));
    opts.resume = true;
    let outcome = train(opts).unwrap();
    assert_eq!(outcome.summary.frames, 160);
    assert_eq!(outcome.summary.steps, 4);
    let lines = jsonl(&RunDir::new(&out).learner());
    let frames: Vec<u64> = lines
        .iter()
        .map(|l| l["frames"].as_u64().unwrap())
        .collect();
    assert_eq!(frames, vec![40, 80, 120, 160]);
    let steps: Vec<u64> = lines.iter().map(|l| l["step"].as_u64().unwrap()).collect();
    assert_eq!(steps, vec![0, 1, 2, 3]);
    // After resuming, lr follows the new total from the restored frame count: lr(80 of 160).
    let lr = lines[2]["charts/learning_rate"].as_f64().unwrap();
    assert!((lr - 0.00048 * (1.0 - 80.0 / 160.0)).abs() < 1e-12, "{lr}");
}

#[test]
fn a_corrupt_checkpoint_is_refused_and_the_previous_one_used() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    train(quiet(tiny(&out, 40))).unwrap();
    let mut opts = quiet(tiny(&out, 80));
    opts.resume = true;
    train(opts).unwrap();
    let ckdir = CheckpointDir::new(RunDir::new(&out).checkpoints(), 3);
    let list = ckdir.list().unwrap();
    assert_eq!(
        list.iter().map(|(f, _)| *f).collect::<Vec<_>>(),
        vec![40, 80]
    );
    // Damage the newest file in its tensor data.
    let newest = &list[1].1;
    let mut bytes = std::fs::read(newest).unwrap();
    let n = bytes.len();
    bytes[n - 10] ^= 0xff;
    std::fs::write(newest, bytes).unwrap();
    let mut opts = quiet(tiny(&out, 120));
    opts.resume = true;
    let outcome = train(opts).unwrap();
    // Resumed from 40 frames: two more updates to reach 120.
    assert_eq!(outcome.summary.frames, 120);
    assert_eq!(outcome.summary.steps, 3);
    let frames: Vec<u64> = jsonl(&RunDir::new(&out).learner())
        .iter()
        .map(|l| l["frames"].as_u64().unwrap())
        .collect();
    assert_eq!(
        frames,
        vec![40, 80, 120],
        "lines of the lost work were replaced"
    );
}

#[test]
fn a_mismatched_checkpoint_is_refused_with_the_field_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    train(quiet(tiny(&out, 40))).unwrap();
    let mut cfg = tiny(&out, 80);
    cfg.variant = impala::config::Variant::Impala;
    let mut opts = quiet(cfg);
    opts.resume = true;
    let err = train(opts).unwrap_err().to_string();
    assert!(
        err.contains("variant") && err.contains("no usable checkpoint"),
        "{err}"
    );
}

#[test]
fn a_panicking_actor_is_restarted() {
    let dir = tempfile::tempdir().unwrap();
    let mut opts = quiet(tiny(&dir.path().join("run"), 80));
    opts.panic_actor_after = Some(3);
    let outcome = train(opts).unwrap();
    assert_eq!(outcome.summary.actor_restarts, 1);
    assert_eq!(outcome.summary.frames, 80);
}

#[test]
fn repeated_non_finite_losses_stop_the_run_and_keep_the_last_good_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut cfg = tiny(&out, 4000);
    cfg.max_bad_updates = 3;
    cfg.checkpoint_minutes = 1e-6; // a checkpoint after every good update
    let mut opts = quiet(cfg);
    opts.poison_after = Some(2);
    match train(opts) {
        Err(TrainError::Diverged { count: 3 }) => {}
        other => panic!("expected Diverged after 3, got {other:?}"),
    }
    let run = RunDir::new(&out);
    let summary: Summary =
        serde_json::from_str(&std::fs::read_to_string(run.summary()).unwrap()).unwrap();
    assert_eq!(
        (summary.steps, summary.frames, summary.skipped_updates),
        (2, 80, 3)
    );
    let newest = CheckpointDir::new(run.checkpoints(), 3)
        .list()
        .unwrap()
        .last()
        .unwrap()
        .0;
    assert_eq!(newest, 80);
}

#[test]
fn replay_fills_each_batch_with_copies_and_counts_only_fresh_frames() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut cfg = tiny(&out, 120);
    cfg.hyper.replay_fraction = 0.5;
    cfg.hyper.replay_capacity = 4;
    let outcome = train(quiet(cfg)).unwrap();
    // Update 0 is all fresh (empty buffer, 40 frames); from then on 1 fresh + 1 replayed.
    let lines = jsonl(&RunDir::new(&out).learner());
    let frames: Vec<u64> = lines
        .iter()
        .map(|l| l["frames"].as_u64().unwrap())
        .collect();
    let replayed: Vec<f64> = lines
        .iter()
        .map(|l| l["perf/replayed"].as_f64().unwrap())
        .collect();
    assert_eq!(frames, [40, 60, 80, 100, 120]);
    assert_eq!(replayed, [0.0, 1.0, 1.0, 1.0, 1.0]);
    assert_eq!(outcome.summary.steps, 5);
    let written = std::fs::read_to_string(RunDir::new(&out).config()).unwrap();
    assert!(written.contains("replay_fraction = 0.5"), "{written}");
}
