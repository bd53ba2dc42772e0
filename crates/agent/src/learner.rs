//! The learner step of AGENT_SPEC §5 extended with the thesis's auxiliary losses: re-run the
//! network over a time-major batch, V-trace, every loss, the (fixed or learned) weighting,
//! NaN/inf quarantine at the loss and gradient boundary, TF-style RMSProp, checkpoints.

use std::collections::HashMap;
use std::path::Path;

use tch::{nn, Device, Kind, Tensor};

use crate::checkpoint;
use crate::losses;
use crate::rmsprop::RmsProp;
use crate::vtrace::{vtrace_from_logits, VTraceClips, VTraceReturns};
use crate::{AgentConfig, AgentError, CoreState, NetOutput, Network, Weighting};

/// Targets are positions divided by this factor (thesis §4-2-1: "normalize the target position
/// by a factor hundred"; 100 game units = one maze cell, ENV_SPEC).
pub const POSITION_SCALE: f64 = 100.0;

/// Checkpoint format tag stored in the metadata.
const FORMAT: &str = "impala-lm-agent/1";

/// One auxiliary loss term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AuxTerm {
    /// Position MSE (4-1).
    Position,
    /// Yaw cross-entropy (4-1).
    Yaw,
    /// Consistency MSE (4-2).
    Consistency,
    /// Local-map MSE (4-3).
    Map,
    /// Reward cross-entropy (4-4).
    Reward,
}

impl AuxTerm {
    /// All terms in a fixed order.
    pub const ALL: [AuxTerm; 5] = [
        AuxTerm::Position,
        AuxTerm::Yaw,
        AuxTerm::Consistency,
        AuxTerm::Map,
        AuxTerm::Reward,
    ];

    /// Short name used in metric tags and checkpoint names.
    pub fn name(self) -> &'static str {
        match self {
            AuxTerm::Position => "position",
            AuxTerm::Yaw => "yaw",
            AuxTerm::Consistency => "consistency",
            AuxTerm::Map => "map",
            AuxTerm::Reward => "reward",
        }
    }

    /// The terms switched on by `cfg.aux`.
    pub fn enabled(cfg: &AgentConfig) -> Vec<AuxTerm> {
        let a = &cfg.aux;
        AuxTerm::ALL
            .into_iter()
            .filter(|t| match t {
                AuxTerm::Position | AuxTerm::Yaw => a.pose,
                AuxTerm::Consistency => a.consistency,
                AuxTerm::Map => a.map,
                AuxTerm::Reward => a.reward,
            })
            .collect()
    }

    fn lambda(self, l: &crate::AuxLambdas) -> f64 {
        match self {
            AuxTerm::Position => l.position,
            AuxTerm::Yaw => l.yaw,
            AuxTerm::Consistency => l.consistency,
            AuxTerm::Map => l.map,
            AuxTerm::Reward => l.reward,
        }
    }
}

/// What the learner needs from B trajectories, time-major [T+1, B] (AGENT_SPEC §4): element 0
/// is the last step of the previous unroll. Agent output i (action, behaviour logits) was
/// chosen after env output i−1; env output i (reward, done, observation, targets) is its result.
#[derive(Debug)]
pub struct Batch {
    /// Observations u8 [T+1, B, H, W, 3].
    pub obs: Tensor,
    /// Behaviour policy logits μ [T+1, B, A] (index 0 unused by the losses).
    pub behaviour_logits: Tensor,
    /// Actions i64 [T+1, B]: `actions[i]` is the previous action at step i.
    pub actions: Tensor,
    /// Raw rewards [T+1, B]: `rewards[i]` is the reward of the transition into step i.
    pub rewards: Tensor,
    /// Done flags bool [T+1, B]: step i is the first observation of a new episode.
    pub dones: Tensor,
    /// True positions in game units [T+1, B, 3] (divided by [`POSITION_SCALE`] inside);
    /// needed by the pose and consistency losses.
    pub positions: Option<Tensor>,
    /// True yaw bins i64 [T+1, B] in [0, 12); needed by the pose loss.
    pub yaw_bins: Option<Tensor>,
    /// True local-map excerpts [T+1, B, S²] in {0, 1}; needed by the map loss.
    pub local_maps: Option<Tensor>,
    /// Level identifiers i64 [T+1, B]; the consistency loss skips pairs whose level changes.
    /// `None`: only episode boundaries are masked.
    pub level_ids: Option<Tensor>,
    /// Core state at the start of the unroll, [B, …] (the actors' state, no gradient).
    pub initial_state: CoreState,
}

