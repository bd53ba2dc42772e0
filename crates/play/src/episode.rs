//! One human episode: the world at the view size, the key → action rule, and the
//! recorder that turns the episode into one [`HumanEpisode`] line for the report.
//!
//! * **Actions.** Only the six actions exist (thesis Table 5-3), one per engine frame
//!   (action repeat 1). With no key held the player must still act, so the session
//!   alternates look-left, look-right (±2.112°, net zero); the view is shown only after
//!   the pair, so standing still does not shimmer. A key pressed after the look-left
//!   waits one frame (16 ms) for its look-right.
//! * **Recording.** The trajectory holds the position at the start of every frame (the
//!   first is the spawn). Targets are the apples of every level with their found flags.
//!   The world resets inside the episode's last frame, so an apple picked up in that
//!   frame is found by replaying the frame's move on a copy of the player with the
//!   world's own pickup test ([`lab::world::touches`], ENV_SPEC §5).
//! * **Levels** counts the levels started before the last frame (a level whose first
//!   frame is the episode's last is not seen and not counted).

use lab::world::{touches, APPLE_Z};
use lab::{Action, TaskConfig, World};
use report::{HumanEpisode, Target, Waypoint};

use crate::error::PlayError;

/// What one frame of a human episode produced.
#[derive(Debug)]
pub struct HumanFrame {
    /// The view changed and should be rendered and sent (false on the first half of
    /// an idle look-left / look-right pair).
    pub show: bool,
    /// The finished episode, when this was its last frame.
    pub finished: Option<HumanEpisode>,
}

/// A human episode in progress (see the module header).
pub struct HumanGame {
    world: World,
    seed: u64,
    /// Position at the start of every frame; capacity reserved for the whole episode.
    trajectory: Vec<Waypoint>,
    /// Apples of the levels already left.
    targets: Vec<Target>,
    /// Apples of the current level, refreshed at the start of every frame.
    level_targets: Vec<Target>,
    level: u32,
    /// Entity layer of the first level.
    maze: String,
    /// The last frame was an idle look-left; the next must be its look-right.
    balance_pending: bool,
}

impl HumanGame {
    /// A new episode: `World::new(task, seed)` (so `seed` reproduces it).
    pub fn new(task: &TaskConfig, seed: u64) -> Result<HumanGame, PlayError> {
        let world = World::new(task, seed)?;
        let maze = world.maze_text();
        let frames = task.episode_frames() as usize;
        let mut game = HumanGame {
            world,
            seed,
            trajectory: Vec::with_capacity(frames),
            targets: Vec::new(),
            level_targets: Vec::with_capacity(task.targets),
            level: 0,
            maze,
            balance_pending: false,
        };
        game.snapshot_level();
        Ok(game)
    }

    /// The world (for ground truth).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Renders the view into `out` ([height, width, 3] RGB at the task's observation size).
    pub fn render(&mut self, out: &mut [u8]) -> Result<(), PlayError> {
        Ok(self.world.render(out)?)
    }

    /// The seed that reproduces this episode.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The action this frame takes when `held` is the key held now (module header).
    fn choose(&mut self, held: Option<Action>) -> Action {
        if self.balance_pending {
            self.balance_pending = false;
            Action::LookRight
        } else if let Some(action) = held {
            action
        } else {
            self.balance_pending = true;
            Action::LookLeft
        }
    }

    fn snapshot_level(&mut self) {
        let level = self.level;
        self.level_targets.clear();
        self.level_targets
            .extend(self.world.apples().iter().map(|a| Target {
                x: a.x as f64,
                y: a.y as f64,
                level,
                found: a.found,
                seen: None,
                view_distance: None,
            }));
    }

