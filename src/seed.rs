//! Seed streams: the only source of randomness. A run's master seed and a seed index give one
//! independent ChaCha8 stream per purpose, so the environment, the agent and the evaluation never
//! share a generator and changing how one draws cannot shift another's numbers.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a random stream is used for. Each purpose is its own ChaCha stream of the seed's key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Per-episode randomness of the environment (start phases, moving obstacles, generators).
    Env = 1,
    /// The agent: initial weights and exploration draws.
    Agent = 2,
    /// Evaluation episodes (tie-breaking, randomised evaluation layouts).
    Eval = 3,
    /// Bootstrap resampling of the statistics over seeds.
    Bootstrap = 4,
    /// Procedural layouts: one stream per layout seed.
    Layout = 5,
    /// Draws of hand-made behaviours (Wander) in greedy evaluations.
    Behaviour = 6,
    /// The evaluation episodes of `reproduce baselines` on a scenario's own layout.
    Baseline = 7,
    /// Held-out crossing encounters: one stream per draw seed.
    Crossing = 8,
}

/// SplitMix64 finaliser: a bijective mix, so distinct (master, index) pairs give distinct keys.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 64-bit key of seed `index` under `master`.
pub fn seed_key(master: u64, index: u64) -> u64 {
    splitmix64(splitmix64(master) ^ index)
}

/// The bootstrap stream of statistic `key` under `master`, for resampling draw `resampling`: 0
/// is the draw every result uses; another gives an independent draw of every statistic's
/// replicates (the tests rerun decisions on several).
pub fn bootstrap_stream(master: u64, key: u64, resampling: u64) -> ChaCha8Rng {
    let master = if resampling == 0 { master } else { splitmix64(master ^ splitmix64(resampling)) };
    stream(master, key, Purpose::Bootstrap)
}

/// The stream for (`master`, `index`, `purpose`).
pub fn stream(master: u64, index: u64, purpose: Purpose) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed_key(master, index));
    rng.set_stream(purpose as u64);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4).map(|_| 0).collect();
        let mut r1 = stream(7, 3, Purpose::Agent);
        let mut r2 = stream(7, 3, Purpose::Agent);
        let x1: Vec<u64> = a.iter().map(|_| r1.random()).collect();
        let x2: Vec<u64> = a.iter().map(|_| r2.random()).collect();
        assert_eq!(x1, x2);
        let mut r3 = stream(7, 3, Purpose::Env);
        let mut r4 = stream(7, 4, Purpose::Agent);
        let x3: Vec<u64> = a.iter().map(|_| r3.random()).collect();
        let x4: Vec<u64> = a.iter().map(|_| r4.random()).collect();
        assert_ne!(x1, x3);
        assert_ne!(x1, x4);
    }
}
