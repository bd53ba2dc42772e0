//! The player's movement: Quake III Arena's `pmove` walk and air moves as DMLab
//! runs them, one 16 ms step per engine frame (ENV_SPEC §9), so speeds, stopping
//! distances and turn rates match the original world.
//!
//! Collision: the solid region is every `*` cell (and everything outside the map)
//! grown by the 1-unit wall slab (ENV_SPEC §3). The player box is 30 × 30 units,
//! so the origin must stay out of each solid cell grown by 16 units. All faces are
//! axis-aligned, so Quake's box trace with up to four clip planes reduces to a
//! sweep along x, then along y, each clamped at the first face and the velocity
//! clipped against it with overclip 1.001 (`PM_ClipVelocity`). This equals the
//! trace except when a diagonal move meets an outer corner exactly, where the
//! order x-then-y decides which face stops it (INFERRED acceptable: a sub-unit
//! difference at corners, never a path through a wall).

use crate::geometry::{Grid, CELL_SIZE, FLOOR_Z};

/// Seconds per engine frame: round(0.96 · 1000 / 60) = 16 ms (ENV_SPEC §7).
pub const FRAME_SECONDS: f32 = 0.016;
/// `g_speed`, units per engine second (ENV_SPEC §9).
pub const MAX_SPEED: f32 = 320.0;
/// `pm_accelerate`.
pub const ACCELERATE: f32 = 10.0;
/// `pm_airaccelerate`.
pub const AIR_ACCELERATE: f32 = 1.0;
/// `pm_friction`.
pub const FRICTION: f32 = 6.0;
/// `pm_stopspeed`.
pub const STOP_SPEED: f32 = 100.0;
/// `g_gravity`, units/s².
pub const GRAVITY: f32 = 800.0;
/// `OVERCLIP`: clipped velocities point slightly away from the face.
pub const OVERCLIP: f32 = 1.001;
/// Half the side of the player box (x, y ∈ [−15, 15]).
pub const PLAYER_HALF_WIDTH: f32 = 15.0;
/// Bottom of the player box below the origin (z ∈ [−24, 32]).
pub const PLAYER_MINS_Z: f32 = -24.0;
/// Eye above the origin (`DEFAULT_VIEWHEIGHT`).
pub const VIEW_HEIGHT: f32 = 26.0;
/// Thickness of a wall slab (ENV_SPEC §3).
pub const WALL_THICKNESS: f32 = 1.0;
/// How far the origin stays from a `*` cell's face: half box + wall slab.
pub const CLEARANCE: f32 = PLAYER_HALF_WIDTH + WALL_THICKNESS;
/// Origin z when standing: floor top + 24 = 25. Quake's ground trace may leave it
/// up to 0.125 higher (ENV_SPEC §13); we land exactly on 25 (INFERRED).
pub const STAND_Z: f32 = FLOOR_Z - PLAYER_MINS_Z;
/// Origin z at spawn: spawn entity z = 30 plus the server's +9 (ENV_SPEC §5).
pub const SPAWN_Z: f32 = 30.0 + 9.0;
/// Degrees turned per frame by a look action of 20 pixels:
/// 20 px · 0.11 · 60/1000 °/ms · 16 ms = 2.112° (ENV_SPEC §8).
pub const TURN_DEGREES_PER_FRAME: f32 = 20.0 * 0.11 * 60.0 / 1000.0 * 16.0;
/// Full scale of `forwardmove` / `rightmove` in a user command.
pub const MOVE_SCALE: f32 = 127.0;

/// One frame's user command (ENV_SPEC §8).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MoveCommand {
    /// `forwardmove`: +127 forward, −127 backward.
    pub forward: f32,
    /// `rightmove`: +127 strafe right, −127 strafe left.
    pub right: f32,
    /// Yaw change this frame in degrees (+ = turn left).
    pub turn_degrees: f32,
}

/// The player's physical state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Player {
    /// Origin east, world units.
    pub x: f32,
    /// Origin north.
    pub y: f32,
    /// Origin up (25 standing, eye at z + 26).
    pub z: f32,
    /// Velocity, units per engine second, integers after every frame (ENV_SPEC §9.6).
    pub velocity: [f32; 3],
    /// On the floor (walk move) or falling (air move).
    pub on_ground: bool,
    /// The client's accumulated view yaw relative to spawn, kept in [0, 360).
    client_yaw: f32,
    /// (cos, sin) of [`Player::yaw_deg`], refreshed only when the yaw changes.
    axes: [f32; 2],
}

