//! Can the agent's network learn its heads at all? A supervised check with everything else held
//! still: WORLDS whole Stage 1 episodes are recorded once (uniform random actions, or the
//! frontier planner or the see-and-grab agent with ε-random actions: `POLICY=frontier:EPS`,
//! `reactive:EPS`), then the network (the
//! experiment's, freshly initialised) is trained on one target of the first WORLDS − 4 worlds, in
//! B × T windows with the LSTM states carried from window to window as in the learner:
//! - `TARGET=value` (default): the baseline V(x_t) regresses the Monte Carlo return
//!   G_t = Σ_k γ^k r_{t+k} (clipped rewards, cut at the episode end); printed: the explained
//!   variance 1 − Var(G − V)/Var(G).
//! - `TARGET=yaw`: the yaw head (IMPALA-LM with pose) classifies the heading's 30° bin; printed:
//!   the cross-entropy and the accuracy.
//! - `TARGET=action`: behaviour cloning — the policy head classifies the recording policy's own
//!   choice (`POLICY=reactive:EPS`: the see-and-grab agent, whose choice depends on the apples
//!   in view); printed: the accuracy on steps with an apple in view and on the others. With
//!   PLAY=N the cloned policy then plays N fresh episodes (sampling), and its return is
//!   printed: can this network, from these pixels, act on the apples it sees?
//!
//! Every EVERY updates it scores 2 training worlds and the 4 held-out worlds, whole episodes,
//! and prints the fractions of core LSTM and encoder units that vary over the held-out samples.
//! No bootstrap, no moving policy, no other loss: what does not learn here cannot learn in the
//! agent either.
//!
//!     cargo run -p eval --release --example head_fit -- OPTIMISER UPDATES [key=value ...]
//!
//! OPTIMISER: `rmsprop` (the learner's own TF-style RMSProp with the configuration's learning
//! rate, ε and decay, on the loss summed over the B × T samples: ½·λ_V·Σ(G − V)² or Σ CE) or
//! `adam:LR` (Adam on the mean). `key=value` are the `train --set` overrides (e.g.
//! `variant=impala`, `hyper.batch_size=8`, `hyper.unroll_length=20`). Environment: WORLDS (16),
//! EVERY (50), SEED (1), THREADS (1), POLICY (random), TARGET (value); STREAMS=N keeps N
//! episodes in flight as N actors would, each batch the next B of them in turn (default B: the
//! learner's batch with as many actors as B); SHUFFLE=1 draws B windows at random worlds and
//! times from a zero state instead; CENTRE=1 starts the
//! baseline's bias at the training returns' mean; DUMP=FILE.npz writes the recorded `obs`,
//! `returns`, `yaw_bins`, `expert` (the recording policy's choice), `prev_actions` (the action
//! taken before each step) and `view_class` (0 an apple ahead, 1 elsewhere in view, 2 none) for
//! tools/head_fit_ref.py.

use agent::{live_fraction, losses, Network, RmsProp};
use eval::agents::sensor::{apple_view, AppleView};
use rand::{Rng, SeedableRng};
use tch::{nn, nn::OptimizerConfig, Device, Kind, Tensor};

