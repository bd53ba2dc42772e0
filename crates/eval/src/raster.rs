//! Which grid cells a straight segment crosses. Coverage ("seen" cells) and the frontier
//! planner's occupancy grid both turn range-sensor rays into cells with this one walk.

/// Visits, in order along the segment, every cell of side `cell` that the segment from
/// (x, y) along the unit direction (dx, dy) of length `len` passes through. Cells are
/// y-up integer pairs (i, j) = (⌊x / cell⌋, ⌊y / cell⌋). Amanatides & Woo's DDA (1987):
/// step to whichever cell boundary, x or y, the segment meets first.
pub fn walk_cells(
    x: f32,
    y: f32,
    dx: f32,
    dy: f32,
    len: f32,
    cell: f32,
    mut visit: impl FnMut(i64, i64),
) {
    let (mut i, mut j) = ((x / cell).floor() as i64, (y / cell).floor() as i64);
    // Per axis: step sign, t of the next boundary, t per cell.
    let axis = |o: f32, d: f32, c: i64| -> (i64, f32, f32) {
        if d > 0.0 {
            (1, ((c + 1) as f32 * cell - o) / d, cell / d)
        } else if d < 0.0 {
            (-1, (c as f32 * cell - o) / d, -cell / d)
        } else {
            (0, f32::INFINITY, f32::INFINITY)
        }
    };
    let (si, mut ti, di) = axis(x, dx, i);
    let (sj, mut tj, dj) = axis(y, dy, j);
    visit(i, j);
    loop {
        if ti <= tj {
            if ti > len {
                return;
            }
            i += si;
            ti += di;
        } else {
            if tj > len {
                return;
            }
            j += sj;
            tj += dj;
        }
        visit(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The definition, literally: the cells of many closely spaced points on the segment.
    fn cells_slow(x: f32, y: f32, dx: f32, dy: f32, len: f32, cell: f32) -> Vec<(i64, i64)> {
        let mut out: Vec<(i64, i64)> = Vec::new();
        let n = (len * 200.0) as usize;
        for k in 0..=n {
            let t = len * k as f32 / n as f32;
            let c = (
                ((x + t * dx) / cell).floor() as i64,
                ((y + t * dy) / cell).floor() as i64,
            );
            if out.last() != Some(&c) {
                out.push(c);
            }
        }
        out
    }

    #[test]
    fn walk_matches_dense_sampling() {
        let mut state = 99u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..300 {
            let (x, y) = (10.0 + 480.0 * next(), 10.0 + 480.0 * next());
            let a = std::f32::consts::TAU * next();
            let len = 300.0 * next();
            let cell = if next() < 0.5 { 25.0 } else { 100.0 };
            let mut fast = Vec::new();
            walk_cells(x, y, a.cos(), a.sin(), len, cell, |i, j| fast.push((i, j)));
            let slow = cells_slow(x, y, a.cos(), a.sin(), len, cell);
            // Dense sampling can only miss a cell the segment clips at a corner.
            assert!(slow.iter().all(|c| fast.contains(c)), "{slow:?} ⊄ {fast:?}");
            assert!(fast.len() <= slow.len() + 2, "{fast:?} vs {slow:?}");
            for w in fast.windows(2) {
                assert_eq!(
                    (w[0].0 - w[1].0).abs() + (w[0].1 - w[1].1).abs(),
                    1,
                    "4-connected"
                );
            }
        }
    }

    #[test]
    fn axis_aligned_by_hand() {
        let mut cells = Vec::new();
        walk_cells(50.0, 50.0, 1.0, 0.0, 240.0, 100.0, |i, j| {
            cells.push((i, j))
        });
        assert_eq!(cells, vec![(0, 0), (1, 0), (2, 0)]);
        cells.clear();
        walk_cells(50.0, 250.0, 0.0, -1.0, 160.0, 100.0, |i, j| {
            cells.push((i, j))
        });
        assert_eq!(cells, vec![(0, 2), (0, 1), (0, 0)]);
    }
}
