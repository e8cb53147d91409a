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
fn bootstrap_stream(master: u64, key: u64, resampling: u64) -> ChaCha8Rng {
    let master = if resampling == 0 { master } else { splitmix64(master ^ splitmix64(resampling)) };
    stream(master, key, Purpose::Bootstrap)
}

/// The registry of bootstrap streams: every statistic a summary resamples, typed by purpose,
/// condition and point. Each has its own stream, so that adding a statistic never shifts
/// another's interval, and no two statistics of one summary share one ([`Streams`] refuses a
/// statistic drawn twice; a test checks that no two keys coincide within the bounds below).
///
/// A summary is one scope: an experiment's (its variants are summaries of their own, whose
/// same statistics resample the same way: paired), an ablation's or the baselines'. The keys
/// are laid out as the committed results were computed with, so every result keeps its bytes:
/// claims take small keys, held-out metrics 100 + m, an ablation's condition c the block
/// 100·c + …, a baselines row (scenario s, controller c) 16·(1000 + 100·s + c) + m, and every
/// curve a block of 2^32 keys (the curve's number << 32, plus the point's index).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stat {
    /// A scalar claim of an experiment's summary.
    Claim(ClaimStat),
    /// Point `point` of one of an experiment's curves.
    Curve(CurveStat, u32),
    /// Held-out metric `metric` (its index in the metric list) of an experiment's summary.
    Heldout(u32),
    /// A statistic of condition `condition` (< [`MAX_CONDITIONS`]) of an ablation.
    Condition {
        /// The condition's index.
        condition: u32,
        /// Which of its statistics.
        stat: ConditionStat,
    },
    /// Point `point` of a curve of condition `condition` of an ablation.
    ConditionCurve {
        /// The condition's index (< [`MAX_CONDITIONS`]).
        condition: u32,
        /// Which curve.
        curve: ConditionCurveStat,
        /// The point's index.
        point: u32,
    },
    /// A metric of one row of the baselines' table.
    Baseline {
        /// The scenario's index.
        scenario: u32,
        /// The controller's index (< [`MAX_CONTROLLERS`]).
        controller: u32,
        /// The metric's index in the metric list (< 8), or [`MUST_REACT`].
        metric: u32,
    },
}

/// The most conditions an ablation may have: their curves' key blocks stay apart.
pub const MAX_CONDITIONS: usize = 30;
/// The most controllers a baselines file may list: their rows' key blocks stay apart.
pub const MAX_CONTROLLERS: usize = 100;
/// The metric index of a baselines row's success on the draws that demand a reaction.
pub const MUST_REACT: u32 = 8;
/// The most counterfactual views (their drops take keys 16 + k, below the held-out block).
pub const MAX_COUNTERFACTUALS: u32 = 84;
/// The most held-out metrics (keys 100 + m; in an ablation 100·c + 10 + m).
pub const MAX_HELDOUT_METRICS: u32 = 8;

/// An experiment's scalar claims.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ClaimStat {
    /// Median epochs to the first greedy success.
    FirstSuccess,
    /// Collisions in the first training episodes.
    EarlyCollisions,
    /// Late greedy success.
    LateSuccess,
    /// The trend of collisions with the mover over tenths of training.
    MovingTrend,
    /// The closest approach to the mover.
    ClosestApproach,
    /// Meets, avoids, arrives.
    MeetsAvoidsArrives,
    /// Epochs until the mean greedy success reaches the target level.
    EpochsToLevel,
    /// Success on the crossing draws that demand a reaction.
    AvoidsThenArrives,
    /// The drop in `AvoidsThenArrives` under counterfactual view `k` (< [`MAX_COUNTERFACTUALS`]).
    CounterfactualDrop(u32),
}

/// An experiment's curves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CurveStat {
    /// Greedy success per evaluation.
    GreedySuccess,
    /// Greedy collision per evaluation.
    GreedyCollision,
    /// Training collisions per epoch (the learning curve's lower panel).
    TrainCollisions,
    /// Training goals per epoch.
    TrainGoals,
    /// Training collisions with the mover per epoch.
    TrainMoving,
    /// Collisions with the mover per tenth of training.
    MovingByTenth,
}

/// An ablation condition's statistics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ConditionStat {
    /// The IQM of the per-seed score.
    Iqm,
    /// The probability of improvement over the reference.
    Improvement,
    /// Final greedy success.
    FinalSuccess,
    /// Median epochs to the first greedy success.
    FirstSuccess,
    /// Held-out metric `m` (< [`MAX_HELDOUT_METRICS`]).
    Heldout(u32),
}

/// An ablation condition's curves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ConditionCurveStat {
    /// Greedy success per evaluation.
    GreedySuccess,
    /// Training collisions per epoch.
    TrainCollisions,
}

