//! Helpers shared by the CLI test files (each file is its own crate and uses some of them).
#![allow(dead_code)]

use std::process::Command;

pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_impala-lm"))
}

/// `train` flags of a tiny run: 2 actors, B = 2, T = 4 → 32 frames per update.
pub const TINY_TRAIN: &[&str] = &[
    "--task",
    "smoke",
    "--actors",
    "2",
    "--actor-groups",
    "1",
    "--env-threads",
    "1",
    "--learner-threads",
    "1",
    "--set",
    "net.size=tiny",
    "--set",
    "hyper.batch_size=2",
    "--set",
    "hyper.unroll_length=4",
    "--no-progress",
];

/// The same run as shared `--set` fields of `experiment` (which sets task and frames itself).
pub const TINY_SET: &[&str] = &[
    "--set",
    "net.size=tiny",
    "--set",
    "actors=2",
    "--set",
    "threads.actor_groups=1",
    "--set",
    "threads.env=1",
    "--set",
    "threads.learner=1",
    "--set",
    "threads.inference=1",
    "--set",
    "hyper.batch_size=2",
    "--set",
    "hyper.unroll_length=4",
    "--no-progress",
];
