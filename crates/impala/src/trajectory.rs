//! The one thing actors and the learner share: a time-major trajectory of T+1 steps plus the
//! core state at its start (AGENT_SPEC §4). Element 0 is the last element of the actor's previous
//! trajectory (one step of overlap), so the learner can bootstrap from x_T and still see every
//! transition exactly once. Buffers are plain `Vec`s, recycled between actor and learner.

/// Sizes of one step's fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepSpec {
    /// Bytes of one observation (72 × 96 × 3 for the thesis).
    pub obs_len: usize,
    /// Number of actions (logits per step).
    pub num_actions: usize,
    /// Cells of one local map (20 × 20).
    pub map_len: usize,
    /// f32 values of one actor's recurrent core state (all LSTMs, h and c).
    pub state_len: usize,
}

/// What the environment returned for one step (the lab's output, one actor's slice).
#[derive(Clone, Copy, Debug)]
pub struct EnvStep<'a> {
    /// Observation x_i, `[72, 96, 3]` u8 (HWC).
    pub obs: &'a [u8],
    /// Reward r_i received together with x_i (the result of the previous action).
    pub reward: f32,
    /// x_i is the first observation of a new episode (the previous step ended one).
    pub done: bool,
    /// Ground-truth position (x, y, z) at x_i, in the units the agent's pose loss expects.
    pub position: [f32; 3],
    /// Ground-truth yaw bin at x_i (12 bins of 30°, thesis 4-2-1).
    pub yaw_bin: i64,
    /// Ground-truth local map at x_i, `[20 × 20]`, 1 = obstructed.
    pub local_map: &'a [f32],
    /// Level index within the episode at x_i (masks the consistency loss across level changes).
    pub level: i64,
}

/// One actor's trajectory, time-major, `len = T + 1` steps.
///
/// Index convention (AGENT_SPEC §4): `action[i]` was chosen after seeing `x_{i−1}` and led to
/// `x_i`; it is the "previous action" input of step i. `logits[i]` are the behaviour logits of
/// `action[i]`. So the learner's transition t = 0..T−1 is (x_t, a_t = action[t+1],
/// μ = logits[t+1], r_t = reward[t+1], done_t = done[t+1]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// The actor (world index) that produced it.
    pub actor: usize,
    /// `[T+1, obs_len]` observations x_i.
    pub obs: Vec<u8>,
    /// `[T+1]` rewards received with x_i.
    pub reward: Vec<f32>,
    /// `[T+1]` x_i starts a new episode.
    pub done: Vec<bool>,
    /// `[T+1]` actions that led to x_i.
    pub action: Vec<i64>,
    /// `[T+1, A]` behaviour logits of `action[i]`.
    pub logits: Vec<f32>,
    /// `[T+1, 3]` ground-truth positions.
    pub position: Vec<f32>,
    /// `[T+1]` ground-truth yaw bins.
    pub yaw_bin: Vec<i64>,
    /// `[T+1, map_len]` ground-truth local maps.
    pub local_map: Vec<f32>,
    /// `[T+1]` level index within the episode.
    pub level: Vec<i64>,
    /// `[state_len]` core state before processing x_0.
    pub initial_state: Vec<f32>,
    /// Oldest parameter version that chose an action in this trajectory (for the policy lag).
    pub param_version: u64,
}

impl Trajectory {
    /// An all-zero trajectory with capacity for `steps = T + 1` steps.
    pub fn zeroed(spec: StepSpec, steps: usize) -> Self {
        Trajectory {
            actor: 0,
            obs: vec![0; steps * spec.obs_len],
            reward: vec![0.0; steps],
            done: vec![false; steps],
            action: vec![0; steps],
            logits: vec![0.0; steps * spec.num_actions],
            position: vec![0.0; steps * 3],
            yaw_bin: vec![0; steps],
            local_map: vec![0.0; steps * spec.map_len],
            level: vec![0; steps],
            initial_state: vec![0.0; spec.state_len],
            param_version: u64::MAX,
        }
    }

    /// Number of steps (T + 1).
    pub fn len(&self) -> usize {
        self.reward.len()
    }

    /// Whether it holds no step.
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }

    fn write(&mut self, spec: StepSpec, i: usize, action: i64, logits: &[f32], env: &EnvStep) {
        self.obs[i * spec.obs_len..(i + 1) * spec.obs_len].copy_from_slice(env.obs);
        self.reward[i] = env.reward;
        self.done[i] = env.done;
        self.action[i] = action;
        self.logits[i * spec.num_actions..(i + 1) * spec.num_actions].copy_from_slice(logits);
        self.position[i * 3..i * 3 + 3].copy_from_slice(&env.position);
        self.yaw_bin[i] = env.yaw_bin;
        self.local_map[i * spec.map_len..(i + 1) * spec.map_len].copy_from_slice(env.local_map);
        self.level[i] = env.level;
    }

    /// Copies step `from` of `src` into step `to` of `self`.
    fn copy_step(&mut self, spec: StepSpec, to: usize, src: &Trajectory, from: usize) {
        let o = spec.obs_len;
        self.obs[to * o..(to + 1) * o].copy_from_slice(&src.obs[from * o..(from + 1) * o]);
        self.reward[to] = src.reward[from];
        self.done[to] = src.done[from];
        self.action[to] = src.action[from];
        let a = spec.num_actions;
        self.logits[to * a..(to + 1) * a].copy_from_slice(&src.logits[from * a..(from + 1) * a]);
        self.position[to * 3..to * 3 + 3].copy_from_slice(&src.position[from * 3..from * 3 + 3]);
        self.yaw_bin[to] = src.yaw_bin[from];
        let m = spec.map_len;
        self.local_map[to * m..(to + 1) * m]
            .copy_from_slice(&src.local_map[from * m..(from + 1) * m]);
        self.level[to] = src.level[from];
    }
}

