//! The experiment configuration: one TOML file (or none) plus command-line overrides, parsed and
//! validated into plain values before anything is opened ("parse, then build"). Every field has
//! its default here, so the resolved config written into a run directory says exactly how the
//! run was made.

use std::path::{Path, PathBuf};

use agent::AuxLambdas;
use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// Which agent learns: the base IMPALA agent or IMPALA-LM with auxiliary losses (thesis 4-3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// IMPALA alone: policy, baseline and entropy losses (4-5).
    Impala,
    /// IMPALA plus the auxiliary losses named in [`ExperimentConfig::aux`] (4-7).
    ImpalaLm,
}

/// One auxiliary loss of IMPALA-LM (thesis chapter 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Aux {
    /// Pose estimation: position MSE + yaw-bin cross entropy (4-1).
    Pose,
    /// Local map prediction: 20×20 map MSE (4-3).
    Map,
    /// Consistent position estimation (4-2), masked across level changes.
    Consistency,
    /// Reward prediction: zero / non-zero cross entropy (4-4).
    Reward,
}

impl Aux {
    /// Every auxiliary loss, in the order of the thesis.
    pub const ALL: [Aux; 4] = [Aux::Pose, Aux::Map, Aux::Consistency, Aux::Reward];

    /// The name used in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Aux::Pose => "pose",
            Aux::Map => "map",
            Aux::Consistency => "consistency",
            Aux::Reward => "reward",
        }
    }

    /// Parses a name used in configs and on the command line.
    pub fn parse(name: &str) -> Result<Aux, ConfigError> {
        Aux::ALL
            .into_iter()
            .find(|a| a.name() == name.trim())
            .ok_or_else(|| ConfigError::Invalid {
                field: "aux".into(),
                value: name.into(),
                allowed: "a comma-separated subset of pose, map, consistency, reward".into(),
            })
    }
}

/// How the auxiliary losses are weighted (thesis 5-3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Weights {
    /// Learned homoscedastic-uncertainty weights, `L e^{-β} + β` (4-9).
    Learned,
    /// Fixed weights λ = 1 (4-8), the thesis' "natural first guess".
    Fixed,
}

/// Where inference and the learner run; the actors always run on the CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DeviceKind {
    /// Everything on the CPU.
    Cpu,
    /// Inference and learner on CUDA device 0.
    Cuda,
}

/// Reward clipping applied by the learner (AGENT_SPEC §5 step 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardClipping {
    /// r̂ = clip(r, −1, 1), the scalable_agent default.
    AbsOne,
    /// s = tanh(r/5); r̂ = 5·(0.3·s if r < 0 else s).
    SoftAsymmetric,
}

/// How the auxiliary means are scaled against the summed IMPALA terms (`agent::AuxScale`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AuxScale {
    /// Means over the batch, as eq. (4-1)…(4-4) write them (per-sample share 1/(B·T)).
    Mean,
    /// The per-sample share the thesis had at 16 × 100 (factor B·T/1600), at any B·T.
    Thesis,
    /// Summed over the batch like the RL terms (factor B·T).
    Sum,
}

