//! Agent configuration: which auxiliary modules exist, how losses are weighted, and every
//! IMPALA hyper-parameter, with thesis Table 5-4 / scalable_agent defaults. Parsed and
//! validated here, before any tensor is built ("parse, then build").

use crate::AgentError;

/// Which auxiliary tasks (thesis §4-2) are switched on.
///
/// All `false` is plain IMPALA: no auxiliary modules are built at all and the core LSTM sees
/// `[encoder 256, one-hot previous action, clipped previous reward]` only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AuxSet {
    /// Pose estimation (eq. 4-1): position (3-D, /100) regression and 12-bin yaw classification.
    pub pose: bool,
    /// Consistent position estimation (eq. 4-2) on consecutive position differences.
    pub consistency: bool,
    /// Local map prediction (eq. 4-3), S×S occupancy excerpt.
    pub map: bool,
    /// Reward prediction (eq. 4-4): {zero, positive} class of the next reward.
    pub reward: bool,
}

impl AuxSet {
    /// Plain IMPALA: no auxiliary task.
    pub const fn none() -> Self {
        AuxSet {
            pose: false,
            consistency: false,
            map: false,
            reward: false,
        }
    }

    /// Full IMPALA-LM: every auxiliary task.
    pub const fn all() -> Self {
        AuxSet {
            pose: true,
            consistency: true,
            map: true,
            reward: true,
        }
    }

    /// Whether the pose LSTM (and its position/yaw/reward heads) exists: it serves the pose,
    /// consistency and reward tasks (Appendix A D/E).
    pub fn has_pose_module(&self) -> bool {
        self.pose || self.consistency || self.reward
    }

    /// Whether any auxiliary task is on.
    pub fn any(&self) -> bool {
        self.has_pose_module() || self.map
    }
}

impl Default for AuxSet {
    fn default() -> Self {
        AuxSet::all()
    }
}

/// Auxiliary weights λ: those of eq. (4-8) with fixed weighting; with learned weighting a
/// constant factor on each term before its learned weight, `e^{−β_i} λ_i L_i + β_i` (all 1 is
/// eq. 4-9 as written; the β_i can undo a λ_i ≠ 1 only at their own slow rate). A term whose
/// task is off is ignored. A run's config file holds them as its `[lambdas]` table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AuxLambdas {
    /// λ_p, position MSE (4-1).
    pub position: f64,
    /// λ_q, yaw cross-entropy (4-1).
    pub yaw: f64,
    /// λ_ce, consistency MSE (4-2).
    pub consistency: f64,
    /// λ_M, local-map MSE (4-3).
    pub map: f64,
    /// λ_r, reward cross-entropy (4-4).
    pub reward: f64,
}

impl AuxLambdas {
    /// Each λ with its config-file name (`lambdas.map`, …), for validation messages.
    pub fn named(&self) -> [(&'static str, f64); 5] {
        [
            ("lambdas.position", self.position),
            ("lambdas.yaw", self.yaw),
            ("lambdas.consistency", self.consistency),
            ("lambdas.map", self.map),
            ("lambdas.reward", self.reward),
        ]
    }
}

impl Default for AuxLambdas {
    /// All 1.0, as in thesis §5-3 ("the fixed weights are set equal to one").
    fn default() -> Self {
        AuxLambdas {
            position: 1.0,
            yaw: 1.0,
            consistency: 1.0,
            map: 1.0,
            reward: 1.0,
        }
    }
}

/// How the auxiliary losses are combined with the IMPALA loss.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Weighting {
    /// Eq. (4-8): `L = L_IMPALA + Σ_i λ_i L_i` (λ from [`AgentConfig::lambdas`]).
    Fixed,
    /// Eq. (4-9): `L = L_IMPALA e^{-α} + α + Σ_i (L_i e^{-β_i} + β_i)`, α and β_i trainable
    /// log-variances, initialised at 0 and trained by the same optimiser.
    Learned,
}

impl Default for Weighting {
    /// Learned: the thesis uses learned weights for every evaluation after §5-3.
    fn default() -> Self {
        Weighting::Learned
    }
}

