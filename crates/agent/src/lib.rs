//! # agent — the IMPALA-LM network and learner on libtorch
//!
//! This crate holds everything that touches gradients, for the thesis re-implementation:
//!
//! * [`Network`] — Appendix A: residual conv encoder (16/32/32 channels) → 256, the pose LSTM
//!   (128) with position / yaw / reward heads, the local-map decoder, and the core LSTM (256) with
//!   policy and baseline heads. [`Network::step`] acts ([B, …]), [`Network::unroll`] re-runs a
//!   time-major trajectory ([T+1, B, …]); both reset the recurrent state where `done`.
//! * [`vtrace_from_logits`] — V-trace targets (eq. 2-4…2-6, AGENT_SPEC §5.6).
//! * [`losses`] — every loss: IMPALA (4-6), pose (4-1), consistency (4-2), local map (4-3),
//!   reward prediction (4-4), fixed (4-8) and learned-uncertainty (4-9) weighting.
//! * [`Learner`] — one update on a [`Batch`]: unroll, V-trace, losses, NaN quarantine, TF-style
//!   [`RmsProp`]; [`Learner::save`] / [`Learner::load`] checkpoints (safetensors + checksum).
//! * [`AgentConfig`] — defaults are thesis Table 5-4; [`AgentConfig::validate`] names the bad
//!   field. [`AuxSet::none`] gives plain IMPALA.
//!
//! Shapes follow scalable_agent: time-major [T+1, B], element 0 overlapping the previous unroll;
//! agent output i (action, logits) is chosen after env output i−1.
//!
//! Performance switches: [`AgentConfig::channels_last`] (conv stack in NHWC memory format) and
//! [`AgentConfig::bf16`] (encoder convolutions and linear layer in bfloat16; LSTMs, heads,
//! losses and optimiser in f32). Torch's intra-op thread count is process-wide: set it once with
//! [`set_torch_threads`].
//!
//! ```no_run
//! use agent::{AgentConfig, Batch, Learner, lr_at};
//! use tch::{Device, Kind, Tensor};
//!
//! tch::manual_seed(1);
//! let cfg = AgentConfig::default(); // IMPALA-LM, learned weights, Table 5-4
//! let mut learner = Learner::new(&cfg, agent::cuda_device().unwrap_or(Device::Cpu))?;
//! println!("{} parameters", learner.network().parameter_count()); // 2,125,480
//! let net = learner.network();
//! let state = net.initial_state(2, net.device());
//! let obs = Tensor::zeros([2, 72, 96, 3], (Kind::Uint8, Device::Cpu));
//! let zeros = Tensor::zeros([2], (Kind::Int64, Device::Cpu));
//! let (out, next_state) = tch::no_grad(|| {
//!     net.step(&obs, &zeros, &zeros.to_kind(Kind::Float), &zeros.to_kind(Kind::Bool), &state)
//! })?;
//! # Ok::<(), agent::AgentError>(())
//! ```
//!
//! A learner step on a [`Batch`] of B trajectories (see its fields for the layout):
//!
//! ```no_run
//! # use agent::{Batch, Learner, lr_at};
//! fn train_step(learner: &mut Learner, batch: &Batch, frames: u64) -> Result<(), agent::AgentError> {
//!     let lr = lr_at(frames, 1_000_000_000, learner.config().learning_rate);
//!     let report = learner.update(batch, lr)?; // NonFinite error: update skipped
//!     for (tag, value) in report.metrics() {
//!         println!("{tag} {value}"); // losses/policy, weights/beta_map, ...
//!     }
//!     Ok(())
//! }
//! ```
#![deny(missing_docs)]

mod checkpoint;
mod config;
mod cuda;
mod learner;
pub mod losses;
mod memory;
mod net;
mod rmsprop;
mod vtrace;

#[cfg(test)]
mod tests;

pub use config::{
    AgentConfig, AuxLambdas, AuxScale, AuxSet, NetSizes, RewardClipping, Weighting,
    THESIS_BATCH_SAMPLES,
};
pub use cuda::cuda_device;
pub use learner::{
    live_fraction, load_network, lr_at, AuxTerm, Batch, Learner, LossTerms, UpdateReport,
    UpdateTimings, POSITION_SCALE,
};
pub use memory::retain_freed_memory;
pub use net::{parameter_count, CoreState, NetOutput, Network, StepOutput};
pub use rmsprop::RmsProp;
pub use vtrace::{
    action_log_probs, vtrace_from_importance_weights, vtrace_from_logits, VTraceClips,
    VTraceReturns,
};

/// Errors of this crate. Each variant says what was wrong and, where known, what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A configuration field is out of range.
    #[error("invalid agent configuration: {field} = {value} (allowed: {allowed})")]
    InvalidConfig {
        /// Field name, e.g. `discount`.
        field: &'static str,
        /// The rejected value.
        value: String,
        /// The allowed range.
        allowed: &'static str,
    },
    /// An input tensor has the wrong shape or kind.
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// Which input.
        what: String,
        /// Expected shape / kind.
        expected: String,
        /// What was given.
        got: String,
    },
    /// An input tensor holds values out of range.
    #[error("{what}: {detail}")]
    Value {
        /// Which input.
        what: String,
        /// What was wrong.
        detail: String,
    },
    /// The loss or the gradient was NaN or infinite; the update was skipped.
    #[error("non-finite {what} ({value}); update skipped")]
    NonFinite {
        /// `total loss` or `gradient norm`.
        what: String,
        /// The offending value.
        value: f64,
    },
    /// A checkpoint could not be written or read.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// File path.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// An error reported by libtorch.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
}

/// Sets torch's intra-op thread count (process-wide); `n = 0` keeps torch's default
/// (one thread per core). Call once at start-up.
///
/// On a machine whose cores are also busy with actors, OpenMP's default spin-waiting makes
/// more than one thread cost far more CPU than it saves (docs/PERFORMANCE.md "## Agent"): use
/// 1 thread, or start the process with `OMP_WAIT_POLICY=PASSIVE` in its environment (libgomp
/// reads it at load time, so it cannot be set from here).
pub fn set_torch_threads(n: usize) {
    if n > 0 {
        tch::set_num_threads(n as i32);
    }
}
