//! Action selection: Boltzmann exploration (eq. 1, computed with log-sum-exp), ε-greedy as a
//! reference, greedy exploitation (eq. 2), and the temperature / ε schedules over epochs.

use rand::Rng;

use crate::lane::{F64x8, Lane};

/// A value that changes with the training epoch (a temperature T or an ε).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Schedule {
    /// The same value at every epoch.
    Constant(f64),
    /// `start` at epoch 0, straight down to `end` at epoch `epochs`, then `end`.
    Linear {
        /// The value at epoch 0.
        start: f64,
        /// The value from epoch `epochs` on.
        end: f64,
        /// Epochs from `start` to `end`.
        epochs: u32,
    },
    /// `start · (end/start)^(e/epochs)`: geometric from `start` to `end` over `epochs`, then `end`.
    Exponential {
        /// The value at epoch 0.
        start: f64,
        /// The value from epoch `epochs` on.
        end: f64,
        /// Epochs from `start` to `end`.
        epochs: u32,
    },
}

impl Schedule {
    /// The value at training epoch `epoch` (0-based).
    ///
    /// ```
    /// use qavoid::agent::explore::Schedule;
    /// let t = Schedule::Linear { start: 1.0, end: 0.5, epochs: 10 };
    /// assert_eq!((t.at(0), t.at(5), t.at(10), t.at(99)), (1.0, 0.75, 0.5, 0.5));
    /// ```
    pub fn at(&self, epoch: u32) -> f64 {
        match *self {
            Schedule::Constant(v) => v,
            Schedule::Linear { start, end, epochs } => {
                let f = progress(epoch, epochs);
                start + (end - start) * f
            }
            Schedule::Exponential { start, end, epochs } => {
                let f = progress(epoch, epochs);
                start * crate::num::pow(end / start, f)
            }
        }
    }
}

fn progress(epoch: u32, epochs: u32) -> f64 {
    if epochs == 0 {
        1.0
    } else {
        (f64::from(epoch) / f64::from(epochs)).min(1.0)
    }
}

/// How a training episode picks actions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exploration {
    /// eq. 1 with temperature T from the schedule.
    Boltzmann(Schedule),
    /// Uniform random action with probability ε, else greedy.
    EpsilonGreedy(Schedule),
}

impl Exploration {
    /// The rule at training epoch `epoch` (0-based): the schedule evaluated once, for every step
    /// of an episode of that epoch.
    pub fn at(&self, epoch: u32) -> Rule {
        match *self {
            Exploration::Boltzmann(t) => Rule::Boltzmann { temperature: t.at(epoch) },
            Exploration::EpsilonGreedy(e) => Rule::EpsilonGreedy { epsilon: e.at(epoch) },
        }
    }
}

/// An exploration rule at one epoch: its schedule's value fixed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// eq. 1 at temperature T.
    Boltzmann {
        /// T.
        temperature: f64,
    },
    /// A uniform random action with probability ε, else greedy.
    EpsilonGreedy {
        /// ε.
        epsilon: f64,
    },
}

impl Rule {
    /// Writes the action probabilities for `q` into `probs`.
    pub fn probabilities(&self, q: &[f64], probs: &mut [f64]) {
        match *self {
            Rule::Boltzmann { temperature } => boltzmann(q, temperature, probs),
            Rule::EpsilonGreedy { epsilon } => {
                let n = q.len() as f64;
                probs.fill(epsilon / n);
                probs[greedy(q)] += 1.0 - epsilon;
            }
        }
    }
}