/// How the auxiliary terms (means over the N = T·B samples of a batch, eq. 4-1…4-4) are scaled
/// against the IMPALA terms (sums over the N samples when `sum_losses`). The factor multiplies
/// each auxiliary term before its weight λ_i or e^{−β_i}.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AuxScale {
    /// Factor 1: the means as the thesis writes them. A sample's auxiliary share against its RL
    /// share is then 1/N, so it changes with B·T (1/1600 at 16 × 100, 1/160 at 8 × 20).
    #[default]
    Mean,
    /// Factor N / 1600: the per-sample balance the thesis had at its 16 × 100 batch, at any B·T
    /// (identical to `Mean` at 16 × 100).
    Thesis,
    /// Factor N: auxiliary terms summed over the batch like the RL terms (per-sample weight 1).
    Sum,
}

/// Samples per batch of the thesis's Table 5-4 (B = 16, T = 100), the reference of
/// [`AuxScale::Thesis`].
pub const THESIS_BATCH_SAMPLES: f64 = 1600.0;

impl AuxScale {
    /// The factor applied to an auxiliary mean over `samples` = T·B samples.
    pub fn factor(self, samples: i64) -> f64 {
        match self {
            AuxScale::Mean => 1.0,
            AuxScale::Thesis => samples as f64 / THESIS_BATCH_SAMPLES,
            AuxScale::Sum => samples as f64,
        }
    }
}

/// Reward clipping of the V-trace rewards and the reward input (AGENT_SPEC §5.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardClipping {
    /// `clip(r, −1, 1)` (scalable_agent default).
    AbsOne,
    /// `s = tanh(r/5); 5·(0.3·s if r < 0 else s)`.
    SoftAsymmetric,
}

/// Layer widths of the network. The default is Appendix A; tests use tiny sizes so that
/// double-precision gradient checks stay fast.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetSizes {
    /// Output channels of the three encoder sections (Appendix A B: 16, 32, 32).
    pub channels: [i64; 3],
    /// Residual blocks per section (2).
    pub res_blocks: usize,
    /// Encoder fully connected width (256).
    pub encoder_out: i64,
    /// Core LSTM width (256).
    pub core_hidden: i64,
    /// Pose LSTM width (128).
    pub pose_hidden: i64,
    /// Hidden layer of the position head (128).
    pub position_hidden: i64,
    /// Hidden layer of the reward head (64).
    pub reward_hidden: i64,
    /// Width of both hidden layers of the local-map decoder (256).
    pub map_hidden: i64,
    /// Number of yaw bins (12 bins of 30°).
    pub yaw_bins: i64,
}

impl Default for NetSizes {
    fn default() -> Self {
        NetSizes {
            channels: [16, 32, 32],
            res_blocks: 2,
            encoder_out: 256,
            core_hidden: 256,
            pose_hidden: 128,
            position_hidden: 128,
            reward_hidden: 64,
            map_hidden: 256,
            yaw_bins: 12,
        }
    }
}

