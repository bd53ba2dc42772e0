//! Whole-world behaviour: pickups, level changes, episode length, walls, local maps,
//! seeding, and the VecLab contract.

use std::collections::VecDeque;

use lab::physics::origin_blocked;
use lab::{Action, LabError, TaskConfig, VecLab, World};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn layout_task(layout: &str, targets: usize) -> TaskConfig {
    let mut task = TaskConfig::named("smoke").unwrap();
    task.layout = Some(layout.to_string());
    task.targets = targets;
    task.validate().unwrap();
    task
}

/// Steps frame by frame until the first reward; returns the positions before and at it.
fn frames_until_pickup(world: &mut World, action: Action) -> ((f32, f32), (f32, f32)) {
    let mut before = (world.ground_truth().x, world.ground_truth().y);
    for _ in 0..2000 {
        let out = world.frame(action);
        let t = world.ground_truth();
        if out.reward > 0.0 {
            assert_eq!(out.reward, 1.0);
            return (before, (t.x, t.y));
        }
        before = (t.x, t.y);
    }
    panic!("no pickup");
}

#[test]
fn apples_are_picked_up_exactly_at_the_box_faces() {
    // Apple at x = 350 east of the spawn (150, 150): reached when x − 350 ≥ −50.
    let mut w = World::new(&layout_task("*******\n*P A  *\n*******", 1), 1).unwrap();
    assert_eq!(w.apples()[0].x, 350.0);
    let (before, at) = frames_until_pickup(&mut w, Action::Forward);
    assert!(
        before.0 - 350.0 < -50.0 && at.0 - 350.0 >= -50.0,
        "{before:?} {at:?}"
    );
    // From the east the box reaches only 44: x − 150 ≤ 44.
    let mut w = World::new(&layout_task("*****\n*A P*\n*****", 1), 1).unwrap();
    let (before, at) = frames_until_pickup(&mut w, Action::Backward);
    assert!(
        before.0 - 150.0 > 44.0 && at.0 - 150.0 <= 44.0,
        "{before:?} {at:?}"
    );
    // North (strafe left at yaw 0) and south: |dy| ≤ 36.
    let mut w = World::new(&layout_task("***\n*A*\n* *\n*P*\n***", 1), 1).unwrap();
    let (before, at) = frames_until_pickup(&mut w, Action::StrafeLeft);
    assert!(
        before.1 - 350.0 < -36.0 && at.1 - 350.0 >= -36.0,
        "{before:?} {at:?}"
    );
    let mut w = World::new(&layout_task("***\n*P*\n* *\n*A*\n***", 1), 1).unwrap();
    let (before, at) = frames_until_pickup(&mut w, Action::StrafeRight);
    assert!(
        before.1 - 150.0 > 36.0 && at.1 - 150.0 <= 36.0,
        "{before:?} {at:?}"
    );
}

/// Scripted player for tests: BFS over open cells to the nearest apple, then
/// turn towards the next cell centre and walk.
struct Oracle {
    path: Vec<(usize, usize)>,
    target: Option<(usize, usize)>,
}

impl Oracle {
    fn new() -> Oracle {
        Oracle {
            path: vec![],
            target: None,
        }
    }

    fn act(&mut self, world: &World) -> Action {
        let t = world.ground_truth();
        let grid = world.grid();
        let here = grid.cell_at(t.x, t.y);
        let here = (here.0 as usize, here.1 as usize);
        let apple = world
            .apples()
            .iter()
            .find(|a| Some(a.cell) == self.target && !a.found);
        if apple.is_none() || self.path.is_empty() {
            self.plan(world, here);
        }
        let Some(&next) = self.path.first() else {
            return Action::Forward;
        };
        let (wx, wy) = grid.cell_centre(next.0, next.1);
        if (wx - t.x).hypot(wy - t.y) < 20.0 && self.path.len() > 1 {
            self.path.remove(0);
            return self.act(world);
        }
        let desired = (wy - t.y).atan2(wx - t.x).to_degrees();
        let err = (desired - t.yaw_deg + 540.0).rem_euclid(360.0) - 180.0;
        if err > 3.0 {
            Action::LookLeft
        } else if err < -3.0 {
            Action::LookRight
        } else {
            Action::Forward
        }
    }