/// One recorded episode per world, time-major over the worlds: [S, W, …].
struct Episodes {
    obs: Tensor,          // u8 [S, W, H, W, 3]
    prev_actions: Tensor, // i64 [S, W]
    rewards_in: Tensor,   // f32 [S, W], reward of the previous step (network input)
    dones: Tensor,        // bool [S, W], true at step 0
    returns: Tensor,      // f32 [S, W], G_t
    yaw_bins: Tensor,     // i64 [S, W], the heading's bin at the observation
    expert: Tensor,       // i64 [S, W], the recording policy's own choice (random: the action)
    in_view: Tensor,      // bool [S, W], an apple in view
    view_class: Tensor,   // i64 [S, W], `AppleView`: 0 ahead, 1 elsewhere in view, 2 none
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Plays one whole episode in each of `worlds` worlds (seeds `seed`, `seed + 1`, …): uniform
/// random actions, or the frontier planner (`frontier:EPS`) or the see-and-grab agent
/// (`reactive:EPS`) with a random action instead of its own with probability `epsilon`: their
/// returns, and their choices, depend on what they see.
fn record(
    task: &lab::TaskConfig,
    worlds: usize,
    seed: u64,
    discount: f64,
    policy: &str,
) -> Episodes {
    let (epsilon, reactive) = match policy.split_once(':') {
        None if policy == "random" => (None, false),
        Some((name @ ("frontier" | "reactive"), eps)) => (
            Some(eps.parse::<f64>().expect("POLICY=NAME:EPS")),
            name == "reactive",
        ),
        _ => panic!("POLICY must be random, frontier:EPS or reactive:EPS, not {policy}"),
    };
    let steps = task.episode_steps() as usize;
    let (h, wd) = (task.observation.height, task.observation.width);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let frame = h * wd * 3;
    let mut obs = vec![0u8; steps * worlds * frame]; // [S, W, H, W, 3]
    let (mut prev, mut rin, mut rout, mut yaw) = (
        vec![0i64; steps * worlds],
        vec![0f32; steps * worlds],
        vec![0f32; steps * worlds],
        vec![0i64; steps * worlds],
    );
    let (mut expert, mut view, mut seen) = (
        vec![0i64; steps * worlds],
        vec![0i64; steps * worlds],
        vec![],
    );
    for j in 0..worlds {
        let mut world = lab::World::new(task, seed + j as u64).expect("world");
        let mut planner: Box<dyn eval::Agent> = if reactive {
            Box::new(eval::ReactiveAgent::new())
        } else {
            Box::new(eval::FrontierAgent::new(eval::FrontierConfig::default()))
        };
        planner.begin_episode(&world, seed).expect("planner");
        let (mut last, mut last_r) = (None, 0.0f32);
        for t in 0..steps {
            let k = t * worlds + j;
            world
                .render(&mut obs[k * frame..(k + 1) * frame])
                .expect("render");
            yaw[k] = i64::from(world.ground_truth().yaw_bin);
            view[k] = apple_view(&world, &mut seen) as i64;
            prev[k] = last.map_or(0, |a: lab::Action| a.index() as i64);
            rin[k] = last_r;
            let random =
                lab::Action::from_index(rng.gen_range(0..lab::NUM_ACTIONS as i64)).expect("action");
            let (action, own) = match epsilon {
                Some(eps) => {
                    let own = planner
                        .act(&eval::Observation {
                            world: &world,
                            pixels: &[],
                            last_action: last,
                            last_reward: last_r,
                        })
                        .expect("planner");
                    (if rng.gen_bool(eps) { random } else { own }, own)
                }
                None => (random, random),
            };
            expert[k] = own.index() as i64;
            let outcome = world.step(action);
            rout[k] = outcome.reward.clamp(-1.0, 1.0);
            (last, last_r) = (Some(action), outcome.reward);
        }
    }
    let mut returns = vec![0f32; steps * worlds];
    for j in 0..worlds {
        let mut g = 0f64;
        for t in (0..steps).rev() {
            g = f64::from(rout[t * worlds + j]) + discount * g;
            returns[t * worlds + j] = g as f32;
        }
    }
    let (s, w) = (steps as i64, worlds as i64);
    let in_view: Vec<bool> = view.iter().map(|&v| v != AppleView::None as i64).collect();
    let mut dones = vec![false; steps * worlds];
    dones[..worlds].iter_mut().for_each(|d| *d = true);
    Episodes {
        obs: Tensor::from_slice(&obs).view([s, w, h as i64, wd as i64, 3]),
        prev_actions: Tensor::from_slice(&prev).view([s, w]),
        rewards_in: Tensor::from_slice(&rin).view([s, w]),
        dones: Tensor::from_slice(&dones).view([s, w]),
        returns: Tensor::from_slice(&returns).view([s, w]),
        yaw_bins: Tensor::from_slice(&yaw).view([s, w]),
        expert: Tensor::from_slice(&expert).view([s, w]),
        in_view: Tensor::from_slice(&in_view).view([s, w]),
        view_class: Tensor::from_slice(&view).view([s, w]),
    }
}

/// Scores of one target on the worlds `ids`.
struct Scores {
    /// Value: explained variance; yaw: accuracy.
    fit: f64,
    /// Value: sd of V; yaw: cross-entropy.
    spread: f64,
    live_core: f64,
    live_encoder: f64,
    mean_abs_core: f64,
}

/// The network over whole episodes of the worlds `ids`, unrolled in chunks of 50 steps with
/// the state carried (one unroll of S steps would hold every activation at once): V [S, n] or
/// the yaw logits [S, n, Y], and the core output and encoder features.
fn outputs(net: &Network, ep: &Episodes, ids: &[i64], target: Target) -> (Tensor, Tensor, Tensor) {
    let idx = Tensor::from_slice(ids);
    let steps = ep.returns.size()[0];
    let mut state = net.initial_state(ids.len() as i64, Device::Cpu);
    let (mut chunks, mut core, mut enc) = (Vec::new(), Vec::new(), Vec::new());
    for start in (0..steps).step_by(50) {
        let len = 50.min(steps - start);
        let pick = |x: &Tensor| x.narrow(0, start, len).index_select(1, &idx);
        let out = tch::no_grad(|| {
            net.unroll(
                &pick(&ep.obs),
                &pick(&ep.prev_actions),
                &pick(&ep.rewards_in),
                &pick(&ep.dones),
                &state,
            )
        })
        .expect("unroll");
        state = out.final_state;
        chunks.push(match target {
            Target::Value => out.baseline.to_kind(Kind::Float),
            Target::Yaw => out.yaw_logits.expect("yaw head").to_kind(Kind::Float),
            Target::Action => out.policy_logits.to_kind(Kind::Float),
        });
        core.push(out.core_output);
        enc.push(out.encoded);
    }
    (
        Tensor::cat(&chunks, 0),
        Tensor::cat(&core, 0),
        Tensor::cat(&enc, 0),
    )
}

fn score(net: &Network, ep: &Episodes, ids: &[i64], target: Target) -> Scores {
    let (out, core, enc) = outputs(net, ep, ids, target);
    let scalar = |x: Tensor| f64::try_from(x).expect("scalar");
    let idx = Tensor::from_slice(ids);
    let (fit, spread) = match target {
        Target::Value => {
            let g = ep.returns.index_select(1, &idx);
            let var = |x: &Tensor| scalar(x.var(false));
            (1.0 - var(&(&g - &out)) / var(&g), var(&out).sqrt())
        }
        Target::Yaw => {
            let bins = ep.yaw_bins.index_select(1, &idx);
            let hits = out.argmax(-1, false).eq_tensor(&bins).to_kind(Kind::Float);
            (
                scalar(hits.mean(Kind::Float)),
                scalar(losses::yaw_loss(&out, &bins)),
            )
        }
        Target::Action => {
            // Accuracy (argmax against the expert's choice) with an apple in view / without.
            let expert = ep.expert.index_select(1, &idx);
            let hits = out.argmax(-1, false).eq_tensor(&expert);
            let in_view = ep.in_view.index_select(1, &idx);
            let mean_where =
                |m: &Tensor| scalar(hits.masked_select(m).to_kind(Kind::Float).mean(Kind::Float));
            (mean_where(&in_view), mean_where(&in_view.logical_not()))
        }
    };
    Scores {
        fit,
        spread,
        live_core: live_fraction(&core),
        live_encoder: live_fraction(&enc),
        mean_abs_core: scalar(core.abs().mean(Kind::Float)),
    }
}

#[derive(Clone, Copy)]
enum Target {
    Value,
    Yaw,
    Action,
}

/// The loss of one window: summed over its B × T samples for RMSProp (as the learner's RL
/// terms), the mean for Adam.
fn window_loss(
    out: &agent::NetOutput,
    target: Target,
    truth: &Tensor,
    sum: bool,
    cost: f64,
) -> Tensor {
    match target {
        Target::Value => losses::baseline_loss(truth, &out.baseline, sum) * cost,
        Target::Yaw => {
            let logits = out.yaw_logits.as_ref().expect("yaw head");
            let n = if sum { truth.numel() as f64 } else { 1.0 };
            losses::yaw_loss(logits, truth) * n
        }
        Target::Action => {
            // Cloning: the expert's action's negative log-probability, summed or averaged.
            let nll = -agent::action_log_probs(&out.policy_logits, truth);
            if sum {
                nll.sum(nll.kind())
            } else {
                nll.mean(nll.kind())
            }
        }
    }
}

/// Flat indices into [S·W] of B windows of T steps: window k covers steps `starts[k]..+T` of
/// world `worlds_idx[k]`; [T·B], time-major.
fn window_index(starts: &[i64], worlds_idx: &[i64], t: i64, worlds: i64) -> Tensor {
    let b = starts.len() as i64;
    let time = Tensor::from_slice(starts).unsqueeze(0)
        + Tensor::arange(t, (Kind::Int64, Device::Cpu)).unsqueeze(1); // [T, B]
    let world = Tensor::from_slice(worlds_idx)
        .unsqueeze(0)
        .expand([t, b], false);
    (time * worlds + world).view([-1])
}

/// The windows `index` of a recording [S, W, …] as [T, B, …].
fn gather(x: &Tensor, index: &Tensor, t: i64, b: i64) -> Tensor {
    let size = x.size();
    let flat: Vec<i64> = [size[0] * size[1]]
        .into_iter()
        .chain(size[2..].iter().copied())
        .collect();
    let out: Vec<i64> = [t, b]
        .into_iter()
        .chain(size[2..].iter().copied())
        .collect();
    x.reshape(flat.as_slice())
        .index_select(0, index)
        .view(out.as_slice())
}

/// N episodes in flight, as N actors keep them: each batch is the next B of them in turn, one
/// window each with its LSTM state carried; an episode that has no whole window left is
/// replaced by a new one (a training world not in flight, from step 0, zero state). N = B is
/// the learner's batch with B actors: the same B episodes, window after window.
struct Streams {
    worlds: Vec<Option<i64>>,
    starts: Vec<i64>,
    states: Vec<agent::CoreState>,
    next: usize,
}

/// A batch's lanes (stream indices; none when shuffled), window starts, worlds and states.
type Windows = (Vec<usize>, Vec<i64>, Vec<i64>, agent::CoreState);

impl Streams {
    fn new(n: usize, net: &Network) -> Streams {
        Streams {
            worlds: vec![None; n],
            starts: vec![0; n],
            states: (0..n).map(|_| net.initial_state(1, Device::Cpu)).collect(),
            next: 0,
        }
    }