impl Stat {
    /// The statistic's stream key under its summary's master seed.
    pub fn key(self) -> u64 {
        let curve = |n: u64, point: u32| (n << 32) + u64::from(point);
        match self {
            Stat::Claim(c) => match c {
                ClaimStat::FirstSuccess => 1,
                ClaimStat::EarlyCollisions => 2,
                ClaimStat::LateSuccess => 4,
                ClaimStat::MovingTrend => 10,
                ClaimStat::ClosestApproach => 12,
                ClaimStat::MeetsAvoidsArrives => 13,
                ClaimStat::EpochsToLevel => 14,
                ClaimStat::AvoidsThenArrives => 15,
                ClaimStat::CounterfactualDrop(k) => 16 + u64::from(k),
            },
            Stat::Curve(c, point) => curve(
                match c {
                    CurveStat::GreedySuccess => 1,
                    CurveStat::GreedyCollision => 2,
                    CurveStat::TrainCollisions => 3,
                    CurveStat::TrainGoals => 4,
                    CurveStat::TrainMoving => 5,
                    CurveStat::MovingByTenth => 6,
                },
                point,
            ),
            Stat::Heldout(m) => 100 + u64::from(m),
            Stat::Condition { condition, stat } => {
                100 * u64::from(condition)
                    + match stat {
                        ConditionStat::Iqm => 0,
                        ConditionStat::Improvement => 1,
                        ConditionStat::FinalSuccess => 2,
                        ConditionStat::FirstSuccess => 3,
                        ConditionStat::Heldout(m) => 10 + u64::from(m),
                    }
            }
            Stat::ConditionCurve { condition, curve: c, point } => curve(
                match c {
                    ConditionCurveStat::GreedySuccess => 10,
                    ConditionCurveStat::TrainCollisions => 40,
                } + u64::from(condition),
                point,
            ),
            Stat::Baseline { scenario, controller, metric } => {
                (1000 + 100 * u64::from(scenario) + u64::from(controller)) * 16 + u64::from(metric)
            }
        }
    }
}

/// The bootstrap streams of one summary: its master seed and resampling draw, and the
/// statistics drawn so far.
#[derive(Debug)]
pub struct Streams {
    master: u64,
    resampling: u64,
    drawn: std::sync::Mutex<std::collections::BTreeSet<u64>>,
}

impl Streams {
    /// The streams of a summary under `master`, resampling draw `resampling` (0 for every
    /// result).
    pub fn new(master: u64, resampling: u64) -> Streams {
        Streams { master, resampling, drawn: Default::default() }
    }

    /// The stream of statistic `stat`.
    ///
    /// # Panics
    /// If `stat`'s key was drawn before in this summary: two statistics would share a stream.
    pub fn rng(&self, stat: Stat) -> ChaCha8Rng {
        let fresh = self.drawn.lock().expect("not poisoned").insert(stat.key());
        assert!(fresh, "bootstrap stream of {stat:?} (key {}) drawn twice in one summary", stat.key());
        bootstrap_stream(self.master, stat.key(), self.resampling)
    }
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

    /// Every statistic of each scope, within the bounds the plans validate: no two share a key.
    #[test]
    fn no_two_statistics_share_a_stream() {
        let mut experiment: Vec<Stat> = [
            ClaimStat::FirstSuccess,
            ClaimStat::EarlyCollisions,
            ClaimStat::LateSuccess,
            ClaimStat::MovingTrend,
            ClaimStat::ClosestApproach,
            ClaimStat::MeetsAvoidsArrives,
            ClaimStat::EpochsToLevel,
            ClaimStat::AvoidsThenArrives,
        ]
        .into_iter()
        .chain((0..MAX_COUNTERFACTUALS).map(ClaimStat::CounterfactualDrop))
        .map(Stat::Claim)
        .chain((0..MAX_HELDOUT_METRICS).map(Stat::Heldout))
        .collect();
        let curves = [
            CurveStat::GreedySuccess,
            CurveStat::GreedyCollision,
            CurveStat::TrainCollisions,
            CurveStat::TrainGoals,
            CurveStat::TrainMoving,
            CurveStat::MovingByTenth,
        ];
        // Curve points: the first and last of a block (2^32 points) stand for all between.
        for c in curves {
            experiment.extend([Stat::Curve(c, 0), Stat::Curve(c, 1), Stat::Curve(c, u32::MAX)]);
        }
        let mut ablation = Vec::new();
        for condition in 0..MAX_CONDITIONS as u32 {
            for stat in [
                ConditionStat::Iqm,
                ConditionStat::Improvement,
                ConditionStat::FinalSuccess,
                ConditionStat::FirstSuccess,
            ]
            .into_iter()
            .chain((0..MAX_HELDOUT_METRICS).map(ConditionStat::Heldout))
            {
                ablation.push(Stat::Condition { condition, stat });
            }
            for curve in [ConditionCurveStat::GreedySuccess, ConditionCurveStat::TrainCollisions] {
                for point in [0, 1, u32::MAX] {
                    ablation.push(Stat::ConditionCurve { condition, curve, point });
                }
            }
        }
        let mut baselines = Vec::new();
        for scenario in 0..20 {
            for controller in 0..MAX_CONTROLLERS as u32 {
                for metric in (0..MAX_HELDOUT_METRICS).chain([MUST_REACT]) {
                    baselines.push(Stat::Baseline { scenario, controller, metric });
                }
            }
        }
        for (name, scope) in [("experiment", &experiment), ("ablation", &ablation), ("baselines", &baselines)]
        {
            let mut keys: Vec<u64> = scope.iter().map(|s| s.key()).collect();
            keys.sort_unstable();
            let before = keys.len();
            keys.dedup();
            assert_eq!(keys.len(), before, "two statistics of the {name} scope share a stream");
        }
        // Curve blocks do not overlap the scalar keys of their scope either (checked above); and
        // the layout is the one the committed results were computed with.
        assert_eq!(Stat::Curve(CurveStat::TrainCollisions, 7).key(), (3 << 32) + 7);
        assert_eq!(
            Stat::ConditionCurve { condition: 2, curve: ConditionCurveStat::TrainCollisions, point: 5 }.key(),
            (42 << 32) + 5
        );
        assert_eq!(
            Stat::Baseline { scenario: 1, controller: 2, metric: MUST_REACT }.key(),
            (1000 + 100 + 2) * 16 + 8
        );
    }

    #[test]
    #[should_panic(expected = "drawn twice")]
    fn a_statistic_drawn_twice_is_refused() {
        let s = Streams::new(1, 0);
        let _ = s.rng(Stat::Claim(ClaimStat::LateSuccess));
        let _ = s.rng(Stat::Claim(ClaimStat::LateSuccess));
    }
}