    fn plan(&mut self, world: &World, start: (usize, usize)) {
        let grid = world.grid();
        let (h, w) = (grid.height, grid.width);
        let mut prev = vec![None; h * w];
        let mut queue = VecDeque::from([start]);
        prev[start.0 * w + start.1] = Some(start);
        let goals: Vec<_> = world
            .apples()
            .iter()
            .filter(|a| !a.found)
            .map(|a| a.cell)
            .collect();
        while let Some((r, c)) = queue.pop_front() {
            if goals.contains(&(r, c)) {
                let mut path = vec![(r, c)];
                let mut at = (r, c);
                while at != start {
                    at = prev[at.0 * w + at.1].unwrap();
                    path.push(at);
                }
                path.reverse();
                self.path = path;
                self.target = Some((r, c));
                return;
            }
            for (dr, dc) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                let (nr, nc) = (r as i64 + dr, c as i64 + dc);
                if grid.is_open(nr, nc) && prev[nr as usize * w + nc as usize].is_none() {
                    prev[nr as usize * w + nc as usize] = Some((r, c));
                    queue.push_back((nr as usize, nc as usize));
                }
            }
        }
        self.path.clear();
    }
}

#[test]
fn finding_the_last_apple_starts_a_new_level_at_the_next_frame() {
    let task = TaskConfig::named("stage1").unwrap();
    let mut world = World::new(&task, 11).unwrap();
    let mut oracle = Oracle::new();
    let first_maze = world.maze_text();
    let mut found = 0;
    for _ in 0..task.episode_frames() {
        let out = world.frame(oracle.act(&world));
        found += out.reward as usize;
        if world.ground_truth().targets_left == 0 {
            break;
        }
    }
    assert_eq!(found, 8, "the oracle should clear stage1 in one episode");
    let t = world.ground_truth();
    assert_eq!((t.level, t.targets_left), (0, 0));
    assert!(world.apples().iter().all(|a| a.found));
    // The next frame (even the same action) runs in a new level.
    let frames_left = t.frames_left;
    let out = world.frame(Action::Forward);
    assert!(!out.done);
    let t = world.ground_truth();
    assert_eq!(t.level, 1);
    assert_eq!(t.targets_left, 8);
    assert_eq!(
        t.frames_left,
        frames_left - 1,
        "level changes take no extra frames"
    );
    assert_eq!(t.episode_return, 8.0);
    assert_ne!(world.maze_text(), first_maze);
    assert!(world.apples().iter().all(|a| !a.found));
    assert!(!world.player().on_ground, "respawned in the air");
    // Spawned on a `P` cell, facing east; apples on distinct `A` cells.
    let (r, c) = world.grid().cell_at(t.x, t.y);
    assert_eq!(world.maze().at(r as usize, c as usize), b'P');
    assert_eq!(t.yaw_deg, 0.0);
    let mut cells: Vec<_> = world.apples().iter().map(|a| a.cell).collect();
    assert!(cells.iter().all(|&(r, c)| world.maze().at(r, c) == b'A'));
    cells.sort();
    cells.dedup();
    assert_eq!(cells.len(), 8);
}

