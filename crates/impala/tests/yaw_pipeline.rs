//! The yaw target, end to end: steps → `TrajectoryAssembler` → `BatchBuilder` → `Learner`.
//! Every observation shows one white column that names its own yaw bin (column k of 16 for bin
//! k), drawn afresh at random each step, so the heading is trivially predictable from the frame — but only if
//! frames and targets stay aligned in time and batch position all the way to the loss. A shift
//! by one step, or a mixed-up column, leaves the yaw cross-entropy at ln 12.

use agent::{AgentConfig, AuxLambdas, AuxScale, AuxSet, Learner, Weighting};
use impala::batch::{step_spec, tiny_sizes, BatchBuilder};
use impala::trajectory::{EnvStep, Trajectory, TrajectoryAssembler};
use rand::{Rng, SeedableRng};
use tch::Device;

const ACTORS: usize = 4;
const UNROLL: usize = 10;
const BINS: i64 = 12;

fn config() -> AgentConfig {
    AgentConfig {
        aux: AuxSet {
            pose: true,
            ..AuxSet::none()
        },
        weighting: Weighting::Fixed,
        lambdas: AuxLambdas {
            position: 0.0,
            ..AuxLambdas::default()
        },
        aux_scale: AuxScale::Sum,
        policy_cost: 0.0,
        baseline_cost: 0.0,
        entropy_cost: 0.0,
        obs_height: 12,
        obs_width: 16,
        sizes: tiny_sizes(),
        ..AgentConfig::default()
    }
}

/// One actor's next step: a black frame with one white pixel column, the column of a random bin.
struct Painter {
    rng: rand_pcg::Pcg64,
    obs: Vec<u8>,
    map: Vec<f32>,
}

impl Painter {
    fn step(&mut self, obs_len: usize) -> (i64, &[u8], &[f32]) {
        let bin = self.rng.gen_range(0..BINS);
        self.obs.clear();
        self.obs.resize(obs_len, 0);
        let width = config().obs_width as usize;
        for (i, px) in self.obs.chunks_mut(3).enumerate() {
            if i % width == bin as usize {
                px.fill(255);
            }
        }
        (bin, &self.obs, &self.map)
    }
}

fn env_step<'a>(bin: i64, obs: &'a [u8], map: &'a [f32]) -> EnvStep<'a> {
    EnvStep {
        obs,
        reward: 0.0,
        done: false,
        position: [0.0; 3],
        yaw_bin: bin,
        local_map: map,
        level: 0,
    }
}

#[test]
fn a_heading_painted_on_every_frame_is_learned_through_the_whole_pipeline() {
    tch::set_num_threads(1);
    tch::manual_seed(3);
    let cfg = config();
    let spec = step_spec(&cfg);
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let mut builder = BatchBuilder::new(&cfg);
    let zero_state = vec![0.0f32; spec.state_len];
    let logits = vec![0.0f32; spec.num_actions];
    let mut painters: Vec<Painter> = (0..ACTORS)
        .map(|j| Painter {
            rng: rand_pcg::Pcg64::seed_from_u64(j as u64),
            obs: Vec::new(),
            map: vec![0.0; spec.map_len],
        })
        .collect();
    let mut assemblers: Vec<TrajectoryAssembler> = (0..ACTORS)
        .map(|j| TrajectoryAssembler::new(spec, UNROLL, j))
        .collect();
    for (asm, p) in assemblers.iter_mut().zip(painters.iter_mut()) {
        let (bin, obs, map) = p.step(spec.obs_len);
        asm.start(&env_step(bin, obs, map), &zero_state);
    }
    let mut first = None;
    let mut last = f64::NAN;
    for update in 0..300 {
        let mut batch: Vec<Trajectory> = Vec::new();
        while batch.len() < ACTORS {
            for (asm, p) in assemblers.iter_mut().zip(painters.iter_mut()) {
                let (bin, obs, map) = p.step(spec.obs_len);
                let step = env_step(bin, obs, map);
                if let Some(t) = asm.push(0, &logits, &step, 0, &zero_state, || None) {
                    batch.push(t);
                }
            }
        }
        let tensors = builder.build(&batch, Device::Cpu);
        let report = learner.update(&tensors, 0.005).unwrap();
        let yaw = report.yaw_loss.unwrap();
        first.get_or_insert(yaw);
        last = yaw;
        if update > 20 && yaw < 0.3 {
            break;
        }
    }
    let first = first.unwrap();
    assert!(first > 2.0, "starts near ln 12 = 2.48: {first}");
    assert!(
        last < 0.5,
        "yaw cross-entropy after training: {last} (from {first})"
    );
}