/// Loss tensors of one batch (scalars). IMPALA terms are unscaled; `impala` applies λ_π, λ_V,
/// λ_H (4-6); `total` is (4-8) or (4-9).
#[derive(Debug)]
pub struct LossTerms {
    /// Σ −log π·A (4-6).
    pub policy: Tensor,
    /// ½ Σ (v_s − V)² (4-6), before λ_V.
    pub baseline: Tensor,
    /// Σ π log π (4-6), before λ_H.
    pub entropy: Tensor,
    /// L_IMPALA = λ_π·policy + λ_V·baseline + λ_H·entropy (4-5, 4-6).
    pub impala: Tensor,
    /// Enabled auxiliary terms, unweighted.
    pub aux: Vec<(AuxTerm, Tensor)>,
    /// The optimised loss (4-7 with 4-8 or 4-9).
    pub total: Tensor,
    /// Mean policy entropy (logging).
    pub mean_entropy: Tensor,
    /// [`losses::policy_state_information`] of the batch (logging).
    pub policy_information: Tensor,
    /// Factor each auxiliary mean was multiplied by in `total` ([`crate::AuxScale`]).
    pub aux_scale: f64,
    /// Baseline V(x_s) [T, B].
    pub values: Tensor,
    /// V-trace targets of this batch.
    pub vtrace: VTraceReturns,
    /// Fractions of live units ([`live_fraction`]): (core LSTM output, encoder output).
    pub live_units: (f64, f64),
    /// The core LSTM's input and output over the batch (for [`Network::core_gate_gain`]).
    pub core_io: (Tensor, Tensor),
}

/// Per-term gradient norms of a diagnosed update ([`Learner::update_diagnosed`]).
#[derive(Debug, Default)]
struct GradNorms {
    encoder: Vec<(String, f64)>,
    core: Vec<(String, f64)>,
}

/// Values of one update, plain numbers (f64). Disabled auxiliary terms are `None`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UpdateReport {
    /// Policy-gradient loss Σ −log π·A.
    pub policy_loss: f64,
    /// ½ Σ (v_s − V)², before λ_V.
    pub baseline_loss: f64,
    /// Σ π log π, before λ_H.
    pub entropy_loss: f64,
    /// L_IMPALA (4-6).
    pub impala_loss: f64,
    /// Position MSE (4-1).
    pub position_loss: Option<f64>,
    /// Yaw cross-entropy (4-1).
    pub yaw_loss: Option<f64>,
    /// Consistency MSE (4-2).
    pub consistency_loss: Option<f64>,
    /// Local-map MSE (4-3).
    pub map_loss: Option<f64>,
    /// Reward cross-entropy (4-4).
    pub reward_loss: Option<f64>,
    /// Total optimised loss.
    pub total_loss: f64,
    /// α of (4-9) (learned weighting only).
    pub alpha: Option<f64>,
    /// Effective weight of L_IMPALA: e^{−α} (learned) or 1.
    pub weight_impala: f64,
    /// (term, β_i) of (4-9) (learned weighting only).
    pub betas: Vec<(AuxTerm, f64)>,
    /// (term, effective weight): e^{−β_i} (learned) or λ_i (fixed).
    pub weights: Vec<(AuxTerm, f64)>,
    /// Learning rate used.
    pub learning_rate: f64,
    /// Mean policy entropy over the batch.
    pub mean_entropy: f64,
    /// How much the policy depends on the state over the batch, nats
    /// ([`losses::policy_state_information`]).
    pub policy_information: f64,
    /// Global gradient norm before clipping.
    pub grad_norm: f64,
    /// Mean V-trace target v_s.
    pub mean_vs: f64,
    /// Explained variance of the baseline, 1 − Var(v_s − V) / Var(v_s).
    pub explained_variance: f64,
    /// Mean |ρ_s (r_s + γ v_{s+1} − V(x_s))|, the policy-gradient advantage.
    pub mean_abs_advantage: f64,
    /// Fraction of the core LSTM's output units that vary over the batch ([`live_fraction`]).
    pub live_core_units: f64,
    /// Fraction of the encoder's output units that vary over the batch ([`live_fraction`]).
    pub live_encoder_units: f64,
    /// Factor of the auxiliary means in the total ([`crate::AuxScale`]).
    pub aux_scale: f64,
    /// (term, ‖∂ weighted term / ∂ encoder‖) when the update was diagnosed, else empty.
    pub encoder_grad_norms: Vec<(String, f64)>,
    /// (term, ‖∂ weighted term / ∂ core LSTM‖) when the update was diagnosed, else empty.
    pub core_grad_norms: Vec<(String, f64)>,
    /// The core's gate gain ([`Network::core_gate_gain`]) when the update was diagnosed.
    pub core_gate_gain: Option<f64>,
    /// Number of updates applied so far, including this one.
    pub updates: u64,
    /// Where the update's wall time went.
    pub timings: UpdateTimings,
}

