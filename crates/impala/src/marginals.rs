//! What the best constant guess would score on each auxiliary loss, from running statistics
//! of the targets the learner has seen. A head whose loss sits at its marginal has learned
//! nothing about the observation beyond the target's distribution; every run logs both so
//! that is visible (`marginal/yaw` beside `losses/yaw`, …).

use agent::{Batch, POSITION_SCALE};
use tch::{Kind, Tensor};

/// Running target statistics over the learner's steps 0..T−1 (the steps the losses use).
#[derive(Debug, Default, Clone)]
pub struct Marginals {
    /// Samples seen.
    samples: f64,
    /// Count per yaw bin.
    yaw_counts: Vec<f64>,
    /// Σ p/100 and Σ (p/100)² per axis.
    position_sum: [f64; 3],
    position_sq: [f64; 3],
    /// Σ of each local-map pixel.
    map_sum: Vec<f64>,
    /// Steps whose reward-prediction target is positive.
    rewarded: f64,
    /// Transitions that target looks ahead (`hyper.reward_horizon`; 0 is taken as 1).
    reward_horizon: i64,
}

fn to_vec(t: &Tensor) -> Vec<f64> {
    Vec::<f64>::try_from(t.to_kind(Kind::Double).contiguous().view([-1])).unwrap_or_default()
}

fn add_into(acc: &mut Vec<f64>, add: &[f64]) {
    if acc.len() < add.len() {
        acc.resize(add.len(), 0.0);
    }
    for (a, b) in acc.iter_mut().zip(add) {
        *a += b;
    }
}

impl Marginals {
    /// Empty statistics for a reward-prediction target over `reward_horizon` transitions.
    pub fn new(reward_horizon: i64) -> Self {
        Marginals {
            reward_horizon,
            ..Marginals::default()
        }
    }

    /// Adds the targets of `batch` ([T+1, B, …]; steps 0..T−1, rewards of transitions 1..T).
    pub fn add(&mut self, batch: &Batch) {
        let t1 = batch.rewards.size()[0];
        if t1 < 2 {
            return;
        }
        let t = t1 - 1;
        let head = |x: &Tensor| x.narrow(0, 0, t);
        let b = batch.rewards.size()[1];
        self.samples += (t * b) as f64;
        if let Some(y) = &batch.yaw_bins {
            let counts = head(y).reshape([-1]).bincount::<Tensor>(None, 0);
            add_into(&mut self.yaw_counts, &to_vec(&counts));
        }
        if let Some(p) = &batch.positions {
            let p = head(p).to_kind(Kind::Double).reshape([-1, 3]) / POSITION_SCALE;
            let s = to_vec(&p.sum_dim_intlist(0, false, Kind::Double));
            let sq = to_vec(&p.square().sum_dim_intlist(0, false, Kind::Double));
            for d in 0..3.min(s.len()) {
                self.position_sum[d] += s[d];
                self.position_sq[d] += sq[d];
            }
        }
        if let Some(m) = &batch.local_maps {
            let pixels = m.size()[2];
            let s = head(m)
                .to_kind(Kind::Double)
                .reshape([-1, pixels])
                .sum_dim_intlist(0, false, Kind::Double);
            add_into(&mut self.map_sum, &to_vec(&s));
        }
        let target = agent::losses::reward_within(
            &batch.rewards.narrow(0, 1, t),
            &batch.dones.narrow(0, 1, t),
            self.reward_horizon,
        );
        let rewarded = target.sum(Kind::Double);
        self.rewarded += f64::try_from(rewarded).unwrap_or(0.0);
    }

    /// Cross-entropy of the yaw-bin frequencies: the yaw loss of the best constant guess.
    pub fn yaw(&self) -> Option<f64> {
        let n: f64 = self.yaw_counts.iter().sum();
        (n > 0.0).then(|| {
            -self
                .yaw_counts
                .iter()
                .filter(|&&c| c > 0.0)
                .map(|&c| (c / n) * (c / n).ln())
                .sum::<f64>()
        })
    }