/// Everything the network, the losses and the optimiser need. `Default` is thesis Table 5-4
/// (which is scalable_agent's defaults, AGENT_SPEC §1) with every auxiliary task on.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    /// Auxiliary tasks; default all on (IMPALA-LM).
    pub aux: AuxSet,
    /// Auxiliary weighting, default learned (4-9).
    pub weighting: Weighting,
    /// The λ_i of the auxiliary terms (see [`AuxLambdas`]); default all 1.
    pub lambdas: AuxLambdas,
    /// Scale of the auxiliary terms against the IMPALA terms; default `Mean` (as written).
    pub aux_scale: AuxScale,
    /// With learned weighting: also learn α on L_IMPALA (eq. 4-9 as written, default). `false`
    /// keeps L_IMPALA at weight 1 and learns only the β_i. Without auxiliary tasks there is no α
    /// in either case: plain IMPALA optimises eq. (4-5).
    pub learn_alpha: bool,
    /// Reward prediction weighs its two classes equally
    /// ([`crate::losses::balanced_reward_loss`]); default false (the plain mean of (4-4)).
    pub reward_balance: bool,
    /// Transitions the reward-prediction target looks ahead ([`crate::losses::reward_within`]);
    /// 1 = the thesis's next transition.
    pub reward_horizon: i64,
    /// Learning rate of α and β_i as a multiple of the network's (annealed together); default 1.
    pub loss_weights_lr_scale: f64,
    /// Learning rate of the value head (`heads.baseline.*`) as a multiple of the network's;
    /// default 1 (the thesis). Its RMSProp steps are ≈ lr whatever λ_V, so only this moves it
    /// faster.
    pub baseline_lr_scale: f64,
    /// Learning rate of the recurrent core (`core.*`) as a multiple of the network's; default 1
    /// (the thesis). Only RL gradients reach the core and they are small, so with ε = 0.1 its
    /// RMSProp steps are plain SGD, ≈ 1 % of the normalised parts' (`tools/optim_regime.py`).
    pub core_lr_scale: f64,
    /// Number of discrete actions (6, thesis Table 5-3).
    pub num_actions: i64,
    /// Observation height in pixels (72).
    pub obs_height: i64,
    /// Observation width in pixels (96).
    pub obs_width: i64,
    /// Side S of the local-map excerpt, S×S cells (20, Table 5-2).
    pub map_size: i64,
    /// Discount γ (0.99).
    pub discount: f64,
    /// λ_V, baseline loss scale (0.5).
    pub baseline_cost: f64,
    /// λ_H, entropy loss scale (0.00025).
    pub entropy_cost: f64,
    /// λ_π, policy loss scale (1.0).
    pub policy_cost: f64,
    /// ρ̄, clip of the importance weights inside δ_t (1.0).
    pub rho_bar: f64,
    /// c̄, clip of the trace coefficients (1.0).
    pub c_bar: f64,
    /// ρ̄_pg, clip of the policy-gradient importance weights (1.0).
    pub rho_bar_pg: f64,
    /// Reward clipping (abs_one).
    pub reward_clipping: RewardClipping,
    /// Base learning rate (0.00048), annealed linearly by [`crate::lr_at`].
    pub learning_rate: f64,
    /// RMSProp decay (0.99).
    pub rmsprop_decay: f64,
    /// RMSProp ε, inside the square root (0.1).
    pub rmsprop_epsilon: f64,
    /// RMSProp momentum (0.0).
    pub rmsprop_momentum: f64,
    /// Mean square from 0 with Adam's bias correction instead of TF's start at 1 (false).
    pub rmsprop_bias_correction: bool,
    /// Optional global-norm gradient clipping; `None` (scalable_agent has none).
    pub grad_clip_norm: Option<f64>,
    /// `true`: IMPALA terms are sums over time and batch (scalable_agent); `false`: means.
    /// Auxiliary terms are means over samples (1/N in eq. 4-1…4-4), times [`AuxScale::factor`].
    pub sum_losses: bool,
    /// Channels-last memory layout for the convolution stack (faster with oneDNN on CPU).
    pub channels_last: bool,
    /// Run the encoder's convolutions and linear layer in bfloat16 (LSTMs, heads, losses and
    /// the optimiser stay in the parameter precision).
    pub bf16: bool,
    /// Initial bias of the position head's three ReLU outputs (in position units, game
    /// units / 100). Default 1: every output starts active. 0 is the Sonnet init, under which an
    /// output whose pre-activation starts negative for all inputs stays dead (docs/RESULTS.md).
    pub position_bias: f64,
    /// Normalise each encoder output vector to zero mean and unit variance (a LayerNorm without
    /// trainable scale or shift) before the core, pose LSTM and map read it. Default false (the
    /// thesis): at initialisation the residual stack's output has norm ≈ 225 and the LSTMs'
    /// gate pre-activations sd ≈ 8, saturated (docs/RESULTS.md, session 14).
    pub encoder_layer_norm: bool,
    /// The policy and baseline heads read the encoder's output beside the core's (a skip
    /// connection past the core LSTM). Default false (Appendix A: the core's output alone);
    /// the core barely trains under the thesis's optimiser (docs/RESULTS.md, session 13), so
    /// without it the policy reads the frame only through a near-random recurrent layer.
    pub head_skip: bool,
    /// Layer widths (Appendix A by default).
    pub sizes: NetSizes,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            aux: AuxSet::all(),
            weighting: Weighting::Learned,
            lambdas: AuxLambdas::default(),
            aux_scale: AuxScale::Mean,
            learn_alpha: true,
            reward_balance: false,
            reward_horizon: 1,
            loss_weights_lr_scale: 1.0,
            baseline_lr_scale: 1.0,
            core_lr_scale: 1.0,
            num_actions: 6,
            obs_height: 72,
            obs_width: 96,
            map_size: 20,
            discount: 0.99,
            baseline_cost: 0.5,
            entropy_cost: 0.00025,
            policy_cost: 1.0,
            rho_bar: 1.0,
            c_bar: 1.0,
            rho_bar_pg: 1.0,
            reward_clipping: RewardClipping::AbsOne,
            learning_rate: 0.00048,
            rmsprop_decay: 0.99,
            rmsprop_epsilon: 0.1,
            rmsprop_momentum: 0.0,
            rmsprop_bias_correction: false,
            grad_clip_norm: None,
            sum_losses: true,
            channels_last: false,
            bf16: false,
            position_bias: 1.0,
            encoder_layer_norm: false,
            head_skip: false,
            sizes: NetSizes::default(),
        }
    }
}