/// Table 5-4 hyperparameters (defaults are the thesis values).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Hyper {
    /// Discount factor γ; default 0.99.
    pub discount: f64,
    /// Trajectories per learner batch; default 16.
    pub batch_size: usize,
    /// Agent steps per trajectory T (each trajectory carries T+1 steps); default 100.
    pub unroll_length: usize,
    /// Environment frames per agent step; default 4.
    pub action_repeat: usize,
    /// Policy-gradient loss scaling λ_π; default 1.0.
    pub policy_cost: f64,
    /// Value loss scaling λ_V; default 0.5.
    pub baseline_cost: f64,
    /// Entropy loss scaling λ_H; default 0.00025.
    pub entropy_cost: f64,
    /// Initial learning rate, annealed linearly to 0 over `total_frames` (or `lr_anneal_frames`);
    /// default 0.00048.
    pub learning_rate: f64,
    /// RMSProp decay; default 0.99.
    pub rmsprop_decay: f64,
    /// RMSProp ε (inside the square root); default 0.1.
    pub rmsprop_epsilon: f64,
    /// RMSProp momentum; default 0.0.
    pub rmsprop_momentum: f64,
    /// RMSProp's mean square starts at 0 and is divided by 1 − decay^t (Adam's bias
    /// correction), so the first steps are ≈ lr like the later ones; default false (TF: it
    /// starts at 1, and with summed losses the first steps are up to 10 × lr).
    pub rmsprop_bias_correction: bool,
    /// Reward clipping; default `abs_one`.
    pub reward_clipping: RewardClipping,
    /// Scale of the auxiliary means against the RL sums; default `mean` (as written).
    pub aux_scale: AuxScale,
    /// Learned weighting also learns α on L_IMPALA (eq. 4-9 as written); default true. Plain
    /// IMPALA never has an α (eq. 4-5).
    pub learn_alpha: bool,
    /// Learning rate of the loss weights α, β_i as a multiple of `learning_rate`; default 1.
    pub loss_weights_lr_scale: f64,
    /// Learning rate of the value head as a multiple of `learning_rate`; default 1 (the thesis).
    pub baseline_lr_scale: f64,
    /// Learning rate of the recurrent core as a multiple of `learning_rate`; default 1 (the
    /// thesis).
    pub core_lr_scale: f64,
    /// Frames over which the learning rate falls linearly to 0; 0 (default) = `total_frames`.
    /// A shorter run with the schedule of a longer one (a screening run of 2·10^6 frames of a
    /// 10^7-frame plan), or scalable_agent's 10^9 (lr almost constant).
    pub lr_anneal_frames: u64,
    /// Every this many updates, log each loss term's gradient norm on the shared encoder
    /// (one extra backward pass per term); 0 = never; default 100.
    pub diagnostics_every: u64,
    /// Start each actor's first episode at a seeded random point of its length, so that episode
    /// ends spread over batches as with DMLab actors started at different times (the cut
    /// first episodes are not logged); default false (all actors start together).
    pub stagger_episodes: bool,
    /// Share of each learner batch drawn uniformly from the newest `replay_capacity`
    /// trajectories instead of fresh from the actors ([`crate::replay`]); 0 (default) = none,
    /// as in the thesis. Frames count only the fresh trajectories, so a run makes
    /// 1/(1 − share) times the updates per frame.
    pub replay_fraction: f64,
    /// Trajectories the replay buffer keeps; default 256.
    pub replay_capacity: usize,
    /// The reward-prediction loss (4-4) weighs the positive and the zero class equally
    /// (`agent::losses::balanced_reward_loss`), as UNREAL's skewed sampling does; default
    /// false (the thesis's plain mean, where 0.4 % positives leave the head at its marginal).
    pub reward_balance: bool,
    /// The reward-prediction target looks this many transitions ahead: positive when a reward
    /// comes within them, in the same episode and unroll (`agent::losses::reward_within`);
    /// default 1 (the thesis: the next transition only).
    pub reward_horizon: usize,
}

impl Default for Hyper {
    fn default() -> Self {
        Hyper {
            discount: 0.99,
            batch_size: 16,
            unroll_length: 100,
            action_repeat: 4,
            policy_cost: 1.0,
            baseline_cost: 0.5,
            entropy_cost: 0.00025,
            learning_rate: 0.00048,
            rmsprop_decay: 0.99,
            rmsprop_epsilon: 0.1,
            rmsprop_momentum: 0.0,
            rmsprop_bias_correction: false,
            reward_clipping: RewardClipping::AbsOne,
            aux_scale: AuxScale::Mean,
            learn_alpha: true,
            loss_weights_lr_scale: 1.0,
            baseline_lr_scale: 1.0,
            core_lr_scale: 1.0,
            lr_anneal_frames: 0,
            diagnostics_every: 100,
            stagger_episodes: false,
            replay_fraction: 0.0,
            replay_capacity: 256,
            reward_balance: false,
            reward_horizon: 1,
        }
    }
}