    /// Σ over x, y, z of the variance of p/100: the position loss of the mean position.
    pub fn position(&self) -> Option<f64> {
        let n = self.samples;
        (n > 0.0 && self.position_sq.iter().any(|&v| v > 0.0)).then(|| {
            (0..3)
                .map(|d| {
                    let mean = self.position_sum[d] / n;
                    (self.position_sq[d] / n - mean * mean).max(0.0)
                })
                .sum()
        })
    }

    /// Σ over pixels of m̄(1 − m̄): the map loss of the per-pixel occupancy rate.
    pub fn map(&self) -> Option<f64> {
        let n = self.samples;
        (n > 0.0 && !self.map_sum.is_empty()).then(|| {
            self.map_sum
                .iter()
                .map(|&s| {
                    let m = s / n;
                    m * (1.0 - m)
                })
                .sum()
        })
    }

    /// Binary entropy of P(r > 0): the reward loss of the constant guess.
    pub fn reward(&self) -> Option<f64> {
        let n = self.samples;
        (n > 0.0).then(|| {
            let p = self.rewarded / n;
            [p, 1.0 - p]
                .into_iter()
                .filter(|&q| q > 0.0)
                .map(|q| -q * q.ln())
                .sum()
        })
    }

    /// `marginal/<term>` metrics for the targets seen so far.
    pub fn metrics(&self) -> Vec<(String, f64)> {
        [
            ("yaw", self.yaw()),
            ("position", self.position()),
            ("map", self.map()),
            ("reward", self.reward()),
        ]
        .into_iter()
        .filter_map(|(name, v)| v.map(|v| (format!("marginal/{name}"), v)))
        .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agent::CoreState;

    fn batch(yaw: &[i64], pos_x: &[f64], maps: &[f32], rewards: &[f32]) -> Batch {
        let t1 = yaw.len() as i64;
        let zeros = Tensor::zeros([1, 1], (Kind::Float, tch::Device::Cpu));
        let pos: Vec<f32> = pos_x.iter().flat_map(|&x| [x as f32, 0.0, 0.0]).collect();
        Batch {
            obs: Tensor::zeros([t1, 1, 1, 1, 3], (Kind::Uint8, tch::Device::Cpu)),
            behaviour_logits: Tensor::zeros([t1, 1, 2], (Kind::Float, tch::Device::Cpu)),
            actions: Tensor::zeros([t1, 1], (Kind::Int64, tch::Device::Cpu)),
            rewards: Tensor::from_slice(rewards).view([t1, 1]),
            dones: Tensor::zeros([t1, 1], (Kind::Bool, tch::Device::Cpu)),
            positions: Some(Tensor::from_slice(&pos).view([t1, 1, 3])),
            yaw_bins: Some(Tensor::from_slice(yaw).view([t1, 1])),
            local_maps: Some(Tensor::from_slice(maps).view([t1, 1, 2])),
            level_ids: None,
            initial_state: CoreState {
                core_h: zeros.shallow_clone(),
                core_c: zeros,
                pose: None,
            },
        }
    }

    #[test]
    fn marginals_are_the_losses_of_the_best_constant_guess() {
        // Steps 0..3 count (the last of T+1 = 5 does not).
        let b = batch(
            &[0, 0, 1, 1, 7],
            &[100.0, 300.0, 100.0, 300.0, 900.0],
            &[1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0],
            &[0.0, 1.0, 0.0, 0.0, 0.0],
        );
        let mut m = Marginals::default();
        m.add(&b);
        assert!((m.yaw().unwrap() - 2f64.ln()).abs() < 1e-12);
        assert!((m.position().unwrap() - 1.0).abs() < 1e-12); // x/100 ∈ {1, 3}: variance 1
                                                              // pixel 0: 1,1,0,0 → 0.25; pixel 1: 0,1,1,0 → 0.25
        assert!((m.map().unwrap() - 0.5).abs() < 1e-12);
        // rewards of transitions 1..4: one of four positive
        let h = -(0.25f64 * 0.25f64.ln() + 0.75 * 0.75f64.ln());
        assert!((m.reward().unwrap() - h).abs() < 1e-12);
        assert_eq!(m.metrics().len(), 4);
    }
}
