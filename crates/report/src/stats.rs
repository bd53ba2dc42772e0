//! The arithmetic behind the figures, kept apart from drawing so each number a figure shows
//! can be tested against a hand computation.

use std::str::FromStr;

/// What the shaded band around a mean curve shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Band {
    /// From the lowest to the highest seed.
    MinMax,
    /// Mean ± one sample standard deviation (n − 1 in the denominator; zero for one seed).
    Std,
}

impl Band {
    /// Words for a legend or table: `"min–max"` or `"±1 std"`.
    pub fn describe(self) -> &'static str {
        match self {
            Band::MinMax => "min–max",
            Band::Std => "±1 std",
        }
    }
}

impl FromStr for Band {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "minmax" | "min-max" => Ok(Band::MinMax),
            "std" => Ok(Band::Std),
            _ => Err(format!("unknown band `{s}`; use `minmax` or `std`")),
        }
    }
}

/// One point of a mean curve over seeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandPoint {
    /// Mean over seeds.
    pub mean: f64,
    /// Lower edge of the band.
    pub lo: f64,
    /// Upper edge of the band.
    pub hi: f64,
}

/// `points` evenly spaced frame counts `end/points, 2·end/points, …, end`.
pub fn grid(end: f64, points: usize) -> Vec<f64> {
    (1..=points)
        .map(|k| end * k as f64 / points as f64)
        .collect()
}

/// Sliding-window smoothing of a learning curve: at every grid point `g`, the mean return of
/// the episodes that finished at frames in `(g − window, g]`; `None` where no episode did.
///
/// `episodes` are `(frames, return)` pairs sorted by frames; `grid` is increasing.
pub fn smooth(episodes: &[(f64, f64)], grid: &[f64], window: f64) -> Vec<Option<f64>> {
    debug_assert!(episodes.windows(2).all(|w| w[0].0 <= w[1].0));
    let (mut start, mut end, mut sum) = (0, 0, 0.0);
    grid.iter()
        .map(|&g| {
            // Two pointers: episodes[start..end] are those with g − window < frames ≤ g.
            while end < episodes.len() && episodes[end].0 <= g {
                sum += episodes[end].1;
                end += 1;
            }
            while start < end && episodes[start].0 <= g - window {
                sum -= episodes[start].1;
                start += 1;
            }
            let n = end - start;
            (n > 0).then(|| sum / n as f64)
        })
        .collect()
}

/// Mean and band over seeds at every grid point where every seed has a value.
///
/// `seeds[s][k]` is seed `s`'s smoothed return at grid point `k`; all have the same length.
pub fn band(seeds: &[Vec<Option<f64>>], band: Band) -> Vec<Option<BandPoint>> {
    let len = seeds.first().map_or(0, Vec::len);
    (0..len)
        .map(|k| {
            let values: Option<Vec<f64>> = seeds.iter().map(|s| s[k]).collect();
            let values = values.filter(|v| !v.is_empty())?;
            let n = values.len() as f64;
            let mean = values.iter().sum::<f64>() / n;
            let (lo, hi) = match band {
                Band::MinMax => (
                    values.iter().copied().fold(f64::INFINITY, f64::min),
                    values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                ),
                Band::Std => {
                    let var = if values.len() > 1 {
                        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
                    } else {
                        0.0
                    };
                    (mean - var.sqrt(), mean + var.sqrt())
                }
            };
            Some(BandPoint { mean, lo, hi })
        })
        .collect()
}

/// Frames at which a curve first reaches `threshold`, linearly interpolated between the last
/// grid point below it and the first at or above it; `None` if it never does.
pub fn frames_to_threshold(grid: &[f64], values: &[Option<f64>], threshold: f64) -> Option<f64> {
    let k = values
        .iter()
        .position(|v| v.is_some_and(|v| v >= threshold))?;
    let y1 = values[k]?;
    match k.checked_sub(1).and_then(|j| values[j]) {
        Some(y0) => {
            let (x0, x1) = (grid[k - 1], grid[k]);
            Some(x0 + (threshold - y0) / (y1 - y0) * (x1 - x0))
        }
        None => Some(grid[k]),
    }
}

/// Fraction of samples `other` saves against `reference` (0.4 = "40 % fewer samples").
pub fn saving(reference: f64, other: f64) -> f64 {
    1.0 - other / reference
}

/// The five numbers and outliers of a Tukey box plot.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxStats {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// Lowest value at or above q1 − 1.5·IQR.
    pub whisker_lo: f64,
    /// Highest value at or below q3 + 1.5·IQR.
    pub whisker_hi: f64,
    /// Values outside the whiskers.
    pub outliers: Vec<f64>,
}

/// Quantile `p` of sorted values by linear interpolation between closest ranks
/// (Hyndman–Fan type 7, numpy's default): h = (n − 1)·p. NaN for no values.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let (i, frac) = (h.floor() as usize, h - h.floor());
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

