//! Every loss of the thesis as one function: the IMPALA terms (4-6), the auxiliary terms
//! (4-1…4-4) and the combinations (4-7…4-9). IMPALA terms are sums over time and batch
//! (scalable_agent) or means; auxiliary terms are means over samples (1/N in the thesis).

use tch::{Kind, Tensor};

use crate::vtrace::action_log_probs;

/// Sum or mean over every element, per `sum` (the `sum_losses` switch).
fn reduce(x: &Tensor, sum: bool) -> Tensor {
    if sum {
        x.sum(x.kind())
    } else {
        x.mean(x.kind())
    }
}

/// Policy-gradient term of (4-6) / gradient (2-5): `Σ −log π(a_s|x_s) · A_s`.
/// `target_logits` [T, B, A], `actions` i64 [T, B], `pg_advantages` [T, B] (constants).
pub fn policy_gradient_loss(
    target_logits: &Tensor,
    actions: &Tensor,
    pg_advantages: &Tensor,
    sum: bool,
) -> Tensor {
    let log_pi = action_log_probs(target_logits, actions); // [T, B]
    reduce(&(-log_pi * pg_advantages.detach()), sum)
}

/// Baseline term of (4-6) / gradient (2-4) without λ_V: `½ Σ (v_s − V(x_s))²`.
/// `vs` [T, B] (constants), `values` [T, B].
pub fn baseline_loss(vs: &Tensor, values: &Tensor, sum: bool) -> Tensor {
    reduce(&((vs.detach() - values).square() * 0.5), sum)
}

/// Entropy term of (4-6) / gradient (2-7) without λ_H: `Σ_s Σ_a π log π` (minus the entropy,
/// so minimising it raises the entropy). `logits` [T, B, A].
pub fn entropy_loss(logits: &Tensor, sum: bool) -> Tensor {
    let log_pi = logits.log_softmax(-1, logits.kind()); // [T, B, A]
    let neg_entropy = (log_pi.exp() * &log_pi).sum_dim_intlist(-1, false, logits.kind()); // [T, B]
    reduce(&neg_entropy, sum)
}

/// Mean policy entropy `−Σ_a π log π` over [T, B] (for logging).
pub fn mean_entropy(logits: &Tensor) -> Tensor {
    let log_pi = logits.log_softmax(-1, logits.kind());
    -(log_pi.exp() * &log_pi)
        .sum_dim_intlist(-1, false, logits.kind())
        .mean(logits.kind())
}

/// How much the policy depends on the state over a batch (for logging): the mutual
/// information between the batch's states and the action, `H(π̄) − mean_s H(π_s)` =
/// `mean_s KL(π_s ‖ π̄)` with π̄ the batch's mean policy. 0 when every state gets the same
/// action distribution (a policy blind to its input); at most ln A. `logits` [T, B, A].
pub fn policy_state_information(logits: &Tensor) -> Tensor {
    let pi = logits
        .log_softmax(-1, Kind::Double)
        .exp()
        .reshape([-1, *logits.size().last().unwrap()]);
    let mean = pi.mean_dim(0, true, Kind::Double);
    let entropy =
        |p: &Tensor| -(p * p.clamp_min(1e-300).log()).sum_dim_intlist(-1, false, Kind::Double);
    entropy(&mean).mean(Kind::Double) - entropy(&pi).mean(Kind::Double)
}

/// Position part of (4-1) without λ_p: `1/N Σ_t ‖p_t − p̂_t‖²` (squared residual summed over
/// x, y, z per sample). `pred`, `target` [T, B, 3], both already divided by 100.
pub fn position_loss(pred: &Tensor, target: &Tensor) -> Tensor {
    (target - pred)
        .square()
        .sum_dim_intlist(-1, false, pred.kind())
        .mean(pred.kind())
}

/// Orientation part of (4-1) without λ_q: `−1/N Σ_t q_t log q̂_t` with one-hot q_t over the
/// yaw bins. `logits` [T, B, Y], `bins` i64 [T, B].
pub fn yaw_loss(logits: &Tensor, bins: &Tensor) -> Tensor {
    -action_log_probs(logits, bins).mean(logits.kind())
}

/// Consistent position estimation (4-2) without λ_ce:
/// `1/N Σ_t ‖(p_t − p_{t−1}) − (p̂_t − p̂_{t−1})‖²` over the valid pairs.
/// `pred`, `target` [T+1, B, 3] (/100); `valid` [T, B] (bool or 0/1): pair (t, t+1) counts only
/// when step t+1 is in the same episode and level as step t. Zero when no pair is valid.
pub fn consistency_loss(pred: &Tensor, target: &Tensor, valid: &Tensor) -> Tensor {
    let t1 = pred.size()[0];
    let kind = pred.kind();
    let d_pred = pred.narrow(0, 1, t1 - 1) - pred.narrow(0, 0, t1 - 1); // [T, B, 3]
    let d_true = target.narrow(0, 1, t1 - 1) - target.narrow(0, 0, t1 - 1); // [T, B, 3]
    let sq = (d_true - d_pred).square().sum_dim_intlist(-1, false, kind); // [T, B]
    let w = valid.to_kind(kind);
    (sq * &w).sum(kind) / w.sum(kind).clamp_min(1.0)
}

