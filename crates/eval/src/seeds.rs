//! Deterministic seeds of the evaluation protocol: episode e of run r under seed S always
//! gets the same world seed, whichever agent plays it, so agents face the same mazes.

/// SplitMix64's finaliser (Steele et al. 2014): a bijective 64-bit mixer.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// World seed of episode `episode` of run `run` under evaluation seed `seed`.
pub fn world_seed(seed: u64, run: u32, episode: u32) -> u64 {
    mix(mix(mix(seed) ^ u64::from(run)) ^ u64::from(episode))
}

/// Seed of the agent's own randomness (action sampling) in that episode: a separate stream,
/// so that sampling never shifts the mazes.
pub fn agent_seed(seed: u64, run: u32, episode: u32) -> u64 {
    mix(world_seed(seed, run, episode) ^ 0xA6E7_5EED_0000_0001)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_deterministic_and_distinct() {
        assert_eq!(world_seed(7, 2, 3), world_seed(7, 2, 3));
        let mut all = std::collections::HashSet::new();
        for seed in 0..3 {
            for run in 0..10 {
                for episode in 0..10 {
                    assert!(all.insert(world_seed(seed, run, episode)));
                    assert!(all.insert(agent_seed(seed, run, episode)));
                }
            }
        }
    }
}