    /// Plays one engine frame with the key `held` now.
    pub fn frame(&mut self, held: Option<Action>) -> HumanFrame {
        let action = self.choose(held);
        let pre = self.world.ground_truth();
        if pre.level != self.level {
            self.targets.append(&mut self.level_targets);
            self.level = pre.level;
        }
        self.snapshot_level();
        self.trajectory
            .push(Waypoint(pre.x as f64, pre.y as f64, pre.level));
        let last = pre.frames_left == 1;
        // A level cleared in the previous frame restarts inside this one: nothing to pick up.
        let predicted = if last && pre.targets_left > 0 {
            self.pickups_of_last_frame(action)
        } else {
            0
        };
        let outcome = self.world.frame(action);
        let show = !self.balance_pending;
        let Some(summary) = outcome.episode else {
            return HumanFrame {
                show,
                finished: None,
            };
        };
        if predicted as f32 != outcome.reward {
            tracing::warn!(
                predicted,
                reward = outcome.reward,
                "last-frame pickups disagree with the world's reward"
            );
        }
        self.targets.append(&mut self.level_targets);
        let episode = HumanEpisode {
            task: self.world.task().name.clone(),
            seed: self.seed,
            ret: summary.episode_return as f64,
            levels: self.level + 1,
            frames: summary.frames as u64,
            trajectory: std::mem::take(&mut self.trajectory),
            targets: std::mem::take(&mut self.targets),
            maze: std::mem::take(&mut self.maze),
        };
        HumanFrame {
            show,
            finished: Some(episode),
        }
    }

