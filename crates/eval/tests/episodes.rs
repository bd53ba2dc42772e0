//! Whole episodes in real worlds: the recorder's bookkeeping, determinism, and the frontier
//! planner on a hand-made maze.

use eval::seeds::{agent_seed, world_seed};
use eval::{
    evaluate, play_episode, summarize, Agent, EvalConfig, FrontierAgent, FrontierConfig,
    Observation, RandomAgent, ReactiveAgent,
};
use lab::{Action, TaskConfig, World};

/// Two rooms joined by a corridor and a dead-end pocket; 4 `A` cells for 4 apples, so every
/// apple position is fixed.
const MAZE: &str = "\
***********
*P  *     *
*   *  A  *
*A        *
*****     *
*   ***** *
* A       *
*   *** A *
*   *     *
***********
";

fn hand_made(seconds: u32) -> TaskConfig {
    let mut task = TaskConfig::named("smoke").unwrap();
    task.name = "hand-made".into();
    task.layout = Some(MAZE.into());
    task.targets = 4;
    task.episode_seconds = seconds;
    task.validate().unwrap();
    task
}

/// Turns on the spot forever.
struct Spinner;

impl Agent for Spinner {
    fn begin_episode(&mut self, _world: &World, _seed: u64) -> Result<(), eval::EvalError> {
        Ok(())
    }
    fn act(&mut self, _o: &Observation<'_>) -> Result<Action, eval::EvalError> {
        Ok(Action::LookLeft)
    }
}

#[test]
fn frontier_planner_finds_every_apple_of_a_hand_made_maze() {
    let task = hand_made(60);
    let mut agent = FrontierAgent::new(FrontierConfig::default());
    for seed in 0..3 {
        let ep = play_episode(&task, seed, seed, &mut agent).unwrap();
        // The first level's four apples, all found.
        let first: Vec<_> = ep.targets.iter().filter(|t| t.level == 0).collect();
        assert_eq!(first.len(), 4);
        assert!(
            first.iter().all(|t| t.found),
            "seed {seed}: {:?}",
            ep.targets
        );
        // Within 30 s (450 of the 900 steps): the second level starts by then.
        let cleared_at = ep
            .trajectory
            .iter()
            .position(|w| w.2 == 1)
            .expect("level 1 reached");
        assert!(
            cleared_at < 450,
            "seed {seed}: level cleared only at step {cleared_at}"
        );
        assert!(
            ep.coverage_seen > 0.9,
            "seed {seed}: seen {}",
            ep.coverage_seen
        );
        assert_eq!(ep.targets_found as f64, ep.ret);
    }
}

#[test]
fn episodes_are_recorded_consistently() {
    let task = TaskConfig::named("smoke").unwrap();
    let mut agent = RandomAgent::new();
    let ep = play_episode(&task, 11, 12, &mut agent).unwrap();
    assert_eq!(ep.trajectory.len() as u32, task.episode_steps());
    assert_eq!(ep.frames, u64::from(task.episode_frames()));
    assert_eq!(ep.maze, World::new(&task, 11).unwrap().maze_text());
    assert_eq!(ep.targets_found as f64, ep.ret, "every reward is one apple");
    assert_eq!(
        ep.targets.iter().filter(|t| t.found).count() as u32,
        ep.targets_found
    );
    assert_eq!(ep.targets.len(), task.targets * ep.levels as usize);
    assert!(ep.trajectory.iter().all(|w| w.2 < ep.levels));
    assert!((0.0..=1.0).contains(&ep.coverage_visited) && ep.coverage_visited > 0.0);
    assert!((0.0..=1.0).contains(&ep.coverage_seen) && ep.coverage_seen > 0.0);
    // Every step's action is counted; a target was seen iff it has a view distance.
    assert_eq!(ep.action_counts.len(), 6);
    assert_eq!(ep.action_counts.iter().sum::<u32>(), task.episode_steps());
    assert!(
        ep.action_counts.iter().all(|&n| n > 0),
        "{:?}",
        ep.action_counts
    );
    for t in &ep.targets {
        assert_eq!(t.seen, Some(t.view_distance.is_some()), "{t:?}");
        if let Some(d) = t.view_distance {
            assert!((0.0..=800.0).contains(&d), "{t:?}");
        }
    }
    // Same seeds, same episode.
    let again = play_episode(&task, 11, 12, &mut agent).unwrap();
    assert_eq!(ep, again);
}

