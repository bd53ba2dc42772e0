//! What the frontier planner may know about the world, and nothing more: a simulated range
//! sensor (depth rays from the renderer's caster), its own pose (odometry), and the apples a
//! camera would see (in the field of view, in range, not behind a wall). No map is given.

use lab::geometry::Grid;
use lab::render::cast_ray;
use lab::Apple;

/// Half of the camera's 90° horizontal field of view (ENV_SPEC §10).
pub const HALF_FOV_DEG: f32 = 45.0;

/// `a` wrapped into [−180, 180) degrees.
pub fn wrap_deg(a: f32) -> f32 {
    (a + 180.0).rem_euclid(360.0) - 180.0
}

/// A fan of depth rays evenly spread over the field of view.
#[derive(Clone, Debug)]
pub struct RangeSensor {
    /// Per ray: angle to the view axis in degrees (+ = left), from +45° to −45°.
    offsets: Vec<f32>,
    /// Readings beyond this are reported as `max_range` (no hit).
    pub max_range: f32,
}

impl RangeSensor {
    /// `rays` ≥ 2 rays from +45° to −45° (both edges included), reading up to `max_range`.
    pub fn new(rays: usize, max_range: f32) -> RangeSensor {
        let n = rays.max(2);
        let offsets = (0..n)
            .map(|k| HALF_FOV_DEG - 2.0 * HALF_FOV_DEG * k as f32 / (n - 1) as f32)
            .collect();
        RangeSensor { offsets, max_range }
    }

    /// Number of rays.
    pub fn rays(&self) -> usize {
        self.offsets.len()
    }

    /// World angle of ray `k` for a sensor heading `yaw_deg`.
    pub fn angle(&self, k: usize, yaw_deg: f32) -> f32 {
        yaw_deg + self.offsets[k]
    }

    /// Reads every ray from (x, y) looking along `yaw_deg` into `out` (one distance per ray;
    /// `max_range` = nothing hit).
    pub fn scan(&self, grid: &Grid, x: f32, y: f32, yaw_deg: f32, out: &mut [f32]) {
        debug_assert_eq!(out.len(), self.offsets.len());
        for (k, d) in out.iter_mut().enumerate() {
            *d = cast_ray(grid, x, y, self.angle(k, yaw_deg), self.max_range);
        }
    }
}

/// Whether the point (px, py) would be in view from (x, y) looking along `yaw_deg`: inside
/// the field of view, within `max_range`, and with no wall in between (a ray to it, cast
/// with the renderer's caster, reaches it).
pub fn in_view(
    grid: &Grid,
    x: f32,
    y: f32,
    yaw_deg: f32,
    px: f32,
    py: f32,
    max_range: f32,
) -> bool {
    let (dx, dy) = (px - x, py - y);
    let dist = dx.hypot(dy);
    if dist > max_range {
        return false;
    }
    let bearing = dy.atan2(dx).to_degrees();
    if wrap_deg(bearing - yaw_deg).abs() > HALF_FOV_DEG {
        return false;
    }
    cast_ray(grid, x, y, bearing, dist) >= dist
}

