//! Experience replay for the learner (IMPALA paper §5.3, "with replay"): part of every batch
//! is drawn uniformly from the most recent trajectories instead of coming fresh from the actors.
//!
//! Why: with a few actors, consecutive batches are consecutive windows of the same few
//! episodes, so dozens of optimiser steps in a row see one narrow slice of the task. The
//! supervised check `head_fit` (docs/RESULTS.md, session 8) measured what that does: the yaw
//! head learns nothing from such batches in 300 updates and learns from B random windows. V-trace
//! corrects the replayed trajectories' policy lag, as it does the actors' own. Each trajectory
//! keeps the core state its actor had, so a replayed one starts from the state it was acted in.
//! The buffer is not checkpointed: a resumed run refills it.

use std::collections::VecDeque;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::trajectory::Trajectory;

/// A bounded buffer of the newest trajectories, sampled uniformly with a seeded generator.
#[derive(Debug)]
pub struct Replay {
    buffer: VecDeque<Trajectory>,
    capacity: usize,
    rng: Pcg64,
}

impl Replay {
    /// An empty buffer of at most `capacity` trajectories.
    pub fn new(capacity: usize, seed: u64) -> Replay {
        Replay {
            buffer: VecDeque::with_capacity(capacity),
            capacity,
            rng: Pcg64::seed_from_u64(seed ^ 0x5245_504c_4159), // "REPLAY"
        }
    }

    /// Trajectories held.
    pub fn len(&self) -> usize {
        self.buffer.len()
    }

    /// Whether the buffer is empty.
    pub fn is_empty(&self) -> bool {
        self.buffer.is_empty()
    }

    /// Keeps a copy of `t`, dropping the oldest trajectory when full.
    pub fn push(&mut self, t: &Trajectory) {
        if self.capacity == 0 {
            return;
        }
        if self.buffer.len() == self.capacity {
            self.buffer.pop_front();
        }
        self.buffer.push_back(t.clone());
    }

    /// Appends copies of `n` trajectories drawn uniformly (with replacement) to `batch`.
    pub fn sample_into(&mut self, n: usize, batch: &mut Vec<Trajectory>) {
        if self.buffer.is_empty() {
            return;
        }
        for _ in 0..n {
            let i = self.rng.gen_range(0..self.buffer.len());
            batch.push(self.buffer[i].clone());
        }
    }
}

/// Fresh trajectories per batch of `batch_size` with a replayed share `fraction`: at least one.
pub fn fresh_per_batch(batch_size: usize, fraction: f64) -> usize {
    let replayed = (fraction * batch_size as f64).round() as usize;
    batch_size.saturating_sub(replayed).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trajectory(actor: usize) -> Trajectory {
        Trajectory {
            actor,
            ..Trajectory::default()
        }
    }

    #[test]
    fn keeps_the_newest_and_samples_the_same_for_the_same_seed() {
        let mut a = Replay::new(3, 7);
        let mut b = Replay::new(3, 7);
        for i in 0..5 {
            a.push(&trajectory(i));
            b.push(&trajectory(i));
        }
        assert_eq!(a.len(), 3);
        let (mut sa, mut sb) = (Vec::new(), Vec::new());
        a.sample_into(50, &mut sa);
        b.sample_into(50, &mut sb);
        let actors = |v: &[Trajectory]| v.iter().map(|t| t.actor).collect::<Vec<_>>();
        assert_eq!(actors(&sa), actors(&sb), "same seed, same draws");
        let drawn = actors(&sa);
        assert!(
            drawn.iter().all(|&i| (2..5).contains(&i)),
            "only the newest 3: {drawn:?}"
        );
        for i in 2..5 {
            assert!(
                drawn.contains(&i),
                "uniform draws reach every entry: {drawn:?}"
            );
        }
        let mut other = Replay::new(3, 8);
        (0..5).for_each(|i| other.push(&trajectory(i)));
        let mut so = Vec::new();
        other.sample_into(50, &mut so);
        assert_ne!(actors(&so), drawn, "another seed, other draws");
    }

    #[test]
    fn an_empty_or_zero_capacity_buffer_adds_nothing() {
        let mut r = Replay::new(0, 1);
        r.push(&trajectory(1));
        assert!(r.is_empty());
        let mut batch = vec![trajectory(9)];
        r.sample_into(4, &mut batch);
        assert_eq!(batch.len(), 1);
    }

    #[test]
    fn fresh_share_rounds_and_keeps_one_fresh_trajectory() {
        assert_eq!(fresh_per_batch(16, 0.0), 16);
        assert_eq!(fresh_per_batch(16, 0.5), 8);
        assert_eq!(fresh_per_batch(8, 0.3), 6); // 2.4 replayed → 2
        assert_eq!(fresh_per_batch(1, 0.9), 1);
        assert_eq!(fresh_per_batch(4, 0.99), 1);
    }
}
