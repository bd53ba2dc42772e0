//! The IMPALA-LM network of thesis Appendix A: residual conv encoder, pose LSTM with
//! position / yaw / reward heads, local-map decoder and the core LSTM with policy and baseline
//! heads. One code path (`unroll`) serves both the learner ([T+1, B]) and acting ([1, B]).

use tch::{nn, Device, Kind, Tensor};

use crate::{AgentConfig, AgentError};

/// Truncated normal (cut at ±2σ, as TF's `truncated_normal`), drawn on the CPU in f32 so that
/// a seed gives the same initial weights on every device.
fn truncated_normal(dims: &[i64], stddev: f64) -> Tensor {
    let mut t = Tensor::randn(dims, (Kind::Float, Device::Cpu));
    loop {
        let outside = t.abs().gt(2.0);
        if !bool::try_from(outside.any()).unwrap_or(false) {
            break;
        }
        let fresh = Tensor::randn(dims, (Kind::Float, Device::Cpu));
        t = fresh.where_self(&outside, &t);
    }
    t * stddev
}

/// Registers a trainable variable under `path/name` initialised from `init`, and records it.
fn add_var(path: &nn::Path, name: &str, init: &Tensor, reg: &mut Vec<(String, Tensor)>) -> Tensor {
    let v = path.var_copy(name, init);
    reg.push((path.path(name), v.shallow_clone()));
    v
}

/// Fully connected layer `y = x Wᵀ + b`, W [out, in]; Sonnet init (truncated normal
/// stddev 1/sqrt(fan_in), zero bias).
#[derive(Debug)]
struct Linear {
    weight: Tensor,
    bias: Tensor,
}

impl Linear {
    fn new(path: nn::Path, in_dim: i64, out_dim: i64, reg: &mut Vec<(String, Tensor)>) -> Linear {
        let w = truncated_normal(&[out_dim, in_dim], 1.0 / (in_dim as f64).sqrt());
        let weight = add_var(&path, "weight", &w, reg);
        let bias = add_var(
            &path,
            "bias",
            &Tensor::zeros([out_dim], (Kind::Float, Device::Cpu)),
            reg,
        );
        Linear { weight, bias }
    }

    /// As [`Linear::new`], with every bias starting at `bias` instead of 0.
    fn with_bias(
        path: nn::Path,
        in_dim: i64,
        out_dim: i64,
        bias: f64,
        reg: &mut Vec<(String, Tensor)>,
    ) -> Linear {
        let layer = Linear::new(path, in_dim, out_dim, reg);
        tch::no_grad(|| {
            let _ = layer.bias.shallow_clone().fill_(bias);
        });
        layer
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        x.linear(&self.weight, Some(&self.bias))
    }

    /// The same layer computed in `kind` (bf16 path); the output stays in `kind`.
    fn forward_as(&self, x: &Tensor, kind: Kind) -> Tensor {
        x.linear(&self.weight.to_kind(kind), Some(&self.bias.to_kind(kind)))
    }
}

/// 3×3 convolution, stride 1, SAME padding; Sonnet init (fan_in = 9·C_in).
#[derive(Debug)]
struct Conv3x3 {
    weight: Tensor,
    bias: Tensor,
}

impl Conv3x3 {
    fn new(path: nn::Path, c_in: i64, c_out: i64, reg: &mut Vec<(String, Tensor)>) -> Conv3x3 {
        let w = truncated_normal(&[c_out, c_in, 3, 3], 1.0 / ((9 * c_in) as f64).sqrt());
        let weight = add_var(&path, "weight", &w, reg);
        let bias = add_var(
            &path,
            "bias",
            &Tensor::zeros([c_out], (Kind::Float, Device::Cpu)),
            reg,
        );
        Conv3x3 { weight, bias }
    }

    /// `x` [N, C_in, H, W] in `kind` → [N, C_out, H, W]; the memory format of `x` is kept.
    fn forward(&self, x: &Tensor, kind: Kind) -> Tensor {
        let (w, b) = if self.weight.kind() == kind {
            (self.weight.shallow_clone(), self.bias.shallow_clone())
        } else {
            (self.weight.to_kind(kind), self.bias.to_kind(kind))
        };
        x.conv2d(&w, Some(&b), [1, 1], [1, 1], [1, 1], 1)
    }
}

/// One encoder section (Appendix A B): conv → max-pool 3×3/2 → residual blocks.
#[derive(Debug)]
struct Section {
    conv: Conv3x3,
    blocks: Vec<(Conv3x3, Conv3x3)>,
}

