//! Can the agent's network learn a value function at all? A supervised check with everything
//! else held still: WORLDS whole Stage 1 episodes are recorded once with uniform random actions,
//! the network (the experiment's, freshly initialised) regresses its baseline V(x_t) on the
//! Monte Carlo return G_t = Σ_k γ^k r_{t+k} (clipped rewards, cut at the episode end) of the
//! first WORLDS − 4 worlds, in B × T windows with the LSTM state carried from window to window
//! as in the learner, and every EVERY updates the explained variance 1 − Var(G − V)/Var(G) is
//! printed on 2 training worlds and on the 4 held-out worlds. No bootstrap, no moving policy, no
//! other loss: whatever does not learn here cannot learn in the agent either.
//!
//!     cargo run -p eval --release --example value_fit -- OPTIMISER UPDATES [key=value ...]
//!
//! OPTIMISER: `rmsprop` (the learner's own: TF-style RMSProp on ½·λ_V·Σ(G − V)², the
//! configuration's learning rate, ε and decay) or `adam:LR` (Adam on the mean squared error).
//! `key=value` are the `train --set` overrides (e.g. `variant=impala`,
//! `hyper.learning_rate=0.0048`, `hyper.batch_size=8`, `hyper.unroll_length=20`); the
//! environment variables WORLDS (16), EVERY (50) and SEED (1) set the rest.

use agent::{losses, Network, RmsProp};
use rand::{Rng, SeedableRng};
use tch::{nn, nn::OptimizerConfig, Device, Kind, Tensor};

/// One recorded episode per world, time-major over the worlds: [S, W, …].
struct Episodes {
    obs: Tensor,          // u8 [S, W, H, W, 3]
    prev_actions: Tensor, // i64 [S, W]
    rewards_in: Tensor,   // f32 [S, W], reward of the previous step (network input)
    dones: Tensor,        // bool [S, W], true at step 0
    returns: Tensor,      // f32 [S, W], G_t
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn record(task: &lab::TaskConfig, worlds: usize, seed: u64, discount: f64) -> Episodes {
    let mut lab = lab::VecLab::new(task, seed, worlds, 1).expect("worlds");
    let mut buf = lab.buffers();
    lab.observe(&mut buf).expect("observe");
    let steps = task.episode_steps() as usize;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let (mut obs, mut prev, mut rin, mut rout) = (vec![], vec![], vec![], vec![]);
    let mut actions = vec![0i64; worlds];
    let mut last = vec![0i64; worlds];
    let mut last_r = vec![0f32; worlds];
    for _ in 0..steps {
        obs.push(buf.observations.clone());
        prev.push(last.clone());
        rin.push(last_r.clone());
        actions
            .iter_mut()
            .for_each(|a| *a = rng.gen_range(0..lab::NUM_ACTIONS as i64));
        lab.step(&actions, &mut buf).expect("step");
        rout.push(
            buf.rewards
                .iter()
                .map(|r| r.clamp(-1.0, 1.0))
                .collect::<Vec<_>>(),
        );
        last.copy_from_slice(&actions);
        last_r.copy_from_slice(&buf.rewards);
    }
    let mut returns = vec![vec![0f32; worlds]; steps];
    let mut g = vec![0f64; worlds];
    for t in (0..steps).rev() {
        for j in 0..worlds {
            g[j] = f64::from(rout[t][j]) + discount * g[j];
            returns[t][j] = g[j] as f32;
        }
    }
    let (s, w) = (steps as i64, worlds as i64);
    let (h, wd) = (
        task.observation.height as i64,
        task.observation.width as i64,
    );
    let mut dones = vec![false; steps * worlds];
    dones[..worlds].iter_mut().for_each(|d| *d = true);
    Episodes {
        obs: Tensor::from_slice(&obs.concat()).view([s, w, h, wd, 3]),
        prev_actions: Tensor::from_slice(&prev.concat()).view([s, w]),
        rewards_in: Tensor::from_slice(&rin.concat()).view([s, w]),
        dones: Tensor::from_slice(&dones).view([s, w]),
        returns: Tensor::from_slice(&returns.concat()).view([s, w]),
    }
}

/// V over whole episodes of the worlds `ids`, [S, len(ids)], unrolled in chunks of 50 steps
/// with the state carried (one unroll of S steps would hold every activation at once).
fn values(net: &Network, ep: &Episodes, ids: &[i64]) -> Tensor {
    let idx = Tensor::from_slice(ids);
    let steps = ep.returns.size()[0];
    let mut state = net.initial_state(ids.len() as i64, Device::Cpu);
    let mut chunks = Vec::new();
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
        chunks.push(out.baseline.to_kind(Kind::Float));
    }
    Tensor::cat(&chunks, 0)
}