/// Wall seconds of the phases of one update (CPU: each phase has finished when its clock stops;
/// on CUDA the kernels of a phase may still run in the next one).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpdateTimings {
    /// Unroll, V-trace and every loss.
    pub forward_s: f64,
    /// The per-term encoder backward passes of a diagnosed update (0 otherwise).
    pub diagnostics_s: f64,
    /// Backward of the total loss and the global gradient norm.
    pub backward_s: f64,
    /// Gradient clipping and the RMSProp step.
    pub optimiser_s: f64,
}

impl UpdateReport {
    /// (tag, value) pairs with CleanRL-like names: `losses/policy`, `losses/map`,
    /// `weights/beta_map`, `weights/map`, `charts/learning_rate`, …
    pub fn metrics(&self) -> Vec<(String, f64)> {
        let mut m = vec![
            ("losses/policy".to_string(), self.policy_loss),
            ("losses/baseline".to_string(), self.baseline_loss),
            ("losses/entropy".to_string(), self.entropy_loss),
            ("losses/impala".to_string(), self.impala_loss),
        ];
        for (term, v) in [
            (AuxTerm::Position, self.position_loss),
            (AuxTerm::Yaw, self.yaw_loss),
            (AuxTerm::Consistency, self.consistency_loss),
            (AuxTerm::Map, self.map_loss),
            (AuxTerm::Reward, self.reward_loss),
        ] {
            if let Some(v) = v {
                m.push((format!("losses/{}", term.name()), v));
            }
        }
        m.push(("losses/total".into(), self.total_loss));
        if let Some(a) = self.alpha {
            m.push(("weights/alpha".into(), a));
        }
        m.push(("weights/impala".into(), self.weight_impala));
        for (t, b) in &self.betas {
            m.push((format!("weights/beta_{}", t.name()), *b));
        }
        for (t, w) in &self.weights {
            m.push((format!("weights/{}", t.name()), *w));
        }
        m.push(("charts/learning_rate".into(), self.learning_rate));
        m.push(("losses/mean_entropy".into(), self.mean_entropy));
        m.push(("charts/policy_information".into(), self.policy_information));
        m.push(("losses/grad_norm".into(), self.grad_norm));
        m.push(("losses/mean_vs".into(), self.mean_vs));
        m.push(("losses/explained_variance".into(), self.explained_variance));
        m.push(("losses/mean_abs_advantage".into(), self.mean_abs_advantage));
        m.push(("charts/live_core_units".into(), self.live_core_units));
        m.push(("charts/live_encoder_units".into(), self.live_encoder_units));
        m.push(("weights/aux_scale".into(), self.aux_scale));
        for (term, norm) in &self.encoder_grad_norms {
            m.push((format!("grad_encoder/{term}"), *norm));
        }
        for (term, norm) in &self.core_grad_norms {
            m.push((format!("grad_core/{term}"), *norm));
        }
        if let Some(g) = self.core_gate_gain {
            m.push(("charts/core_gate_gain".into(), g));
        }
        m
    }
}

/// 1 − Var(target − prediction) / Var(target) over all elements (NaN when Var(target) = 0).
fn explained_variance(target: &Tensor, prediction: &Tensor) -> f64 {
    let t = target.detach().to_kind(Kind::Double);
    let residual = &t - prediction.detach().to_kind(Kind::Double);
    let var_t = val(&t.var(false));
    1.0 - val(&residual.var(false)) / var_t
}

/// Unit counted live when its standard deviation over a batch's samples exceeds this.
pub const LIVE_UNIT_SD: f64 = 0.01;

/// Fraction of the units of `features` [T+1, B, U] whose standard deviation over the T·B
/// samples of steps 0..T−1 exceeds [`LIVE_UNIT_SD`]. A unit that is constant over a batch
/// (a dead ReLU, a saturated or shut LSTM unit) carries nothing to the heads that read it.
pub fn live_fraction(features: &Tensor) -> f64 {
    let s = features.size();
    let flat = features
        .narrow(0, 0, s[0] - 1)
        .detach()
        .to_kind(Kind::Double)
        .reshape([-1, s[2]]);
    let sd = flat.std_dim(0, false, false);
    val(&sd.gt(LIVE_UNIT_SD).to_kind(Kind::Double).mean(Kind::Double))
}

/// Linearly annealed learning rate, `base · (1 − min(frames, total)/total)` (AGENT_SPEC §5.9,
/// TF `polynomial_decay` with power 1 to 0). `total_frames == 0` gives `base`.
pub fn lr_at(frames: u64, total_frames: u64, base: f64) -> f64 {
    if total_frames == 0 {
        return base;
    }
    base * (1.0 - frames.min(total_frames) as f64 / total_frames as f64)
}