/// Appends to `out` the (x, y) of every apple still present that is in view.
pub fn visible_apples(
    grid: &Grid,
    apples: &[Apple],
    x: f32,
    y: f32,
    yaw_deg: f32,
    max_range: f32,
    out: &mut Vec<(f32, f32)>,
) {
    for a in apples.iter().filter(|a| !a.found) {
        if in_view(grid, x, y, yaw_deg, a.x, a.y, max_range) {
            out.push((a.x, a.y));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_span_the_fov_and_read_walls() {
        let s = RangeSensor::new(64, 800.0);
        assert_eq!(s.rays(), 64);
        assert_eq!(s.angle(0, 10.0), 55.0);
        assert_eq!(s.angle(63, 10.0), -35.0);
        // A 1 × 9 corridor: from the centre of column 1 looking east, the east wall face is
        // 1 unit inside column 7: x = 799 − 150 = 649 away.
        let grid = Grid::from_rows(&["*********", "*.......*", "*********"]);
        let mut out = vec![0.0; 64];
        s.scan(&grid, 150.0, 150.0, 0.0, &mut out);
        let centre = cast_ray(&grid, 150.0, 150.0, 0.0, 800.0);
        assert!((centre - 649.0).abs() < 1e-3, "{centre}");
        // The edge rays hit the side walls at 49 / sin 45°.
        assert!((out[0] - 49.0 * 2f32.sqrt()).abs() < 1e-2, "{}", out[0]);
        let short = RangeSensor::new(3, 300.0);
        let mut out = vec![0.0; 3];
        short.scan(&grid, 150.0, 150.0, 0.0, &mut out);
        assert_eq!(out[1], 300.0, "beyond range reads max_range");
    }

    #[test]
    fn view_test_checks_fov_range_and_walls() {
        let grid = Grid::from_rows(&["*****", "*...*", "***.*", "*...*", "*****"]);
        // Eye at (1,1) = (150, 350).
        assert!(
            in_view(&grid, 150.0, 350.0, 0.0, 350.0, 350.0, 800.0),
            "straight ahead"
        );
        assert!(
            !in_view(&grid, 150.0, 350.0, 180.0, 350.0, 350.0, 800.0),
            "behind"
        );
        assert!(
            !in_view(&grid, 150.0, 350.0, 0.0, 350.0, 350.0, 150.0),
            "out of range"
        );
        // (3,1) = (150, 150) is straight south behind the wall row 2.
        assert!(
            !in_view(&grid, 150.0, 350.0, -90.0, 150.0, 150.0, 800.0),
            "occluded"
        );
        assert!(
            !in_view(&grid, 150.0, 350.0, 0.0, 150.0, 320.0, 800.0),
            "outside the fov (90° right)"
        );
        assert!(
            in_view(&grid, 150.0, 350.0, -60.0, 150.0, 320.0, 800.0),
            "30° off the axis"
        );
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-180.0), -180.0);
        let apples = [
            Apple {
                cell: (1, 3),
                x: 350.0,
                y: 350.0,
                found: false,
            },
            Apple {
                cell: (1, 2),
                x: 250.0,
                y: 350.0,
                found: true,
            },
            Apple {
                cell: (3, 1),
                x: 150.0,
                y: 150.0,
                found: false,
            },
        ];
        let mut out = Vec::new();
        visible_apples(&grid, &apples, 150.0, 350.0, 0.0, 800.0, &mut out);
        assert_eq!(
            out,
            vec![(350.0, 350.0)],
            "found apples and occluded ones are not seen"
        );
    }

    #[test]
    fn nearest_bearing_is_the_nearest_apples_angle_positive_to_the_left() {
        // Looking east from (150, 350): +y is north, to the left.
        let seen = [(450.0, 350.0), (250.0, 450.0)];
        let b = nearest_bearing(150.0, 350.0, 0.0, &seen).unwrap();
        assert!(
            (b - 45.0).abs() < 1e-4,
            "nearest (100 east, 100 north): {b}"
        );
        let b = nearest_bearing(150.0, 350.0, 170.0, &seen).unwrap();
        assert!((b + 125.0).abs() < 1e-4, "45 − 170: {b}");
        let b = nearest_bearing(150.0, 350.0, -170.0, &[(50.0, 350.0)]).unwrap();
        assert!((b + 10.0).abs() < 1e-4, "west from −170 wraps to −10: {b}");
        assert_eq!(nearest_bearing(0.0, 0.0, 0.0, &[]), None);
    }
}

/// What the camera shows of the apples, for probes that label steps by the ground truth.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AppleView {
    /// An apple in view within `AHEAD_RANGE` and `AHEAD_DEG` of the view axis.
    Ahead = 0,
    /// Apples in view (up to [`super::APPLE_RANGE`]), none of them ahead.
    Elsewhere = 1,
    /// No apple in view.
    None = 2,
}

/// "Ahead": within this distance, world units (three maze cells) …
pub const AHEAD_RANGE: f32 = 300.0;
/// … and this angle to the view axis, degrees.
pub const AHEAD_DEG: f32 = 15.0;

/// The label of `world`'s present view; `seen` is scratch space (left holding the apples in
/// view).
pub fn apple_view(world: &lab::World, seen: &mut Vec<(f32, f32)>) -> AppleView {
    let t = world.ground_truth();
    seen.clear();
    visible_apples(
        world.grid(),
        world.apples(),
        t.x,
        t.y,
        t.yaw_deg,
        super::APPLE_RANGE,
        seen,
    );
    let ahead = seen.iter().any(|&(ax, ay)| {
        let err = wrap_deg((ay - t.y).atan2(ax - t.x).to_degrees() - t.yaw_deg);
        (ax - t.x).hypot(ay - t.y) <= AHEAD_RANGE && err.abs() <= AHEAD_DEG
    });
    match (ahead, seen.is_empty()) {
        (true, _) => AppleView::Ahead,
        (false, false) => AppleView::Elsewhere,
        (false, true) => AppleView::None,
    }
}

/// Bearing of the nearest of `seen` (apples in view, as [`apple_view`] leaves them) from an
/// eye at (x, y) looking along `yaw_deg`, degrees in [−180, 180): positive to the left, the
/// way a left turn (+yaw) goes. `None` if `seen` is empty.
pub fn nearest_bearing(x: f32, y: f32, yaw_deg: f32, seen: &[(f32, f32)]) -> Option<f32> {
    let dist = |&(ax, ay): &(f32, f32)| (ax - x).hypot(ay - y);
    let &(ax, ay) = seen.iter().min_by(|a, b| dist(a).total_cmp(&dist(b)))?;
    Some(wrap_deg((ay - y).atan2(ax - x).to_degrees() - yaw_deg))
}