fn explained_variance(net: &Network, ep: &Episodes, ids: &[i64]) -> (f64, f64) {
    let v = values(net, ep, ids);
    let g = ep.returns.index_select(1, &Tensor::from_slice(ids));
    let var = |x: &Tensor| f64::try_from(x.var(false)).expect("scalar");
    let ev = 1.0 - var(&(&g - &v)) / var(&g);
    (ev, var(&v).sqrt())
}

enum Opt {
    RmsProp(RmsProp, f64),
    Adam(nn::Optimizer),
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(opt_name), Some(updates)) = (args.first(), args.get(1)) else {
        return Err("usage: value_fit rmsprop|adam:LR UPDATES [key=value ...]".into());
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

    let clock = std::time::Instant::now();
    let ep = record(&task, worlds, seed, acfg.discount);
    let steps = ep.returns.size()[0];
    let g_sd = f64::try_from(ep.returns.std(false))?;
    println!(
        "recorded {worlds} worlds × {steps} steps in {:.0} s; sd G {g_sd:.3}, mean G {:.3}",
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
    let (mut start, mut ids, mut state) =
        (steps, Tensor::zeros([b], (Kind::Int64, Device::Cpu)), None);
    let report = |u: u64, net: &Network, loss: f64| {
        let (ev_train, sd_train) = explained_variance(net, &ep, &train[..2]);
        let (ev_test, sd_test) = explained_variance(net, &ep, &held_out);
        println!(
            "update {u:5}  loss {loss:8.4}  EV train {ev_train:6.3} (sd V {sd_train:.3})  EV held-out {ev_test:6.3} (sd V {sd_test:.3})  {:.0} s",
            clock.elapsed().as_secs_f64()
        );
    };
    report(0, &net, f64::NAN);
    let mut loss_sum = 0.0;
    for u in 1..=updates {
        if start + t > steps {
            // New episodes: B training worlds from step 0, state reset.
            let mut pool = train.clone();
            let chosen: Vec<i64> = (0..b)
                .map(|_| pool.swap_remove(rng.gen_range(0..pool.len())))
                .collect();
            ids = Tensor::from_slice(&chosen);
            start = 0;
            state = Some(net.initial_state(b, Device::Cpu));
        }
        let window = |x: &Tensor| x.narrow(0, start, t).index_select(1, &ids);
        let out = net.unroll(
            &window(&ep.obs),
            &window(&ep.prev_actions),
            &window(&ep.rewards_in),
            &window(&ep.dones),
            state.as_ref().expect("state"),
        )?;
        let g = window(&ep.returns);
        state = Some(out.final_state.detach());
        start += t;
        match &mut opt {
            Opt::RmsProp(rms, lr) => {
                let loss = losses::baseline_loss(&g, &out.baseline, true) * acfg.baseline_cost;
                for mut p in vs.trainable_variables() {
                    p.zero_grad();
                }
                loss.backward();
                rms.step(*lr, u);
                loss_sum += f64::try_from(&loss)? / (b * t) as f64;
            }
            Opt::Adam(adam) => {
                let loss = losses::baseline_loss(&g, &out.baseline, false);
                adam.backward_step(&loss);
                loss_sum += f64::try_from(&loss)?;
            }
        }
        if u % every == 0 {
            report(u, &net, loss_sum / every as f64);
            loss_sum = 0.0;
        }
    }
    Ok(())
}