#[test]
fn episodes_are_5400_frames_and_done_comes_at_the_last_step() {
    let task = TaskConfig::named("stage1").unwrap();
    let mut world = World::new(&task, 5).unwrap();
    let mut rng = Pcg64::seed_from_u64(1);
    for episode in 0..2 {
        let mut ret = 0.0;
        for step in 1..=1350 {
            let out = world.step(Action::ALL[rng.gen_range(0..6)]);
            ret += out.reward;
            assert_eq!(out.frames, 4);
            if step < 1350 {
                assert!(!out.done, "episode {episode} ended early at step {step}");
                assert_eq!(world.ground_truth().frames_left, 5400 - 4 * step);
            } else {
                assert!(out.done);
                let summary = out.episode.unwrap();
                assert_eq!(summary.frames, 5400);
                assert_eq!(summary.episode_return, ret);
                // Already reset: the first state of the next episode.
                let t = world.ground_truth();
                assert_eq!((t.frames_left, t.level, t.episode_return), (5400, 0, 0.0));
                assert_eq!(t.targets_left, 8);
            }
        }
    }
    // An action repeat that does not divide the episode: the last step is short.
    let mut task = TaskConfig::named("smoke").unwrap();
    task.action_repeat = 7;
    let mut world = World::new(&task, 5).unwrap();
    let steps = task.episode_steps();
    assert_eq!(steps, 1200u32.div_ceil(7));
    for step in 1..=steps {
        let out = world.step(Action::LookLeft);
        assert_eq!(out.done, step == steps);
        assert_eq!(
            out.frames,
            if step == steps {
                1200 - 7 * (steps - 1)
            } else {
                7
            }
        );
    }
}

#[test]
fn deferred_reset_keeps_the_last_state_and_draws_the_same_episodes() {
    let task = TaskConfig::named("smoke").unwrap();
    let steps = task.episode_steps();
    let mut auto = World::new(&task, 9).unwrap();
    let mut deferred = World::new(&task, 9).unwrap();
    deferred.set_auto_reset(false);
    let mut rng = Pcg64::seed_from_u64(2);
    let (mut a_view, mut d_view) = (vec![0u8; 72 * 96 * 3], vec![0u8; 72 * 96 * 3]);
    for episode in 0..3 {
        for step in 1..=steps {
            let action = Action::ALL[rng.gen_range(0..6)];
            let (a, d) = (auto.step(action), deferred.step(action));
            assert_eq!(a, d, "episode {episode} step {step}");
            if step < steps {
                assert!(!deferred.episode_over());
                assert_eq!(auto.ground_truth(), deferred.ground_truth());
            }
        }
        // The deferred world still shows the episode's last frame; the other has moved on.
        assert!(deferred.episode_over() && !auto.episode_over());
        let last = deferred.ground_truth();
        assert_eq!(last.frames_left, 0);
        assert_ne!(last, auto.ground_truth());
        // Alternate the two ways out of the deferred state: reset(), or just the next step.
        if episode % 2 == 0 {
            deferred.reset();
            assert_eq!(auto.ground_truth(), deferred.ground_truth());
            auto.render(&mut a_view).unwrap();
            deferred.render(&mut d_view).unwrap();
            assert_eq!(a_view, d_view);
        }
    }
    // reset() mid-episode abandons it: same as an auto world that ran to its end.
    let mut w = World::new(&task, 9).unwrap();
    w.step(Action::Forward);
    w.reset();
    let mut fresh = World::new(&task, 9).unwrap();
    for _ in 0..steps {
        fresh.step(Action::Forward);
    }
    assert_eq!(w.ground_truth(), fresh.ground_truth());
    assert_eq!(w.episode_seed(), fresh.episode_seed());
}

/// Independent check: the 30 × 30 box against every `*` cell grown by 1 nearby.
fn inside_a_wall(world: &World) -> bool {
    let t = world.ground_truth();
    let grid = world.grid();
    let (row, col) = grid.cell_at(t.x, t.y);
    for r in row - 1..=row + 1 {
        for c in col - 1..=col + 1 {
            if grid.is_open(r, c) {
                continue;
            }
            let (x0, y0) = (
                c as f32 * 100.0 - 1.0,
                (grid.height as i64 - 1 - r) as f32 * 100.0 - 1.0,
            );
            if t.x + 15.0 > x0
                && t.x - 15.0 < x0 + 102.0
                && t.y + 15.0 > y0
                && t.y - 15.0 < y0 + 102.0
            {
                return true;
            }
        }
    }
    !grid.is_open_at(t.x, t.y)
}

