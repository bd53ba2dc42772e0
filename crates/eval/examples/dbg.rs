use eval::{play_episode, FrontierAgent, FrontierConfig};
use lab::TaskConfig;
const MAZE: &str = "***********\n*P  *     *\n*   *  A  *\n*A        *\n*****     *\n*   ***** *\n* A       *\n*   *** A *\n*   *     *\n***********\n";
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut task = TaskConfig::named(args.get(1).map_or("smoke", |s| s.as_str())).unwrap();
    if args.get(1).is_none() { task.layout = Some(MAZE.into()); task.targets = 4; task.episode_seconds = 60; }
    let mut agent = FrontierAgent::new(FrontierConfig::default());
    let n: u64 = args.get(2).map_or(1, |s| s.parse().unwrap());
    let mut total = 0.0;
    for seed in 0..n {
        let ep = play_episode(&task, seed, seed, &mut agent).unwrap();
        total += ep.ret;
        println!("seed {seed} ret {} levels {} seen {:.2} visited {:.2} stuck {}", ep.ret, ep.levels, ep.coverage_seen, ep.coverage_visited, agent.stuck_events());
        if n == 1 { for (k, w) in ep.trajectory.iter().enumerate().step_by(5) { println!("{k} {:.0} {:.0} {}", w.0, w.1, w.2); } }
    }
    println!("mean {}", total / n as f64);
}