    fn len(&self) -> usize {
        self.worlds.len()
    }

    /// The next `b` streams (lanes), their window starts and worlds, and their states batched.
    fn take(
        &mut self,
        b: usize,
        t: i64,
        steps: i64,
        train: &[i64],
        net: &Network,
        rng: &mut impl Rng,
    ) -> Result<Windows, agent::AgentError> {
        let lanes: Vec<usize> = (0..b).map(|i| (self.next + i) % self.len()).collect();
        self.next = (self.next + b) % self.len();
        for &i in &lanes {
            if self.worlds[i].is_none() || self.starts[i] + t > steps {
                self.worlds[i] = None;
                let free: Vec<i64> = train
                    .iter()
                    .copied()
                    .filter(|w| !self.worlds.contains(&Some(*w)))
                    .collect();
                let pool = if free.is_empty() { train } else { &free[..] };
                self.worlds[i] = Some(pool[rng.gen_range(0..pool.len())]);
                self.starts[i] = 0;
                self.states[i] = net.initial_state(1, Device::Cpu);
            }
        }
        let states: Vec<&agent::CoreState> = lanes.iter().map(|&i| &self.states[i]).collect();
        let initial = agent::CoreState::cat(&states)?;
        let starts = lanes.iter().map(|&i| self.starts[i]).collect();
        let worlds = lanes
            .iter()
            .map(|&i| self.worlds[i].expect("set above"))
            .collect();
        Ok((lanes, starts, worlds, initial))
    }