/// eq. 1, P(a_i|s) = e^{Q(s,a_i)/T} / Σ_a e^{Q(s,a)/T}, computed as
/// exp((Q_i − max_j Q_j)/T) / Σ exp(…): the exponents are ≤ 0 and the largest is exactly 0, so the
/// result is finite and sums to 1 for any finite Q and any T > 0 (a difference that overflows to
/// −∞ gives probability 0). Writes one probability per entry of `q` into `probs`.
///
/// With Q = (0, ln 3) and T = 1 the weights are 1 and 3, so the probabilities are ¼ and ¾:
///
/// ```
/// use qavoid::agent::explore::boltzmann;
/// let mut p = [0.0; 2];
/// boltzmann(&[0.0, 3f64.ln()], 1.0, &mut p);
/// assert!((p[0] - 0.25).abs() < 1e-12 && (p[1] - 0.75).abs() < 1e-12);
/// // Halving T squares the ratio: 1 : 9.
/// boltzmann(&[0.0, 3f64.ln()], 0.5, &mut p);
/// assert!((p[0] - 0.1).abs() < 1e-12 && (p[1] - 0.9).abs() < 1e-12);
/// ```
pub fn boltzmann(q: &[f64], temperature: f64, probs: &mut [f64]) {
    debug_assert!(temperature > 0.0);
    debug_assert!(q.iter().all(|v| v.is_finite()), "non-finite Q: {q:?}");
    boltzmann_one(crate::lane::Kernel::current(), q, temperature, probs);
}

/// [`boltzmann`] lane by lane, written once: `boltzmann` is its one-lane case, so each lane of an
/// `F64x8` (a seed, at its own temperature) gets exactly the probabilities it gets alone.
#[inline(always)]
pub fn boltzmann_lanes<L: Lane>(q: &[L], temperature: L, probs: &mut [L]) {
    let m = q.iter().fold(L::splat(f64::NEG_INFINITY), |m, &v| m.max(v));
    // The exponentials first, then their sum in index order: apart, the exponentials of one
    // state run side by side in vector registers (the same values).
    for (p, &v) in probs.iter_mut().zip(q) {
        *p = crate::num::exp_lanes((v - m) / temperature);
    }
    let sum = probs.iter().fold(L::splat(0.0), |sum, &p| sum + p);
    // sum ≥ 1 because the maximal term is exp(0) = 1.
    for p in probs.iter_mut() {
        *p = *p / sum;
    }
}

/// [`boltzmann_lanes`] for one seed, the paper's two action counts (7 static, 3 dynamic) with
/// their lengths known to the compiler, which then unrolls the loops.
#[inline(always)]
fn boltzmann_one_body(q: &[f64], temperature: f64, probs: &mut [f64]) {
    match q.len() {
        7 => boltzmann_lanes(&q[..7], temperature, &mut probs[..7]),
        3 => boltzmann_lanes(&q[..3], temperature, &mut probs[..3]),
        _ => boltzmann_lanes(q, temperature, probs),
    }
}

// eq. 1 for one seed and over eight lanes (the seed lanes of `experiment::lockstep`), compiled
// for AVX-512, AVX2 and the baseline: the same bits from each.
crate::lane::dispatch_kernels! {
    fn boltzmann_one(q: &[f64], temperature: f64, probs: &mut [f64]) => boltzmann_one_body;
    pub(crate) fn boltzmann_with(q: &[F64x8], temperature: F64x8, probs: &mut [F64x8]) => boltzmann_lanes;
}

/// eq. 2, argmax_b Q(s, b); ties go to the lowest index.
///
/// ```
/// assert_eq!(qavoid::agent::explore::greedy(&[1.0, 3.0, 3.0, -1.0]), 1);
/// ```
pub fn greedy(q: &[f64]) -> usize {
    greedy_and_max(q.iter().copied()).0
}

/// [`greedy`] over values as they come, with the greatest value: `(index, value)`, ties to the
/// lowest index (the batch kernels' greedy actions, `agent::batch`). Panics on no values.
pub(crate) fn greedy_and_max(q: impl IntoIterator<Item = f64>) -> (usize, f64) {
    let mut q = q.into_iter().enumerate();
    let mut best = q.next().expect("greedy over no values");
    for (i, v) in q {
        if v > best.1 {
            best = (i, v);
        }
    }
    best
}