#[test]
fn a_million_random_frames_never_end_inside_a_wall() {
    let mut rng = Pcg64::seed_from_u64(99);
    let mut frames = 0u64;
    for (k, name) in ["stage1", "test3", "smoke", "stage4"]
        .iter()
        .cycle()
        .take(40)
        .enumerate()
    {
        let task = TaskConfig::named(name).unwrap();
        let mut world = World::new(&task, k as u64).unwrap();
        for _ in 0..1100 {
            // Hold each action for a while so the player reaches full speed.
            let action = Action::ALL[rng.gen_range(0..6)];
            for _ in 0..rng.gen_range(1..50) {
                world.frame(action);
                frames += 1;
                assert!(
                    !inside_a_wall(&world),
                    "{name} seed {k}: {:?}",
                    world.ground_truth()
                );
                assert!(!origin_blocked(
                    world.grid(),
                    world.ground_truth().x,
                    world.ground_truth().y
                ));
            }
        }
        assert_eq!(world.wall_violations(), 0);
    }
    assert!(frames >= 1_000_000, "{frames}");
}

#[test]
fn local_map_of_a_hand_made_maze() {
    let layout = "\
*******
*  *  *
*  P  *
* *** *
*A    *
*******";
    let mut task = layout_task(layout, 1);
    task.local_map.size = 8;
    task.local_map.units_per_pixel = 50.0;
    let world = World::new(&task, 0).unwrap();
    let t = world.ground_truth();
    // Spawn at the centre of P = (row 2, col 3): x = 350, y = 100·(6−1−2)+50 = 350.
    assert_eq!((t.x, t.y), (350.0, 350.0));
    let mut map = vec![0.5; 64];
    world.local_map(&mut map).unwrap();
    // 8 px of 50 units centred on (350, 350): pixel centres at x = 350 + (c − 3.5)·50
    // → columns 1,2,2,3,3,4,4,5; y = 350 + (3.5 − r)·50 → rows 0,1,1,2,2,3,3,4.
    let rows: Vec<String> = map
        .chunks(8)
        .map(|r| {
            r.iter()
                .map(|&v| if v == 1.0 { '#' } else { '.' })
                .collect()
        })
        .collect();
    let expected = [
        "########", // row 0 "*******"
        "...##...", // row 1 "*  *  *"
        "...##...", "........", // row 2 "*  P  *"
        "........", ".######.", // row 3 "* *** *"
        ".######.", "........", // row 4 "*A    *"
    ];
    assert_eq!(rows, expected, "\n{}", rows.join("\n"));
}

#[test]
fn too_few_a_cells_is_a_configuration_error_naming_the_task() {
    let err = World::new(&layout_task("*****\n*PA *\n*****", 2), 0)
        .err()
        .unwrap();
    assert!(matches!(err, LabError::TooFewTargetCells { .. }));
    assert!(err.to_string().contains("smoke"), "{err}");
    // 7×7 with one room has 4 `A` cells at most; 5 targets never fit.
    let mut task = TaskConfig::named("smoke").unwrap();
    task.targets = 5;
    task.maze_retries = 20;
    let err = World::new(&task, 0).err().unwrap().to_string();
    assert!(
        err.contains("`smoke`")
            && err.contains("20 generated mazes")
            && err.contains("the most was 4"),
        "{err}"
    );
    let err = World::new(&layout_task("*****\n*AA *\n*****", 1), 0)
        .err()
        .unwrap();
    assert!(matches!(err, LabError::NoSpawn { .. }), "{err}");
}