impl Section {
    #[allow(clippy::assign_op_pattern)] // tch's `+=` works in place
    fn forward(&self, x: &Tensor, kind: Kind) -> Tensor {
        let x = self.conv.forward(x, kind); // [N, C, H, W]
                                            // Max-pool 3×3 stride 2 with padding 1 → ceil(H/2) × ceil(W/2), the output size of TF
                                            // SAME. (TF pads only bottom/right for even sizes; the window offset differs by one
                                            // pixel, which does not matter for learning.)
        let mut x = x.max_pool2d([3, 3], [2, 2], [1, 1], [1, 1], false); // [N, C, H/2, W/2]
        for (c0, c1) in &self.blocks {
            // Residual block: x + conv(relu(conv(relu(x)))).
            let y = c1.forward(&c0.forward(&x.relu(), kind).relu(), kind);
            x = x + y; // not `+=`: tch's assign ops are in place, hiding values autograd needs
        }
        x
    }
}

/// Residual convolutional encoder (Appendix A B): image/255 → 3 sections → ReLU → flatten →
/// Linear(256) → ReLU [→ LayerNorm without parameters, `encoder_layer_norm`].
#[derive(Debug)]
struct Encoder {
    sections: Vec<Section>,
    linear: Linear,
    channels_last: bool,
    bf16: bool,
    layer_norm: bool,
}

impl Encoder {
    fn new(path: nn::Path, cfg: &AgentConfig, reg: &mut Vec<(String, Tensor)>) -> Encoder {
        let s = &cfg.sizes;
        let mut c_in = 3;
        let mut sections = Vec::new();
        for (i, &c) in s.channels.iter().enumerate() {
            let p = &path / format!("section{i}");
            let conv = Conv3x3::new(&p / "conv", c_in, c, reg);
            let blocks = (0..s.res_blocks)
                .map(|j| {
                    let pb = &p / format!("res{j}");
                    (
                        Conv3x3::new(&pb / "conv0", c, c, reg),
                        Conv3x3::new(&pb / "conv1", c, c, reg),
                    )
                })
                .collect();
            sections.push(Section { conv, blocks });
            c_in = c;
        }
        let (gh, gw) = cfg.encoder_grid();
        let linear = Linear::new(&path / "linear", c_in * gh * gw, s.encoder_out, reg);
        Encoder {
            sections,
            linear,
            channels_last: cfg.channels_last,
            bf16: cfg.bf16,
            layer_norm: cfg.encoder_layer_norm,
        }
    }

    /// `obs` u8 [N, H, W, 3] → [N, encoder_out] in `kind` (the parameter kind).
    fn forward(&self, obs: &Tensor, kind: Kind) -> Tensor {
        let compute = if self.bf16 { Kind::BFloat16 } else { kind };
        // [N, H, W, 3] → [N, 3, H, W]: the permuted view already has channels-last strides.
        let mut x = (obs.to_kind(compute) / 255.0).permute([0, 3, 1, 2]);
        if !self.channels_last {
            x = x.contiguous(); // NCHW reference layout
        }
        for s in &self.sections {
            x = s.forward(&x, compute); // [N, C_i, H/2^i, W/2^i]
        }
        // flatten in the logical (C, H, W) order whatever the memory format: [N, C·h·w]
        let x = x.relu().flatten(1, -1);
        let y = if self.bf16 {
            self.linear.forward_as(&x, compute)
        } else {
            self.linear.forward(&x)
        };
        let y = y.relu().to_kind(kind); // [N, encoder_out]
        if self.layer_norm {
            let e = y.size()[1];
            y.layer_norm([e], None::<&Tensor>, None::<&Tensor>, 1e-5, false) // per row: mean 0, var 1
        } else {
            y
        }
    }
}

/// LSTM with one fused kernel on `[x, h]` and a single bias, as TF's `LSTMBlockCell`
/// (torch's LSTM has two biases; one is enough and keeps the parameter count of the thesis).
/// Gate order i, j (cell input), f, o; `forget_bias = 1.0` is a constant added to the f gate,
/// the trainable bias starts at zero; the kernel is glorot-uniform (TF default).
#[derive(Debug)]
struct LstmCell {
    /// [in + hidden, 4·hidden]
    kernel: Tensor,
    /// [4·hidden]
    bias: Tensor,
    in_dim: i64,
    hidden: i64,
}

const FORGET_BIAS: f64 = 1.0;

impl LstmCell {
    fn new(path: nn::Path, in_dim: i64, hidden: i64, reg: &mut Vec<(String, Tensor)>) -> LstmCell {
        let (fan_in, fan_out) = (in_dim + hidden, 4 * hidden);
        let limit = (6.0 / (fan_in + fan_out) as f64).sqrt();
        let k = Tensor::rand([fan_in, fan_out], (Kind::Float, Device::Cpu)) * (2.0 * limit) - limit;
        let kernel = add_var(&path, "kernel", &k, reg);
        let bias = add_var(
            &path,
            "bias",
            &Tensor::zeros([fan_out], (Kind::Float, Device::Cpu)),
            reg,
        );
        LstmCell {
            kernel,
            bias,
            in_dim,
            hidden,
        }
    }