/// Thread counts: actors, inference and the learner share the machine's cores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Threads {
    /// Threads of the vectorised environment stepper; default 2 (all cores: stepping and
    /// inference alternate, so they do not compete).
    pub env: usize,
    /// libtorch intra-op threads of the inference loop; default 1 (see docs/PERFORMANCE.md).
    pub inference: usize,
    /// libtorch intra-op threads of the learner; default: every core of the machine. With
    /// passive OpenMP waiting (the `impala-lm` binary sets it) the learner takes the cores the
    /// actors leave idle (2 cores: 1.25× the frames/s of 1 thread, docs/PERFORMANCE.md).
    pub learner: usize,
    /// Actor groups: each group owns `actors / groups` worlds and its own inference loop, so one
    /// group can step while another infers; default 1 (one forward pass over all actors; the
    /// run is learner-bound, docs/PERFORMANCE.md).
    pub actor_groups: usize,
    /// Capacity of the trajectory queue, in trajectories; default `2 × batch_size` when 0.
    pub queue_capacity: usize,
}

impl Default for Threads {
    fn default() -> Self {
        Threads {
            env: 2,
            inference: 1,
            learner: std::thread::available_parallelism()
                .map_or(1, |n| n.get())
                .min(256),
            actor_groups: 1,
            queue_capacity: 0,
        }
    }
}

/// Network size preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NetSize {
    /// Appendix A of the thesis (2.1 M parameters).
    Thesis,
    /// A few thousand parameters: tests and quick pipeline checks only.
    Tiny,
}

/// Network construction switches (performance levers of the agent crate).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Net {
    /// Layer widths; default `thesis`.
    pub size: NetSize,
    /// Channels-last memory layout of the conv stack; default true (same maths, faster with
    /// oneDNN on CPU, see docs/PERFORMANCE.md).
    pub channels_last: bool,
    /// Encoder convolutions and linear layer in bfloat16. Default: on where the CPU computes
    /// bf16 natively (AVX512-BF16: the learner step is 1.9× faster, docs/PERFORMANCE.md, and
    /// every learning result in docs/RESULTS.md used it), off elsewhere, where oneDNN would
    /// emulate it slowly. The resolved value is written to the run's config.toml.
    pub bf16: bool,
    /// Initial bias of the position head's ReLU outputs; default 1 (0: every bias at zero, the
    /// runs before Dec 15 2026, where an output could start dead, docs/RESULTS.md).
    pub position_bias: f64,
    /// The encoder's output normalised per frame (LayerNorm, no parameters) before the LSTMs
    /// and the map read it; default false (the thesis).
    pub encoder_layer_norm: bool,
    /// The policy and baseline heads read the encoder's output beside the core's (a skip
    /// past the core LSTM); default false (Appendix A).
    pub head_skip: bool,
}

impl Default for Net {
    fn default() -> Self {
        Net {
            size: NetSize::Thesis,
            channels_last: true,
            bf16: native_bf16(),
            position_bias: 1.0,
            encoder_layer_norm: false,
            head_skip: false,
        }
    }
}

