//! `impala-lm lab …`: look at the world — render a first-person view and a top-down
//! map as PNG, or replay an action sequence and print the state after every step
//! (or engine frame) as JSON lines, to check the physics and the task by eye or diff.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use lab::{Action, TaskConfig, World};
use rand::{Rng, SeedableRng};

/// The `lab` subcommands.
#[derive(clap::Subcommand)]
pub enum LabCommand {
    /// Write the first-person view and a top-down map of a world as PNG files.
    Render(RenderArgs),
    /// Replay actions and print the state after each step as one JSON line.
    Replay(ReplayArgs),
}

/// Which task and world.
#[derive(clap::Args)]
pub struct WorldArgs {
    /// A shipped task (stage1..stage4, test1..test3, smoke) or a task file ending in `.toml`.
    #[arg(long, default_value = "stage1")]
    task: String,
    /// World seed: the same seed gives the same mazes, frames and rewards.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Flags of `lab render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    world: WorldArgs,
    /// View width in pixels.
    #[arg(long, default_value_t = 384)]
    width: usize,
    /// View height in pixels.
    #[arg(long, default_value_t = 288)]
    height: usize,
    /// Agent steps before rendering (default: the number of --actions, else 0).
    #[arg(long)]
    steps: Option<usize>,
    /// Action indices, comma separated (0 forward, 1 backward, 2 strafe left,
    /// 3 strafe right, 4 look left, 5 look right), cycled for --steps; without
    /// them, --steps takes random actions drawn from the seed.
    #[arg(long, value_delimiter = ',')]
    actions: Vec<i64>,
    /// Pixels per maze cell in the top-down map.
    #[arg(long, default_value_t = 32)]
    map_scale: usize,
    /// Folder for `<task>_view.png` and `<task>_map.png` (created if missing).
    #[arg(long)]
    out: PathBuf,
}

/// Flags of `lab replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    #[command(flatten)]
    world: WorldArgs,
    /// Action indices, comma separated (0 forward, 1 backward, 2 strafe left,
    /// 3 strafe right, 4 look left, 5 look right).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        conflicts_with = "actions_file"
    )]
    actions: Vec<i64>,
    /// A file of action indices separated by commas, spaces or newlines.
    #[arg(long)]
    actions_file: Option<PathBuf>,
    /// Print every engine frame (action_repeat per step) instead of every step.
    #[arg(long)]
    per_frame: bool,
}

/// Runs one `lab` subcommand.
pub fn run(command: LabCommand) -> anyhow::Result<()> {
    match command {
        LabCommand::Render(args) => render(args),
        LabCommand::Replay(args) => replay(args),
    }
}

/// Resolves `--task`: a `.toml` path or a shipped name.
pub fn load_task(task: &str) -> anyhow::Result<TaskConfig> {
    if task.ends_with(".toml") {
        TaskConfig::from_file(task)
            .with_context(|| format!("loading task file {task}; check the path and the fields"))
    } else {
        TaskConfig::named(task).context("use --task with a shipped name or a path ending in .toml")
    }
}

fn parse_actions(indices: &[i64]) -> anyhow::Result<Vec<Action>> {
    indices
        .iter()
        .map(|&i| Action::from_index(i).context("fix --actions: use indices 0..=5"))
        .collect()
}

fn render(args: RenderArgs) -> anyhow::Result<()> {
    let mut task = load_task(&args.world.task)?;
    task.observation.width = args.width;
    task.observation.height = args.height;
    task.validate().context("fix --width/--height")?;
    let actions = parse_actions(&args.actions)?;
    let steps = args.steps.unwrap_or(actions.len());
    let mut world = World::new(&task, args.world.seed)?;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(args.world.seed);
    for k in 0..steps {
        let action = if actions.is_empty() {
            Action::ALL[rng.gen_range(0..lab::NUM_ACTIONS)]
        } else {
            actions[k % actions.len()]
        };
        world.step(action);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output folder {}", args.out.display()))?;
    let mut view = vec![0u8; args.width * args.height * 3];
    world.render(&mut view)?;
    let view_path = args.out.join(format!("{}_view.png", task.name));
    lab::picture::write_png(&view_path, args.width, args.height, &view)?;
    let map_path = args.out.join(format!("{}_map.png", task.name));
    lab::picture::top_down_map(&world, args.map_scale).write_png(&map_path)?;
    let t = world.ground_truth();
    println!("{}", view_path.display());
    println!("{}", map_path.display());
    eprintln!(
        "task {} seed {} after {steps} steps: x {:.1} y {:.1} yaw {:.1}°, level {}, {} targets left",
        task.name, args.world.seed, t.x, t.y, t.yaw_deg, t.level, t.targets_left
    );
    Ok(())
}

fn read_actions_file(path: &Path) -> anyhow::Result<Vec<i64>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading --actions-file {}; check the path", path.display()))?;
    text.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<i64>().with_context(|| {
                format!(
                    "--actions-file {}: `{s}` is not an action index (0..=5)",
                    path.display()
                )
            })
        })
        .collect()
}

fn replay(args: ReplayArgs) -> anyhow::Result<()> {
    let task = load_task(&args.world.task)?;
    let indices = match &args.actions_file {
        Some(path) => read_actions_file(path)?,
        None => args.actions.clone(),
    };
    if indices.is_empty() {
        bail!("no actions to replay; pass --actions 0,0,4,… or --actions-file FILE");
    }
    let actions = parse_actions(&indices)?;
    let mut world = World::new(&task, args.world.seed)?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut frame = 0u64;
    for (k, &action) in actions.iter().enumerate() {
        let step = k + 1;
        if args.per_frame {
            for _ in 0..task.action_repeat {
                let o = world.frame(action);
                frame += 1;
                let mut line = state_json(&world, step, o.reward, o.done);
                line["frame"] = frame.into();
                writeln!(out, "{line}")?;
                if o.done {
                    break;
                }
            }
        } else {
            let o = world.step(action);
            writeln!(out, "{}", state_json(&world, step, o.reward, o.done))?;
        }
    }
    out.flush()?;
    Ok(())
}

/// The state after a step: position, velocity, yaw, reward and task progress.
fn state_json(world: &World, step: usize, reward: f32, done: bool) -> serde_json::Value {
    let t = world.ground_truth();
    serde_json::json!({
        "step": step,
        "x": t.x,
        "y": t.y,
        "z": t.z,
        "vx": t.velocity[0],
        "vy": t.velocity[1],
        "yaw": t.yaw_deg,
        "reward": reward,
        "targets_left": t.targets_left,
        "level": t.level,
        "done": done,
    })
}