    /// Runs the cell over time. `x` [T, B, in]; `not_done` [T, B] (0 where the state must be
    /// reset to zero before the step, AGENT_SPEC §3); `(h, c)` [B, hidden].
    /// Returns outputs [T, B, hidden] and the final state.
    #[allow(clippy::assign_op_pattern)] // tch's `*=` works in place
    fn unroll(
        &self,
        x: &Tensor,
        not_done: &Tensor,
        h: &Tensor,
        c: &Tensor,
    ) -> (Tensor, Tensor, Tensor) {
        let t_len = x.size()[0];
        let w_x = self.kernel.narrow(0, 0, self.in_dim); // [in, 4H]
        let w_h = self.kernel.narrow(0, self.in_dim, self.hidden); // [H, 4H]
                                                                   // The input part of [x, h]·K for every step at once: [T, B, 4H].
        let gx = x.matmul(&w_x) + &self.bias;
        let mut h = h.shallow_clone();
        let mut c = c.shallow_clone();
        let mut outs = Vec::with_capacity(t_len as usize);
        for t in 0..t_len {
            let keep = not_done.get(t).unsqueeze(-1); // [B, 1]
            h = h * &keep; // not `*=` (in place in tch, breaks autograd)
            c = c * &keep;
            let gates = gx.get(t) + h.mm(&w_h); // [B, 4H]
            let g = gates.chunk(4, -1);
            let i = g[0].sigmoid();
            let j = g[1].tanh();
            let f = (&g[2] + FORGET_BIAS).sigmoid();
            let o = g[3].sigmoid();
            c = c * f + i * j; // [B, H]
            h = c.tanh() * o; // [B, H]
            outs.push(h.shallow_clone());
        }
        (Tensor::stack(&outs, 0), h, c)
    }

    /// The gate pre-activations z_t = [x_t, h_{t−1}]·K + b of an [`LstmCell::unroll`] that read
    /// `x` from `h0` and returned `outputs` [T, B, H] (h_{t−1} reset where `not_done` is 0):
    /// [T, B, 4H] in the order i, j, f, o, before the forget bias.
    fn pre_activations(
        &self,
        x: &Tensor,
        not_done: &Tensor,
        h0: &Tensor,
        outputs: &Tensor,
    ) -> Tensor {
        let t_len = x.size()[0];
        let h_prev = Tensor::cat(&[h0.unsqueeze(0), outputs.narrow(0, 0, t_len - 1)], 0)
            * not_done.unsqueeze(-1); // [T, B, H]
        Tensor::cat(&[x, &h_prev], -1).matmul(&self.kernel) + &self.bias
    }

    /// How far the gates of an unroll are from saturation: the mean over gates and samples of
    /// σ'(z)/σ'(0) (i, f, o) and tanh'(z)/tanh'(0) (j); 1 where every gate sits at its steepest
    /// point, near 0 where they are stuck at 0 or 1 and pass almost no gradient.
    fn gate_gain(&self, x: &Tensor, not_done: &Tensor, h0: &Tensor, outputs: &Tensor) -> Tensor {
        let z = self.pre_activations(x, not_done, h0, outputs);
        let g = z.chunk(4, -1);
        let sigmoid_gain = |z: &Tensor| -> Tensor {
            let s = z.sigmoid();
            &s * (1.0 - &s) * 4.0
        };
        let tanh_gain: Tensor = 1.0 - g[1].tanh().square();
        let forget: Tensor = &g[2] + FORGET_BIAS;
        let total: Tensor =
            sigmoid_gain(&g[0]) + tanh_gain + sigmoid_gain(&forget) + sigmoid_gain(&g[3]);
        total.mean(Kind::Double) / 4.0
    }
}

/// Pose LSTM (128) with the position (128 → ReLU → 3 → ReLU), yaw (12 logits) and reward
/// (64 → ReLU → 2 logits) heads of Appendix A D/E.
#[derive(Debug)]
struct PoseModule {
    lstm: LstmCell,
    position_hidden: Linear,
    position_out: Linear,
    yaw: Linear,
    reward_hidden: Linear,
    reward_out: Linear,
}

/// Local-map decoder (Appendix A F): Linear 256 → ReLU on the encoder output, Linear 256 → ReLU
/// on [that, pose estimate], Linear S² → sigmoid.
#[derive(Debug)]
struct MapDecoder {
    hidden0: Linear,
    hidden1: Linear,
    out: Linear,
}

