use lab::{TaskConfig, World};
use eval::{Agent, FrontierAgent, FrontierConfig, Observation};
const MAZE: &str = "***********\n*P  *     *\n*   *  A  *\n*A        *\n*****     *\n*   ***** *\n* A       *\n*   *** A *\n*   *     *\n***********\n";
fn main() {
    let mut task = TaskConfig::named("smoke").unwrap();
    task.layout = Some(MAZE.into()); task.targets = 4; task.episode_seconds = 60;
    let mut world = World::new(&task, 0).unwrap();
    let mut agent = FrontierAgent::new(FrontierConfig::default());
    agent.begin_episode(&world, 0).unwrap();
    for k in 0..120 {
        let t = world.ground_truth();
        let a = agent.act(&Observation { world: &world, pixels: &[], last_action: None, last_reward: 0.0 }).unwrap();
        println!("{k} {:.0} {:.0} yaw {:.1} {:?} mem {:?}", t.x, t.y, t.yaw_deg, a, agent.remembered_apples());
        world.step(a);
    }
    let m = agent.map();
    for j in (0..m.rows() as i64).rev() {
        let line: String = (0..m.cols() as i64).map(|i| match m.get(i, j) { eval::agents::Occupancy::Unknown => ' ', eval::agents::Occupancy::Free => '.', _ => '#' }).collect();
        println!("{line}");
    }
}