/// Local-map prediction (4-3) without λ_M: `1/N Σ_t ‖M − M̂‖²`, the element-wise squared
/// difference summed over all S² pixels per sample. `pred` (sigmoid), `target` [T, B, S²].
pub fn map_loss(pred: &Tensor, target: &Tensor) -> Tensor {
    (target - pred)
        .square()
        .sum_dim_intlist(-1, false, pred.kind())
        .mean(pred.kind())
}

/// Reward prediction (4-4) without λ_r: `−1/N Σ_t r_t log r̂_t`, two classes {zero, positive}.
/// `logits` [T, B, 2] (output at step t), `next_rewards` [T, B] raw rewards of transition
/// t → t+1; class 1 iff the reward is > 0.
pub fn reward_loss(logits: &Tensor, next_rewards: &Tensor) -> Tensor {
    let classes = next_rewards.gt(0.0).to_kind(Kind::Int64); // [T, B]
    -action_log_probs(logits, &classes).mean(logits.kind())
}

/// (4-4) with both classes at equal weight: `½ (CE over the positive samples / their count +
/// CE over the zero samples / their count)`, the expectation of UNREAL's sampling of rewarding
/// and non-rewarding steps half and half (Jaderberg et al. 2017, §3.2). A batch without
/// positives gives the plain mean. Shapes as [`reward_loss`].
pub fn balanced_reward_loss(logits: &Tensor, next_rewards: &Tensor) -> Tensor {
    let positive = next_rewards.gt(0.0); // [T, B]
    let ce = -action_log_probs(logits, &positive.to_kind(Kind::Int64)); // [T, B]
    let kind = logits.kind();
    let pos = positive.to_kind(kind);
    let neg = positive.logical_not().to_kind(kind);
    let (n_pos, n_neg) = (pos.sum(kind), neg.sum(kind));
    let mean_pos = (&ce * &pos).sum(kind) / n_pos.clamp_min(1.0);
    let mean_neg = (&ce * &neg).sum(kind) / n_neg.clamp_min(1.0);
    let both = n_pos.gt(0.0).logical_and(&n_neg.gt(0.0));
    // Both classes present: ½ each; one missing: the plain mean.
    ((&mean_pos + &mean_neg) * 0.5).where_self(&both, &ce.mean(kind))
}

/// The reward-prediction target over `k` transitions: 1 at step t when a reward > 0 comes in
/// transitions t → t+1 … t+k−1 → t+k of the same episode, else 0. `next_rewards` [T, B] as in
/// [`reward_loss`]; `next_dones` [T, B] true where transition t → t+1 ended the episode. The
/// unroll's last k − 1 steps see only the transitions left in it. k ≤ 1: the thesis's target.
pub fn reward_within(next_rewards: &Tensor, next_dones: &Tensor, k: i64) -> Tensor {
    let t = next_rewards.size()[0];
    let positive = next_rewards.gt(0.0); // [T, B]
    let ahead = |x: &Tensor, j: i64, fill: bool| {
        let pad = x.narrow(0, 0, j).full_like(i64::from(fill)); // [j, B] bool
        Tensor::cat(&[x.narrow(0, j, t - j), pad], 0) // row i: x[i + j]
    };
    let mut hit = positive.shallow_clone();
    let mut open = next_dones.logical_not(); // the episode goes on after transition i
    for j in 1..k.min(t) {
        hit = hit.logical_or(&open.logical_and(&ahead(&positive, j, false)));
        open = open.logical_and(&ahead(next_dones, j, true).logical_not());
    }
    hit.to_kind(next_rewards.kind())
}

/// Fixed weighting (4-7)/(4-8): `L_base + Σ_i λ_i L_i`. `aux`: pairs (λ_i, L_i).
pub fn fixed_weighting(base: &Tensor, aux: &[(f64, &Tensor)]) -> Tensor {
    aux.iter()
        .fold(base.shallow_clone(), |acc, (lambda, l)| acc + *l * *lambda)
}