/// Draws an index from `probs` (which sum to 1) with one uniform draw.
pub fn sample(probs: &[f64], rng: &mut impl Rng) -> usize {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (i, &p) in probs.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    // Rounding left u ≥ Σp: the last action with non-zero probability.
    probs.iter().rposition(|&p| p > 0.0).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn boltzmann_is_finite_for_extreme_q_and_t() {
        let mut p = [0.0; 3];
        boltzmann(&[1e6, -1e6, 0.0], 1e-6, &mut p);
        assert_eq!(p, [1.0, 0.0, 0.0]);
        boltzmann(&[800.0, 800.0, -800.0], 1e-3, &mut p);
        assert_eq!(p, [0.5, 0.5, 0.0]);
        // Q/T overflows f64 here (1e300 / 1e-10); the difference form does not.
        boltzmann(&[1e300, 0.0, -1e300], 1e-10, &mut p);
        assert_eq!(p, [1.0, 0.0, 0.0]);
        boltzmann(&[-1e308, 1e308, 0.0], 1e-300, &mut p);
        assert_eq!(p, [0.0, 1.0, 0.0]);
        boltzmann(&[3.0, -2.0, 1.0], 1e12, &mut p);
        for v in p {
            assert!((v - 1.0 / 3.0).abs() < 1e-9);
        }
    }

    /// Exact (to 1e-9) where a naive e^{Q/T} overflows or underflows: Q/T around ±1e6 with the
    /// same differences as the hand-computed case give the same probabilities, at any T.
    #[test]
    fn boltzmann_is_exact_for_q_over_t_up_to_1e6() {
        let mut p = [0.0; 3];
        for t in [1e-3, 1.0, 1e3] {
            for offset in [-1e6, -1e3, 0.0, 1e3, 1e6] {
                let q = [offset * t, (offset + 2f64.ln()) * t, (offset + 3f64.ln()) * t];
                boltzmann(&q, t, &mut p);
                for (v, e) in p.iter().zip([1.0 / 6.0, 2.0 / 6.0, 0.5]) {
                    assert!((v - e).abs() < 1e-9, "Q/T ≈ {offset}, T = {t}: {p:?}");
                }
            }
        }
    }

    #[test]
    fn boltzmann_hand_computed() {
        // Q = [ln 1, ln 2, ln 3] at T = 1: probabilities 1/6, 2/6, 3/6.
        let mut p = [0.0; 3];
        boltzmann(&[0.0, 2f64.ln(), 3f64.ln()], 1.0, &mut p);
        for (v, e) in p.iter().zip([1.0 / 6.0, 2.0 / 6.0, 0.5]) {
            assert!((v - e).abs() < 1e-12, "{v} vs {e}");
        }
        // T = 0.5 squares the ratios: 1, 4, 9 over 14.
        boltzmann(&[0.0, 2f64.ln(), 3f64.ln()], 0.5, &mut p);
        for (v, e) in p.iter().zip([1.0 / 14.0, 4.0 / 14.0, 9.0 / 14.0]) {
            assert!((v - e).abs() < 1e-12, "{v} vs {e}");
        }
    }

    #[test]
    fn sampling_follows_the_distribution() {
        let probs = [0.1, 0.6, 0.3];
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut counts = [0usize; 3];
        let n = 100_000;
        for _ in 0..n {
            counts[sample(&probs, &mut rng)] += 1;
        }
        for (c, p) in counts.iter().zip(probs) {
            // 5 standard errors of a binomial proportion at n = 1e5 is < 0.008.
            assert!((*c as f64 / n as f64 - p).abs() < 0.008, "{counts:?}");
        }
    }

    #[test]
    fn schedules_hit_their_end_points() {
        let e = Schedule::Exponential { start: 1.0, end: 0.01, epochs: 200 };
        assert!((e.at(0) - 1.0).abs() < 1e-12);
        assert!((e.at(100) - 0.1).abs() < 1e-12);
        assert!((e.at(200) - 0.01).abs() < 1e-12);
        assert!((e.at(900) - 0.01).abs() < 1e-12);
        let l = Schedule::Linear { start: 1.0, end: 0.2, epochs: 100 };
        assert!((l.at(50) - 0.6).abs() < 1e-12);
        assert!((l.at(100) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn greedy_and_epsilon_greedy() {
        assert_eq!(greedy(&[1.0, 3.0, 3.0, -1.0]), 1);
        let mut p = [0.0; 4];
        Exploration::EpsilonGreedy(Schedule::Constant(0.2))
            .at(0)
            .probabilities(&[0.0, 5.0, 1.0, 2.0], &mut p);
        for (v, e) in p.iter().zip([0.05, 0.85, 0.05, 0.05]) {
            assert!((v - e).abs() < 1e-12, "{p:?}");
        }
    }
}