impl Player {
    /// A player at rest at spawn height above (x, y), facing east (yaw 0).
    pub fn spawn(x: f32, y: f32) -> Player {
        Player {
            x,
            y,
            z: SPAWN_Z,
            velocity: [0.0; 3],
            on_ground: false,
            client_yaw: 0.0,
            axes: [1.0, 0.0],
        }
    }

    /// View yaw in degrees, [−180, 180): the client angle sent as a 16-bit short
    /// (`ANGLE2SHORT`, truncating) and read back signed (`PM_UpdateViewAngles`), ENV_SPEC §3, §8.
    #[inline]
    pub fn yaw_deg(&self) -> f32 {
        let short = ((self.client_yaw * 65536.0 / 360.0) as i32 & 65535) as u16 as i16;
        short as f32 * (360.0 / 65536.0)
    }

    /// Horizontal speed, units per engine second.
    pub fn speed(&self) -> f32 {
        (self.velocity[0] * self.velocity[0] + self.velocity[1] * self.velocity[1]).sqrt()
    }

    /// Sets the client yaw (degrees, any value; wrapped into [0, 360)).
    pub fn set_yaw(&mut self, yaw_deg: f32) {
        self.client_yaw = yaw_deg.rem_euclid(360.0);
        let (sin, cos) = self.yaw_deg().to_radians().sin_cos();
        self.axes = [cos, sin];
    }

    /// One engine frame of `PmoveSingle` (ENV_SPEC §9, steps 1–6).
    pub fn frame(&mut self, grid: &Grid, cmd: MoveCommand) {
        // §9.1: the new yaw applies before moving.
        if cmd.turn_degrees != 0.0 {
            self.set_yaw(self.client_yaw + cmd.turn_degrees);
        }
        // §9.2: forward = (cos, sin, 0), right = (sin, −cos, 0).
        let [cos, sin] = self.axes;
        let forward = [cos, sin];
        let right = [sin, -cos];
        self.friction();
        // §9.4 `PM_CmdScale`: a single ±127 key gives wishspeed = g_speed exactly.
        let wish = [
            forward[0] * cmd.forward + right[0] * cmd.right,
            forward[1] * cmd.forward + right[1] * cmd.right,
        ];
        let len = (wish[0] * wish[0] + wish[1] * wish[1]).sqrt();
        if len > 0.0 {
            let max = cmd.forward.abs().max(cmd.right.abs());
            let scale = MAX_SPEED * max / (MOVE_SCALE * len);
            let wishdir = [wish[0] / len, wish[1] / len];
            let accel = if self.on_ground {
                ACCELERATE
            } else {
                AIR_ACCELERATE
            };
            self.accelerate(wishdir, len * scale, accel);
        }
        if self.on_ground {
            // `PM_WalkMove`: no gravity; nothing to do when standing still.
            if self.velocity[0] != 0.0 || self.velocity[1] != 0.0 {
                self.slide(grid, FRAME_SECONDS);
            }
        } else {
            // `PM_AirMove` → `PM_StepSlideMove(gravity)`: the move uses the mean of
            // the vertical speeds before and after this frame's gravity.
            let end_vz = self.velocity[2] - GRAVITY * FRAME_SECONDS;
            let mean_vz = 0.5 * (self.velocity[2] + end_vz);
            self.slide(grid, FRAME_SECONDS);
            self.z += mean_vz * FRAME_SECONDS;
            self.velocity[2] = end_vz;
            if self.z <= STAND_Z {
                // Landing clips the velocity against the floor plane (v_z → 0).
                self.z = STAND_Z;
                self.velocity[2] = 0.0;
                self.on_ground = true;
            }
        }
        // §9.6 `trap_SnapVector`: round to nearest (ties to even, as the x87/SSE default).
        for v in &mut self.velocity {
            *v = v.round_ties_even();
        }
    }