/// Recurrent state carried between steps: core LSTM (h, c) [B, 256] and, when the pose module
/// exists, pose LSTM (h, c) [B, 128]. Zeros at the start of an actor.
#[derive(Debug)]
pub struct CoreState {
    /// Core LSTM output h [B, core_hidden].
    pub core_h: Tensor,
    /// Core LSTM cell c [B, core_hidden].
    pub core_c: Tensor,
    /// Pose LSTM (h, c) [B, pose_hidden], present iff the pose module exists.
    pub pose: Option<(Tensor, Tensor)>,
}

impl CoreState {
    /// Batch size B.
    pub fn batch_size(&self) -> i64 {
        self.core_h.size()[0]
    }

    /// A handle sharing the same storage.
    pub fn shallow_clone(&self) -> CoreState {
        CoreState {
            core_h: self.core_h.shallow_clone(),
            core_c: self.core_c.shallow_clone(),
            pose: self
                .pose
                .as_ref()
                .map(|(h, c)| (h.shallow_clone(), c.shallow_clone())),
        }
    }

    fn map(&self, f: impl Fn(&Tensor) -> Tensor) -> CoreState {
        CoreState {
            core_h: f(&self.core_h),
            core_c: f(&self.core_c),
            pose: self.pose.as_ref().map(|(h, c)| (f(h), f(c))),
        }
    }

    /// Detached copy (no gradient history), e.g. to send the state to the learner.
    pub fn detach(&self) -> CoreState {
        self.map(|t| t.detach().copy())
    }

    /// Moves (copies) the state to `device`.
    pub fn to_device(&self, device: Device) -> CoreState {
        self.map(|t| t.to_device(device))
    }

    /// Rows `start..start+len` of the batch.
    pub fn narrow(&self, start: i64, len: i64) -> CoreState {
        self.map(|t| t.narrow(0, start, len))
    }

    /// Concatenates states along the batch dimension (e.g. B trajectories into one batch).
    pub fn cat(states: &[&CoreState]) -> Result<CoreState, AgentError> {
        let first = states.first().ok_or(AgentError::Shape {
            what: "CoreState::cat input".into(),
            expected: "at least one state".into(),
            got: "none".into(),
        })?;
        if states
            .iter()
            .any(|s| s.pose.is_some() != first.pose.is_some())
        {
            return Err(AgentError::Shape {
                what: "CoreState::cat input".into(),
                expected: "all states with or without pose LSTM state".into(),
                got: "a mix".into(),
            });
        }
        let cat = |f: &dyn Fn(&CoreState) -> &Tensor| {
            let ts: Vec<&Tensor> = states.iter().map(|s| f(s)).collect();
            Tensor::f_cat(&ts, 0).map_err(AgentError::from)
        };
        let pose = if first.pose.is_some() {
            Some((
                cat(&|s| &s.pose.as_ref().expect("checked above").0)?,
                cat(&|s| &s.pose.as_ref().expect("checked above").1)?,
            ))
        } else {
            None
        };
        Ok(CoreState {
            core_h: cat(&|s| &s.core_h)?,
            core_c: cat(&|s| &s.core_c)?,
            pose,
        })
    }
}

/// Learner outputs over a trajectory, time-major [T+1, B, …]. Auxiliary fields are `None`
/// when their module does not exist.
#[derive(Debug)]
pub struct NetOutput {
    /// Policy logits [T+1, B, A].
    pub policy_logits: Tensor,
    /// Baseline V(x) [T+1, B].
    pub baseline: Tensor,
    /// Position estimate p̂/100 [T+1, B, 3] (ReLU output, cell units).
    pub position: Option<Tensor>,
    /// Yaw-bin logits [T+1, B, 12].
    pub yaw_logits: Option<Tensor>,
    /// Local-map occupancy probabilities (sigmoid) [T+1, B, S²].
    pub local_map: Option<Tensor>,
    /// Reward-class logits {zero, positive} of the NEXT reward [T+1, B, 2].
    pub reward_logits: Option<Tensor>,
    /// Encoder output [T+1, B, E] (the ReLU features every head and the core read).
    pub encoded: Tensor,
    /// What the core LSTM read [T+1, B, core_in] (encoder, previous action and reward, pose).
    pub core_input: Tensor,
    /// Core LSTM output [T+1, B, H] (the policy and value heads' input).
    pub core_output: Tensor,
    /// State after the last step.
    pub final_state: CoreState,
}

/// Acting outputs for one step, [B, …].
#[derive(Debug)]
pub struct StepOutput {
    /// Policy logits [B, A].
    pub policy_logits: Tensor,
    /// Baseline `[B]`.
    pub baseline: Tensor,
    /// Action sampled from softmax(policy_logits) with torch's generator `[B]` i64.
    pub action: Tensor,
    /// Position estimate /100 [B, 3].
    pub position: Option<Tensor>,
    /// Yaw-bin logits [B, 12].
    pub yaw_logits: Option<Tensor>,
    /// Local-map probabilities [B, S²].
    pub local_map: Option<Tensor>,
    /// Next-reward class logits [B, 2].
    pub reward_logits: Option<Tensor>,
}