/// Box-plot numbers of `values`; `None` when empty.
pub fn box_stats(values: &[f64]) -> Option<BoxStats> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (q1, median, q3) = (
        quantile(&sorted, 0.25),
        quantile(&sorted, 0.5),
        quantile(&sorted, 0.75),
    );
    let (fence_lo, fence_hi) = (q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1));
    let inside = || {
        sorted
            .iter()
            .copied()
            .filter(|v| (fence_lo..=fence_hi).contains(v))
    };
    Some(BoxStats {
        n: sorted.len(),
        mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
        q1,
        median,
        q3,
        whisker_lo: inside().fold(f64::INFINITY, f64::min),
        whisker_hi: inside().fold(f64::NEG_INFINITY, f64::max),
        outliers: sorted
            .iter()
            .copied()
            .filter(|v| !(fence_lo..=fence_hi).contains(v))
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The definition, literally: filter every episode for every grid point.
    fn smooth_slow(episodes: &[(f64, f64)], grid: &[f64], window: f64) -> Vec<Option<f64>> {
        grid.iter()
            .map(|&g| {
                let inside: Vec<f64> = episodes
                    .iter()
                    .filter(|e| e.0 > g - window && e.0 <= g)
                    .map(|e| e.1)
                    .collect();
                (!inside.is_empty()).then(|| inside.iter().sum::<f64>() / inside.len() as f64)
            })
            .collect()
    }

    #[test]
    fn smooth_matches_the_literal_definition() {
        // Deterministic irregular episode times (LCG), several windows and grids.
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f64 / (1u64 << 31) as f64
        };
        let mut frames = 0.0;
        let episodes: Vec<(f64, f64)> = (0..500)
            .map(|_| {
                frames += (next() * 3000.0).floor();
                (frames, next() * 10.0)
            })
            .collect();
        for (points, window) in [(10, 50_000.0), (137, 7_000.0), (400, 1_000.0), (50, 1e9)] {
            let g = grid(frames + 10_000.0, points);
            let (fast, slow) = (
                smooth(&episodes, &g, window),
                smooth_slow(&episodes, &g, window),
            );
            assert_eq!(fast.len(), slow.len());
            for (f, s) in fast.iter().zip(&slow) {
                assert_eq!(f.is_some(), s.is_some());
                assert!(
                    (f.unwrap_or(0.0) - s.unwrap_or(0.0)).abs() < 1e-9,
                    "{f:?} vs {s:?}"
                );
            }
        }
    }

    #[test]
    fn smooth_by_hand() {
        let episodes = [(100.0, 1.0), (200.0, 3.0), (250.0, 5.0), (900.0, 7.0)];
        let g = [100.0, 300.0, 500.0, 900.0];
        // Window (g − 200, g]: {1}, {3, 5} (100 is not > 100), {}, {7}.
        assert_eq!(
            smooth(&episodes, &g, 200.0),
            vec![Some(1.0), Some(4.0), None, Some(7.0)]
        );
    }

    #[test]
    fn band_by_hand() {
        let seeds = vec![
            vec![Some(1.0), Some(2.0), None],
            vec![Some(3.0), Some(6.0), Some(1.0)],
        ];
        let minmax = band(&seeds, Band::MinMax);
        assert_eq!(
            minmax[0],
            Some(BandPoint {
                mean: 2.0,
                lo: 1.0,
                hi: 3.0
            })
        );
        assert_eq!(
            minmax[1],
            Some(BandPoint {
                mean: 4.0,
                lo: 2.0,
                hi: 6.0
            })
        );
        assert_eq!(
            minmax[2], None,
            "a point where a seed has no value is left out"
        );
        // Sample std of {2, 6}: sqrt(((2−4)² + (6−4)²) / 1) = sqrt(8).
        let std = band(&seeds, Band::Std)[1].unwrap();
        assert!(
            (std.hi - 4.0 - 8f64.sqrt()).abs() < 1e-12
                && (std.lo - 4.0 + 8f64.sqrt()).abs() < 1e-12
        );
        let single = band(&[vec![Some(5.0)]], Band::Std)[0].unwrap();
        assert_eq!((single.lo, single.hi), (5.0, 5.0));
    }

    #[test]
    fn frames_to_threshold_interpolates_and_reports_never() {
        let g = [10.0, 20.0, 30.0, 40.0];
        // Crosses 8 between 20 (y = 6) and 30 (y = 10): 20 + (8 − 6)/(10 − 6)·10 = 25.
        let v = [Some(2.0), Some(6.0), Some(10.0), Some(12.0)];
        assert_eq!(frames_to_threshold(&g, &v, 8.0), Some(25.0));
        assert_eq!(
            frames_to_threshold(&g, &v, 6.0),
            Some(20.0),
            "exactly reached at a grid point"
        );
        assert_eq!(frames_to_threshold(&g, &v, 12.5), None, "never reached");
        assert_eq!(
            frames_to_threshold(&g, &[None, Some(9.0), None, None], 8.0),
            Some(20.0)
        );
        assert_eq!(frames_to_threshold(&g, &v, 1.0), Some(10.0));
        assert!((saving(10.0e6, 6.0e6) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn box_stats_by_hand() {
        // Sorted: 1 2 3 4 5 6 7 8 100; n = 9.
        // q1: h = 8·0.25 = 2 → 3; median: h = 4 → 5; q3: h = 6 → 7; IQR 4, fences −3 and 13.
        let b = box_stats(&[7.0, 1.0, 100.0, 3.0, 2.0, 5.0, 4.0, 8.0, 6.0]).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (3.0, 5.0, 7.0));
        assert_eq!((b.whisker_lo, b.whisker_hi), (1.0, 8.0));
        assert_eq!(b.outliers, vec![100.0]);
        assert_eq!(b.mean, 136.0 / 9.0);
        // Sorted 1 2 4 10, n = 4: q1 h = 0.75 → 1 + 0.75·1 = 1.75; median h = 1.5 → 3;
        // q3 h = 2.25 → 4 + 0.25·6 = 5.5.
        let b = box_stats(&[10.0, 2.0, 4.0, 1.0]).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (1.75, 3.0, 5.5));
        assert_eq!(box_stats(&[3.0]).unwrap().median, 3.0);
        assert!(quantile(&[], 0.5).is_nan());
        // numpy.quantile([1, 2, 4, 10], 0.9) = 4 + 0.7·6 = 8.2.
        assert!((quantile(&[1.0, 2.0, 4.0, 10.0], 0.9) - 8.2).abs() < 1e-12);
        assert!(box_stats(&[]).is_none());
    }
}
