//! Does the baseline the learner trains on equal the one the actors compute? Plays T+1 steps
//! in WORLDS fresh worlds with a checkpoint's sampled policy (`Network::step`, the actors'
//! path), re-runs the same sequence through `Network::unroll` (the learner's path), and prints
//! mean V of both, the on-policy V-trace targets v_s of the sequence, and the rewards.
//!
//!     cargo run -p eval --release --example value_consistency -- CKPT [TASK] [WORLDS] [T]

use std::path::PathBuf;

use tch::{Device, Kind, Tensor};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first().map(PathBuf::from) else {
        return Err("usage: value_consistency CKPT [TASK] [WORLDS] [T]".into());
    };
    let task_name = args.get(1).map_or("stage1", String::as_str);
    let worlds: usize = args.get(2).map_or(Ok(16), |s| s.parse())?;
    let unroll: usize = args.get(3).map_or(Ok(100), |s| s.parse())?;
    tch::set_num_threads(1);
    let task = lab::TaskConfig::named(task_name)?;
    let agent = eval::CheckpointAgent::load(&path, &task, Device::Cpu, false)?;
    let net = agent.network();
    let (h, w) = (net.config().obs_height, net.config().obs_width);
    tch::manual_seed(1);
    let mut lab = lab::VecLab::new(&task, 1, worlds, 1)?;
    let mut buf = lab.buffers();
    lab.observe(&mut buf)?;
    let mut state = net.initial_state(worlds as i64, Device::Cpu);
    let (mut prev, mut done) = (vec![0i64; worlds], vec![true; worlds]);
    let mut rewards_in = vec![0f32; worlds];
    let (mut obs, mut acts, mut rews, mut dones, mut vals) =
        (vec![], vec![], vec![], vec![], vec![]);
    let mut actions = vec![0i64; worlds];
    for _ in 0..=unroll {
        let o = Tensor::from_slice(&buf.observations).view([worlds as i64, h, w, 3]);
        let (p, r, d) = (
            Tensor::from_slice(&prev),
            Tensor::from_slice(&rewards_in),
            Tensor::from_slice(&done),
        );
        let (out, next) = tch::no_grad(|| net.step(&o, &p, &r, &d, &state))?;
        state = next;
        obs.push(o);
        acts.push(p);
        rews.push(r);
        dones.push(d);
        vals.push(out.baseline.to_kind(Kind::Float));
        out.action.copy_data(&mut actions, worlds);
        lab.step(&actions, &mut buf)?;
        rewards_in.copy_from_slice(&buf.rewards);
        prev.copy_from_slice(&actions);
        done.copy_from_slice(&buf.dones);
    }
    let stack = |v: &[Tensor]| Tensor::stack(v, 0);
    let (obs, acts, rews, dones) = (stack(&obs), stack(&acts), stack(&rews), stack(&dones));
    let v_step = stack(&vals); // [T+1, B]
    let zero = net.initial_state(worlds as i64, Device::Cpu);
    let out = tch::no_grad(|| net.unroll(&obs, &acts, &rews, &dones, &zero))?;
    let v_unroll = out.baseline.to_kind(Kind::Float);
    let mean = |t: &Tensor| f64::try_from(t.mean(Kind::Double)).unwrap();
    let diff = f64::try_from((&v_step - &v_unroll).abs().max()).unwrap();
    println!(
        "{worlds} worlds x {} steps: mean V step {:.4}, mean V unroll {:.4}, max |diff| {diff:.2e}",
        unroll + 1,
        mean(&v_step),
        mean(&v_unroll)
    );
    // On-policy V-trace (ρ = c = 1): v_s = r_s + γ_s v_{s+1}, bootstrapped from V(x_T).
    let t = unroll as i64;
    let rewards = rews.narrow(0, 1, t).clamp(-1.0, 1.0); // r of the action chosen at s
    let discounts = dones.narrow(0, 1, t).logical_not().to_kind(Kind::Float) * 0.99;
    let mut next = v_unroll.get(t);
    let mut vs = Vec::new();
    for s in (0..t).rev() {
        next = rewards.get(s) + discounts.get(s) * &next;
        vs.push(next.shallow_clone());
    }
    let vs = Tensor::stack(&vs, 0);
    println!(
        "mean reward {:.4}, mean v_s {:.4}, mean V(x_s) {:.4}",
        mean(&rewards),
        mean(&vs),
        mean(&v_unroll.narrow(0, 0, t))
    );
    Ok(())
}
