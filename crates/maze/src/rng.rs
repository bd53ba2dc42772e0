//! The random primitives of labmaze 1.0.6 (ENV_SPEC §2.3), reproduced draw for draw.
//!
//! Bit-compatibility needs `std::mt19937_64` and the exact GNU libstdc++ 10
//! reductions (`uniform_int_distribution`, `generate_canonical`, `std::shuffle`);
//! no Rust crate promises those, so the engine (≈ 40 lines) is written here.

const NN: usize = 312;
const MM: usize = 156;
const MATRIX_A: u64 = 0xB502_6F5A_A966_19E9;
const UPPER_MASK: u64 = 0xFFFF_FFFF_8000_0000;
const LOWER_MASK: u64 = 0x7FFF_FFFF;

/// `SCALES[n] = ⌊(2^64 − 1)/n⌋` for the small ranges `U` sees most.
const SCALES: [u64; 512] = {
    let mut t = [0u64; 512];
    let mut n = 1;
    while n < 512 {
        t[n] = u64::MAX / n as u64;
        n += 1;
    }
    t
};

/// `⌊r / scale⌋` for `scale = ⌊(2^64 − 1)/n⌋` and `r < n·scale`. `r·n / 2^64` is
/// below the true quotient by less than `(n+1)/scale ≤ 1` when `n < 2^31`, so one
/// correction step makes it exact; larger `n` divide.
#[inline]
fn div_by_scale(r: u64, n: u64, scale: u64) -> u64 {
    if n >= 1 << 31 {
        return r / scale;
    }
    let q = ((u128::from(r) * u128::from(n)) >> 64) as u64;
    if (q + 1) * scale <= r {
        q + 1
    } else {
        q
    }
}

/// `std::mt19937_64` (Matsumoto & Nishimura, 64-bit Mersenne Twister), standard constants.
#[derive(Clone)]
pub struct Mt19937_64 {
    state: [u64; NN],
    index: usize,
}

impl Mt19937_64 {
    /// Seeds like `std::mt19937_64(seed)` (the C++ `seed(result_type)` recurrence).
    pub fn new(seed: u64) -> Self {
        let mut state = [0u64; NN];
        state[0] = seed;
        for i in 1..NN {
            let prev = state[i - 1];
            state[i] = 6_364_136_223_846_793_005u64
                .wrapping_mul(prev ^ (prev >> 62))
                .wrapping_add(i as u64);
        }
        Mt19937_64 { state, index: NN }
    }

    /// Regenerates all 312 words at once (the reference "twist").
    fn twist(&mut self) {
        let mt = &mut self.state;
        for i in 0..NN {
            let x = (mt[i] & UPPER_MASK) | (mt[(i + 1) % NN] & LOWER_MASK);
            let mag = if x & 1 == 1 { MATRIX_A } else { 0 };
            mt[i] = mt[(i + MM) % NN] ^ (x >> 1) ^ mag;
        }
        self.index = 0;
    }