#[test]
fn smoke_mazes_always_have_enough_a_cells() {
    let task = TaskConfig::named("smoke").unwrap();
    for seed in 0..200 {
        let maze = maze::generate(&task.maze_params(seed)).unwrap();
        let objects = maze.entity.iter().filter(|&&c| c == b'A').count();
        assert_eq!(objects, 4, "seed {seed}:\n{}", maze.entity_layer());
    }
}

#[test]
fn same_seed_same_world_different_seed_different_world() {
    let task = TaskConfig::named("stage4").unwrap();
    let run = |seed| {
        let mut w = World::new(&task, seed).unwrap();
        let mut rng = Pcg64::seed_from_u64(3);
        let mut frame = vec![0u8; 96 * 72 * 3];
        let mut trace = vec![];
        for _ in 0..300 {
            let out = w.step(Action::ALL[rng.gen_range(0..6)]);
            let t = w.ground_truth();
            trace.push((
                out.reward,
                t.x.to_bits(),
                t.y.to_bits(),
                t.yaw_deg.to_bits(),
            ));
        }
        w.render(&mut frame).unwrap();
        (w.maze_text(), w.themes().clone(), trace, frame)
    };
    let a = run(21);
    assert_eq!(a, run(21));
    let b = run(22);
    assert_ne!(a.0, b.0);
    // Five themes drawn per level: not all default.
    assert!(a.1 .0[1..=5].iter().any(|t| t.floor != 0 || t.wall != 0));
}

#[test]
fn buffers_of_the_wrong_size_are_errors() {
    let task = TaskConfig::named("smoke").unwrap();
    let mut w = World::new(&task, 0).unwrap();
    let err = w.render(&mut [0u8; 10]).unwrap_err().to_string();
    assert!(
        err.contains("observation") && err.contains("20736"),
        "{err}"
    );
    assert!(w.local_map(&mut [0.0; 3]).is_err());
    let mut lab = VecLab::new(&task, 0, 2, 1).unwrap();
    let mut buf = lab.buffers();
    assert!(lab
        .step(&[0], &mut buf)
        .unwrap_err()
        .to_string()
        .contains("actions"));
    let err = lab.step(&[0, 6], &mut buf).unwrap_err();
    assert!(matches!(err, LabError::BadAction(6)));
    buf.rewards.pop();
    assert!(lab
        .step(&[0, 1], &mut buf)
        .unwrap_err()
        .to_string()
        .contains("rewards"));
    assert!(VecLab::new(&task, 0, 0, 1).is_err());
}

fn run_vec(threads: usize, steps: usize) -> (Vec<lab::VecBuffers>, u64) {
    let task = TaskConfig::named("stage1").unwrap();
    let mut lab = VecLab::new(&task, 42, 5, threads).unwrap();
    assert_eq!(lab.threads(), threads);
    let mut buf = lab.buffers();
    lab.observe(&mut buf).unwrap();
    assert!(buf.dones.iter().all(|&d| d) && buf.rewards.iter().all(|&r| r == 0.0));
    let mut rng = Pcg64::seed_from_u64(8);
    let mut out = vec![buf.clone()];
    let mut actions = vec![0i64; 5];
    for _ in 0..steps {
        actions.iter_mut().for_each(|a| *a = rng.gen_range(0..6));
        lab.step(&actions, &mut buf).unwrap();
        out.push(buf.clone());
    }
    (out, lab.wall_violations())
}

#[test]
fn vec_lab_is_byte_identical_on_one_and_two_threads() {
    let (one, v1) = run_vec(1, 150);
    let (two, v2) = run_vec(2, 150);
    assert_eq!(one, two);
    assert_eq!((v1, v2), (0, 0));
    // The observations change over time and differ between worlds.
    let last = one.last().unwrap();
    assert_ne!(one[0].observations, last.observations);
    assert_ne!(last.observation(0), last.observation(1));
}

#[test]
fn vec_lab_world_i_matches_a_lone_world_with_its_seed() {
    // 2 threads (the pool) and 1 thread (the caller's thread) must both match.
    for threads in [2, 1] {
        vec_lab_matches_lone_world(threads);
    }
}