    /// After the update: each lane's stream moves one window on, with the state it ended in.
    fn advance(&mut self, lanes: &[usize], t: i64, final_state: &agent::CoreState) {
        for (k, &i) in lanes.iter().enumerate() {
            self.starts[i] += t;
            self.states[i] = final_state.narrow(k as i64, 1);
        }
    }
}

enum Opt {
    RmsProp(RmsProp, f64),
    Adam(nn::Optimizer),
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(opt_name), Some(updates)) = (args.first(), args.get(1)) else {
        return Err("usage: head_fit rmsprop|adam:LR UPDATES [key=value ...]".into());
    };
    let updates: u64 = updates.parse()?;
    let overrides: Vec<(String, String)> = args[2..]
        .iter()
        .map(|kv| {
            let (k, v) = kv.split_once('=').ok_or(format!("not key=value: {kv}"))?;
            Ok((k.to_string(), v.to_string()))
        })
        .collect::<Result<_, String>>()?;
    let (worlds, every, seed) = (
        env_or("WORLDS", 16usize),
        env_or("EVERY", 50u64),
        env_or("SEED", 1u64),
    );
    agent::retain_freed_memory();
    tch::set_num_threads(env_or("THREADS", 1));
    tch::manual_seed(seed as i64);
    let cfg = impala::ExperimentConfig::load(None, &overrides)?;
    let task = lab::TaskConfig::named(&cfg.task)?;
    let acfg = impala::batch::agent_config(
        &cfg,
        task.observation.height,
        task.observation.width,
        task.local_map.size,
    );
    let (b, t) = (cfg.hyper.batch_size as i64, cfg.hyper.unroll_length as i64);
    if worlds < b as usize + 4 {
        return Err(format!("WORLDS must be at least batch_size + 4 = {}", b + 4).into());
    }