/// The whole IMPALA-LM (or plain IMPALA) network. Parameter names are stable (tch joins path
/// components with `.`): `encoder.section{0,1,2}.conv.{weight,bias}`,
/// `encoder.section{i}.res{j}.conv{0,1}.…`, `encoder.linear.…`, `pose.lstm.{kernel,bias}`,
/// `pose.position.{hidden,out}.…`, `pose.yaw.…`, `pose.reward.{hidden,out}.…`,
/// `map.{hidden0,hidden1,out}.…`, `core.lstm.{kernel,bias}`, `heads.policy.…`, `heads.baseline.…`.
///
/// Module existence: the pose LSTM and its three heads exist iff any of pose / consistency /
/// reward is on; the map decoder iff map is on. The core input is `[encoder, one-hot previous
/// action, clipped previous reward]` plus `[pose-LSTM output, pose estimate (3 + 12 softmax)]`
/// only when the pose module exists; the map decoder's second layer likewise takes the pose
/// estimate only when it exists.
#[derive(Debug)]
pub struct Network {
    cfg: AgentConfig,
    encoder: Encoder,
    pose: Option<PoseModule>,
    map: Option<MapDecoder>,
    core: LstmCell,
    policy: Linear,
    baseline: Linear,
    params: Vec<(String, Tensor)>,
    device: Device,
}

fn shape_err(what: &str, expected: String, got: &Tensor) -> AgentError {
    AgentError::Shape {
        what: what.into(),
        expected,
        got: format!("{:?} {:?}", got.size(), got.kind()),
    }
}

impl Network {
    /// Builds the network under `path` (variables are created in the VarStore's kind and
    /// device; initial values come from torch's global generator, see `tch::manual_seed`).
    pub fn new(path: &nn::Path, cfg: &AgentConfig) -> Result<Network, AgentError> {
        cfg.validate()?;
        let s = &cfg.sizes;
        let mut reg = Vec::new();
        let encoder = Encoder::new(path / "encoder", cfg, &mut reg);
        let yaw_bins = s.yaw_bins;
        let pose = cfg.aux.has_pose_module().then(|| {
            let p = path / "pose";
            PoseModule {
                lstm: LstmCell::new(&p / "lstm", s.encoder_out, s.pose_hidden, &mut reg),
                position_hidden: Linear::new(
                    &p / "position" / "hidden",
                    s.pose_hidden,
                    s.position_hidden,
                    &mut reg,
                ),
                // A positive bias keeps each ReLU output alive at the start: with a zero bias an
                // output whose pre-activation starts negative for every input never learns.
                position_out: Linear::with_bias(
                    &p / "position" / "out",
                    s.position_hidden,
                    3,
                    cfg.position_bias,
                    &mut reg,
                ),
                yaw: Linear::new(&p / "yaw", s.pose_hidden, yaw_bins, &mut reg),
                reward_hidden: Linear::new(
                    &p / "reward" / "hidden",
                    s.pose_hidden,
                    s.reward_hidden,
                    &mut reg,
                ),
                reward_out: Linear::new(&p / "reward" / "out", s.reward_hidden, 2, &mut reg),
            }
        });
        let pose_est = if pose.is_some() { 3 + yaw_bins } else { 0 };
        let map = cfg.aux.map.then(|| {
            let p = path / "map";
            MapDecoder {
                hidden0: Linear::new(&p / "hidden0", s.encoder_out, s.map_hidden, &mut reg),
                hidden1: Linear::new(
                    &p / "hidden1",
                    s.map_hidden + pose_est,
                    s.map_hidden,
                    &mut reg,
                ),
                out: Linear::new(
                    &p / "out",
                    s.map_hidden,
                    cfg.map_size * cfg.map_size,
                    &mut reg,
                ),
            }
        });
        let pose_in = if pose.is_some() {
            s.pose_hidden + pose_est
        } else {
            0
        };
        let core_in = s.encoder_out + cfg.num_actions + 1 + pose_in;
        let core = LstmCell::new(path / "core" / "lstm", core_in, s.core_hidden, &mut reg);
        let head_in = s.core_hidden + if cfg.head_skip { s.encoder_out } else { 0 };
        let policy = Linear::new(
            path / "heads" / "policy",
            head_in,
            cfg.num_actions,
            &mut reg,
        );
        let baseline = Linear::new(path / "heads" / "baseline", head_in, 1, &mut reg);
        Ok(Network {
            cfg: cfg.clone(),
            encoder,
            pose,
            map,
            core,
            policy,
            baseline,
            params: reg,
            device: path.device(),
        })
    }