/// Learned weighting (4-9): `L_base e^{−α} + α + Σ_i (L_i e^{−β_i} + β_i)` with α, β_i
/// trainable log-variances (scalars). `aux`: pairs (β_i, L_i).
pub fn learned_weighting(base: &Tensor, alpha: &Tensor, aux: &[(&Tensor, &Tensor)]) -> Tensor {
    learned_aux_weighting(&(base * (-alpha).exp() + alpha), aux)
}

/// (4-9) with L_base at weight 1: `L_base + Σ_i (L_i e^{−β_i} + β_i)` (`learn_alpha = false`;
/// with no auxiliary pair this is eq. 4-5 alone, plain IMPALA).
pub fn learned_aux_weighting(base: &Tensor, aux: &[(&Tensor, &Tensor)]) -> Tensor {
    aux.iter().fold(base.shallow_clone(), |acc, (beta, l)| {
        acc + *l * (-*beta).exp() + *beta
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    fn t(v: &[f64], dims: &[i64]) -> Tensor {
        Tensor::from_slice(v).view(dims)
    }
    fn val(x: &Tensor) -> f64 {
        f64::try_from(x).unwrap()
    }

    #[test]
    fn learned_weighting_by_hand() {
        // L_base = 2, α = 0.5; L_1 = 3, β_1 = −1; L_2 = 0.25, β_2 = 2.
        let base = t(&[2.0], &[]);
        let alpha = t(&[0.5], &[]);
        let (l1, b1, l2, b2) = (
            t(&[3.0], &[]),
            t(&[-1.0], &[]),
            t(&[0.25], &[]),
            t(&[2.0], &[]),
        );
        let got = val(&learned_weighting(&base, &alpha, &[(&b1, &l1), (&b2, &l2)]));
        let want =
            2.0 * (-0.5f64).exp() + 0.5 + 3.0 * 1.0f64.exp() - 1.0 + 0.25 * (-2.0f64).exp() + 2.0;
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        // ∂L/∂β_1 = 1 − L_1 e^{−β_1}: zero at β = log L (the optimum of the uncertainty weight).
        let beta = t(&[3.0f64.ln()], &[]).set_requires_grad(true);
        learned_weighting(&base, &alpha, &[(&beta, &l1)]).backward();
        assert!(val(&beta.grad()).abs() < 1e-12);
        let got = val(&fixed_weighting(&base, &[(0.5, &l1), (2.0, &l2)]));
        assert!((got - (2.0 + 1.5 + 0.5)).abs() < 1e-12);
    }

    #[test]
    fn auxiliary_losses_by_hand() {
        // 2 samples (T=1, B=2).
        let pred = t(&[1.0, 2.0, 0.0, 0.5, 0.5, 0.5], &[1, 2, 3]);
        let target = t(&[1.5, 2.0, 1.0, 0.5, 0.0, 0.5], &[1, 2, 3]);
        assert!((val(&position_loss(&pred, &target)) - (0.25 + 1.0 + 0.25) / 2.0).abs() < 1e-12);
        assert!((val(&map_loss(&pred, &target)) - 1.5 / 2.0).abs() < 1e-12);
        let logits = t(&[0.0, 1.0, 2.0, 0.0], &[1, 2, 2]);
        let next_r = t(&[0.0, 3.0], &[1, 2]);
        let lse = |a: f64, b: f64| (a.exp() + b.exp()).ln();
        let want = ((lse(0.0, 1.0) - 0.0) + (lse(2.0, 0.0) - 0.0)) / 2.0;
        assert!((val(&reward_loss(&logits, &next_r)) - want).abs() < 1e-12);
        let bins = Tensor::from_slice(&[1i64, 0]).view([1, 2]);
        let want = ((lse(0.0, 1.0) - 1.0) + (lse(2.0, 0.0) - 2.0)) / 2.0;
        assert!((val(&yaw_loss(&logits, &bins)) - want).abs() < 1e-12);
    }

    #[test]
    fn reward_within_looks_k_transitions_ahead_and_stops_at_episode_ends() {
        // One column, T = 6: rewards of transitions 0→1 … 5→6; the episode ends at 3→4.
        let r = Tensor::from_slice(&[0f32, 0., 1., 0., 0., 1.]).view([6, 1]);
        let d = Tensor::from_slice(&[false, false, false, true, false, false]).view([6, 1]);
        let got = |k| Vec::<f32>::try_from(reward_within(&r, &d, k).view([-1])).unwrap();
        assert_eq!(got(1), [0., 0., 1., 0., 0., 1.]); // the thesis's target
        assert_eq!(got(0), got(1)); // k ≤ 1 is the one-step target (the marginals' default)
        assert_eq!(got(2), [0., 1., 1., 0., 1., 1.]);
        assert_eq!(got(3), [1., 1., 1., 0., 1., 1.]); // step 3's episode ends before step 5's reward
        assert_eq!(got(100), [1., 1., 1., 0., 1., 1.]);
    }

    #[test]
    fn balanced_reward_loss_weighs_each_class_by_its_own_count() {
        // 4 samples (T=2, B=2), one positive: ½ CE(positive) + ½ mean CE(the three zeros).
        let logits = t(&[0.0, 1.0, 2.0, 0.0, 0.5, 0.5, 1.0, -1.0], &[2, 2, 2]);
        let next_r = t(&[0.0, 1.0, 0.0, 0.0], &[2, 2]);
        let lse = |a: f64, b: f64| (a.exp() + b.exp()).ln();
        let ce = [
            lse(0.0, 1.0) - 0.0,
            lse(2.0, 0.0) - 0.0, // the positive
            lse(0.5, 0.5) - 0.5,
            lse(1.0, -1.0) - 1.0,
        ];
        let want = 0.5 * ce[1] + 0.5 * (ce[0] + ce[2] + ce[3]) / 3.0;
        assert!((val(&balanced_reward_loss(&logits, &next_r)) - want).abs() < 1e-12);
        // No positive in the batch: the plain mean, as reward_loss.
        let zeros = t(&[0.0; 4], &[2, 2]);
        let plain = val(&reward_loss(&logits, &zeros));
        assert!((val(&balanced_reward_loss(&logits, &zeros)) - plain).abs() < 1e-12);
    }

    #[test]
    fn consistency_masks_pairs() {
        // T+1 = 3, B = 1, positions along x only.
        let pred = t(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 5.0, 0.0, 0.0], &[3, 1, 3]);
        let target = t(&[0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0], &[3, 1, 3]);
        // pair 0: Δtrue 2, Δpred 1 → 1; pair 1: Δtrue 0, Δpred 4 → 16
        let all = Tensor::ones([2, 1], (Kind::Bool, Device::Cpu));
        assert!((val(&consistency_loss(&pred, &target, &all)) - 8.5).abs() < 1e-12);
        let first_only = Tensor::from_slice(&[true, false]).view([2, 1]);
        assert!((val(&consistency_loss(&pred, &target, &first_only)) - 1.0).abs() < 1e-12);
        let none = Tensor::zeros([2, 1], (Kind::Bool, Device::Cpu));
        assert_eq!(val(&consistency_loss(&pred, &target, &none)), 0.0);
    }

    #[test]
    fn impala_terms_by_hand() {
        let logits = t(&[0.0, 0.0, 1.0, 0.0], &[2, 1, 2]);
        let actions = Tensor::from_slice(&[0i64, 1]).view([2, 1]);
        let adv = t(&[1.0, -2.0], &[2, 1]);
        let lse = (1.0f64.exp() + 1.0).ln();
        let want = -((0.5f64).ln() * 1.0 + (0.0 - lse) * -2.0);
        assert!((val(&policy_gradient_loss(&logits, &actions, &adv, true)) - want).abs() < 1e-12);
        assert!(
            (val(&policy_gradient_loss(&logits, &actions, &adv, false)) - want / 2.0).abs() < 1e-12
        );
        let vs = t(&[1.0, 2.0], &[2, 1]);
        let v = t(&[0.0, 4.0], &[2, 1]);
        assert!((val(&baseline_loss(&vs, &v, true)) - 0.5 * (1.0 + 4.0)).abs() < 1e-12);
        let p1 = 1.0f64.exp() / (1.0f64.exp() + 1.0);
        let want = 2.0 * 0.5f64.ln() * 0.5 + (p1 * p1.ln() + (1.0 - p1) * (1.0 - p1).ln());
        assert!((val(&entropy_loss(&logits, true)) - want).abs() < 1e-12);
        assert!((val(&mean_entropy(&logits)) + want / 2.0).abs() < 1e-12);
    }
    #[test]
    fn policy_state_information_is_zero_for_a_blind_policy_and_ln2_for_two_opposite_ones() {
        let same = Tensor::from_slice(&[0.3f32, -1.0, 2.0, 0.3, -1.0, 2.0]).view([2, 1, 3]);
        assert!(val(&policy_state_information(&same)).abs() < 1e-9);
        // Two states, each certain of a different action: I = ln 2.
        let opposite = Tensor::from_slice(&[50.0f32, -50.0, -50.0, 50.0]).view([1, 2, 2]);
        assert!((val(&policy_state_information(&opposite)) - 2f64.ln()).abs() < 1e-9);
        // Partly state-dependent: strictly between.
        let some = Tensor::from_slice(&[1.0f32, 0.0, 0.0, 1.0]).view([2, 1, 2]);
        let i = val(&policy_state_information(&some));
        assert!(i > 0.01 && i < 2f64.ln(), "{i}");
    }
}