/// Network, learned loss weights and optimiser, in one VarStore.
#[derive(Debug)]
pub struct Learner {
    cfg: AgentConfig,
    vs: nn::VarStore,
    net: Network,
    /// α of (4-9), `loss_weights.alpha`.
    alpha: Option<Tensor>,
    /// β_i of (4-9), `loss_weights.beta_<term>`.
    betas: Vec<(AuxTerm, Tensor)>,
    opt: RmsProp,
    updates: u64,
    /// Fault injection: the next updates' gradients get a NaN after the backward pass.
    gradient_fault: bool,
}

fn val(t: &Tensor) -> f64 {
    f64::try_from(t.detach().to_kind(Kind::Double)).unwrap_or(f64::NAN)
}

fn need<'a>(t: &'a Option<Tensor>, what: &str, term: AuxTerm) -> Result<&'a Tensor, AgentError> {
    t.as_ref().ok_or_else(|| AgentError::Shape {
        what: format!("Batch::{what}"),
        expected: format!("a tensor (the {} loss is on)", term.name()),
        got: "None".into(),
    })
}

fn check_shape(t: &Tensor, what: &str, dims: &[i64]) -> Result<(), AgentError> {
    if t.size() != dims {
        return Err(AgentError::Shape {
            what: format!("Batch::{what}"),
            expected: format!("{dims:?}"),
            got: format!("{:?}", t.size()),
        });
    }
    Ok(())
}

impl Learner {
    /// A learner with f32 parameters on `device`; the network is initialised from torch's
    /// global generator (`tch::manual_seed` first for reproducible runs).
    pub fn new(cfg: &AgentConfig, device: Device) -> Result<Learner, AgentError> {
        Learner::with_kind(cfg, device, Kind::Float)
    }

    /// As [`Learner::new`] with parameters of `kind` (Double for gradient checks).
    pub fn with_kind(cfg: &AgentConfig, device: Device, kind: Kind) -> Result<Learner, AgentError> {
        cfg.validate()?;
        let mut vs = nn::VarStore::new(device);
        vs.set_kind(kind);
        let net = Network::new(&vs.root(), cfg)?;
        let root = vs.root() / "loss_weights";
        // Plain IMPALA optimises eq. (4-5): with no auxiliary term there is nothing to weight.
        let terms = AuxTerm::enabled(cfg);
        let learned = cfg.weighting == Weighting::Learned && !terms.is_empty();
        let alpha = (learned && cfg.learn_alpha).then(|| root.zeros("alpha", &[]));
        let betas = if learned {
            terms
                .into_iter()
                .map(|t| (t, root.zeros(&format!("beta_{}", t.name()), &[])))
                .collect()
        } else {
            Vec::new()
        };
        let mut named: Vec<(String, Tensor)> = vs
            .variables()
            .into_iter()
            .filter(|(_, t)| t.requires_grad())
            .collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let mut opt = RmsProp::new(
            named,
            cfg.rmsprop_decay,
            cfg.rmsprop_epsilon,
            cfg.rmsprop_momentum,
        );
        if cfg.rmsprop_bias_correction {
            opt.correct_bias();
        }
        opt.scale_lr("loss_weights.", cfg.loss_weights_lr_scale);
        opt.scale_lr("heads.baseline.", cfg.baseline_lr_scale);
        opt.scale_lr("core.", cfg.core_lr_scale);
        Ok(Learner {
            cfg: cfg.clone(),
            vs,
            net,
            alpha,
            betas,
            opt,
            updates: 0,
            gradient_fault: false,
        })
    }

    /// Fault injection for reliability tests: while `on`, every update's gradient gets a NaN
    /// after its (finite) loss was backpropagated, so the update must be refused.
    #[doc(hidden)]
    pub fn set_gradient_fault(&mut self, on: bool) {
        self.gradient_fault = on;
    }

    /// The network being trained.
    pub fn network(&self) -> &Network {
        &self.net
    }

    /// The VarStore holding the network (at the root) and `loss_weights.*`.
    pub fn var_store(&self) -> &nn::VarStore {
        &self.vs
    }

    /// The configuration.
    pub fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    /// Number of updates applied (restored by [`Learner::load`]).
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Copies the network parameters into `dst`, the VarStore of another [`Network`] built
    /// with the same configuration (e.g. the inference copy used by the actors; any device).
    pub fn publish(&self, dst: &mut nn::VarStore) -> Result<(), AgentError> {
        dst.copy(&self.vs).map_err(AgentError::from)
    }

    /// Computes every loss of `batch` with gradient tracking (no update).
    pub fn losses(&self, batch: &Batch) -> Result<LossTerms, AgentError> {
        let out = self.net.unroll(
            &batch.obs,
            &batch.actions,
            &batch.rewards,
            &batch.dones,
            &batch.initial_state,
        )?;
        self.losses_from_output(batch, &out)
    }