    /// The configuration the network was built with.
    pub fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    /// Device of the parameters.
    pub fn device(&self) -> Device {
        self.device
    }

    /// Floating-point kind of the parameters (Float normally, Double in gradient checks).
    pub fn kind(&self) -> Kind {
        self.policy.weight.kind()
    }

    /// Named parameters (shallow handles), in construction order.
    pub fn parameters(&self) -> &[(String, Tensor)] {
        &self.params
    }

    /// Number of scalar parameters. Appendix A with single-bias LSTMs gives 2,125,480
    /// (see the `full_parameter_count` test for the per-module sum).
    pub fn parameter_count(&self) -> usize {
        self.params.iter().map(|(_, t)| t.numel()).sum()
    }

    /// Encoder alone: `obs` u8 [N, H, W, 3] → [N, encoder_out] (benchmarks and analysis).
    pub fn encode(&self, obs: &Tensor) -> Tensor {
        self.encoder
            .forward(&obs.to_device(self.device), self.kind())
    }

    /// All-zero initial state for `batch` actors.
    pub fn initial_state(&self, batch: i64, device: Device) -> CoreState {
        let s = &self.cfg.sizes;
        let z = |w: i64| Tensor::zeros([batch, w], (self.kind(), device));
        CoreState {
            core_h: z(s.core_hidden),
            core_c: z(s.core_hidden),
            pose: self
                .pose
                .as_ref()
                .map(|_| (z(s.pose_hidden), z(s.pose_hidden))),
        }
    }

    /// One acting step. `obs` u8 [B, H, W, 3]; `prev_action` i64 `[B]`; `reward` `[B]` raw (clipped
    /// inside); `done` bool `[B]`: rows of `state` are reset to zero BEFORE the step where true
    /// (AGENT_SPEC §3). Wrap in `tch::no_grad` when acting.
    pub fn step(
        &self,
        obs: &Tensor,
        prev_action: &Tensor,
        reward: &Tensor,
        done: &Tensor,
        state: &CoreState,
    ) -> Result<(StepOutput, CoreState), AgentError> {
        let out = self.unroll(
            &obs.unsqueeze(0),
            &prev_action.unsqueeze(0),
            &reward.unsqueeze(0),
            &done.unsqueeze(0),
            state,
        )?;
        let logits = out.policy_logits.squeeze_dim(0); // [B, A]
        let action = logits
            .softmax(-1, Kind::Float)
            .multinomial(1, true)
            .squeeze_dim(-1); // [B]
        let sq = |t: Option<Tensor>| t.map(|t| t.squeeze_dim(0));
        Ok((
            StepOutput {
                baseline: out.baseline.squeeze_dim(0),
                policy_logits: logits,
                action,
                position: sq(out.position),
                yaw_logits: sq(out.yaw_logits),
                local_map: sq(out.local_map),
                reward_logits: sq(out.reward_logits),
            },
            out.final_state,
        ))
    }

    fn check_inputs(
        &self,
        obs: &Tensor,
        prev_actions: &Tensor,
        rewards: &Tensor,
        dones: &Tensor,
        initial: &CoreState,
    ) -> Result<(i64, i64), AgentError> {
        let c = &self.cfg;
        let os = obs.size();
        if os.len() != 5
            || os[2] != c.obs_height
            || os[3] != c.obs_width
            || os[4] != 3
            || obs.kind() != Kind::Uint8
        {
            return Err(shape_err(
                "obs",
                format!("[T+1, B, {}, {}, 3] Uint8", c.obs_height, c.obs_width),
                obs,
            ));
        }
        let (t1, b) = (os[0], os[1]);
        if prev_actions.size() != [t1, b] || prev_actions.kind() != Kind::Int64 {
            return Err(shape_err(
                "prev_actions",
                format!("[{t1}, {b}] Int64"),
                prev_actions,
            ));
        }
        if rewards.size() != [t1, b] || !rewards.is_floating_point() {
            return Err(shape_err("rewards", format!("[{t1}, {b}] float"), rewards));
        }
        if dones.size() != [t1, b] || dones.kind() != Kind::Bool {
            return Err(shape_err("dones", format!("[{t1}, {b}] Bool"), dones));
        }
        let s = &c.sizes;
        let want = [b, s.core_hidden];
        if initial.core_h.size() != want || initial.core_c.size() != want {
            return Err(shape_err(
                "initial core state",
                format!("{want:?}"),
                &initial.core_h,
            ));
        }
        match (&self.pose, &initial.pose) {
            (Some(_), Some((h, cc))) => {
                let want = [b, s.pose_hidden];
                if h.size() != want || cc.size() != want {
                    return Err(shape_err("initial pose state", format!("{want:?}"), h));
                }
            }
            (None, None) => {}
            (Some(_), None) => {
                return Err(AgentError::Shape {
                    what: "initial state".into(),
                    expected: "pose LSTM state (this network has a pose module)".into(),
                    got: "none".into(),
                })
            }
            (None, Some(_)) => {
                return Err(AgentError::Shape {
                    what: "initial state".into(),
                    expected: "no pose LSTM state (this network has no pose module)".into(),
                    got: "a pose state".into(),
                })
            }
        }
        if t1 > 0 && b > 0 {
            let (lo, hi) = (
                i64::try_from(prev_actions.min())?,
                i64::try_from(prev_actions.max())?,
            );
            if lo < 0 || hi >= c.num_actions {
                return Err(AgentError::Value {
                    what: "prev_actions".into(),
                    detail: format!("values in [{lo}, {hi}], allowed [0, {})", c.num_actions),
                });
            }
        }
        Ok((t1, b))
    }