/// Builds one actor's consecutive trajectories from its step stream.
///
/// Call [`start`](Self::start) with the first environment output of a (re)started actor, then
/// [`push`](Self::push) once per agent step. Every T pushes a trajectory of T+1 steps comes out.
pub struct TrajectoryAssembler {
    spec: StepSpec,
    unroll: usize,
    actor: usize,
    current: Trajectory,
    /// Next index of `current` to fill (1..=T once started).
    next: usize,
}

impl TrajectoryAssembler {
    /// An assembler for `actor` producing trajectories of `unroll + 1` steps.
    pub fn new(spec: StepSpec, unroll: usize, actor: usize) -> Self {
        assert!(unroll >= 1, "unroll length must be at least 1");
        TrajectoryAssembler {
            spec,
            unroll,
            actor,
            current: Trajectory::zeroed(spec, unroll + 1),
            next: 0,
        }
    }

    /// (Re)starts the actor: element 0 is the first observation with done = true, previous action
    /// 0, zero logits and reward (AGENT_SPEC §2: the initial output has done = True), and the core
    /// state before it is `initial_state` (zeros for a fresh actor). Any partial trajectory is
    /// discarded.
    pub fn start(&mut self, first: &EnvStep, initial_state: &[f32]) {
        let zeros = vec![0.0; self.spec.num_actions];
        let first = EnvStep {
            done: true,
            reward: 0.0,
            ..*first
        };
        self.current.write(self.spec, 0, 0, &zeros, &first);
        self.current.initial_state.copy_from_slice(initial_state);
        self.current.actor = self.actor;
        self.current.param_version = u64::MAX;
        self.next = 1;
    }

    /// Whether the next [`push`](Self::push) completes a trajectory (then it needs the state).
    pub fn completes_next(&self) -> bool {
        self.next == self.unroll
    }

    /// The "previous action" and observation the actor feeds the network for its next step:
    /// `(action[next−1], x_{next−1})`.
    pub fn last_action(&self) -> i64 {
        self.current.action[self.next - 1]
    }

    /// Records one agent step: the network saw x_{next−1} with parameter `version` and chose
    /// `action` (behaviour `logits`); the environment answered `env`. `state_after` is the actor's
    /// core state after that forward pass; it becomes the initial state of the next trajectory if
    /// this push completes one. `spare` is an empty trajectory to reuse for the next one.
    pub fn push(
        &mut self,
        action: i64,
        logits: &[f32],
        env: &EnvStep,
        version: u64,
        state_after: &[f32],
        spare: impl FnOnce() -> Option<Trajectory>,
    ) -> Option<Trajectory> {
        assert!(self.next >= 1, "TrajectoryAssembler::push before start");
        let i = self.next;
        self.current.write(self.spec, i, action, logits, env);
        self.current.param_version = self.current.param_version.min(version);
        self.next += 1;
        if self.next <= self.unroll {
            return None;
        }
        let steps = self.unroll + 1;
        let mut fresh = spare()
            .filter(|t| t.len() == steps && t.initial_state.len() == self.spec.state_len)
            .unwrap_or_else(|| Trajectory::zeroed(self.spec, steps));
        // One step of overlap: the new element 0 is the finished trajectory's element T.
        fresh.copy_step(self.spec, 0, &self.current, self.unroll);
        fresh.initial_state.copy_from_slice(state_after);
        fresh.actor = self.actor;
        fresh.param_version = u64::MAX;
        self.next = 1;
        Some(std::mem::replace(&mut self.current, fresh))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: StepSpec = StepSpec {
        obs_len: 2,
        num_actions: 3,
        map_len: 4,
        state_len: 2,
    };

    /// A fake environment step k: every field encodes k so the tests can trace where it went.
    fn step_fields(k: usize) -> ([u8; 2], [f32; 4]) {
        ([k as u8, 100 + k as u8], [k as f32; 4])
    }

    fn env(k: usize, obs: &[u8; 2], map: &[f32; 4], done: bool) -> EnvStep<'static> {
        // Leak is fine in a test: the slices must outlive the call.
        let obs: &'static [u8] = Box::leak(Box::new(*obs));
        let map: &'static [f32] = Box::leak(Box::new(*map));
        EnvStep {
            obs,
            reward: k as f32 * 0.5,
            done,
            position: [k as f32, 0.0, 1.0],
            yaw_bin: k as i64 % 12,
            local_map: map,
            level: (k / 4) as i64,
        }
    }