/// Whether this CPU computes bf16 natively (AVX512-BF16), the default of `net.bf16`.
pub fn native_bf16() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512bf16")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One experiment: what learns on which task for how long, and where the results go.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// Task: a lab task name (`stage1` … `stage4`, `smoke`, …) or a path to a task TOML file.
    pub task: String,
    /// Agent variant; default `impala-lm`.
    pub variant: Variant,
    /// Auxiliary losses of IMPALA-LM; default pose + map (the set of thesis 5-5).
    pub aux: Vec<Aux>,
    /// Auxiliary weighting; default learned (thesis 5-3).
    pub weights: Weights,
    /// The auxiliary weights λ_i: of eq. (4-8) with `weights = "fixed"`, a constant factor on
    /// each term before its learned weight with `weights = "learned"`; default all 1 (thesis).
    pub lambdas: AuxLambdas,
    /// Total environment frames (agent steps × action repeat); default 10^7 (Stage 1).
    pub total_frames: u64,
    /// Seed of the network initialisation, the worlds and the action sampling; default 1.
    pub seed: u64,
    /// Number of actors (worlds); default 20.
    pub actors: usize,
    /// Device of inference and learner; default cpu.
    pub device: DeviceKind,
    /// Minutes between periodic checkpoints; default 10.
    pub checkpoint_minutes: f64,
    /// Checkpoints kept on disk (older ones are deleted); default 3.
    pub keep_checkpoints: usize,
    /// Consecutive non-finite losses or gradients that stop the run; default 10.
    pub max_bad_updates: usize,
    /// Output directory of the run; default `runs/stage1`.
    pub out: PathBuf,
    /// Table 5-4 hyperparameters.
    pub hyper: Hyper,
    /// Thread counts.
    pub threads: Threads,
    /// Network switches.
    pub net: Net,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        ExperimentConfig {
            task: "stage1".into(),
            variant: Variant::ImpalaLm,
            aux: vec![Aux::Pose, Aux::Map],
            weights: Weights::Learned,
            lambdas: AuxLambdas::default(),
            total_frames: 10_000_000,
            seed: 1,
            actors: 20,
            device: DeviceKind::Cpu,
            checkpoint_minutes: 10.0,
            keep_checkpoints: 3,
            max_bad_updates: 10,
            out: PathBuf::from("runs/stage1"),
            hyper: Hyper::default(),
            threads: Threads::default(),
            net: Net::default(),
        }
    }
}

/// Every overridable field, as `key = allowed` lines, for help texts and error messages.
pub const FIELDS: &[(&str, &str)] = &[
    (
        "task",
        "a task name (stage1..stage4, smoke, ...) or a task TOML file",
    ),
    ("variant", "impala | impala-lm"),
    ("aux", "a subset of pose, map, consistency, reward"),
    ("weights", "learned | fixed"),
    ("lambdas.position", "0 <= x <= 10000"),
    ("lambdas.yaw", "0 <= x <= 10000"),
    ("lambdas.consistency", "0 <= x <= 10000"),
    ("lambdas.map", "0 <= x <= 10000"),
    ("lambdas.reward", "0 <= x <= 10000"),
    ("total_frames", "1 ..= 10^12"),
    ("seed", "any u64"),
    ("actors", "1 ..= 1024"),
    ("device", "cpu | cuda"),
    ("checkpoint_minutes", "0 < x <= 10080"),
    ("keep_checkpoints", "1 ..= 1000"),
    ("max_bad_updates", "1 ..= 10^6"),
    ("out", "a directory path"),
    ("hyper.discount", "0 <= x <= 1"),
    ("hyper.batch_size", "1 ..= actors x 64"),
    ("hyper.unroll_length", "1 ..= 10000"),
    ("hyper.action_repeat", "1 ..= 100"),
    ("hyper.policy_cost", "0 <= x <= 1000"),
    ("hyper.baseline_cost", "0 <= x <= 1000"),
    ("hyper.entropy_cost", "0 <= x <= 1000"),
    ("hyper.learning_rate", "0 < x <= 1"),
    ("hyper.rmsprop_decay", "0 <= x < 1"),
    ("hyper.rmsprop_epsilon", "0 < x <= 10"),
    ("hyper.rmsprop_momentum", "0 <= x < 1"),
    ("hyper.rmsprop_bias_correction", "true | false"),
    ("hyper.reward_clipping", "abs_one | soft_asymmetric"),
    ("hyper.aux_scale", "mean | thesis | sum"),
    ("hyper.learn_alpha", "true | false"),
    ("hyper.loss_weights_lr_scale", "0 <= x <= 10000"),
    ("hyper.baseline_lr_scale", "0 <= x <= 10000"),
    ("hyper.core_lr_scale", "0 <= x <= 10000"),
    ("hyper.lr_anneal_frames", "0 (= total_frames) ..= 10^12"),
    ("hyper.diagnostics_every", "0 (never) ..= 10^9 updates"),
    ("hyper.stagger_episodes", "true | false"),
    ("hyper.replay_fraction", "0 <= x < 1"),
    ("hyper.replay_capacity", "1 ..= 100000 trajectories"),
    ("hyper.reward_balance", "true | false"),
    ("hyper.reward_horizon", "1 ..= 1000 transitions"),
    ("threads.env", "1 ..= 256"),
    ("threads.inference", "1 ..= 256"),
    ("threads.learner", "1 ..= 256"),
    ("threads.actor_groups", "1 ..= actors"),
    ("threads.queue_capacity", "0 (= 2 x batch_size) ..= 100000"),
    ("net.size", "thesis | tiny"),
    ("net.channels_last", "true | false"),
    ("net.bf16", "true | false"),
    ("net.position_bias", "0 <= x <= 100"),
    ("net.encoder_layer_norm", "true | false"),
    ("net.head_skip", "true | false"),
];

