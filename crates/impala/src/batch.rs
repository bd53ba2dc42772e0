//! The bridge between plain trajectories and the agent's tensors: the agent configuration of an
//! experiment, core states as flat f32 rows (so actors can keep them in plain buffers), and B
//! trajectories stacked into one time-major [`agent::Batch`] of shape [T+1, B, …].

use agent::{AgentConfig, AuxSet, Batch, CoreState, NetSizes, Weighting};
use tch::{Device, Kind, Tensor};

use crate::config::{
    native_bf16, Aux, AuxScale, ExperimentConfig, NetSize, RewardClipping, Weights,
};
use crate::trajectory::{StepSpec, Trajectory};

/// The agent configuration of `cfg` on a task with `obs_h × obs_w` views and `map_size²` maps.
pub fn agent_config(
    cfg: &ExperimentConfig,
    obs_h: usize,
    obs_w: usize,
    map_size: usize,
) -> AgentConfig {
    let aux = cfg.active_aux();
    let h = &cfg.hyper;
    AgentConfig {
        aux: AuxSet {
            pose: aux.contains(&Aux::Pose),
            consistency: aux.contains(&Aux::Consistency),
            map: aux.contains(&Aux::Map),
            reward: aux.contains(&Aux::Reward),
        },
        weighting: match cfg.weights {
            Weights::Learned => Weighting::Learned,
            Weights::Fixed => Weighting::Fixed,
        },
        lambdas: cfg.lambdas,
        aux_scale: match h.aux_scale {
            AuxScale::Mean => agent::AuxScale::Mean,
            AuxScale::Thesis => agent::AuxScale::Thesis,
            AuxScale::Sum => agent::AuxScale::Sum,
        },
        learn_alpha: h.learn_alpha,
        reward_balance: h.reward_balance,
        reward_horizon: h.reward_horizon as i64,
        loss_weights_lr_scale: h.loss_weights_lr_scale,
        baseline_lr_scale: h.baseline_lr_scale,
        core_lr_scale: h.core_lr_scale,
        num_actions: lab::NUM_ACTIONS as i64,
        obs_height: obs_h as i64,
        obs_width: obs_w as i64,
        map_size: map_size as i64,
        discount: h.discount,
        baseline_cost: h.baseline_cost,
        entropy_cost: h.entropy_cost,
        policy_cost: h.policy_cost,
        reward_clipping: match h.reward_clipping {
            RewardClipping::AbsOne => agent::RewardClipping::AbsOne,
            RewardClipping::SoftAsymmetric => agent::RewardClipping::SoftAsymmetric,
        },
        learning_rate: h.learning_rate,
        rmsprop_decay: h.rmsprop_decay,
        rmsprop_epsilon: h.rmsprop_epsilon,
        rmsprop_momentum: h.rmsprop_momentum,
        rmsprop_bias_correction: h.rmsprop_bias_correction,
        channels_last: cfg.net.channels_last,
        bf16: cfg.net.bf16,
        position_bias: cfg.net.position_bias,
        encoder_layer_norm: cfg.net.encoder_layer_norm,
        head_skip: cfg.net.head_skip,
        sizes: match cfg.net.size {
            NetSize::Thesis => NetSizes::default(),
            NetSize::Tiny => tiny_sizes(),
        },
        ..AgentConfig::default()
    }
}

/// [`agent_config`] for acting with a trained network (eval, play, probes): bf16 only where this
/// CPU computes it natively. A checkpoint trained with `net.bf16` on an AVX512-BF16 machine
/// keeps its f32 weights; elsewhere oneDNN would emulate bf16 many times slower than f32.
pub fn inference_config(
    cfg: &ExperimentConfig,
    obs_h: usize,
    obs_w: usize,
    map_size: usize,
) -> AgentConfig {
    let mut acfg = agent_config(cfg, obs_h, obs_w, map_size);
    acfg.bf16 &= native_bf16();
    acfg
}

/// Layer widths of the `tiny` network (tests and quick checks).
pub fn tiny_sizes() -> NetSizes {
    NetSizes {
        channels: [4, 8, 8],
        res_blocks: 1,
        encoder_out: 32,
        core_hidden: 32,
        pose_hidden: 16,
        position_hidden: 16,
        reward_hidden: 8,
        map_hidden: 32,
        yaw_bins: 12,
    }
}

/// f32 values of one actor's core state: core (h, c) and, with a pose module, pose (h, c).
pub fn state_len(cfg: &AgentConfig) -> usize {
    let s = &cfg.sizes;
    let pose = if cfg.aux.has_pose_module() {
        2 * s.pose_hidden
    } else {
        0
    };
    (2 * s.core_hidden + pose) as usize
}

/// The step layout of trajectories for `cfg`.
pub fn step_spec(cfg: &AgentConfig) -> StepSpec {
    StepSpec {
        obs_len: (cfg.obs_height * cfg.obs_width * 3) as usize,
        num_actions: cfg.num_actions as usize,
        map_len: (cfg.map_size * cfg.map_size) as usize,
        state_len: state_len(cfg),
    }
}