fn check(
    ok: bool,
    field: &'static str,
    value: impl ToString,
    allowed: &'static str,
) -> Result<(), AgentError> {
    if ok {
        Ok(())
    } else {
        Err(AgentError::InvalidConfig {
            field,
            value: value.to_string(),
            allowed,
        })
    }
}

impl AgentConfig {
    /// Checks every field; the error names the field, its value and the allowed range.
    pub fn validate(&self) -> Result<(), AgentError> {
        let finite_nonneg = |x: f64| x.is_finite() && x >= 0.0;
        check(
            self.num_actions >= 2,
            "num_actions",
            self.num_actions,
            ">= 2",
        )?;
        check(self.obs_height >= 1, "obs_height", self.obs_height, ">= 1")?;
        check(self.obs_width >= 1, "obs_width", self.obs_width, ">= 1")?;
        check(self.map_size >= 1, "map_size", self.map_size, ">= 1")?;
        check(
            (0.0..=1.0).contains(&self.discount),
            "discount",
            self.discount,
            "[0, 1]",
        )?;
        check(
            finite_nonneg(self.baseline_cost),
            "baseline_cost",
            self.baseline_cost,
            "finite, >= 0",
        )?;
        check(
            finite_nonneg(self.position_bias),
            "position_bias",
            self.position_bias,
            "finite, >= 0",
        )?;
        check(
            finite_nonneg(self.entropy_cost),
            "entropy_cost",
            self.entropy_cost,
            "finite, >= 0",
        )?;
        check(
            finite_nonneg(self.policy_cost),
            "policy_cost",
            self.policy_cost,
            "finite, >= 0",
        )?;
        check(
            self.rho_bar > 0.0 && !self.rho_bar.is_nan(),
            "rho_bar",
            self.rho_bar,
            "> 0",
        )?;
        check(
            self.c_bar > 0.0 && !self.c_bar.is_nan(),
            "c_bar",
            self.c_bar,
            "> 0",
        )?;
        check(
            self.rho_bar_pg > 0.0 && !self.rho_bar_pg.is_nan(),
            "rho_bar_pg",
            self.rho_bar_pg,
            "> 0",
        )?;
        check(
            self.learning_rate.is_finite() && self.learning_rate > 0.0,
            "learning_rate",
            self.learning_rate,
            "finite, > 0",
        )?;
        check(
            (0.0..1.0).contains(&self.rmsprop_decay),
            "rmsprop_decay",
            self.rmsprop_decay,
            "[0, 1)",
        )?;
        check(
            self.rmsprop_epsilon.is_finite() && self.rmsprop_epsilon > 0.0,
            "rmsprop_epsilon",
            self.rmsprop_epsilon,
            "finite, > 0",
        )?;
        check(
            (0.0..1.0).contains(&self.rmsprop_momentum),
            "rmsprop_momentum",
            self.rmsprop_momentum,
            "[0, 1)",
        )?;
        check(
            self.loss_weights_lr_scale.is_finite() && self.loss_weights_lr_scale >= 0.0,
            "loss_weights_lr_scale",
            self.loss_weights_lr_scale,
            "finite, >= 0",
        )?;
        check(
            self.baseline_lr_scale.is_finite() && self.baseline_lr_scale >= 0.0,
            "baseline_lr_scale",
            self.baseline_lr_scale,
            "finite, >= 0",
        )?;
        check(
            self.core_lr_scale.is_finite() && self.core_lr_scale >= 0.0,
            "core_lr_scale",
            self.core_lr_scale,
            "finite, >= 0",
        )?;
        if let Some(c) = self.grad_clip_norm {
            check(
                c.is_finite() && c > 0.0,
                "grad_clip_norm",
                c,
                "None or finite > 0",
            )?;
        }
        for (field, v) in self.lambdas.named() {
            check(finite_nonneg(v), field, v, "finite, >= 0")?;
        }
        let s = &self.sizes;
        check(
            s.channels.iter().all(|&c| c >= 1),
            "sizes.channels",
            format!("{:?}", s.channels),
            "each >= 1",
        )?;
        for (field, v) in [
            ("sizes.encoder_out", s.encoder_out),
            ("sizes.core_hidden", s.core_hidden),
            ("sizes.pose_hidden", s.pose_hidden),
            ("sizes.position_hidden", s.position_hidden),
            ("sizes.reward_hidden", s.reward_hidden),
            ("sizes.map_hidden", s.map_hidden),
        ] {
            check(v >= 1, field, v, ">= 1")?;
        }
        check(s.yaw_bins >= 2, "sizes.yaw_bins", s.yaw_bins, ">= 2")?;
        Ok(())
    }