    /// The next 64-bit output (`operator()`), tempered.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        if self.index >= NN {
            self.twist();
        }
        let mut x = self.state[self.index];
        self.index += 1;
        x ^= (x >> 29) & 0x5555_5555_5555_5555;
        x ^= (x << 17) & 0x71D6_7FFF_EDA6_0000;
        x ^= (x << 37) & 0xFFF7_EEE0_0000_0000;
        x ^= x >> 43;
        x
    }

    /// `U(a, b)`: libstdc++ ≤ 10 `uniform_int_distribution` on a 64-bit engine
    /// (ENV_SPEC §2.3): `n = b−a+1`, `scale = ⌊(2^64−1)/n⌋`, reject `r ≥ n·scale`,
    /// return `a + r/scale`. Consumes at least one draw, even when `a == b`.
    #[inline]
    pub fn uniform(&mut self, a: i64, b: i64) -> i64 {
        debug_assert!(a <= b);
        let n = (b - a) as u64 + 1;
        // The maze draws from small ranges millions of times; a table and a
        // multiply replace the two 64-bit divisions (≈ 40 cycles each) there.
        let scale = if (n as usize) < SCALES.len() {
            SCALES[n as usize]
        } else {
            u64::MAX / n
        };
        let limit = n * scale;
        loop {
            let r = self.next_u64();
            if r < limit {
                return a + div_by_scale(r, n, scale) as i64;
            }
        }
    }

    /// `G(a, b)` (ENV_SPEC §2.3): `a` without drawing if `a ≥ b`, else `U(a, b)`.
    #[inline]
    pub fn guarded(&mut self, a: i64, b: i64) -> i64 {
        if a >= b {
            a
        } else {
            self.uniform(a, b)
        }
    }

    /// `R()`: `uniform_real_distribution<double>(0, 1)` via libstdc++
    /// `generate_canonical<double, 53>`: one draw, `(double)r / 2^64`, kept below 1.
    #[inline]
    pub fn real(&mut self) -> f64 {
        let v = self.next_u64() as f64 / 18_446_744_073_709_551_616.0;
        if v >= 1.0 {
            1.0 - f64::EPSILON / 2.0
        } else {
            v
        }
    }

    /// libstdc++ `std::shuffle` (ENV_SPEC §2.3), "two swaps per draw" path, valid
    /// because `n² < 2^64` for every vector this crate shuffles.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        let n = v.len();
        if n <= 1 {
            return;
        }
        let mut i = 1;
        if n & 1 == 0 {
            let j = self.uniform(0, 1) as usize;
            v.swap(1, j);
            i = 2;
        }
        while i < n {
            let b0 = (i + 1) as u64;
            let b1 = (i + 2) as u64;
            let x = self.uniform(0, (b0 * b1 - 1) as i64) as u64;
            v.swap(i, (x / b1) as usize);
            v.swap(i + 1, (x % b1) as usize);
            i += 2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mt19937_64_reference_outputs() {
        // First outputs of mt19937_64 seeded 5489 (the C++ default), as printed by
        // the reference implementation mt19937-64.c / any libstdc++ program.
        let mut g = Mt19937_64::new(5489);
        assert_eq!(g.next_u64(), 14_514_284_786_278_117_030);
        assert_eq!(g.next_u64(), 4_620_546_740_167_642_908);
        assert_eq!(g.next_u64(), 13_109_570_281_517_897_720);
        // C++11 [rand.predef]: the 10000th invocation of a default-constructed
        // mt19937_64 produces 9981545732273789042.
        let mut g = Mt19937_64::new(5489);
        for _ in 0..9999 {
            g.next_u64();
        }
        assert_eq!(g.next_u64(), 9_981_545_732_273_789_042);
    }

    #[test]
    fn uniform_matches_literal_formula() {
        let mut g = Mt19937_64::new(42);
        let mut raw = Mt19937_64::new(42);
        for &(a, b) in &[
            (0i64, 0i64),
            (0, 1),
            (3, 3),
            (-2, 5),
            (0, 1_000_000),
            (7, 8),
        ] {
            let got = g.uniform(a, b);
            // Slow literal transcription of the libstdc++ rejection loop in u128.
            let n = (b - a + 1) as u128;
            let scale = (u64::MAX as u128) / n;
            let want = loop {
                let r = raw.next_u64() as u128;
                if r < n * scale {
                    break a + (r / scale) as i64;
                }
            };
            assert_eq!(got, want);
            assert!((a..=b).contains(&got));
        }
    }

    #[test]
    fn fast_quotient_equals_division() {
        let mut g = Mt19937_64::new(11);
        for n in (1u64..2000).chain([65_535, 1 << 20, (1 << 31) - 1, 1 << 31, 1 << 40]) {
            let scale = u64::MAX / n;
            assert!(n as usize >= SCALES.len() || SCALES[n as usize] == scale);
            let limit = n * scale;
            // Random draws plus the edges of every quotient band near 0 and the limit.
            let mut rs: Vec<u64> = (0..50).map(|_| g.next_u64() % limit).collect();
            for k in [1, 2.min(n), n.max(2) - 1, n] {
                rs.extend([k * scale - 1, (k * scale).min(limit - 1), limit - 1]);
            }
            for r in rs {
                assert_eq!(div_by_scale(r, n, scale), r / scale, "n {n} r {r}");
            }
        }
    }

    #[test]
    fn degenerate_uniform_consumes_a_draw_and_guarded_does_not() {
        let mut g = Mt19937_64::new(7);
        let mut h = Mt19937_64::new(7);
        assert_eq!(g.uniform(4, 4), 4);
        h.next_u64();
        assert_eq!(g.next_u64(), h.next_u64());
        assert_eq!(g.guarded(5, 5), 5);
        assert_eq!(g.guarded(6, 2), 6);
        assert_eq!(g.next_u64(), h.next_u64());
    }

    #[test]
    fn real_is_one_draw_over_two_to_the_64() {
        let mut g = Mt19937_64::new(9);
        let mut h = Mt19937_64::new(9);
        for _ in 0..100 {
            let r = g.real();
            assert!((0.0..1.0).contains(&r));
            assert_eq!(r, h.next_u64() as f64 * 2f64.powi(-64));
        }
    }

    /// Slow literal transcription of libstdc++'s `std::shuffle` (bits/stl_algo.h).
    fn shuffle_literal(g: &mut Mt19937_64, v: &mut [u32]) {
        let n = v.len();
        if n == 0 {
            return;
        }
        let mut i = 1;
        if n & 1 == 0 {
            let d = g.uniform(0, 1) as usize;
            v.swap(i, d);
            i += 1;
        }
        while i != n {
            let swap_range = i as u64 + 1;
            let x = g.uniform(0, (swap_range * (swap_range + 1) - 1) as i64) as u64;
            let (p0, p1) = (x / (swap_range + 1), x % (swap_range + 1));
            v.swap(i, p0 as usize);
            i += 1;
            v.swap(i, p1 as usize);
            i += 1;
        }
    }

    #[test]
    fn shuffle_matches_literal_and_is_a_permutation() {
        for n in 0..20u32 {
            let mut g = Mt19937_64::new(u64::from(n) * 31 + 1);
            let mut h = g.clone();
            let mut a: Vec<u32> = (0..n).collect();
            let mut b = a.clone();
            g.shuffle(&mut a);
            shuffle_literal(&mut h, &mut b);
            assert_eq!(a, b);
            assert_eq!(g.next_u64(), h.next_u64());
            let mut sorted = a.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..n).collect::<Vec<_>>());
        }
        // n ≤ 1 draws nothing.
        let mut g = Mt19937_64::new(3);
        let mut h = Mt19937_64::new(3);
        g.shuffle(&mut [1u8]);
        assert_eq!(g.next_u64(), h.next_u64());
    }
}