    fn losses_from_output(&self, batch: &Batch, out: &NetOutput) -> Result<LossTerms, AgentError> {
        let cfg = &self.cfg;
        let (dev, kind) = (self.net.device(), self.net.kind());
        let s = batch.actions.size();
        let (t1, b) = (s[0], s[1]);
        if t1 < 2 {
            return Err(AgentError::Shape {
                what: "Batch::actions".into(),
                expected: "[T+1, B] with T >= 1".into(),
                got: format!("{s:?}"),
            });
        }
        let t = t1 - 1;
        check_shape(
            &batch.behaviour_logits,
            "behaviour_logits",
            &[t1, b, cfg.num_actions],
        )?;
        let f = |x: &Tensor| x.to_device(dev).to_kind(kind);
        let head = |x: &Tensor| x.narrow(0, 0, t); // learner outputs 0..T−1
        let tail = |x: &Tensor| x.narrow(0, 1, t); // agent / env outputs 1..T

        // AGENT_SPEC §5.2–5.5: shift, clip rewards, γ_t = γ·(1 − done_t).
        let target_logits = head(&out.policy_logits); // [T, B, A]
        let values = head(&out.baseline); // [T, B]
        let bootstrap = out.baseline.get(t); // [B]
        let behaviour_logits = f(&tail(&batch.behaviour_logits)); // [T, B, A]
        let actions = tail(&batch.actions).to_device(dev); // [T, B]
        let rewards = cfg.clip_rewards(&f(&tail(&batch.rewards))); // [T, B]
        let dones = tail(&batch.dones).to_device(dev); // [T, B]
        let discounts = dones.logical_not().to_kind(kind) * cfg.discount; // [T, B]
        let vtrace = vtrace_from_logits(
            &behaviour_logits,
            &target_logits,
            &actions,
            &discounts,
            &rewards,
            &values,
            &bootstrap,
            VTraceClips {
                rho_bar: cfg.rho_bar,
                c_bar: cfg.c_bar,
                rho_bar_pg: cfg.rho_bar_pg,
            },
        )?;
        // (4-6), AGENT_SPEC §5.7
        let sum = cfg.sum_losses;
        let policy =
            losses::policy_gradient_loss(&target_logits, &actions, &vtrace.pg_advantages, sum);
        let baseline = losses::baseline_loss(&vtrace.vs, &values, sum);
        let entropy = losses::entropy_loss(&target_logits, sum);
        let impala =
            &policy * cfg.policy_cost + &baseline * cfg.baseline_cost + &entropy * cfg.entropy_cost;

        // Auxiliary terms use steps 0..T−1 (consistency: the pairs (i−1, i), i = 1..T), so each
        // observation counts once across consecutive unrolls (step T is step 0 of the next).
        let mut aux = Vec::new();
        for term in AuxTerm::enabled(cfg) {
            let missing_head = || AgentError::Shape {
                what: "network output".into(),
                expected: format!("the {} head", term.name()),
                got: "None".into(),
            };
            let l = match term {
                AuxTerm::Position => {
                    let p = need(&batch.positions, "positions", term)?;
                    check_shape(p, "positions", &[t1, b, 3])?;
                    let pred = out.position.as_ref().ok_or_else(missing_head)?;
                    losses::position_loss(&head(pred), &(f(&head(p)) / POSITION_SCALE))
                    // (4-1)
                }
                AuxTerm::Yaw => {
                    let y = need(&batch.yaw_bins, "yaw_bins", term)?;
                    check_shape(y, "yaw_bins", &[t1, b])?;
                    let (lo, hi) = (i64::try_from(y.min())?, i64::try_from(y.max())?);
                    if lo < 0 || hi >= cfg.sizes.yaw_bins {
                        return Err(AgentError::Value {
                            what: "Batch::yaw_bins".into(),
                            detail: format!(
                                "values in [{lo}, {hi}], allowed [0, {})",
                                cfg.sizes.yaw_bins
                            ),
                        });
                    }
                    let logits = out.yaw_logits.as_ref().ok_or_else(missing_head)?;
                    losses::yaw_loss(&head(logits), &head(y).to_device(dev)) // (4-1)
                }
                AuxTerm::Consistency => {
                    let p = need(&batch.positions, "positions", term)?;
                    check_shape(p, "positions", &[t1, b, 3])?;
                    let pred = out.position.as_ref().ok_or_else(missing_head)?;
                    // pair (i−1, i), i = 1..T: valid iff step i starts no episode, same level
                    let mut valid = tail(&batch.dones).to_device(dev).logical_not(); // [T, B]
                    if let Some(ids) = &batch.level_ids {
                        check_shape(ids, "level_ids", &[t1, b])?;
                        valid = valid.logical_and(&tail(ids).eq_tensor(&head(ids)).to_device(dev));
                    }
                    losses::consistency_loss(pred, &(f(p) / POSITION_SCALE), &valid)
                    // (4-2)
                }
                AuxTerm::Map => {
                    let m = need(&batch.local_maps, "local_maps", term)?;
                    let s2 = cfg.map_size * cfg.map_size;
                    check_shape(m, "local_maps", &[t1, b, s2])?;
                    let pred = out.local_map.as_ref().ok_or_else(missing_head)?;
                    losses::map_loss(&head(pred), &f(&head(m))) // (4-3)
                }
                AuxTerm::Reward => {
                    let logits = out.reward_logits.as_ref().ok_or_else(missing_head)?;
                    // output at step i predicts the reward of transition i → i+1 (4-4)
                    let next = losses::reward_within(
                        &f(&tail(&batch.rewards)),
                        &tail(&batch.dones).to_device(dev),
                        cfg.reward_horizon,
                    );
                    if cfg.reward_balance {
                        losses::balanced_reward_loss(&head(logits), &next)
                    } else {
                        losses::reward_loss(&head(logits), &next)
                    }
                }
            };
            aux.push((term, l));
        }

        // Each auxiliary mean enters the total times the configured scale (AuxScale).
        let scale = cfg.aux_scale.factor(t * b);
        // ... and times its λ_i (eq. 4-8; a constant prior factor under learned weights).
        let scaled: Vec<(AuxTerm, Tensor)> = aux
            .iter()
            .map(|(term, l)| (*term, l * (scale * term.lambda(&cfg.lambdas))))
            .collect();
        let total = match &cfg.weighting {
            Weighting::Learned => {
                let pairs: Vec<(&Tensor, &Tensor)> = scaled
                    .iter()
                    .map(|(term, l)| (self.beta(*term), l))
                    .collect();
                match &self.alpha {
                    Some(alpha) => losses::learned_weighting(&impala, alpha, &pairs), // (4-9)
                    None => losses::learned_aux_weighting(&impala, &pairs),
                }
            }
            Weighting::Fixed => {
                let pairs: Vec<(f64, &Tensor)> = scaled.iter().map(|(_, l)| (1.0, l)).collect();
                losses::fixed_weighting(&impala, &pairs) // (4-8), λ_i applied above
            }
        };
        let (mean_entropy, policy_information) = tch::no_grad(|| {
            (
                losses::mean_entropy(&target_logits),
                losses::policy_state_information(&target_logits),
            )
        });
        Ok(LossTerms {
            policy,
            baseline,
            entropy,
            impala,
            aux,
            total,
            mean_entropy,
            policy_information,
            aux_scale: scale,
            values,
            vtrace,
            live_units: (live_fraction(&out.core_output), live_fraction(&out.encoded)),
            core_io: (
                out.core_input.shallow_clone(),
                out.core_output.shallow_clone(),
            ),
        })
    }