impl ExperimentConfig {
    /// Reads a config file, applies `key=value` overrides (dotted keys, TOML values; a value that
    /// is not valid TOML is taken as a string), then validates. Missing fields take defaults.
    pub fn load(file: Option<&Path>, overrides: &[(String, String)]) -> Result<Self, ConfigError> {
        let mut root = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
                    path: path.to_owned(),
                    source,
                })?;
                text.parse::<toml::Table>()
                    .map_err(|e| ConfigError::Parse {
                        path: path.to_owned(),
                        message: e.to_string(),
                    })?
            }
            None => toml::Table::new(),
        };
        for (key, value) in overrides {
            set_dotted(&mut root, key, value)?;
        }
        let config: ExperimentConfig =
            toml::Value::Table(root)
                .try_into()
                .map_err(|e: toml::de::Error| ConfigError::Field {
                    message: e.to_string(),
                })?;
        config.validate()?;
        Ok(config)
    }

    /// The resolved config as TOML (what `config.toml` of a run holds).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the config contains only TOML-representable values")
    }

    /// Parses a resolved config written by [`to_toml`](Self::to_toml).
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let config: ExperimentConfig = toml::from_str(text).map_err(|e| ConfigError::Field {
            message: e.to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every field against its allowed range ([`FIELDS`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let h = &self.hyper;
        let t = &self.threads;
        range_u("total_frames", self.total_frames, 1, 1_000_000_000_000)?;
        range_u("actors", self.actors as u64, 1, 1024)?;
        range_f(
            "checkpoint_minutes",
            self.checkpoint_minutes,
            0.0,
            false,
            10080.0,
        )?;
        range_u("keep_checkpoints", self.keep_checkpoints as u64, 1, 1000)?;
        range_u("max_bad_updates", self.max_bad_updates as u64, 1, 1_000_000)?;
        for (field, v) in self.lambdas.named() {
            range_f(field, v, 0.0, true, 10_000.0)?;
        }
        range_f("hyper.discount", h.discount, 0.0, true, 1.0)?;
        range_u(
            "hyper.batch_size",
            h.batch_size as u64,
            1,
            self.actors as u64 * 64,
        )?;
        range_u("hyper.unroll_length", h.unroll_length as u64, 1, 10_000)?;
        range_u("hyper.action_repeat", h.action_repeat as u64, 1, 100)?;
        range_f("hyper.policy_cost", h.policy_cost, 0.0, true, 1000.0)?;
        range_f("hyper.baseline_cost", h.baseline_cost, 0.0, true, 1000.0)?;
        range_f("hyper.entropy_cost", h.entropy_cost, 0.0, true, 1000.0)?;
        range_f("hyper.learning_rate", h.learning_rate, 0.0, false, 1.0)?;
        range_f("hyper.rmsprop_epsilon", h.rmsprop_epsilon, 0.0, false, 10.0)?;
        range_f(
            "hyper.loss_weights_lr_scale",
            h.loss_weights_lr_scale,
            0.0,
            true,
            10_000.0,
        )?;
        range_f(
            "hyper.baseline_lr_scale",
            h.baseline_lr_scale,
            0.0,
            true,
            10_000.0,
        )?;
        range_f("hyper.core_lr_scale", h.core_lr_scale, 0.0, true, 10_000.0)?;
        range_u(
            "hyper.lr_anneal_frames",
            h.lr_anneal_frames,
            0,
            1_000_000_000_000,
        )?;
        range_u(
            "hyper.diagnostics_every",
            h.diagnostics_every,
            0,
            1_000_000_000,
        )?;
        if !(0.0..1.0).contains(&h.replay_fraction) {
            return Err(invalid("hyper.replay_fraction", h.replay_fraction));
        }
        range_u(
            "hyper.replay_capacity",
            h.replay_capacity as u64,
            1,
            100_000,
        )?;
        range_u("hyper.reward_horizon", h.reward_horizon as u64, 1, 1000)?;
        if !(0.0..1.0).contains(&h.rmsprop_decay) {
            return Err(invalid("hyper.rmsprop_decay", h.rmsprop_decay));
        }
        if !(0.0..1.0).contains(&h.rmsprop_momentum) {
            return Err(invalid("hyper.rmsprop_momentum", h.rmsprop_momentum));
        }
        range_f(
            "net.position_bias",
            self.net.position_bias,
            0.0,
            true,
            100.0,
        )?;
        range_u("threads.env", t.env as u64, 1, 256)?;
        range_u("threads.inference", t.inference as u64, 1, 256)?;
        range_u("threads.learner", t.learner as u64, 1, 256)?;
        range_u(
            "threads.actor_groups",
            t.actor_groups as u64,
            1,
            self.actors as u64,
        )?;
        range_u(
            "threads.queue_capacity",
            t.queue_capacity as u64,
            0,
            100_000,
        )?;
        if self.task.trim().is_empty() {
            return Err(invalid("task", "\"\""));
        }
        if self.out.as_os_str().is_empty() {
            return Err(invalid("out", "\"\""));
        }
        let mut seen = self.aux.clone();
        seen.sort();
        seen.dedup();
        if seen.len() != self.aux.len() {
            return Err(invalid("aux", format!("{:?}", self.aux)));
        }
        Ok(())
    }

    /// The auxiliary losses actually used: none for the base IMPALA agent.
    pub fn active_aux(&self) -> Vec<Aux> {
        match self.variant {
            Variant::Impala => Vec::new(),
            Variant::ImpalaLm => self.aux.clone(),
        }
    }

    /// Fresh trajectories in a batch once the replay buffer is full enough to replay
    /// (B without replay).
    pub fn fresh_per_batch(&self) -> usize {
        crate::replay::fresh_per_batch(self.hyper.batch_size, self.hyper.replay_fraction)
    }

    /// Environment frames consumed by one learner update without replay: B × T × action repeat
    /// (AGENT_SPEC §5.10). An update that replays consumes only [`Self::fresh_per_batch`] × T ×
    /// action repeat.
    pub fn frames_per_update(&self) -> u64 {
        (self.hyper.batch_size * self.hyper.unroll_length * self.hyper.action_repeat) as u64
    }

    /// The learning rate after `frames` frames: linear from `hyper.learning_rate` to 0 over
    /// `hyper.lr_anneal_frames` (or `total_frames`).
    pub fn learning_rate_at(&self, frames: u64) -> f64 {
        let horizon = match self.hyper.lr_anneal_frames {
            0 => self.total_frames,
            n => n,
        };
        agent::lr_at(frames, horizon, self.hyper.learning_rate)
    }

    /// Capacity of the trajectory queue.
    pub fn queue_capacity(&self) -> usize {
        if self.threads.queue_capacity == 0 {
            2 * self.hyper.batch_size
        } else {
            self.threads.queue_capacity
        }
    }
}

fn allowed(field: &str) -> String {
    FIELDS
        .iter()
        .find(|(k, _)| *k == field)
        .map(|(_, a)| a.to_string())
        .unwrap_or_default()
}

fn invalid(field: &str, value: impl ToString) -> ConfigError {
    ConfigError::Invalid {
        field: field.into(),
        value: value.to_string(),
        allowed: allowed(field),
    }
}

fn range_u(field: &str, value: u64, lo: u64, hi: u64) -> Result<(), ConfigError> {
    if value < lo || value > hi {
        return Err(ConfigError::Invalid {
            field: field.into(),
            value: value.to_string(),
            allowed: format!("{lo} ..= {hi}"),
        });
    }
    Ok(())
}

fn range_f(
    field: &str,
    value: f64,
    lo: f64,
    lo_inclusive: bool,
    hi: f64,
) -> Result<(), ConfigError> {
    let above = if lo_inclusive {
        value >= lo
    } else {
        value > lo
    };
    if !value.is_finite() || !above || value > hi {
        return Err(invalid(field, value));
    }
    Ok(())
}

/// Sets `a.b.c = value` in a TOML table, creating sub-tables; rejects unknown keys.
fn set_dotted(root: &mut toml::Table, key: &str, raw: &str) -> Result<(), ConfigError> {
    if !FIELDS.iter().any(|(k, _)| *k == key) {
        let known: Vec<&str> = FIELDS.iter().map(|(k, _)| *k).collect();
        return Err(ConfigError::UnknownField {
            field: key.into(),
            known: known.join(", "),
        });
    }
    let value = parse_value(key, raw);
    let mut parts: Vec<&str> = key.split('.').collect();
    let leaf = parts.pop().expect("split yields at least one part");
    let mut table = root;
    for part in parts {
        let entry = table
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(ConfigError::Invalid {
                    field: part.into(),
                    value: entry.to_string(),
                    allowed: "a table".into(),
                })
            }
        };
    }
    table.insert(leaf.to_string(), value);
    Ok(())
}