    /// Learner unroll from `initial` over T+1 steps. `obs` u8 [T+1, B, H, W, 3];
    /// `prev_actions` i64 [T+1, B] (agent output i = action chosen after env output i−1, used
    /// as the previous action at step i, scalable_agent convention); `rewards` [T+1, B] raw;
    /// `dones` bool [T+1, B] (state reset before the step where true).
    pub fn unroll(
        &self,
        obs: &Tensor,
        prev_actions: &Tensor,
        rewards: &Tensor,
        dones: &Tensor,
        initial: &CoreState,
    ) -> Result<NetOutput, AgentError> {
        let (t1, b) = self.check_inputs(obs, prev_actions, rewards, dones, initial)?;
        let (dev, kind) = (self.device, self.kind());
        let c = &self.cfg;
        let n = t1 * b;
        let obs = obs
            .to_device(dev)
            .reshape([n, c.obs_height, c.obs_width, 3]);
        let not_done = dones.to_device(dev).logical_not().to_kind(kind); // [T+1, B]
        let enc = self.encoder.forward(&obs, kind); // [N, E]
        let enc_t = enc.view([t1, b, -1]); // [T+1, B, E]

        let mut core_parts = vec![
            enc_t.shallow_clone(),
            prev_actions
                .to_device(dev)
                .one_hot(c.num_actions)
                .to_kind(kind), // [T+1, B, A]
            c.clip_rewards(&rewards.to_device(dev).to_kind(kind))
                .unsqueeze(-1), // [T+1, B, 1]
        ];
        let mut position = None;
        let mut yaw_logits = None;
        let mut reward_logits = None;
        let mut pose_est = None;
        let mut pose_state = None;
        if let (Some(p), Some((h0, c0))) = (&self.pose, &initial.pose) {
            let (hs, h, cc) =
                p.lstm
                    .unroll(&enc_t, &not_done, &h0.to_device(dev), &c0.to_device(dev)); // [T+1, B, P]
            let pos = p
                .position_out
                .forward(&p.position_hidden.forward(&hs).relu())
                .relu(); // [T+1, B, 3]
            let yaw = p.yaw.forward(&hs); // [T+1, B, Y]
            let rew = p.reward_out.forward(&p.reward_hidden.forward(&hs).relu()); // [T+1, B, 2]
            let est = Tensor::cat(&[&pos, &yaw.softmax(-1, kind)], -1); // [T+1, B, 3+Y]
            core_parts.push(hs);
            core_parts.push(est.shallow_clone());
            position = Some(pos);
            yaw_logits = Some(yaw);
            reward_logits = Some(rew);
            pose_est = Some(est);
            pose_state = Some((h, cc));
        }
        let local_map = self.map.as_ref().map(|m| {
            let m0 = m.hidden0.forward(&enc_t).relu(); // [T+1, B, 256]
            let m_in = match &pose_est {
                Some(e) => Tensor::cat(&[&m0, e], -1), // [T+1, B, 256+15]
                None => m0,
            };
            m.out.forward(&m.hidden1.forward(&m_in).relu()).sigmoid() // [T+1, B, S²]
        });
        let core_in = Tensor::cat(&core_parts, -1); // [T+1, B, core_in]
        let (hs, h, cc) = self.core.unroll(
            &core_in,
            &not_done,
            &initial.core_h.to_device(dev),
            &initial.core_c.to_device(dev),
        ); // [T+1, B, 256]
        let head_in = if c.head_skip {
            Tensor::cat(&[&hs, &enc_t], -1) // [T+1, B, 256+E]
        } else {
            hs.shallow_clone()
        };
        let policy_logits = self.policy.forward(&head_in); // [T+1, B, A]
        let baseline = self.baseline.forward(&head_in).squeeze_dim(-1); // [T+1, B]
        Ok(NetOutput {
            policy_logits,
            baseline,
            encoded: enc_t,
            core_input: core_in,
            core_output: hs,
            position,
            yaw_logits,
            local_map,
            reward_logits,
            final_state: CoreState {
                core_h: h,
                core_c: cc,
                pose: pose_state,
            },
        })
    }