    fn beta(&self, term: AuxTerm) -> &Tensor {
        &self
            .betas
            .iter()
            .find(|(t, _)| *t == term)
            .expect("one β per enabled term")
            .1
    }

    /// The weight each term carries in the total, as plain numbers: (name, term, weight).
    /// IMPALA terms: λ · e^{−α} (or λ); auxiliary terms: scale · e^{−β_i} (or scale · λ_i).
    fn weighted_terms<'a>(&self, terms: &'a LossTerms) -> Vec<(String, &'a Tensor, f64)> {
        let cfg = &self.cfg;
        let base = self.alpha.as_ref().map_or(1.0, |a| (-val(a)).exp());
        let mut out = vec![
            ("policy".to_string(), &terms.policy, cfg.policy_cost * base),
            (
                "baseline".to_string(),
                &terms.baseline,
                cfg.baseline_cost * base,
            ),
            (
                "entropy".to_string(),
                &terms.entropy,
                cfg.entropy_cost * base,
            ),
        ];
        for (term, l) in &terms.aux {
            let w = term.lambda(&cfg.lambdas)
                * match &cfg.weighting {
                    Weighting::Learned => (-val(self.beta(*term))).exp(),
                    Weighting::Fixed => 1.0,
                };
            out.push((term.name().to_string(), l, terms.aux_scale * w));
        }
        out
    }

    /// Gradient norm of each weighted term on the shared encoder's parameters (`encoder.*`) and
    /// on the recurrent core's (`core.*`): which loss drives the representation, and how much
    /// reaches the core. One extra backward pass per term; the graph is kept for the update's
    /// own backward. Returns (encoder norms, core norms).
    fn term_grad_norms(&self, terms: &LossTerms) -> GradNorms {
        let group = |prefix: &str| -> Vec<Tensor> {
            self.vs
                .variables()
                .into_iter()
                .filter(|(name, t)| name.starts_with(prefix) && t.requires_grad())
                .map(|(_, t)| t)
                .collect()
        };
        let (encoder, core) = (group("encoder."), group("core."));
        let params: Vec<Tensor> = encoder
            .iter()
            .chain(&core)
            .map(Tensor::shallow_clone)
            .collect();
        let norm = |grads: &[Tensor]| -> f64 {
            grads
                .iter()
                .filter(|g| g.defined())
                .map(|g| val(&g.to_kind(Kind::Double).square().sum(Kind::Double)))
                .sum::<f64>()
                .sqrt()
        };
        let mut out = GradNorms::default();
        for (name, l, w) in self.weighted_terms(terms) {
            if w == 0.0 || !l.requires_grad() {
                continue;
            }
            let grads = Tensor::run_backward(&[l], &params, true, false); // keep the graph, no double-backward graph
            let (g_enc, g_core) = grads.split_at(encoder.len());
            out.encoder.push((name.clone(), w.abs() * norm(g_enc)));
            out.core.push((name, w.abs() * norm(g_core)));
        }
        out
    }

    /// One learner update at `learning_rate`. A non-finite loss or gradient norm is an error
    /// and the parameters are left unchanged (quarantine, as rapier's NaN choke points).
    pub fn update(
        &mut self,
        batch: &Batch,
        learning_rate: f64,
    ) -> Result<UpdateReport, AgentError> {
        self.update_diagnosed(batch, learning_rate, false)
    }

    /// [`Learner::update`]; with `diagnose`, the report also carries each term's gradient norm
    /// on the shared encoder ([`UpdateReport::encoder_grad_norms`]), at one backward per term.
    pub fn update_diagnosed(
        &mut self,
        batch: &Batch,
        learning_rate: f64,
        diagnose: bool,
    ) -> Result<UpdateReport, AgentError> {
        if !(learning_rate.is_finite() && learning_rate >= 0.0) {
            return Err(AgentError::Value {
                what: "learning_rate".into(),
                detail: format!("{learning_rate}, allowed finite >= 0"),
            });
        }
        let clock = std::time::Instant::now();
        let mut timings = UpdateTimings::default();
        let terms = self.losses(batch)?;
        let total = val(&terms.total);
        timings.forward_s = clock.elapsed().as_secs_f64();
        if !total.is_finite() {
            return Err(AgentError::NonFinite {
                what: "total loss".into(),
                value: total,
            });
        }
        let (grad_norms, core_gate_gain) = if diagnose {
            let (input, output) = &terms.core_io;
            let gain = self
                .net
                .core_gate_gain(input, output, &batch.dones, &batch.initial_state);
            (self.term_grad_norms(&terms), Some(gain))
        } else {
            (GradNorms::default(), None)
        };
        timings.diagnostics_s = clock.elapsed().as_secs_f64() - timings.forward_s;
        let mut params = self.vs.trainable_variables();
        for p in params.iter_mut() {
            p.zero_grad();
        }
        terms.total.f_backward()?;
        let grads: Vec<Tensor> = params
            .iter()
            .map(|p| p.grad())
            .filter(|g| g.defined())
            .collect();
        if self.gradient_fault {
            if let Some(g) = grads.first() {
                let _ = g.view([-1]).get(0).fill_(f64::NAN);
            }
        }
        let sq: Vec<Tensor> = grads
            .iter()
            .map(|g| g.to_kind(Kind::Double).square().sum(Kind::Double))
            .collect();
        let grad_norm = if sq.is_empty() {
            0.0
        } else {
            val(&Tensor::stack(&sq, 0).sum(Kind::Double)).sqrt()
        };
        if !grad_norm.is_finite() {
            for p in params.iter_mut() {
                p.zero_grad();
            }
            return Err(AgentError::NonFinite {
                what: "gradient norm".into(),
                value: grad_norm,
            });
        }
        let backward_end = clock.elapsed().as_secs_f64();
        timings.backward_s = backward_end - timings.forward_s - timings.diagnostics_s;
        if let Some(max) = self.cfg.grad_clip_norm {
            if grad_norm > max {
                let scale = max / grad_norm;
                tch::no_grad(|| {
                    for g in &grads {
                        let _ = g.shallow_clone().g_mul_scalar_(scale);
                    }
                });
            }
        }
        self.opt.step(learning_rate, self.updates + 1);
        self.updates += 1;
        timings.optimiser_s = clock.elapsed().as_secs_f64() - backward_end;

        let aux_val = |term: AuxTerm| {
            terms
                .aux
                .iter()
                .find(|(t, _)| *t == term)
                .map(|(_, l)| val(l))
        };
        let betas: Vec<(AuxTerm, f64)> = self.betas.iter().map(|(t, b)| (*t, val(b))).collect();
        let weights = match &self.cfg.weighting {
            Weighting::Learned => betas.iter().map(|(t, b)| (*t, (-b).exp())).collect(),
            Weighting::Fixed => AuxTerm::enabled(&self.cfg)
                .into_iter()
                .map(|t| (t, t.lambda(&self.cfg.lambdas)))
                .collect(),
        };
        let alpha = self.alpha.as_ref().map(val);
        Ok(UpdateReport {
            policy_loss: val(&terms.policy),
            baseline_loss: val(&terms.baseline),
            entropy_loss: val(&terms.entropy),
            impala_loss: val(&terms.impala),
            position_loss: aux_val(AuxTerm::Position),
            yaw_loss: aux_val(AuxTerm::Yaw),
            consistency_loss: aux_val(AuxTerm::Consistency),
            map_loss: aux_val(AuxTerm::Map),
            reward_loss: aux_val(AuxTerm::Reward),
            total_loss: total,
            alpha,
            weight_impala: alpha.map_or(1.0, |a| (-a).exp()),
            betas,
            weights,
            learning_rate,
            mean_entropy: val(&terms.mean_entropy),
            policy_information: val(&terms.policy_information),
            grad_norm,
            mean_vs: val(&terms.vtrace.vs.mean(Kind::Double)),
            explained_variance: explained_variance(&terms.vtrace.vs, &terms.values),
            mean_abs_advantage: val(&terms.vtrace.pg_advantages.abs().mean(Kind::Double)),
            live_core_units: terms.live_units.0,
            live_encoder_units: terms.live_units.1,
            aux_scale: terms.aux_scale,
            encoder_grad_norms: grad_norms.encoder,
            core_grad_norms: grad_norms.core,
            core_gate_gain,
            updates: self.updates,
            timings,
        })
    }

    fn checkpoint_tensors(&self) -> Vec<(String, Tensor)> {
        let mut all: Vec<(String, Tensor)> = self.vs.variables().into_iter().collect();
        all.extend(self.opt.state());
        all.push((
            "meta.updates".into(),
            Tensor::from_slice(&[self.updates as i64]),
        ));
        all
    }

    /// Saves network, learned weights, optimiser state and update count (safetensors with a
    /// checksum; written atomically).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), AgentError> {
        let mut meta = HashMap::new();
        meta.insert("format".to_string(), FORMAT.to_string());
        meta.insert("config".to_string(), format!("{:?}", self.cfg));
        checkpoint::write(path.as_ref(), &self.checkpoint_tensors(), meta)
    }

    /// Restores a file written by [`Learner::save`] with the same configuration. A corrupt file
    /// or one of another configuration is an error and leaves the learner unchanged.
    pub fn load(&mut self, path: impl AsRef<Path>) -> Result<(), AgentError> {
        let path = path.as_ref();
        let (file, meta) = checkpoint::read(path, self.vs.device())?;
        if meta.get("format").map(String::as_str) != Some(FORMAT) {
            return Err(AgentError::Checkpoint {
                path: path.display().to_string(),
                reason: format!("format {:?}, expected {FORMAT:?}", meta.get("format")),
            });
        }
        let targets = self.checkpoint_tensors();
        // Check everything before touching any parameter.
        for (name, dst) in &targets {
            let src = file
                .get(name)
                .ok_or_else(|| checkpoint::missing(path, name))?;
            checkpoint::check(path, name, dst, src)?;
        }
        let known: std::collections::HashSet<&String> = targets.iter().map(|(n, _)| n).collect();
        let extra: Vec<&String> = file.keys().filter(|k| !known.contains(k)).collect();
        if !extra.is_empty() {
            return Err(checkpoint::unexpected(path, &extra));
        }
        for (name, dst) in &targets {
            if name == "meta.updates" {
                self.updates = i64::try_from(&file[name].get(0))? as u64;
            } else {
                checkpoint::assign(path, name, dst, &file[name])?;
            }
        }
        Ok(())
    }
}

/// Loads only the network parameters of a learner checkpoint into `vs` (e.g. an inference
/// or evaluation network built with the same configuration).
pub fn load_network(vs: &mut nn::VarStore, path: impl AsRef<Path>) -> Result<(), AgentError> {
    let path = path.as_ref();
    let (file, _) = checkpoint::read(path, vs.device())?;
    let vars = vs.variables();
    for (name, dst) in &vars {
        let src = file
            .get(name)
            .ok_or_else(|| checkpoint::missing(path, name))?;
        checkpoint::check(path, name, dst, src)?;
    }
    for (name, dst) in &vars {
        checkpoint::assign(path, name, dst, &file[name])?;
    }
    Ok(())
}