    /// §9.3 `PM_Friction`: ground friction with the stop-speed floor.
    fn friction(&mut self) {
        let vz = if self.on_ground {
            0.0
        } else {
            self.velocity[2]
        };
        let speed =
            (self.velocity[0] * self.velocity[0] + self.velocity[1] * self.velocity[1] + vz * vz)
                .sqrt();
        if speed < 1.0 {
            self.velocity[0] = 0.0;
            self.velocity[1] = 0.0;
            return;
        }
        let drop = if self.on_ground {
            speed.max(STOP_SPEED) * FRICTION * FRAME_SECONDS
        } else {
            0.0
        };
        let scale = (speed - drop).max(0.0) / speed;
        for v in &mut self.velocity {
            *v *= scale;
        }
    }

    /// §9.4 `PM_Accelerate` (Quake III's, not the "proper" variant).
    fn accelerate(&mut self, wishdir: [f32; 2], wishspeed: f32, accel: f32) {
        let current = self.velocity[0] * wishdir[0] + self.velocity[1] * wishdir[1];
        let add = wishspeed - current;
        if add <= 0.0 {
            return;
        }
        let step = (accel * FRAME_SECONDS * wishspeed).min(add);
        self.velocity[0] += step * wishdir[0];
        self.velocity[1] += step * wishdir[1];
    }

    /// §9.5 collide-and-slide, axis by axis (module header).
    fn slide(&mut self, grid: &Grid, dt: f32) {
        let dx = self.velocity[0] * dt;
        if dx != 0.0 {
            let target = self.x + dx;
            if origin_blocked(grid, target, self.y) {
                self.x = if dx > 0.0 {
                    // The first grown face east of us: column of the leading edge.
                    CELL_SIZE * ((target + CLEARANCE) / CELL_SIZE).floor() - CLEARANCE
                } else {
                    CELL_SIZE * ((target - CLEARANCE) / CELL_SIZE).floor() + CELL_SIZE + CLEARANCE
                };
                self.velocity[0] -= OVERCLIP * self.velocity[0];
            } else {
                self.x = target;
            }
        }
        let dy = self.velocity[1] * dt;
        if dy != 0.0 {
            let target = self.y + dy;
            if origin_blocked(grid, self.x, target) {
                self.y = if dy > 0.0 {
                    CELL_SIZE * ((target + CLEARANCE) / CELL_SIZE).floor() - CLEARANCE
                } else {
                    CELL_SIZE * ((target - CLEARANCE) / CELL_SIZE).floor() + CELL_SIZE + CLEARANCE
                };
                self.velocity[1] -= OVERCLIP * self.velocity[1];
            } else {
                self.y = target;
            }
        }
    }
}