    #[test]
    fn trajectories_overlap_by_one_step_and_carry_the_state() {
        let t = 3;
        let mut asm = TrajectoryAssembler::new(SPEC, t, 5);
        let (o, m) = step_fields(0);
        asm.start(&env(0, &o, &m, false), &[0.0, 0.0]);
        let mut out = Vec::new();
        for k in 1..=7 {
            let (o, m) = step_fields(k);
            let done = k == 5; // x_5 starts a new episode.
            let logits = [k as f32, -(k as f32), 0.0];
            let state = [k as f32, 10.0 * k as f32];
            assert_eq!(
                asm.last_action(),
                if k == 1 { 0 } else { (k - 1) as i64 + 10 }
            );
            if let Some(tr) = asm.push(
                k as i64 + 10,
                &logits,
                &env(k, &o, &m, done),
                100 + k as u64,
                &state,
                || None,
            ) {
                out.push(tr);
            }
        }
        assert_eq!(out.len(), 2);
        let (a, b) = (&out[0], &out[1]);
        assert_eq!(a.actor, 5);
        // First trajectory: element 0 is the start (done forced true, reward 0, action 0).
        assert_eq!(a.obs, vec![0, 100, 1, 101, 2, 102, 3, 103]);
        assert_eq!(a.done, vec![true, false, false, false]);
        assert_eq!(a.reward, vec![0.0, 0.5, 1.0, 1.5]);
        assert_eq!(a.action, vec![0, 11, 12, 13]);
        assert_eq!(&a.logits[..3], &[0.0, 0.0, 0.0]);
        assert_eq!(&a.logits[9..], &[3.0, -3.0, 0.0]);
        assert_eq!(a.initial_state, vec![0.0, 0.0]);
        assert_eq!(a.param_version, 101);
        // Second: element 0 = element T of the first; initial state = state after step T.
        assert_eq!(b.obs, vec![3, 103, 4, 104, 5, 105, 6, 106]);
        assert_eq!(b.action, vec![13, 14, 15, 16]);
        assert_eq!(b.done, vec![false, false, true, false]);
        assert_eq!(b.level, vec![0, 1, 1, 1]);
        assert_eq!(&b.position[..3], &[3.0, 0.0, 1.0]);
        assert_eq!(&b.local_map[..4], &[3.0; 4]);
        assert_eq!(b.initial_state, vec![3.0, 30.0]);
        assert_eq!(b.param_version, 104);
    }

    #[test]
    fn restart_discards_the_partial_trajectory() {
        let mut asm = TrajectoryAssembler::new(SPEC, 2, 0);
        let (o, m) = step_fields(0);
        asm.start(&env(0, &o, &m, false), &[0.0, 0.0]);
        let (o1, m1) = step_fields(1);
        assert!(asm
            .push(
                1,
                &[0.0; 3],
                &env(1, &o1, &m1, false),
                0,
                &[1.0, 1.0],
                || None
            )
            .is_none());
        // Restart (e.g. after a panicking actor): the next trajectory starts from the new first step.
        let (o9, m9) = step_fields(9);
        asm.start(&env(9, &o9, &m9, false), &[0.0, 0.0]);
        let (o2, m2) = step_fields(2);
        assert!(asm
            .push(
                2,
                &[0.0; 3],
                &env(2, &o2, &m2, false),
                0,
                &[2.0, 2.0],
                || None
            )
            .is_none());
        let (o3, m3) = step_fields(3);
        let tr = asm
            .push(
                3,
                &[0.0; 3],
                &env(3, &o3, &m3, false),
                0,
                &[3.0, 3.0],
                || None,
            )
            .unwrap();
        assert_eq!(tr.obs, vec![9, 109, 2, 102, 3, 103]);
        assert_eq!(tr.done, vec![true, false, false]);
    }

    #[test]
    fn spare_buffers_are_reused() {
        let mut asm = TrajectoryAssembler::new(SPEC, 1, 0);
        let (o, m) = step_fields(0);
        asm.start(&env(0, &o, &m, false), &[0.0, 0.0]);
        let mut spare = Trajectory::zeroed(SPEC, 2);
        spare.obs[0] = 77;
        let ptr = spare.obs.as_ptr();
        let (o1, m1) = step_fields(1);
        asm.push(1, &[0.0; 3], &env(1, &o1, &m1, false), 0, &[0.0; 2], || {
            Some(spare)
        })
        .unwrap();
        let (o2, m2) = step_fields(2);
        let second = asm
            .push(2, &[0.0; 3], &env(2, &o2, &m2, false), 0, &[0.0; 2], || {
                None
            })
            .unwrap();
        assert_eq!(second.obs.as_ptr(), ptr);
        assert_eq!(second.obs, vec![1, 101, 2, 102]);
    }
}
