//! V-trace off-policy targets (thesis eq. 2-4…2-6, AGENT_SPEC §5.6), following DeepMind's
//! `vtrace.py`. Notation: T time steps, B batch elements, A actions; every input is time-major.
//! The returned targets are constants: the whole computation runs without gradient.

use tch::Tensor;

use crate::AgentError;

/// Truncation levels of the importance weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VTraceClips {
    /// ρ̄ in the paper: clip of ρ_t inside δ_t V (2-6).
    pub rho_bar: f64,
    /// c̄: clip of the trace coefficients c_i (2-6).
    pub c_bar: f64,
    /// ρ̄_pg: clip of ρ_s in the policy-gradient advantage (2-5).
    pub rho_bar_pg: f64,
}

impl Default for VTraceClips {
    fn default() -> Self {
        VTraceClips {
            rho_bar: 1.0,
            c_bar: 1.0,
            rho_bar_pg: 1.0,
        }
    }
}

/// V-trace outputs, [T, B], detached.
#[derive(Debug)]
pub struct VTraceReturns {
    /// v_s, the value targets (2-6).
    pub vs: Tensor,
    /// min(ρ̄_pg, ρ_s)·(r_s + γ_s v_{s+1} − V(x_s)), the policy-gradient advantages (2-5).
    pub pg_advantages: Tensor,
    /// log ρ_s = log π(a_s|x_s) − log μ(a_s|x_s).
    pub log_rhos: Tensor,
}

fn expect(what: &str, t: &Tensor, dims: &[i64]) -> Result<(), AgentError> {
    if t.size() != dims {
        return Err(AgentError::Shape {
            what: what.into(),
            expected: format!("{dims:?}"),
            got: format!("{:?}", t.size()),
        });
    }
    Ok(())
}

/// The size of `t`, which must have the named dimensions, e.g. "[T, B]".
fn dims_of(what: &str, t: &Tensor, names: &str) -> Result<Vec<i64>, AgentError> {
    let s = t.size();
    if s.len() != names.split(',').count() {
        return Err(AgentError::Shape {
            what: what.into(),
            expected: names.into(),
            got: format!("{s:?}"),
        });
    }
    Ok(s)
}

/// log π(a|x) of the taken actions: `logits` [T, B, A], `actions` i64 [T, B] → [T, B].
pub fn action_log_probs(logits: &Tensor, actions: &Tensor) -> Tensor {
    logits
        .log_softmax(-1, logits.kind())
        .gather(-1, &actions.unsqueeze(-1), false)
        .squeeze_dim(-1)
}

/// V-trace from behaviour (μ) and target (π) policy logits, as `vtrace.from_logits`.
///
/// * `behaviour_logits`, `target_logits`: [T, B, A] (μ and π)
/// * `actions`: i64 [T, B], a_s
/// * `discounts`: [T, B], γ_s = γ·(1 − done_s) (an episode end cuts bootstrap and trace)
/// * `rewards`: [T, B], r_s (already clipped)
/// * `values`: [T, B], V(x_s)
/// * `bootstrap_value`: `[B]`, V(x_T)
#[allow(clippy::too_many_arguments)] // mirrors vtrace.from_logits argument for argument
pub fn vtrace_from_logits(
    behaviour_logits: &Tensor,
    target_logits: &Tensor,
    actions: &Tensor,
    discounts: &Tensor,
    rewards: &Tensor,
    values: &Tensor,
    bootstrap_value: &Tensor,
    clips: VTraceClips,
) -> Result<VTraceReturns, AgentError> {
    let s = dims_of("target_logits", target_logits, "[T, B, A]")?;
    expect("behaviour_logits", behaviour_logits, &s)?;
    expect("actions", actions, &s[..2])?;
    tch::no_grad(|| {
        let log_rhos =
            action_log_probs(target_logits, actions) - action_log_probs(behaviour_logits, actions);
        vtrace_from_importance_weights(
            &log_rhos,
            discounts,
            rewards,
            values,
            bootstrap_value,
            clips,
        )
    })
}