    /// Replays the frame's move on a copy of the player and marks the apples it touches
    /// (World::frame's order: move, then the §5 pickup test). Returns how many.
    fn pickups_of_last_frame(&mut self, action: Action) -> u32 {
        let mut player = *self.world.player();
        player.frame(self.world.grid(), action.command());
        let mut found = 0;
        for (target, apple) in self.level_targets.iter_mut().zip(self.world.apples()) {
            if !apple.found && touches(player.x - apple.x, player.y - apple.y, player.z - APPLE_Z) {
                target.found = true;
                found += 1;
            }
        }
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task(seconds: u32) -> TaskConfig {
        let mut task = TaskConfig::named("smoke").unwrap();
        task.episode_seconds = seconds;
        task
    }

    /// Steers towards the nearest unfound apple: turn until it is ahead, then walk.
    fn seek(world: &World) -> Action {
        let gt = world.ground_truth();
        let Some(apple) = world.apples().iter().filter(|a| !a.found).min_by(|a, b| {
            let da = (a.x - gt.x).hypot(a.y - gt.y);
            let db = (b.x - gt.x).hypot(b.y - gt.y);
            da.total_cmp(&db)
        }) else {
            return Action::Forward;
        };
        let bearing = (apple.y - gt.y).atan2(apple.x - gt.x).to_degrees();
        let off = (bearing - gt.yaw_deg + 540.0).rem_euclid(360.0) - 180.0;
        if off > 6.0 {
            Action::LookLeft
        } else if off < -6.0 {
            Action::LookRight
        } else {
            Action::Forward
        }
    }

    /// Plays a whole episode with `policy`, returning the record and the world's summary
    /// as seen by a second world stepped with the same actions.
    fn play(
        seconds: u32,
        seed: u64,
        policy: impl Fn(&World, u32) -> Option<Action>,
    ) -> (HumanEpisode, lab::EpisodeSummary, u32) {
        let task = task(seconds);
        let mut game = HumanGame::new(&task, seed).unwrap();
        let mut twin = World::new(&task, seed).unwrap();
        let mut shown = 0;
        for frame in 0..task.episode_frames() {
            let held = policy(game.world(), frame);
            let balance = game.balance_pending;
            let out = game.frame(held);
            let action = if balance {
                Action::LookRight
            } else {
                held.unwrap_or(Action::LookLeft)
            };
            let twin_out = twin.frame(action);
            shown += out.show as u32;
            if let Some(ep) = out.finished {
                assert_eq!(frame + 1, task.episode_frames());
                return (ep, twin_out.episode.unwrap(), shown);
            }
            assert_eq!(
                game.world().ground_truth(),
                twin.ground_truth(),
                "frame {frame}"
            );
        }
        panic!("the episode did not end");
    }

    #[test]
    fn records_a_whole_episode_consistently() {
        // The seeker clears several levels of the smoke world in 20 s.
        let (ep, summary, shown) = play(20, 11, |w, _| Some(seek(w)));
        assert_eq!(ep.task, "smoke");
        assert_eq!(ep.seed, 11);
        assert_eq!(ep.frames, 1200);
        assert_eq!(ep.ret, summary.episode_return as f64);
        assert!(
            ep.ret >= 4.0,
            "the seeker should clear levels, got {}",
            ep.ret
        );
        assert_eq!(ep.trajectory.len(), 1200);
        assert_eq!(shown, 1200, "a held key shows every frame");
        // Every apple of every level is listed, and the found ones add up to the return.
        assert_eq!(ep.targets.iter().filter(|t| t.found).count() as f64, ep.ret);
        assert_eq!(ep.levels, ep.trajectory.last().unwrap().2 + 1);
        assert!(ep.levels == summary.levels_cleared || ep.levels == summary.levels_cleared + 1);
        for level in 0..ep.levels {
            assert_eq!(
                ep.targets.iter().filter(|t| t.level == level).count(),
                2,
                "level {level}"
            );
        }
        // The trajectory starts at a spawn cell centre of the recorded first maze.
        let rows: Vec<&str> = ep.maze.lines().collect();
        let Waypoint(x, y, level) = ep.trajectory[0];
        assert_eq!(level, 0);
        let (col, row) = (
            ((x - 50.0) / 100.0) as usize,
            rows.len() - 1 - ((y - 50.0) / 100.0) as usize,
        );
        assert_eq!(
            rows[row].as_bytes()[col],
            b'P',
            "spawn at ({x}, {y}) in\n{}",
            ep.maze
        );
        // Levels are non-decreasing along the path.
        assert!(ep.trajectory.windows(2).all(|w| w[0].2 <= w[1].2));
    }

    #[test]
    fn an_apple_found_in_the_last_frame_is_recorded() {
        // Search seeds and lengths for an episode whose very last frame picks up an apple.
        let mut checked = 0;
        for seed in 0..40 {
            let task = task(20);
            let mut world = World::new(&task, seed).unwrap();
            // Record the frame of every pickup of a seeking episode.
            let mut pickups = vec![];
            for frame in 0..task.episode_frames() {
                let out = world.frame(seek(&world));
                if out.reward > 0.0 {
                    pickups.push(frame);
                }
            }
            // Cut the episode (in whole seconds) right after a pickup frame, if one lands on a second.
            for &frame in &pickups {
                if (frame + 1) % 60 == 0 {
                    let seconds = (frame + 1) / 60;
                    let (ep, summary, _) = play(seconds, seed, |w, _| Some(seek(w)));
                    assert_eq!(ep.ret, summary.episode_return as f64);
                    assert_eq!(
                        ep.targets.iter().filter(|t| t.found).count() as f64,
                        ep.ret,
                        "seed {seed}, {seconds} s"
                    );
                    checked += 1;
                }
            }
        }
        assert!(
            checked > 0,
            "no seed had a pickup on a whole second; widen the search"
        );
    }

    #[test]
    fn idle_frames_hold_still_and_show_every_other_frame() {
        let (ep, _, shown) = play(2, 3, |_, _| None);
        assert_eq!(shown, 60);
        // Standing still: the whole path is within a few units of the spawn (the drop from
        // spawn height moves nothing sideways).
        let Waypoint(x0, y0, _) = ep.trajectory[0];
        assert!(ep
            .trajectory
            .iter()
            .all(|w| (w.0 - x0).abs() < 1e-3 && (w.1 - y0).abs() < 1e-3));
        // A key pressed during the pair waits one frame; a release starts a new pair.
        let task = task(2);
        let mut game = HumanGame::new(&task, 3).unwrap();
        assert!(!game.frame(None).show);
        let yaw0 = game.world().ground_truth().yaw_deg;
        assert!(game.frame(Some(Action::Forward)).show);
        assert!(
            game.world().ground_truth().yaw_deg.abs() < 0.01,
            "look-right balanced, yaw {yaw0}"
        );
        assert!(game.frame(Some(Action::Forward)).show);
        assert!(
            game.world().ground_truth().velocity[0] > 0.0,
            "forward now walks east"
        );
    }
}