    let target = match std::env::var("TARGET").as_deref() {
        Err(_) | Ok("value") => Target::Value,
        Ok("yaw") if acfg.aux.pose => Target::Yaw,
        Ok("yaw") => {
            return Err("TARGET=yaw needs the pose head (variant=impala-lm, aux with pose)".into())
        }
        Ok("action") => Target::Action,
        Ok(other) => return Err(format!("TARGET must be value, yaw or action, not {other}").into()),
    };
    let clock = std::time::Instant::now();
    let policy = std::env::var("POLICY").unwrap_or_else(|_| "random".into());
    let ep = record(&task, worlds, seed, acfg.discount, &policy);
    if let Some(file) = std::env::var_os("DUMP") {
        let named = [
            ("obs", &ep.obs),
            ("returns", &ep.returns),
            ("yaw_bins", &ep.yaw_bins),
            ("expert", &ep.expert),
            ("prev_actions", &ep.prev_actions),
            ("view_class", &ep.view_class),
        ];
        Tensor::write_npz(&named, file)?;
    }
    if matches!(target, Target::Action) {
        // The expert's action shares with an apple in view and without: what a constant guess
        // scores.
        for (name, mask) in [
            ("in view", ep.in_view.shallow_clone()),
            ("elsewhere", ep.in_view.logical_not()),
        ] {
            let chosen = ep
                .expert
                .masked_select(&mask)
                .bincount(None::<Tensor>, lab::NUM_ACTIONS as i64);
            let shares =
                Vec::<f64>::try_from(chosen.to_kind(Kind::Double) / mask.sum(Kind::Double))?;
            println!("expert's action shares {name}: {shares:.3?}");
        }
    }
    let steps = ep.returns.size()[0];
    let g_sd = f64::try_from(ep.returns.std(false))?;
    println!(
        "recorded {worlds} worlds × {steps} steps ({policy}) in {:.0} s; sd G {g_sd:.3}, mean G {:.3}",
        clock.elapsed().as_secs_f64(),
        f64::try_from(ep.returns.mean(Kind::Float))?
    );