fn parts(state: &CoreState) -> Vec<&Tensor> {
    let mut p = vec![&state.core_h, &state.core_c];
    if let Some((h, c)) = &state.pose {
        p.push(h);
        p.push(c);
    }
    p
}

/// Writes a [n, …] state as n rows of [`state_len`] f32 into `rows` ([n, state_len]).
pub fn state_to_rows(state: &CoreState, rows: &mut [f32]) {
    let n = state.batch_size() as usize;
    let row_len = rows.len() / n.max(1);
    let mut offset = 0;
    for part in parts(state) {
        let width = part.size()[1] as usize;
        let host: Vec<f32> = Vec::try_from(
            part.to_device(Device::Cpu)
                .to_kind(Kind::Float)
                .contiguous()
                .view([-1]),
        )
        .expect("a float state converts to Vec<f32>");
        for i in 0..n {
            rows[i * row_len + offset..i * row_len + offset + width]
                .copy_from_slice(&host[i * width..(i + 1) * width]);
        }
        offset += width;
    }
    debug_assert_eq!(offset, row_len, "state rows have the wrong length");
}

/// Builds a [n, …] state on `device` from n rows of [`state_len`] f32.
pub fn rows_to_state(cfg: &AgentConfig, rows: &[&[f32]], device: Device) -> CoreState {
    let s = &cfg.sizes;
    let mut widths = vec![s.core_hidden, s.core_hidden];
    if cfg.aux.has_pose_module() {
        widths.extend([s.pose_hidden, s.pose_hidden]);
    }
    let n = rows.len() as i64;
    let mut offset = 0usize;
    let mut tensors = Vec::with_capacity(4);
    for w in widths {
        let w = w as usize;
        let mut flat = Vec::with_capacity(rows.len() * w);
        for r in rows {
            flat.extend_from_slice(&r[offset..offset + w]);
        }
        tensors.push(
            Tensor::from_slice(&flat)
                .view([n, w as i64])
                .to_device(device),
        );
        offset += w;
    }
    let mut it = tensors.into_iter();
    let core_h = it.next().expect("two core tensors");
    let core_c = it.next().expect("two core tensors");
    let pose = it
        .next()
        .map(|h| (h, it.next().expect("pose c after pose h")));
    CoreState {
        core_h,
        core_c,
        pose,
    }
}

/// Reusable host buffers for stacking B trajectories time-major.
pub struct BatchBuilder {
    spec: StepSpec,
    cfg: AgentConfig,
    obs: Vec<u8>,
    logits: Vec<f32>,
    actions: Vec<i64>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    positions: Vec<f32>,
    yaw_bins: Vec<i64>,
    local_maps: Vec<f32>,
    levels: Vec<i64>,
}

impl BatchBuilder {
    /// A builder for trajectories of `cfg`'s layout.
    pub fn new(cfg: &AgentConfig) -> Self {
        BatchBuilder {
            spec: step_spec(cfg),
            cfg: cfg.clone(),
            obs: Vec::new(),
            logits: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            dones: Vec::new(),
            positions: Vec::new(),
            yaw_bins: Vec::new(),
            local_maps: Vec::new(),
            levels: Vec::new(),
        }
    }