/// V-trace from log importance weights log ρ_s [T, B] (`vtrace.from_importance_weights`).
/// Other arguments as in [`vtrace_from_logits`].
pub fn vtrace_from_importance_weights(
    log_rhos: &Tensor,
    discounts: &Tensor,
    rewards: &Tensor,
    values: &Tensor,
    bootstrap_value: &Tensor,
    clips: VTraceClips,
) -> Result<VTraceReturns, AgentError> {
    let s = dims_of("log_rhos", log_rhos, "[T, B]")?;
    expect("discounts", discounts, &s)?;
    expect("rewards", rewards, &s)?;
    expect("values", values, &s)?;
    expect("bootstrap_value", bootstrap_value, &s[1..])?;
    let t_len = s[0];
    tch::no_grad(|| {
        let kind = values.kind();
        let (log_rhos, discounts, rewards, values, bootstrap) = (
            log_rhos.detach().to_kind(kind),
            discounts.detach().to_kind(kind),
            rewards.detach().to_kind(kind),
            values.detach(),
            bootstrap_value.detach().to_kind(kind),
        );
        let rhos = log_rhos.exp(); // ρ_s = π/μ
        let clipped_rhos = rhos.clamp_max(clips.rho_bar); // min(ρ̄, ρ_s)
        let cs = rhos.clamp_max(clips.c_bar); // c_i = min(c̄, ρ_i)
                                              // V(x_{t+1}), bootstrapping from V(x_T) at the end: [T, B]
        let values_t_plus_1 =
            Tensor::cat(&[values.narrow(0, 1, t_len - 1), bootstrap.unsqueeze(0)], 0);
        // δ_t V = ρ_t (r_t + γ_t V(x_{t+1}) − V(x_t)) (2-6)
        let deltas = &clipped_rhos * (&rewards + &discounts * &values_t_plus_1 - &values);
        // v_s − V(x_s) = Σ_{t≥s} (Π_{i<t} γ_i c_i) δ_t, by the backward recursion
        // acc_s = δ_s + γ_s c_s acc_{s+1}, acc_T = 0 (2-6).
        let mut acc = bootstrap.zeros_like();
        let mut accs = Vec::with_capacity(t_len as usize);
        for t in (0..t_len).rev() {
            acc = deltas.get(t) + discounts.get(t) * cs.get(t) * &acc;
            accs.push(acc.shallow_clone());
        }
        accs.reverse();
        let vs = Tensor::stack(&accs, 0) + &values; // [T, B]
                                                    // v_{s+1}, with v_T = V(x_T)
        let vs_t_plus_1 = Tensor::cat(&[vs.narrow(0, 1, t_len - 1), bootstrap.unsqueeze(0)], 0);
        // min(ρ̄_pg, ρ_s)(r_s + γ_s v_{s+1} − V(x_s)) (2-5)
        let pg_advantages =
            rhos.clamp_max(clips.rho_bar_pg) * (&rewards + &discounts * &vs_t_plus_1 - &values);
        Ok(VTraceReturns {
            vs,
            pg_advantages,
            log_rhos,
        })
    })
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // the slow references read best with indices
mod tests {
    use super::*;
    use tch::{Device, Kind};

    /// Deliberately slow transcription of (2-6) with per-step discounts:
    /// v_s = V_s + Σ_{t=s}^{T−1} (Π_{i=s}^{t−1} γ_i c_i) δ_t.
    fn direct_sum(
        log_rhos: &[Vec<f64>],
        discounts: &[Vec<f64>],
        rewards: &[Vec<f64>],
        values: &[Vec<f64>],
        bootstrap: &[f64],
        clips: VTraceClips,
    ) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let t_len = log_rhos.len();
        let b = bootstrap.len();
        let v = |t: usize, j: usize| {
            if t < t_len {
                values[t][j]
            } else {
                bootstrap[j]
            }
        };
        let mut vs = vec![vec![0.0; b]; t_len];
        for j in 0..b {
            for s in 0..t_len {
                let mut total = v(s, j);
                for t in s..t_len {
                    let mut prod = 1.0;
                    for i in s..t {
                        prod *= discounts[i][j] * log_rhos[i][j].exp().min(clips.c_bar);
                    }
                    let rho = log_rhos[t][j].exp().min(clips.rho_bar);
                    let delta = rho * (rewards[t][j] + discounts[t][j] * v(t + 1, j) - v(t, j));
                    total += prod * delta;
                }
                vs[s][j] = total;
            }
        }
        let mut pg = vec![vec![0.0; b]; t_len];
        for j in 0..b {
            for s in 0..t_len {
                let next = if s + 1 < t_len {
                    vs[s + 1][j]
                } else {
                    bootstrap[j]
                };
                let rho = log_rhos[s][j].exp().min(clips.rho_bar_pg);
                pg[s][j] = rho * (rewards[s][j] + discounts[s][j] * next - values[s][j]);
            }
        }
        (vs, pg)
    }

    fn to_t(x: &[Vec<f64>]) -> Tensor {
        let flat: Vec<f64> = x.iter().flatten().copied().collect();
        Tensor::from_slice(&flat).view([x.len() as i64, x[0].len() as i64])
    }

    fn to_v(t: &Tensor) -> Vec<Vec<f64>> {
        let s = t.size();
        let flat: Vec<f64> = Vec::try_from(t.reshape([-1])).unwrap();
        flat.chunks(s[1] as usize).map(|c| c.to_vec()).collect()
    }

    /// A tiny deterministic generator so the test inputs are fixed.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn matches_direct_sum_where_clips_bind() {
        let clips = VTraceClips {
            rho_bar: 3.7,
            c_bar: 1.0,
            rho_bar_pg: 2.2,
        };
        for &(t_len, b) in &[(1usize, 1usize), (5, 3), (17, 4)] {
            let mut g = Lcg(42 + t_len as u64);
            // ρ spread log-uniformly over [0.08, 12] (golden-ratio sequence, so every range
            // is hit: some ρ above ρ̄ = 3.7, between ρ̄_pg and ρ̄, and far below c̄ = 1)
            let (lo, hi) = ((0.08f64).ln(), (12.0f64).ln());
            let log_rhos: Vec<Vec<f64>> = (0..t_len)
                .map(|t| {
                    (0..b)
                        .map(|j| lo + ((t * b + j) as f64 * 0.618_034 + 0.1).fract() * (hi - lo))
                        .collect()
                })
                .collect();
            // per-batch discount levels, with episode ends (γ_t = 0) inside the trajectory
            let gammas: Vec<f64> = (0..b).map(|j| 0.9 + 0.03 * j as f64).collect();
            let discounts: Vec<Vec<f64>> = (0..t_len)
                .map(|t| {
                    (0..b)
                        .map(|j| if (t + j) % 4 == 2 { 0.0 } else { gammas[j] })
                        .collect()
                })
                .collect();
            let rewards: Vec<Vec<f64>> = (0..t_len)
                .map(|_| (0..b).map(|_| g.next() * 2.0 - 1.0).collect())
                .collect();
            let values: Vec<Vec<f64>> = (0..t_len)
                .map(|_| (0..b).map(|_| g.next() * 4.0 - 2.0).collect())
                .collect();
            let bootstrap: Vec<f64> = (0..b).map(|_| g.next()).collect();
            let spread: Vec<f64> = log_rhos.iter().flatten().map(|l| l.exp()).collect();
            if t_len * b > 10 {
                assert!(
                    spread.iter().any(|&r| r > 3.7)
                        && spread.iter().any(|&r| (2.2..3.7).contains(&r))
                );
                assert!(spread.iter().any(|&r| r < 0.2));
            }
            let out = vtrace_from_importance_weights(
                &to_t(&log_rhos),
                &to_t(&discounts),
                &to_t(&rewards),
                &to_t(&values),
                &Tensor::from_slice(&bootstrap),
                clips,
            )
            .unwrap();
            let (vs, pg) = direct_sum(&log_rhos, &discounts, &rewards, &values, &bootstrap, clips);
            for (got, want) in [(to_v(&out.vs), vs), (to_v(&out.pg_advantages), pg)] {
                for (g_row, w_row) in got.iter().zip(&want) {
                    for (a, b) in g_row.iter().zip(w_row) {
                        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
                    }
                }
            }
        }
    }

    #[test]
    fn on_policy_equals_n_step_returns() {
        // π = μ: v_s = Σ_{t=s}^{T−1} (Π_{i<t} γ_i) r_t + (Π γ) V(x_T), the n-step Bellman target.
        let _rng = crate::tests::exclusive();
        let (t_len, b) = (6usize, 2usize);
        let logits = Tensor::randn([t_len as i64, b as i64, 4], (Kind::Double, Device::Cpu));
        let actions = Tensor::from_slice(&[0i64, 1, 2, 3, 0, 1, 2, 3, 1, 1, 0, 2])
            .view([t_len as i64, b as i64]);
        let rewards = Tensor::randn([t_len as i64, b as i64], (Kind::Double, Device::Cpu));
        let values = Tensor::randn([t_len as i64, b as i64], (Kind::Double, Device::Cpu));
        let disc_v: Vec<Vec<f64>> = (0..t_len)
            .map(|t| {
                (0..b)
                    .map(|j| if t == 3 && j == 1 { 0.0 } else { 0.97 })
                    .collect()
            })
            .collect();
        let bootstrap = Tensor::from_slice(&[0.5f64, -1.5]);
        let out = vtrace_from_logits(
            &logits,
            &logits,
            &actions,
            &to_t(&disc_v),
            &rewards,
            &values,
            &bootstrap,
            VTraceClips::default(),
        )
        .unwrap();
        let r = to_v(&rewards);
        let boot: Vec<f64> = Vec::try_from(&bootstrap).unwrap();
        let vs = to_v(&out.vs);
        for j in 0..b {
            for s in 0..t_len {
                let mut ret = 0.0;
                let mut disc = 1.0;
                for t in s..t_len {
                    ret += disc * r[t][j];
                    disc *= disc_v[t][j];
                }
                ret += disc * boot[j];
                assert!(
                    (vs[s][j] - ret).abs() < 1e-9,
                    "s={s} j={j}: {} vs {ret}",
                    vs[s][j]
                );
            }
        }
        assert!(f64::try_from(out.log_rhos.abs().max()).unwrap() < 1e-12);
    }

    #[test]
    fn wrong_shapes_are_named() {
        let z = Tensor::zeros([3, 2], (Kind::Float, Device::Cpu));
        let err = vtrace_from_importance_weights(
            &z,
            &z,
            &z.narrow(0, 0, 2),
            &z,
            &Tensor::zeros([2], (Kind::Float, Device::Cpu)),
            VTraceClips::default(),
        )
        .unwrap_err();
        assert!(err.to_string().contains("rewards"), "{err}");
        let err = vtrace_from_importance_weights(
            &z,
            &z,
            &z,
            &z,
            &Tensor::zeros([3], (Kind::Float, Device::Cpu)),
            VTraceClips::default(),
        )
        .unwrap_err();
        assert!(err.to_string().contains("bootstrap_value"), "{err}");
    }
}