#[test]
fn see_and_grab_takes_the_apples_it_sees_and_beats_random() {
    // The hand-made maze: from the spawn, the first room's apple at (1, 3) is in view after
    // a turn; the agent keeps no memory, so it must walk to each apple while it sees it.
    let task = hand_made(60);
    let mut reactive = ReactiveAgent::new();
    let mut random = RandomAgent::new();
    let (mut got, mut baseline) = (0.0, 0.0);
    for seed in 0..4 {
        let ep = play_episode(&task, seed, seed, &mut reactive).unwrap();
        assert_eq!(
            ep,
            play_episode(&task, seed, seed, &mut reactive).unwrap(),
            "seeded"
        );
        // What it sees near by, it takes: no apple in view within two cells is left.
        for t in ep
            .targets
            .iter()
            .filter(|t| t.view_distance.is_some_and(|d| d < 200.0))
        {
            assert!(
                t.found,
                "seed {seed}: passed an apple it saw close by: {t:?}"
            );
        }
        assert_eq!(
            ep.action_counts[1..4].iter().sum::<u32>(),
            0,
            "forward and turns only"
        );
        got += ep.ret;
        baseline += play_episode(&task, seed, seed, &mut random).unwrap().ret;
    }
    assert!(
        got >= 2.0 * baseline.max(1.0),
        "see-and-grab {got} against random {baseline}"
    );
    let cfg = EvalConfig {
        task,
        runs: 2,
        episodes: 2,
        seed: 0,
        greedy: false,
        agent: "reactive".into(),
        checkpoint: None,
    };
    let s = summarize(&evaluate(&cfg, &mut reactive, |_, _, _| {}).unwrap());
    let shares = &s.action_shares;
    assert_eq!(shares.len(), 6);
    assert!((shares.iter().sum::<f64>() - 1.0).abs() < 1e-9 && shares[0] > 0.3);
    assert!(s.found_of_seen.unwrap() > 0.5 && s.targets_seen.unwrap() > 0.5);
    // It only walks forward to what it sees: nothing is found unseen.
    assert_eq!(s.found_unseen, Some(0.0));
}

#[test]
fn a_spinner_sees_around_and_visits_one_cell() {
    let task = hand_made(5);
    let ep = play_episode(&task, 0, 0, &mut Spinner).unwrap();
    assert_eq!(ep.ret, 0.0);
    // 57 floor cells; only the spawn cell is visited.
    assert!(
        (ep.coverage_visited - 1.0 / 57.0).abs() < 1e-12,
        "{}",
        ep.coverage_visited
    );
    // A full turn from (1,1) sees at least the first room (3 × 3), not the hidden rooms.
    assert!(
        ep.coverage_seen >= 9.0 / 57.0 - 1e-12,
        "{}",
        ep.coverage_seen
    );
    assert!(ep.coverage_seen < 0.5, "{}", ep.coverage_seen);
    assert_eq!(ep.targets_per_minute, 0.0);
    assert_eq!(
        ep.action_counts[4],
        task.episode_steps(),
        "every step a left turn"
    );
    // The first room's apple (cell (1, 3), two cells from the spawn) comes into view; the
    // apples of the hidden rooms never do.
    let near = (150.0, 650.0);
    for t in &ep.targets {
        let (dx, dy) = (t.x - near.0, t.y - near.1);
        if dx.hypot(dy) < 1.0 {
            assert!(
                t.view_distance.is_some_and(|d| (d - 200.0).abs() < 1.0),
                "{t:?}"
            );
        } else if t.x > 450.0 {
            assert_eq!(t.seen, Some(false), "{t:?}");
        }
    }
}

#[test]
fn every_agent_faces_the_same_mazes() {
    let cfg = EvalConfig {
        task: TaskConfig::named("smoke").unwrap(),
        runs: 2,
        episodes: 2,
        seed: 3,
        greedy: false,
        agent: "x".into(),
        checkpoint: None,
    };
    let random = evaluate(&cfg, &mut RandomAgent::new(), |_, _, _| {}).unwrap();
    let frontier = evaluate(
        &cfg,
        &mut FrontierAgent::new(FrontierConfig::default()),
        |_, _, _| {},
    )
    .unwrap();
    for (a, b) in random.runs.iter().zip(&frontier.runs) {
        for (e, (x, y)) in a.episodes.iter().zip(&b.episodes).enumerate() {
            assert_eq!(x.maze, y.maze);
            assert_eq!(x.trajectory[0], y.trajectory[0], "same spawn");
            let world = World::new(&cfg.task, world_seed(3, a.run, e as u32)).unwrap();
            assert_eq!(x.maze, world.maze_text());
        }
    }
    assert_ne!(world_seed(3, 0, 1), agent_seed(3, 0, 1));
}
