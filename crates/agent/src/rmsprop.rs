//! RMSProp exactly as TF 1.x `RMSPropOptimizer` (AGENT_SPEC §5.8): the mean-square slot starts
//! at 1.0 and ε sits inside the square root. tch's own RMSprop starts at 0 with ε outside, which
//! gives very different first steps, hence this small implementation.

use tch::Tensor;

/// TF-style RMSProp over named parameters, keyed by VarStore name so checkpoints are stable.
#[derive(Debug)]
pub struct RmsProp {
    /// (name, parameter, ms slot, momentum slot)
    slots: Vec<(String, Tensor, Tensor, Tensor)>,
    /// (name prefix, learning-rate factor): a parameter whose name starts with the prefix steps
    /// at `lr × factor` (the loss weights' own learning rate).
    lr_scales: Vec<(String, f64)>,
    decay: f64,
    epsilon: f64,
    momentum: f64,
    /// ms starts at 0 and is read as ms / (1 − decay^t) (Adam's bias correction).
    bias_correction: bool,
}

impl RmsProp {
    /// Creates slots for `params` (name, trainable tensor): ms = 1, mom = 0.
    pub fn new(params: Vec<(String, Tensor)>, decay: f64, epsilon: f64, momentum: f64) -> RmsProp {
        let slots = params
            .into_iter()
            .map(|(name, p)| {
                let ms = p.ones_like().detach();
                let mom = p.zeros_like().detach();
                (name, p, ms, mom)
            })
            .collect();
        RmsProp {
            slots,
            lr_scales: Vec::new(),
            decay,
            epsilon,
            momentum,
            bias_correction: false,
        }
    }

    /// From now on: ms restarts at 0 and each step divides it by 1 − decay^t, so that the
    /// first steps are as large as the later ones (TF's ms = 1 makes the first steps of a
    /// summed loss up to 1/√(1 − decay) = 10 × larger, decaying over ≈ 1/(1 − decay) updates).
    pub fn correct_bias(&mut self) {
        self.bias_correction = true;
        for (_, _, ms, _) in &mut self.slots {
            let _ = ms.zero_();
        }
    }

    /// Parameters named `prefix…` step at `factor ×` the learning rate from now on.
    pub fn scale_lr(&mut self, prefix: &str, factor: f64) {
        self.lr_scales.push((prefix.to_string(), factor));
    }

    fn lr_factor(&self, name: &str) -> f64 {
        self.lr_scales
            .iter()
            .filter(|(prefix, _)| name.starts_with(prefix.as_str()))
            .map(|(_, f)| *f)
            .product()
    }