fn vec_lab_matches_lone_world(threads: usize) {
    let task = TaskConfig::named("smoke").unwrap();
    let mut lab = VecLab::new(&task, 9, 3, threads).unwrap();
    let mut lone = World::new(&task, lab::vec_env::world_seed(9, 2)).unwrap();
    let mut buf = lab.buffers();
    let mut frame = vec![0u8; 96 * 72 * 3];
    let mut map = vec![0.0f32; 400];
    let mut rng = Pcg64::seed_from_u64(4);
    let mut dones = 0;
    // The smoke episode is 300 steps: cross one episode end.
    for _ in 0..320 {
        let a: Vec<i64> = (0..3).map(|_| rng.gen_range(0..6)).collect();
        lab.step(&a, &mut buf).unwrap();
        let out = lone.step(Action::from_index(a[2]).unwrap());
        lone.render(&mut frame).unwrap();
        lone.local_map(&mut map).unwrap();
        let t = lone.ground_truth();
        assert_eq!(buf.observation(2), &frame[..]);
        assert_eq!(buf.local_map(2), &map[..]);
        assert_eq!(&buf.positions[6..9], &[t.x, t.y, t.z]);
        assert_eq!(
            (buf.rewards[2], buf.dones[2], buf.yaw_bins[2]),
            (out.reward, out.done, t.yaw_bin)
        );
        assert_eq!(
            (buf.levels[2], buf.targets_left[2]),
            (t.level, t.targets_left)
        );
        if out.done {
            dones += 1;
            let s = out.episode.unwrap();
            assert_eq!(
                (buf.episode_returns[2], buf.episode_levels[2]),
                (s.episode_return, s.levels_cleared)
            );
        } else {
            assert_eq!((buf.episode_returns[2], buf.episode_levels[2]), (0.0, 0));
        }
    }
    assert_eq!(dones, 1);
}

#[test]
fn decals_follow_the_formula_and_the_seed() {
    let task = TaskConfig::named("stage1").unwrap();
    let a = World::new(&task, 5).unwrap();
    let faces = lab::decals::faces(a.grid());
    let expected = ((0.5 + 0.1 * faces.len() as f64).floor() as usize).min(80);
    assert_eq!(a.decals().len(), expected, "{} faces", faces.len());
    assert!(expected > 0);
    for d in a.decals() {
        assert!(faces.contains(&d.face), "{d:?}");
    }
    let b = World::new(&task, 5).unwrap();
    assert_eq!(a.decals(), b.decals(), "same seed, same decals");
    assert_eq!(a.lights(), b.lights(), "same seed, same lights");
    let c = World::new(&task, 6).unwrap();
    assert_ne!(a.decals(), c.decals());
    // Lights: one per open cell of the (H − 1 − row + col)-even checkerboard.
    let g = a.grid();
    let lit = (0..g.height)
        .flat_map(|r| (0..g.width).map(move |c| (r, c)))
        .filter(|&(r, c)| g.is_open(r as i64, c as i64) && (g.height - 1 - r + c) & 1 == 0)
        .count();
    assert_eq!(a.lights().len(), lit);
}

#[test]
fn same_seed_same_frames_with_decals_and_sky() {
    let task = TaskConfig::named("stage1").unwrap();
    let frames = |seed| {
        let mut w = World::new(&task, seed).unwrap();
        let mut rng = Pcg64::seed_from_u64(9);
        let mut all = vec![];
        let mut frame = vec![0u8; 96 * 72 * 3];
        for _ in 0..40 {
            w.step(Action::ALL[rng.gen_range(0..6)]);
            w.render(&mut frame).unwrap();
            all.extend_from_slice(&frame);
        }
        all
    };
    let a = frames(2);
    assert!(a == frames(2), "same seed, different frames");
    assert!(a != frames(3));
}