/// Whether the player box at origin (x, y) overlaps the solid region (faces may
/// touch). At most 2 × 2 cells can overlap a 32-unit box.
#[inline]
pub fn origin_blocked(grid: &Grid, x: f32, y: f32) -> bool {
    let c0 = ((x - CLEARANCE) / CELL_SIZE).floor() as i64;
    let c1 = ((x + CLEARANCE) / CELL_SIZE).floor() as i64;
    let b0 = ((y - CLEARANCE) / CELL_SIZE).floor() as i64;
    let b1 = ((y + CLEARANCE) / CELL_SIZE).floor() as i64;
    let h = grid.height as i64;
    if c0 == c1 && b0 == b1 {
        // The box (with clearance) lies within one cell: the common case.
        return !grid.is_open(h - 1 - b0, c0);
    }
    for band in b0..=b1 {
        let (ylo, yhi) = (band as f32 * CELL_SIZE, (band + 1) as f32 * CELL_SIZE);
        if !(y + CLEARANCE > ylo && y - CLEARANCE < yhi) {
            continue;
        }
        for col in c0..=c1 {
            let (xlo, xhi) = (col as f32 * CELL_SIZE, (col + 1) as f32 * CELL_SIZE);
            if x + CLEARANCE > xlo && x - CLEARANCE < xhi && !grid.is_open(h - 1 - band, col) {
                return true;
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A 1-cell-wide corridor plus a 3×3 room.
    fn grid() -> Grid {
        Grid::from_rows(&[
            "*******", //
            "*     *", //
            "* *** *", //
            "* *   *", //
            "* *   *", //
            "*     *", //
            "*******",
        ])
    }

    fn landed(x: f32, y: f32) -> Player {
        let mut p = Player::spawn(x, y);
        p.z = STAND_Z;
        p.on_ground = true;
        p
    }

    const FORWARD: MoveCommand = MoveCommand {
        forward: 127.0,
        right: 0.0,
        turn_degrees: 0.0,
    };
    const IDLE: MoveCommand = MoveCommand {
        forward: 0.0,
        right: 0.0,
        turn_degrees: 0.0,
    };

    /// Slow literal transcription of §9.3–9.6 for a straight run along +x on open
    /// floor, in f64: the reference the fast path must match.
    fn reference_speeds(frames: usize) -> Vec<f64> {
        let (dt, mut v, mut out) = (0.016f64, 0.0f64, vec![]);
        for _ in 0..frames {
            if v < 1.0 {
                v = 0.0;
            } else {
                let drop = v.max(100.0) * 6.0 * dt;
                v *= (v - drop).max(0.0) / v;
            }
            let add = 320.0 - v;
            if add > 0.0 {
                v += (10.0 * dt * 320.0).min(add);
            }
            v = v.round();
            out.push(v);
        }
        out
    }

    #[test]
    fn speed_profile_from_rest_matches_env_spec() {
        // ENV_SPEC §9: the speed (units per engine second) after each frame.
        let expected = [
            51.0, 93.0, 135.0, 173.0, 208.0, 239.0, 267.0, 293.0, 316.0, 320.0,
        ];
        let reference = reference_speeds(10);
        let g = Grid::from_rows(&[
            "*".repeat(40).as_str(),
            &format!("*{}*", " ".repeat(38)),
            "*".repeat(40).as_str(),
        ]);
        let mut p = landed(150.0, 150.0);
        for (i, &e) in expected.iter().enumerate() {
            p.frame(&g, FORWARD);
            assert_eq!(p.speed(), e, "frame {}", i + 1);
            assert_eq!(reference[i], e as f64);
        }
        for _ in 0..20 {
            p.frame(&g, FORWARD);
            assert_eq!(p.velocity, [320.0, 0.0, 0.0]);
        }
        // Top speed 320 units/s = 5.12 units per frame.
        let x = p.x;
        p.frame(&g, FORWARD);
        assert!((p.x - x - 5.12).abs() < 1e-3);
        // Releasing the keys from 320: stops in 22 frames after ≈ 40 units.
        let x = p.x;
        let mut frames = 0;
        while p.speed() > 0.0 {
            p.frame(&g, IDLE);
            frames += 1;
        }
        assert_eq!(frames, 22);
        assert!((p.x - x - 40.0).abs() < 3.0, "slid {}", p.x - x);
    }

    #[test]
    fn strafe_and_backward_run_at_the_same_speed_in_their_directions() {
        let g = grid();
        for (cmd, dir) in [
            (
                MoveCommand {
                    forward: -127.0,
                    ..IDLE
                },
                [-1.0, 0.0],
            ),
            (
                MoveCommand {
                    right: 127.0,
                    ..IDLE
                },
                [0.0, -1.0],
            ),
            (
                MoveCommand {
                    right: -127.0,
                    ..IDLE
                },
                [0.0, 1.0],
            ),
        ] {
            let mut p = landed(450.0, 350.0);
            for _ in 0..3 {
                p.frame(&g, cmd);
            }
            assert_eq!(p.velocity, [135.0 * dir[0], 135.0 * dir[1], 0.0], "{cmd:?}");
        }
    }

    #[test]
    fn turning_is_2_112_degrees_per_frame_and_wraps_into_minus_180_180() {
        assert!((TURN_DEGREES_PER_FRAME - 2.112).abs() < 1e-6);
        let g = grid();
        let mut p = landed(150.0, 150.0);
        let quantum = 360.0 / 65536.0;
        for n in 1..=400 {
            p.frame(
                &g,
                MoveCommand {
                    turn_degrees: TURN_DEGREES_PER_FRAME,
                    ..IDLE
                },
            );
            let exact = (n as f64 * 2.112).rem_euclid(360.0);
            let exact = if exact >= 180.0 { exact - 360.0 } else { exact };
            let yaw = p.yaw_deg() as f64;
            assert!((-180.0..180.0).contains(&yaw));
            let err = (yaw - exact).abs().min(360.0 - (yaw - exact).abs());
            assert!(err < 2.0 * quantum + 1e-3, "frame {n}: {yaw} vs {exact}");
        }
        let mut p = landed(150.0, 150.0);
        p.frame(
            &g,
            MoveCommand {
                turn_degrees: -TURN_DEGREES_PER_FRAME,
                ..IDLE
            },
        );
        assert!((p.yaw_deg() as f64 + 2.112).abs() < 2.0 * quantum);
    }

    #[test]
    fn facing_north_moves_north() {
        let g = grid();
        let mut p = landed(150.0, 150.0);
        // 90° left in frames of 2.112°, standing still.
        while p.yaw_deg() < 90.0 - 1.0 {
            p.frame(
                &g,
                MoveCommand {
                    turn_degrees: TURN_DEGREES_PER_FRAME,
                    ..IDLE
                },
            );
        }
        let yaw = p.yaw_deg();
        p.frame(&g, FORWARD);
        let expected = [51.2 * yaw.to_radians().cos(), 51.2 * yaw.to_radians().sin()];
        assert_eq!(p.velocity[0], expected[0].round());
        assert_eq!(p.velocity[1], expected[1].round());
        assert!(p.velocity[1] > 50.0);
    }

    #[test]
    fn falls_from_spawn_to_the_floor() {
        let g = grid();
        let mut p = Player::spawn(150.0, 150.0);
        assert_eq!(p.z, 39.0);
        let mut frames = 0;
        while !p.on_ground {
            p.frame(&g, IDLE);
            frames += 1;
            assert!(frames < 100);
        }
        assert_eq!(p.z, STAND_Z);
        assert_eq!(STAND_Z, 25.0);
        // 14 units at 800 units/s²: √(2·14/800) s ≈ 11.7 frames (ENV_SPEC §5: ≈ 12).
        assert!((11..=13).contains(&frames), "{frames}");
        // Air acceleration is 1, not 10: 5.12 units/s per frame.
        let mut p = Player::spawn(150.0, 150.0);
        p.frame(&g, FORWARD);
        assert_eq!(p.velocity[0], 5.0);
    }

    #[test]
    fn walls_stop_the_box_16_units_from_the_cell_face() {
        let g = grid();
        // Row 1 is a corridor y ∈ [500, 600); wall row 0 above it starts at y = 600.
        let mut p = landed(150.0, 550.0);
        for _ in 0..100 {
            p.frame(
                &g,
                MoveCommand {
                    right: -127.0,
                    ..IDLE
                },
            ); // strafe left = north at yaw 0
        }
        assert_eq!(p.y, 600.0 - CLEARANCE);
        assert_eq!(p.velocity[1], 0.0);
        // East end of the corridor: the `*` at column 6 starts at x = 600.
        for _ in 0..200 {
            p.frame(&g, FORWARD);
        }
        assert_eq!(p.x, 600.0 - CLEARANCE);
        assert!(!origin_blocked(&g, p.x, p.y));
        assert!(origin_blocked(&g, p.x + 0.01, p.y));
    }

    #[test]
    fn sliding_along_a_wall_keeps_the_parallel_speed() {
        let g = grid();
        let mut p = landed(150.0, 600.0 - CLEARANCE);
        // Face 45° north-east into the north wall of the corridor.
        p.set_yaw(45.0);
        for _ in 0..30 {
            p.frame(&g, FORWARD);
        }
        assert_eq!(p.y, 600.0 - CLEARANCE);
        assert_eq!(p.velocity[1], 0.0);
        assert!(p.velocity[0] > 200.0, "{:?}", p.velocity);
    }

    #[test]
    fn origin_blocked_matches_a_slow_point_in_rectangles_test() {
        let g = grid();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for _ in 0..20_000 {
            let (x, y) = (
                rng.gen_range(-50.0..750.0f32),
                rng.gen_range(-50.0..750.0f32),
            );
            let mut slow = false;
            for row in -1..=7i64 {
                for col in -1..=7i64 {
                    if g.is_open(row, col) {
                        continue;
                    }
                    let (xlo, ylo) = (col as f32 * 100.0 - 16.0, (6 - row) as f32 * 100.0 - 16.0);
                    slow |= x > xlo && x < xlo + 132.0 && y > ylo && y < ylo + 132.0;
                }
            }
            assert_eq!(origin_blocked(&g, x, y), slow, "({x}, {y})");
        }
    }
}