    /// Update number `t` (1 for the first) with the gradients currently stored in the
    /// parameters (`.grad()`): ms ← ρ·ms + (1−ρ)·g²; mom ← μ·mom + lr·g/√(m̂s + ε) with
    /// m̂s = ms, or ms / (1 − ρ^t) with bias correction; θ ← θ − mom (μ = 0: plain RMSProp).
    /// Parameters without a gradient are left untouched.
    pub fn step(&mut self, lr: f64, t: u64) {
        let correction = if self.bias_correction {
            1.0 - self.decay.powf(t.max(1) as f64)
        } else {
            1.0
        };
        let factors: Vec<f64> = self.slots.iter().map(|s| self.lr_factor(&s.0)).collect();
        tch::no_grad(|| {
            for ((_, p, ms, mom), factor) in self.slots.iter_mut().zip(factors) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let lr = lr * factor;
                let _ = ms.g_mul_scalar_(self.decay);
                let _ = ms.g_add_(&(g.square() * (1.0 - self.decay)));
                let update = &g * lr / (&*ms / correction + self.epsilon).sqrt();
                if self.momentum > 0.0 {
                    let _ = mom.g_mul_scalar_(self.momentum);
                    let _ = mom.g_add_(&update);
                    let _ = p.g_sub_(mom);
                } else {
                    let _ = p.g_sub_(&update);
                }
            }
        })
    }

    /// Named optimiser state tensors (`optimizer.ms.<param>` and, with momentum,
    /// `optimizer.mom.<param>`), for checkpoints.
    pub fn state(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::new();
        for (name, _, ms, mom) in &self.slots {
            out.push((format!("optimizer.ms.{name}"), ms.shallow_clone()));
            if self.momentum > 0.0 {
                out.push((format!("optimizer.mom.{name}"), mom.shallow_clone()));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Kind;

    #[test]
    fn matches_hand_computation() {
        // θ = [1, −2], loss = Σ c·θ² with c = [3, 0.5] → g = 2cθ.
        let p = Tensor::from_slice(&[1.0f64, -2.0]).set_requires_grad(true);
        let c = Tensor::from_slice(&[3.0f64, 0.5]);
        let mut opt = RmsProp::new(vec![("p".into(), p.shallow_clone())], 0.99, 0.1, 0.0);
        let lr = 0.01;
        let mut theta = [1.0f64, -2.0];
        let mut ms = [1.0f64, 1.0];
        for t in 1..=3 {
            let mut pp = p.shallow_clone();
            pp.zero_grad();
            (&p * &p * &c).sum(Kind::Double).backward();
            opt.step(lr, t);
            for i in 0..2 {
                let g = 2.0 * [3.0, 0.5][i] * theta[i];
                ms[i] = 0.99 * ms[i] + 0.01 * g * g;
                theta[i] -= lr * g / (ms[i] + 0.1).sqrt();
            }
            let got: Vec<f64> = Vec::try_from(&p.detach()).unwrap();
            for i in 0..2 {
                assert!(
                    (got[i] - theta[i]).abs() < 1e-14,
                    "{} vs {}",
                    got[i],
                    theta[i]
                );
            }
        }
        let ms_t: Vec<f64> = Vec::try_from(&opt.state()[0].1).unwrap();
        assert!((ms_t[0] - ms[0]).abs() < 1e-14);
    }

    #[test]
    fn bias_correction_makes_the_first_steps_lr_sized() {
        // loss = 100·θ (g = 100 every step): TF's ms = 1 gives a first step of ≈ 10 × lr;
        // with the correction ms/(1 − ρ^t) = g² from the first step, so every step ≈ lr.
        let steps = |correct: bool| -> Vec<f64> {
            let p = Tensor::from_slice(&[0.0f64]).set_requires_grad(true);
            let mut opt = RmsProp::new(vec![("p".into(), p.shallow_clone())], 0.99, 0.1, 0.0);
            if correct {
                opt.correct_bias();
            }
            let mut out = Vec::new();
            for t in 1..=3 {
                let mut pp = p.shallow_clone();
                pp.zero_grad();
                let before = f64::try_from(&p.detach()).unwrap();
                (&p * 100.0).sum(Kind::Double).backward();
                opt.step(0.01, t);
                out.push((before - f64::try_from(&p.detach()).unwrap()) / 0.01);
            }
            out
        };
        let (tf, corrected) = (steps(false), steps(true));
        let mut ms = 1.0f64;
        for got in &tf {
            ms = 0.99 * ms + 0.01 * 1e4;
            assert!((got - 100.0 / (ms + 0.1).sqrt()).abs() < 1e-9, "{tf:?}");
        }
        assert!(tf[0] > 9.9, "TF's first step is ≈ 10 lr: {tf:?}");
        for got in &corrected {
            assert!(
                (got - 100.0 / (1e4f64 + 0.1).sqrt()).abs() < 1e-9,
                "{corrected:?}"
            );
        }
    }

    #[test]
    fn scaled_prefix_steps_at_its_own_rate() {
        let a = Tensor::from_slice(&[1.0f64]).set_requires_grad(true);
        let b = Tensor::from_slice(&[1.0f64]).set_requires_grad(true);
        let named = vec![
            ("loss_weights.alpha".into(), a.shallow_clone()),
            ("net.w".into(), b.shallow_clone()),
        ];
        let mut opt = RmsProp::new(named, 0.99, 0.1, 0.0);
        opt.scale_lr("loss_weights.", 10.0);
        (&a + &b).sum(Kind::Double).backward(); // g = 1 for both
        opt.step(0.01, 1);
        let step = |t: &Tensor| 1.0 - f64::try_from(&t.detach()).unwrap();
        let plain = 0.01 / (0.99 + 0.01 + 0.1f64).sqrt();
        assert!((step(&b) - plain).abs() < 1e-14);
        assert!((step(&a) - 10.0 * plain).abs() < 1e-13);
    }

    #[test]
    fn momentum_matches_hand_computation() {
        let p = Tensor::from_slice(&[0.5f64]).set_requires_grad(true);
        let mut opt = RmsProp::new(vec![("p".into(), p.shallow_clone())], 0.9, 0.1, 0.5);
        let (mut theta, mut ms, mut mom) = (0.5f64, 1.0f64, 0.0f64);
        for _ in 0..3 {
            let mut pp = p.shallow_clone();
            pp.zero_grad();
            (&p * &p).sum(Kind::Double).backward();
            opt.step(0.1, 1);
            let g = 2.0 * theta;
            ms = 0.9 * ms + 0.1 * g * g;
            mom = 0.5 * mom + 0.1 * g / (ms + 0.1).sqrt();
            theta -= mom;
            assert!((f64::try_from(&p.detach()).unwrap() - theta).abs() < 1e-14);
        }
    }
}