    /// Stacks `trajs` (all of T+1 steps) into a [T+1, B, …] batch on `device`: element (i, b)
    /// is step i of trajectory b.
    pub fn build(&mut self, trajs: &[Trajectory], device: Device) -> Batch {
        let b = trajs.len();
        let t1 = trajs[0].len();
        let sp = self.spec;
        let (h, w) = (self.cfg.obs_height, self.cfg.obs_width);
        fn stack<T: Copy + Default>(
            out: &mut Vec<T>,
            trajs: &[Trajectory],
            t1: usize,
            width: usize,
            field: fn(&Trajectory) -> &[T],
        ) {
            let b = trajs.len();
            out.clear();
            out.resize(t1 * b * width, T::default());
            for (j, tr) in trajs.iter().enumerate() {
                let src = field(tr);
                for i in 0..t1 {
                    out[(i * b + j) * width..(i * b + j + 1) * width]
                        .copy_from_slice(&src[i * width..(i + 1) * width]);
                }
            }
        }
        stack(&mut self.obs, trajs, t1, sp.obs_len, |t| &t.obs);
        stack(&mut self.logits, trajs, t1, sp.num_actions, |t| &t.logits);
        stack(&mut self.actions, trajs, t1, 1, |t| &t.action);
        stack(&mut self.rewards, trajs, t1, 1, |t| &t.reward);
        stack(&mut self.dones, trajs, t1, 1, |t| &t.done);
        stack(&mut self.positions, trajs, t1, 3, |t| &t.position);
        stack(&mut self.yaw_bins, trajs, t1, 1, |t| &t.yaw_bin);
        stack(&mut self.local_maps, trajs, t1, sp.map_len, |t| {
            &t.local_map
        });
        stack(&mut self.levels, trajs, t1, 1, |t| &t.level);
        let (t1, b) = (t1 as i64, b as i64);
        let dev = |t: Tensor| t.to_device(device);
        let rows: Vec<&[f32]> = trajs.iter().map(|t| t.initial_state.as_slice()).collect();
        Batch {
            obs: dev(Tensor::from_slice(&self.obs).view([t1, b, h, w, 3])),
            behaviour_logits: dev(Tensor::from_slice(&self.logits).view([
                t1,
                b,
                sp.num_actions as i64,
            ])),
            actions: dev(Tensor::from_slice(&self.actions).view([t1, b])),
            rewards: dev(Tensor::from_slice(&self.rewards).view([t1, b])),
            dones: dev(Tensor::from_slice(&self.dones).view([t1, b])),
            positions: Some(dev(Tensor::from_slice(&self.positions).view([t1, b, 3]))),
            yaw_bins: Some(dev(Tensor::from_slice(&self.yaw_bins).view([t1, b]))),
            local_maps: Some(dev(Tensor::from_slice(&self.local_maps).view([
                t1,
                b,
                sp.map_len as i64,
            ]))),
            level_ids: Some(dev(Tensor::from_slice(&self.levels).view([t1, b]))),
            initial_state: rows_to_state(&self.cfg, &rows, device),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::tiny_agent_config;

    #[test]
    fn state_rows_round_trip() {
        let cfg = tiny_agent_config(AuxSet::all());
        let n = 3;
        let len = state_len(&cfg);
        let rows: Vec<Vec<f32>> = (0..n)
            .map(|i| (0..len).map(|k| (i * 1000 + k) as f32).collect())
            .collect();
        let refs: Vec<&[f32]> = rows.iter().map(|r| r.as_slice()).collect();
        let state = rows_to_state(&cfg, &refs, Device::Cpu);
        assert_eq!(state.core_h.size(), vec![n as i64, cfg.sizes.core_hidden]);
        assert_eq!(
            f32::try_from(state.core_c.get(1).get(0)).unwrap(),
            (1000 + cfg.sizes.core_hidden) as f32
        );
        let mut back = vec![0.0; n * len];
        state_to_rows(&state, &mut back);
        assert_eq!(back, rows.concat());
    }

    #[test]
    fn batches_are_time_major_with_trajectory_b_in_column_b() {
        let cfg = AgentConfig {
            obs_height: 2,
            obs_width: 2,
            map_size: 2,
            ..tiny_agent_config(AuxSet::none())
        };
        let spec = step_spec(&cfg);
        let t1 = 3;
        let trajs: Vec<Trajectory> = (0..2)
            .map(|b| {
                let mut t = Trajectory::zeroed(spec, t1);
                for i in 0..t1 {
                    let tag = (10 * b + i) as f32;
                    t.obs[i * spec.obs_len] = tag as u8;
                    t.reward[i] = tag;
                    t.action[i] = i as i64 + b as i64;
                    t.done[i] = i == b;
                    t.position[i * 3] = tag;
                    t.level[i] = tag as i64;
                }
                t.initial_state.iter_mut().for_each(|x| *x = b as f32);
                t
            })
            .collect();
        let batch = BatchBuilder::new(&cfg).build(&trajs, Device::Cpu);
        assert_eq!(batch.obs.size(), vec![3, 2, 2, 2, 3]);
        let rewards: Vec<f32> = Vec::try_from(batch.rewards.view([-1])).unwrap();
        assert_eq!(rewards, vec![0.0, 10.0, 1.0, 11.0, 2.0, 12.0]);
        let dones: Vec<bool> = Vec::try_from(batch.dones.view([-1])).unwrap();
        assert_eq!(dones, vec![true, false, false, true, false, false]);
        assert_eq!(
            u8::try_from(batch.obs.get(2).get(1).get(0).get(0).get(0)).unwrap(),
            12
        );
        assert_eq!(
            f32::try_from(batch.positions.as_ref().unwrap().get(1).get(1).get(0)).unwrap(),
            11.0
        );
        assert_eq!(
            f32::try_from(batch.initial_state.core_h.get(1).get(0)).unwrap(),
            1.0
        );
        assert!(batch.initial_state.pose.is_none());
    }

    #[test]
    fn the_run_lambdas_reach_the_agent_under_either_weighting() {
        let mut cfg = ExperimentConfig::default();
        cfg.lambdas.map = 0.05;
        cfg.lambdas.reward = 2.0;
        for weights in [Weights::Learned, Weights::Fixed] {
            cfg.weights = weights;
            let l = agent_config(&cfg, 72, 96, 20).lambdas;
            assert_eq!((l.map, l.reward, l.position), (0.05, 2.0, 1.0));
        }
    }

    #[test]
    fn inference_uses_bf16_only_where_the_cpu_has_it() {
        let mut cfg = ExperimentConfig::default();
        for stored in [true, false] {
            cfg.net.bf16 = stored;
            assert_eq!(
                agent_config(&cfg, 72, 96, 20).bf16,
                stored,
                "training keeps it"
            );
            let acting = inference_config(&cfg, 72, 96, 20);
            assert_eq!(acting.bf16, stored && native_bf16(), "stored {stored}");
        }
    }
}