    let vs = nn::VarStore::new(Device::Cpu);
    let net = Network::new(&vs.root(), &acfg)?;
    let mut named: Vec<(String, Tensor)> = vs
        .variables()
        .into_iter()
        .filter(|(_, p)| p.requires_grad())
        .collect();
    named.sort_by(|x, y| x.0.cmp(&y.0));
    if env_or("CENTRE", 0u8) == 1 {
        // The baseline's bias starts at the training returns' mean: only the state-dependent
        // part is left to learn.
        let mean_g = f64::try_from(ep.returns.narrow(1, 0, worlds as i64 - 4).mean(Kind::Float))?;
        let mut bias = vs.variables()["heads.baseline.bias"].shallow_clone();
        let _ = tch::no_grad(|| bias.fill_(mean_g));
    }
    let mut opt = match opt_name.split_once(':') {
        None if opt_name == "rmsprop" => Opt::RmsProp(
            RmsProp::new(
                named,
                acfg.rmsprop_decay,
                acfg.rmsprop_epsilon,
                acfg.rmsprop_momentum,
            ),
            acfg.learning_rate,
        ),
        Some(("adam", lr)) => Opt::Adam(nn::Adam::default().build(&vs, lr.parse()?)?),
        _ => return Err(format!("unknown optimiser {opt_name}: rmsprop or adam:LR").into()),
    };
    let train: Vec<i64> = (0..worlds as i64 - 4).collect();
    let held_out: Vec<i64> = (worlds as i64 - 4..worlds as i64).collect();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed + 1);
    let (fit, spread) = match target {
        Target::Value => ("EV", "sd V"),
        Target::Yaw => ("accuracy", "CE"),
        Target::Action => ("accuracy in view", "elsewhere"),
    };
    let report = |u: u64, net: &Network, loss: f64| {
        let tr = score(net, &ep, &train[..2], target);
        let te = score(net, &ep, &held_out, target);
        println!(
            "update {u:5}  loss {loss:8.4}  {fit} train {:6.3} ({spread} {:.3})  held-out {:6.3} ({spread} {:.3})  live core {:.2} |h| {:.3} encoder {:.2}  {:.0} s",
            tr.fit, tr.spread, te.fit, te.spread, te.live_core, te.mean_abs_core, te.live_encoder,
            clock.elapsed().as_secs_f64()
        );
    };
    let shuffle = env_or("SHUFFLE", 0u8) == 1;
    let (cost, vs) = (acfg.baseline_cost, &vs);
    let step = |opt: &mut Opt,
                vs: &nn::VarStore,
                out: &agent::NetOutput,
                truth: &Tensor,
                u: u64|
     -> Result<f64, tch::TchError> {
        Ok(match opt {
            Opt::RmsProp(rms, lr) => {
                let loss = window_loss(out, target, truth, true, cost);
                for mut p in vs.trainable_variables() {
                    p.zero_grad();
                }
                loss.backward();
                rms.step(*lr, u);
                f64::try_from(&loss)? / truth.numel() as f64
            }
            Opt::Adam(adam) => {
                let loss = window_loss(out, target, truth, false, 1.0);
                adam.backward_step(&loss);
                f64::try_from(&loss)?
            }
        })
    };
    report(0, &net, f64::NAN);
    let mut loss_sum = 0.0;
    let mut streams = Streams::new(env_or("STREAMS", b as usize), &net);
    if !shuffle && streams.len() < b as usize {
        return Err(format!("STREAMS must be at least batch_size = {b}").into());
    }
    for u in 1..=updates {
        let (lanes, starts, chosen, initial) = if shuffle {
            // B windows at random worlds and times, each from a zero state.
            let starts = (0..b).map(|_| rng.gen_range(0..=steps - t)).collect();
            let chosen = (0..b)
                .map(|_| train[rng.gen_range(0..train.len())])
                .collect();
            (vec![], starts, chosen, net.initial_state(b, Device::Cpu))
        } else {
            streams.take(b as usize, t, steps, &train, &net, &mut rng)?
        };
        let index = window_index(&starts, &chosen, t, worlds as i64);
        let window = |x: &Tensor| gather(x, &index, t, b);
        let out = net.unroll(
            &window(&ep.obs),
            &window(&ep.prev_actions),
            &window(&ep.rewards_in),
            &window(&ep.dones),
            &initial,
        )?;
        let truth = match target {
            Target::Value => window(&ep.returns),
            Target::Yaw => window(&ep.yaw_bins),
            Target::Action => window(&ep.expert),
        };
        streams.advance(&lanes, t, &out.final_state.detach());
        loss_sum += step(&mut opt, vs, &out, &truth, u)?;
        if u % every == 0 {
            report(u, &net, loss_sum / every as f64);
            loss_sum = 0.0;
        }
    }
    let games = env_or("PLAY", 0u64);
    if games > 0 {
        let returns = play(&net, &task, games, seed + 1_000_000)?;
        let mean = returns.iter().sum::<f64>() / returns.len() as f64;
        println!("played {games} episodes (sampling): mean return {mean:.2}, each {returns:?}");
    }
    Ok(())
}

/// The network's sampled policy on `games` fresh episodes (worlds `seed`, `seed + 1`, …),
/// one world at a time: each episode's return.
fn play(
    net: &Network,
    task: &lab::TaskConfig,
    games: u64,
    seed: u64,
) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    let (h, w) = (
        task.observation.height as i64,
        task.observation.width as i64,
    );
    let mut pixels = vec![0u8; (h * w * 3) as usize];
    let mut returns = Vec::new();
    for g in 0..games {
        let mut world = lab::World::new(task, seed + g)?;
        let mut state = net.initial_state(1, Device::Cpu);
        let (mut last, mut last_r, mut total) = (0i64, 0f32, 0f64);
        for t in 0..task.episode_steps() {
            world.render(&mut pixels)?;
            let obs = Tensor::from_slice(&pixels).view([1, h, w, 3]);
            let (out, next) = tch::no_grad(|| {
                net.step(
                    &obs,
                    &Tensor::from_slice(&[last]),
                    &Tensor::from_slice(&[last_r]),
                    &Tensor::from_slice(&[t == 0]),
                    &state,
                )
            })?;
            state = next;
            last = out.action.int64_value(&[0]);
            let outcome = world.step(lab::Action::from_index(last)?);
            (last_r, total) = (outcome.reward, total + f64::from(outcome.reward));
        }
        returns.push(total);
    }
    Ok(returns)
}