    /// Spatial size after the three stride-2 pools: each halves, rounding up (SAME padding).
    pub fn encoder_grid(&self) -> (i64, i64) {
        let mut h = self.obs_height;
        let mut w = self.obs_width;
        for _ in 0..3 {
            h = (h + 1) / 2;
            w = (w + 1) / 2;
        }
        (h, w)
    }

    /// Apply the configured reward clipping (AGENT_SPEC §5.4) to a reward tensor.
    pub fn clip_rewards(&self, r: &tch::Tensor) -> tch::Tensor {
        match self.reward_clipping {
            RewardClipping::AbsOne => r.clamp(-1.0, 1.0),
            RewardClipping::SoftAsymmetric => {
                let s = (r / 5.0).tanh();
                let neg = r.lt(0.0);
                (s.where_self(&neg.logical_not(), &(&s * 0.3))) * 5.0
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_matches_table_5_4() {
        let c = AgentConfig::default();
        c.validate().unwrap();
        assert_eq!(
            (c.discount, c.baseline_cost, c.entropy_cost),
            (0.99, 0.5, 0.00025)
        );
        assert_eq!(
            (c.learning_rate, c.rmsprop_decay, c.rmsprop_epsilon),
            (0.00048, 0.99, 0.1)
        );
        assert_eq!(c.encoder_grid(), (9, 12));
    }

    #[test]
    fn validation_names_the_field_and_range() {
        let cases: Vec<(AgentConfig, &str)> = vec![
            (
                AgentConfig {
                    discount: 1.5,
                    ..Default::default()
                },
                "discount",
            ),
            (
                AgentConfig {
                    learning_rate: 0.0,
                    ..Default::default()
                },
                "learning_rate",
            ),
            (
                AgentConfig {
                    rmsprop_decay: 1.0,
                    ..Default::default()
                },
                "rmsprop_decay",
            ),
            (
                AgentConfig {
                    num_actions: 1,
                    ..Default::default()
                },
                "num_actions",
            ),
            (
                AgentConfig {
                    grad_clip_norm: Some(-1.0),
                    ..Default::default()
                },
                "grad_clip_norm",
            ),
            (
                AgentConfig {
                    rho_bar: f64::NAN,
                    ..Default::default()
                },
                "rho_bar",
            ),
            (
                AgentConfig {
                    lambdas: AuxLambdas {
                        map: -2.0,
                        ..Default::default()
                    },
                    ..Default::default()
                },
                "lambdas.map",
            ),
        ];
        for (cfg, field) in cases {
            let err = cfg.validate().unwrap_err();
            match &err {
                AgentError::InvalidConfig { field: f, .. } => assert_eq!(*f, field),
                other => panic!("unexpected {other:?}"),
            }
            let msg = err.to_string();
            assert!(msg.contains(field), "{msg}");
            assert!(msg.contains("allowed"), "{msg}");
        }
    }

    #[test]
    fn soft_asymmetric_clipping() {
        let c = AgentConfig {
            reward_clipping: RewardClipping::SoftAsymmetric,
            ..Default::default()
        };
        let r = tch::Tensor::from_slice(&[-10.0f64, 0.0, 2.0]);
        let got: Vec<f64> = Vec::try_from(c.clip_rewards(&r)).unwrap();
        let want = [5.0 * 0.3 * (-2.0f64).tanh(), 0.0, 5.0 * (0.4f64).tanh()];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-12);
        }
    }
}