/// A command-line value as TOML: numbers (also `1e7` for integer fields), booleans, lists for
/// `aux` (`pose,map`), otherwise a string.
fn parse_value(key: &str, raw: &str) -> toml::Value {
    if key == "aux" {
        let items = raw.split(',').map(str::trim).filter(|s| !s.is_empty());
        return toml::Value::Array(items.map(|s| toml::Value::String(s.into())).collect());
    }
    let integer_fields = [
        "total_frames",
        "seed",
        "actors",
        "keep_checkpoints",
        "max_bad_updates",
        "hyper.batch_size",
        "hyper.unroll_length",
        "hyper.action_repeat",
        "hyper.diagnostics_every",
        "hyper.lr_anneal_frames",
        "threads.env",
        "threads.inference",
        "threads.learner",
        "threads.actor_groups",
        "threads.queue_capacity",
    ];
    if integer_fields.contains(&key) {
        if let Ok(i) = raw.replace('_', "").parse::<i64>() {
            return toml::Value::Integer(i);
        }
        // Scientific notation such as `1e7`, exact when it names an integer.
        if let Ok(f) = raw.parse::<f64>() {
            if f.fract() == 0.0 && f.abs() < 9.0e18 {
                return toml::Value::Integer(f as i64);
            }
        }
        return toml::Value::String(raw.into());
    }
    match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => {
            let v = t.remove("v").expect("just parsed");
            // Integers given for float fields stay valid: `--set hyper.discount=1`.
            match v {
                toml::Value::Integer(i) if !integer_fields.contains(&key) => {
                    toml::Value::Float(i as f64)
                }
                other => other,
            }
        }
        Err(_) => toml::Value::String(raw.into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn defaults_are_the_thesis_settings() {
        let c = ExperimentConfig::load(None, &[]).unwrap();
        assert_eq!(c.task, "stage1");
        assert_eq!(c.variant, Variant::ImpalaLm);
        assert_eq!(c.aux, vec![Aux::Pose, Aux::Map]);
        assert_eq!(c.weights, Weights::Learned);
        assert_eq!(c.total_frames, 10_000_000);
        assert_eq!(c.actors, 20);
        // Table 5-4.
        let h = &c.hyper;
        assert_eq!(
            (h.batch_size, h.unroll_length, h.action_repeat),
            (16, 100, 4)
        );
        assert_eq!(
            (h.discount, h.policy_cost, h.baseline_cost, h.entropy_cost),
            (0.99, 1.0, 0.5, 0.00025)
        );
        assert_eq!(
            (
                h.learning_rate,
                h.rmsprop_decay,
                h.rmsprop_epsilon,
                h.rmsprop_momentum
            ),
            (0.00048, 0.99, 0.1, 0.0)
        );
        assert_eq!(c.frames_per_update(), 6400);
    }

    #[test]
    fn overrides_apply_over_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("exp.toml");
        std::fs::write(
            &path,
            "task = \"smoke\"\nseed = 7\n[hyper]\nlearning_rate = 0.001\n",
        )
        .unwrap();
        let c = ExperimentConfig::load(
            Some(&path),
            &set(&[
                ("seed", "9"),
                ("total_frames", "1e7"),
                ("aux", "pose,map,reward"),
                ("hyper.discount", "1"),
                ("lambdas.map", "0.05"),
            ]),
        )
        .unwrap();
        assert_eq!(c.lambdas.map, 0.05);
        assert_eq!(c.lambdas.yaw, 1.0);
        assert_eq!(c.task, "smoke");
        assert_eq!(c.seed, 9);
        assert_eq!(c.total_frames, 10_000_000);
        assert_eq!(c.aux, vec![Aux::Pose, Aux::Map, Aux::Reward]);
        assert_eq!(c.hyper.learning_rate, 0.001);
        assert_eq!(c.hyper.discount, 1.0);
    }

    #[test]
    fn resolved_config_round_trips() {
        let c =
            ExperimentConfig::load(None, &set(&[("task", "smoke"), ("weights", "fixed")])).unwrap();
        assert_eq!(ExperimentConfig::from_toml(&c.to_toml()).unwrap(), c);
    }

    #[test]
    fn invalid_values_name_the_field_and_range() {
        let cases = [
            ("hyper.discount", "1.5", "hyper.discount", "0 <= x <= 1"),
            ("actors", "0", "actors", "1 ..= 1024"),
            (
                "hyper.learning_rate",
                "0",
                "hyper.learning_rate",
                "0 < x <= 1",
            ),
            (
                "threads.actor_groups",
                "50",
                "threads.actor_groups",
                "1 ..= 20",
            ),
            ("hyper.batch_size", "0", "hyper.batch_size", "1 ..= 1280"),
            ("lambdas.map", "-1", "lambdas.map", "0 <= x <= 10000"),
        ];
        for (key, value, field, range) in cases {
            let err = ExperimentConfig::load(None, &set(&[(key, value)]))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(field) && err.contains(range),
                "{key}={value}: {err}"
            );
        }
    }

    #[test]
    fn learning_rate_anneals_over_total_frames_or_its_own_horizon() {
        let plain = ExperimentConfig::load(None, &set(&[("total_frames", "2000000")])).unwrap();
        assert_eq!(plain.learning_rate_at(0), 0.00048);
        assert_eq!(plain.learning_rate_at(2_000_000), 0.0);
        let screen = ExperimentConfig::load(
            None,
            &set(&[
                ("total_frames", "2000000"),
                ("hyper.lr_anneal_frames", "10000000"),
            ]),
        )
        .unwrap();
        // The first 2·10^6 frames of a 10^7-frame schedule: 0.8 of the rate at the end.
        assert!((screen.learning_rate_at(2_000_000) - 0.8 * 0.00048).abs() < 1e-15);
        assert!(ExperimentConfig::load(None, &set(&[("hyper.lr_anneal_frames", "-1")])).is_err());
    }

    #[test]
    fn unknown_or_mistyped_fields_are_rejected() {
        let err = ExperimentConfig::load(None, &set(&[("hyper.lr", "0.1")]))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("hyper.lr") && err.contains("hyper.learning_rate"),
            "{err}"
        );
        let err = ExperimentConfig::load(None, &set(&[("variant", "a3c")]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("variant") || err.contains("a3c"), "{err}");
        let err = ExperimentConfig::load(None, &set(&[("aux", "pose,pose")]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("aux"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, "sed = 3\n").unwrap();
        let err = ExperimentConfig::load(Some(&path), &[])
            .unwrap_err()
            .to_string();
        assert!(err.contains("sed"), "{err}");
    }
}