    /// The core's gate gain over an [`Network::unroll`] that read `core_input` and returned
    /// `core_output` ([`NetOutput`]; `dones` and `initial` as given to it): 1 = linear regime,
    /// near 0 = saturated gates (a diagnostic, without gradient).
    pub fn core_gate_gain(
        &self,
        core_input: &Tensor,
        core_output: &Tensor,
        dones: &Tensor,
        initial: &CoreState,
    ) -> f64 {
        tch::no_grad(|| {
            let dev = self.device;
            let not_done = dones.to_device(dev).logical_not().to_kind(self.kind()); // [T+1, B]
            let gain = self.core.gate_gain(
                core_input,
                &not_done,
                &initial.core_h.to_device(dev),
                core_output,
            );
            f64::try_from(gain).unwrap_or(f64::NAN)
        })
    }
}

/// Number of trainable scalars in a VarStore (network plus, for a learner, the learned loss
/// weights).
pub fn parameter_count(vs: &nn::VarStore) -> usize {
    vs.trainable_variables().iter().map(Tensor::numel).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(in_dim: i64, hidden: i64) -> LstmCell {
        let vs = nn::VarStore::new(Device::Cpu);
        LstmCell::new(&vs.root() / "cell", in_dim, hidden, &mut Vec::new())
    }

    #[test]
    fn pre_activations_reproduce_the_unroll() {
        tch::manual_seed(3);
        let c = cell(5, 4);
        let x = Tensor::randn([6, 2, 5], (Kind::Float, Device::Cpu));
        let not_done =
            Tensor::from_slice(&[1f32, 1., 1., 1., 0., 1., 1., 0., 1., 1., 1., 1.]).view([6, 2]);
        let h0 = Tensor::randn([2, 4], (Kind::Float, Device::Cpu));
        let c0 = Tensor::randn([2, 4], (Kind::Float, Device::Cpu));
        let (outs, _, _) = c.unroll(&x, &not_done, &h0, &c0);
        // The LSTM equations run again from the reconstructed z give the same h_t.
        let z = c.pre_activations(&x, &not_done, &h0, &outs);
        let mut state = c0;
        for t in 0..6 {
            let g = z.get(t).chunk(4, -1);
            let keep = not_done.get(t).unsqueeze(-1);
            state = &state * &keep * (&g[2] + FORGET_BIAS).sigmoid() + g[0].sigmoid() * g[1].tanh();
            let h = state.tanh() * g[3].sigmoid();
            let err = f64::try_from((h - outs.get(t)).abs().max()).unwrap();
            assert!(err < 1e-5, "step {t}: {err}");
        }
    }

    #[test]
    fn gate_gain_is_one_less_the_forget_bias_at_zero_and_falls_with_scale() {
        let c = cell(3, 2);
        let _ = tch::no_grad(|| c.kernel.shallow_clone().zero_());
        let x = Tensor::ones([1, 1, 3], (Kind::Float, Device::Cpu));
        let zeros = Tensor::zeros([1, 2], (Kind::Float, Device::Cpu));
        let ones = Tensor::ones([1, 1], (Kind::Float, Device::Cpu));
        let outs = Tensor::zeros([1, 1, 2], (Kind::Float, Device::Cpu));
        // z = 0 for every gate: gains 1, 1, σ'(1)/σ'(0), 1.
        let s1 = 1.0 / (1.0 + (-1f64).exp());
        let expected = (3.0 + 4.0 * s1 * (1.0 - s1)) / 4.0;
        let g = f64::try_from(c.gate_gain(&x, &ones, &zeros, &outs)).unwrap();
        assert!((g - expected).abs() < 1e-6, "{g} vs {expected}");
        // A random kernel: larger inputs saturate more gates.
        tch::manual_seed(4);
        let c = cell(8, 4);
        let x = Tensor::randn([1, 16, 8], (Kind::Float, Device::Cpu));
        let (h0, ones) = (
            Tensor::zeros([16, 4], (Kind::Float, Device::Cpu)),
            Tensor::ones([1, 16], (Kind::Float, Device::Cpu)),
        );
        let outs = Tensor::zeros([1, 16, 4], (Kind::Float, Device::Cpu));
        let gain =
            |scale: f64| f64::try_from(c.gate_gain(&(&x * scale), &ones, &h0, &outs)).unwrap();
        let (small, large) = (gain(0.1), gain(100.0));
        assert!(small > 0.9 && large < 0.2, "{small} {large}");
    }
}
