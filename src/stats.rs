//! Aggregate statistics over seeds: mean, median, interquartile mean, percentile-bootstrap and stratified-bootstrap confidence intervals, probability of improvement.
//!
//! Every confidence interval in the project comes from this module. Results are
//! thought of as a (seeds × conditions) matrix in the sense of rliable
//! (Agarwal et al., 2021, "Deep RL at the edge of the statistical precipice").
//!
//! # Conventions a caller must know
//!
//! * **Purity and determinism.** Nothing here does I/O, reads a clock or touches a
//!   global RNG. All randomness comes from the caller's `&mut ChaCha8Rng`, so the
//!   same RNG state gives bit-identical results. Resample indices are drawn as
//!   `rng.random_range(0..n)` draws them, one per resampled value, in order, and the
//!   stream is left where those calls would leave it.
//! * **Empty input** gives `NaN` from every statistic (and a [`Ci`] whose `point`,
//!   `lo` and `hi` are `NaN`).
//! * **Infinities are allowed.** They are how censored "never happened" values
//!   (e.g. time-to-collision when no collision occurred) are encoded: `+inf` sorts
//!   last, medians/quantiles/bootstrap replicates may be `+inf` and are kept, so a
//!   CI bound may be `+inf`. Only genuinely undefined operations yield `NaN`
//!   (the mean of `-inf` and `+inf`, interpolating strictly between them).
//! * **NaN in input data is a caller error.** It is checked with `debug_assert!`
//!   (debug/test builds panic); in release builds values are sorted with
//!   [`f64::total_cmp`] (positive NaN after `+inf`) and the result is whatever
//!   falls out, typically `NaN`.
//!
//! ```
//! use qavoid::stats::{iqm, mean, median};
//!
//! // Eight seeds' scores: the IQM drops the lowest and highest two and averages the rest.
//! let scores = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 100.0];
//! assert_eq!(mean(&scores), 16.0); // 128 / 8
//! assert_eq!(median(&scores), 4.5); // (4 + 5) / 2
//! assert_eq!(iqm(&scores), 4.5); // mean of [3, 4, 5, 6]
//! ```

#![warn(missing_docs)]

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Arithmetic mean (plain left-to-right sum divided by `n`).
///
/// Returns `NaN` for an empty slice. `+inf` values give `+inf`; mixing `+inf`
/// and `-inf` gives `NaN`. NaN input is a caller error (`debug_assert!`).
///
/// ```
/// use qavoid::stats::mean;
///
/// assert_eq!(mean(&[1.0, 2.0, 3.0, 4.0]), 2.5); // 10 / 4
/// assert_eq!(mean(&[1.0, f64::INFINITY]), f64::INFINITY);
/// assert!(mean(&[]).is_nan());
/// ```
pub fn mean(xs: &[f64]) -> f64 {
    debug_assert_no_nan(xs);
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Median: the middle value for odd `n`, the average `(a + b) / 2` of the two
/// middle values for even `n` (numpy's convention).
///
/// Values are sorted with [`f64::total_cmp`] on a copy, so `+inf` (censored
/// "never happened" values) sort last: `median([1, 2, inf]) = 2`,
/// `median([1, inf, inf]) = inf`, `median([1, inf]) = inf`.
/// Returns `NaN` for an empty slice. NaN input is a caller error (`debug_assert!`).
///
/// ```
/// use qavoid::stats::median;
///
/// assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
/// assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5); // (2 + 3) / 2
/// assert_eq!(median(&[1.0, 2.0, f64::INFINITY]), 2.0);
/// ```
pub fn median(xs: &[f64]) -> f64 {
    debug_assert_no_nan(xs);
    let sorted = sorted_copy(xs);
    median_sorted(&sorted)
}

/// [`median`] of a slice already sorted ascending (no copy, no allocation).
pub fn median_sorted(sorted: &[f64]) -> f64 {
    debug_assert_sorted(sorted);
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        let (a, b) = (sorted[n / 2 - 1], sorted[n / 2]);
        if a == b {
            // Also covers two equal infinities without any arithmetic.
            a
        } else {
            (a + b) / 2.0
        }
    }
}

/// Interquartile mean, exactly as rliable's `IQM` =
/// `scipy.stats.trim_mean(x, proportiontocut=0.25)`.
///
/// Convention: sort ascending, let `k = floor(0.25 * n)` (= `n / 4` in integer
/// arithmetic), drop `k` values from **each** end and return the plain mean of the
/// remaining `n - 2k` values. No fractional weighting of boundary values is done, so
/// for `n < 4` nothing is trimmed (the IQM equals the mean), e.g.
/// `iqm([1..=8]) = mean([3, 4, 5, 6]) = 4.5`, `iqm([1, 2, 3, 100]) = 2.5`,
/// `iqm([1, 2, 9]) = 4`.
///
/// Returns `NaN` for an empty slice. Infinities are allowed (an untrimmed `+inf`
/// makes the IQM `+inf`). NaN input is a caller error (`debug_assert!`).
///
/// ```
/// use qavoid::stats::iqm;
///
/// // n = 4, k = 1: the outlier 100 and the minimum 1 are trimmed, mean of [2, 3].
/// assert_eq!(iqm(&[100.0, 3.0, 1.0, 2.0]), 2.5);
/// // n = 5, k = 1: mean of [2, 3, 4].
/// assert_eq!(iqm(&[100.0, 4.0, 3.0, 2.0, 1.0]), 3.0);
/// // n = 3, k = 0: nothing trimmed, (1 + 2 + 9) / 3.
/// assert_eq!(iqm(&[1.0, 2.0, 9.0]), 4.0);
/// // A censored +inf in the top quarter is trimmed away.
/// assert_eq!(iqm(&[1.0, 2.0, 3.0, f64::INFINITY]), 2.5);
/// ```
pub fn iqm(xs: &[f64]) -> f64 {
    debug_assert_no_nan(xs);
    let sorted = sorted_copy(xs);
    iqm_sorted(&sorted)
}

/// [`iqm`] of a slice already sorted ascending (no copy, no allocation).
pub fn iqm_sorted(sorted: &[f64]) -> f64 {
    debug_assert_sorted(sorted);
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let k = n / 4;
    mean(&sorted[k..n - k])
}

/// Quantile `q` (clamped to `[0, 1]`) of a slice sorted ascending, by linear
/// interpolation between closest ranks — numpy's default `method="linear"`:
/// with `h = (n - 1) q`, `i = floor(h)`, `t = h - i`, the result is
/// `x[i] + t (x[i+1] - x[i])` (computed as numpy does, from the upper end when
/// `t >= 0.5`, so finite results match numpy bit for bit).
///
/// Infinities: no interpolation is done when `t == 0` or the two neighbours are
/// equal; interpolating between a finite value and an infinity gives that infinity;
/// strictly between `-inf` and `+inf` gives `NaN`.
///
/// Returns `NaN` for an empty slice or a NaN `q`. Unsorted or NaN-containing input
/// is a caller error (`debug_assert!`), as is a NaN `q`.
///
/// ```
/// use qavoid::stats::quantile;
///
/// let v = [1.0, 2.0, 3.0, 4.0];
/// assert_eq!(quantile(&v, 0.5), 2.5); // h = 1.5
/// assert_eq!(quantile(&v, 0.25), 1.75); // h = 0.75: 1 + 0.75 · (2 − 1)
/// assert_eq!(quantile(&v, 1.5), 4.0); // q clamped to 1
/// ```
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    debug_assert_sorted(sorted);
    debug_assert!(!q.is_nan(), "quantile: q is NaN");
    quantile_unchecked(sorted, q)
}

/// Fraction of `true` values (e.g. success rate over seeds). `NaN` for an empty slice.
///
/// ```
/// assert_eq!(qavoid::stats::fraction(&[true, false, true, true]), 0.75);
/// ```
pub fn fraction(xs: &[bool]) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.iter().filter(|&&b| b).count() as f64 / xs.len() as f64
}

/// Probability of improvement `P(X > Y) + 0.5 P(X = Y)`, with `X` drawn uniformly
/// from `x` and `Y` independently from `y`; this is the Mann–Whitney
/// `U / (n m)` statistic used by rliable (per task; rliable then averages over
/// tasks). Ties, including equal infinities, count one half.
///
/// Returns `NaN` if either slice is empty. `probability_of_improvement(x, y) +
/// probability_of_improvement(y, x) == 1`. NaN input is a caller error
/// (`debug_assert!`). Runs in `O((n + m) log m)`.
///
/// ```
/// use qavoid::stats::probability_of_improvement;
///
/// // x = [1, 2], y = [1, 3]: the pairs (1,1) tie ½, (1,3) lose, (2,1) win, (2,3) lose: 1.5 / 4.
/// assert_eq!(probability_of_improvement(&[1.0, 2.0], &[1.0, 3.0]), 0.375);
/// assert_eq!(probability_of_improvement(&[1.0, 3.0], &[1.0, 2.0]), 0.625);
/// ```
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    debug_assert_no_nan(x);
    debug_assert_no_nan(y);
    if x.is_empty() || y.is_empty() {
        return f64::NAN;
    }
    let ys = sorted_copy(y);
    // Twice U, counted in integers so the result is exact up to the final division.
    let mut twice_u: u128 = 0;
    for &xi in x {
        let less = ys.partition_point(|&v| v < xi);
        let less_or_equal = ys.partition_point(|&v| v <= xi);
        twice_u += 2 * less as u128 + (less_or_equal - less) as u128;
    }
    twice_u as f64 / (2.0 * x.len() as f64 * y.len() as f64)
}

/// A confidence interval around a point estimate, with the Monte-Carlo bands of its two ends
/// (for decisions that do not hinge on the resampling draw).
///
/// ```
/// use qavoid::stats::{Ci, Decision};
///
/// // An interval [0.51, 0.9] whose lower end could fall anywhere in [0.49, 0.53] under another
/// // resampling draw: "above 0.5" is then within Monte-Carlo error.
/// let c = Ci { lo_band: (0.49, 0.53), ..Ci::exact(0.7, 0.51, 0.9, 0.95) };
/// assert_eq!(c.above(0.5), Decision::Inconclusive);
/// assert_eq!(c.above(0.4), Decision::Yes);
/// assert_eq!(c.above(0.6), Decision::No);
/// assert!(c.contains(0.7) && (c.width() - 0.39).abs() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ci {
    /// Statistic of the original (not resampled) data.
    pub point: f64,
    /// Lower bound: the `(1 - level) / 2` quantile of the bootstrap replicates.
    pub lo: f64,
    /// Upper bound: the `(1 + level) / 2` quantile of the bootstrap replicates.
    pub hi: f64,
    /// Nominal coverage, e.g. `0.95`.
    pub level: f64,
    /// Where `lo` would fall under another resampling draw: the replicate order statistics at
    /// the ranks of a 95 % binomial band around its quantile ([`quantile_band`]). A decision
    /// on `lo` against a threshold inside this band is within Monte-Carlo error.
    pub lo_band: (f64, f64),
    /// The same for `hi`.
    pub hi_band: (f64, f64),
}

/// A decision of a CI end against a threshold, robust to the resampling draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Decision {
    /// The statement holds over the whole Monte-Carlo band of the end concerned.
    Yes,
    /// The statement fails over the whole band.
    No,
    /// The threshold lies within the end's Monte-Carlo band: another resampling draw could
    /// decide either way.
    Inconclusive,
}

impl Ci {
    /// A degenerate interval `lo = hi = point`.
    pub fn degenerate(point: f64, level: f64) -> Self {
        Ci { point, lo: point, hi: point, level, lo_band: (point, point), hi_band: (point, point) }
    }

    /// An interval with the given ends and no Monte-Carlo error on them (not from resampling).
    pub fn exact(point: f64, lo: f64, hi: f64, level: f64) -> Self {
        Ci { point, lo, hi, level, lo_band: (lo, lo), hi_band: (hi, hi) }
    }

    /// Whether the interval lies above `t` (`lo > t`), for every resampling draw within
    /// Monte-Carlo error.
    pub fn above(&self, t: f64) -> Decision {
        decide(self.lo_band.0 > t, self.lo_band.1 > t)
    }

    /// Whether the interval lies below `t` (`hi < t`), for every resampling draw within
    /// Monte-Carlo error.
    pub fn below(&self, t: f64) -> Decision {
        decide(self.hi_band.1 < t, self.hi_band.0 < t)
    }

    /// Whether the interval reaches no further than `t` (`hi ≤ t`), within Monte-Carlo error.
    pub fn at_most(&self, t: f64) -> Decision {
        decide(self.hi_band.1 <= t, self.hi_band.0 <= t)
    }

    /// The interval of an empty sample: `point`, `lo`, `hi` all `NaN`; `level` kept.
    pub fn nan(level: f64) -> Self {
        Ci::degenerate(f64::NAN, level)
    }

    /// `hi - lo` (`+inf` if `hi` is `+inf` and `lo` finite).
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    /// Whether `lo <= v <= hi`.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }
}

/// How one interval compares with another (or with a reference value), robust to the
/// resampling draw of both.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Comparison {
    /// The first interval lies above the second (or above the reference) for every resampling
    /// draw within Monte-Carlo error.
    Better,
    /// The first interval lies below the second (or below the reference), robustly.
    Worse,
    /// The intervals overlap for every resampling draw within Monte-Carlo error.
    Indistinguishable,
    /// Within Monte-Carlo error of the decision: another resampling draw could decide it.
    Inconclusive,
}

impl Comparison {
    /// From whether `better` and `worse` hold (each robustly decided): `Better` if `better` is
    /// `Yes`, else `Worse` if `worse` is `Yes`, `Indistinguishable` if both are `No`, and
    /// `Inconclusive` otherwise.
    pub fn of(better: Decision, worse: Decision) -> Comparison {
        match (better, worse) {
            (Decision::Yes, _) => Comparison::Better,
            (_, Decision::Yes) => Comparison::Worse,
            (Decision::No, Decision::No) => Comparison::Indistinguishable,
            _ => Comparison::Inconclusive,
        }
    }

    /// `a` against `b` by their intervals: better when `a`'s lies wholly above `b`'s, worse when
    /// wholly below, each decided over both ends' Monte-Carlo bands.
    pub fn of_intervals(a: &Ci, b: &Ci) -> Comparison {
        let better = decide(a.lo_band.0 > b.hi_band.1, a.lo_band.1 > b.hi_band.0);
        let worse = decide(a.hi_band.1 < b.lo_band.0, a.hi_band.0 < b.lo_band.1);
        Comparison::of(better, worse)
    }
}

/// `Yes` when the decision holds at both ends of the band, `No` at neither, else inconclusive.
fn decide(whole_band: bool, some_of_band: bool) -> Decision {
    match (whole_band, some_of_band) {
        (true, _) => Decision::Yes,
        (false, false) => Decision::No,
        (false, true) => Decision::Inconclusive,
    }
}

/// Settings for the bootstrap CIs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BootstrapConfig {
    /// Number of bootstrap replicates. `0` gives a degenerate interval at the point estimate.
    pub reps: usize,
    /// Nominal coverage in `[0, 1]`, e.g. `0.95`.
    pub level: f64,
    /// Which resampling draw (`seed::Streams`): 0 for every result.
    pub resampling: u64,
    /// Replicates behind a statistic that decides something (a criterion on a CI end, a
    /// comparison): more than `reps`, so that fewer decisions fall within Monte-Carlo error.
    pub decision_reps: usize,
}

impl BootstrapConfig {
    /// The same settings with `decision_reps` replicates.
    pub fn for_decisions(&self) -> BootstrapConfig {
        BootstrapConfig { reps: self.decision_reps, ..*self }
    }
}

impl Default for BootstrapConfig {
    /// 2000 replicates (10 000 for decisions), 95 % level, the results' resampling draw.
    fn default() -> Self {
        BootstrapConfig { reps: 2000, level: 0.95, resampling: 0, decision_reps: 10_000 }
    }
}

/// A statistic the bootstrap computes on every replicate: [`Mean`], [`Median`], [`Iqm`], or any
/// `Fn(&[f64]) -> f64` (a closure, or a function such as [`mean`]).
///
/// The bootstrap hands a statistic its replicates as resample indices into the pooled sample,
/// many replicates at once ([`Statistic::of_replicates`]). Any implementation must give, for
/// each replicate, exactly the bits of [`Statistic::of`] on that replicate's values in the order
/// they were drawn; [`Mean`], [`Median`] and [`Iqm`] do so faster than copying each replicate
/// out, and a test holds each to the bits of its function.
pub trait Statistic {
    /// The statistic of `xs`.
    fn of(&self, xs: &[f64]) -> f64;

    /// Pushes onto `out` the statistic of each replicate in `draws`, in order. `draws` holds
    /// whole replicates one after another, each `pooled.len()` indices into `pooled` in the
    /// order drawn. The default copies each replicate's values out and calls [`Statistic::of`].
    fn of_replicates(&self, pooled: &[f64], draws: &[usize], out: &mut Vec<f64>) {
        let mut buf = vec![0.0; pooled.len()];
        for replicate in draws.chunks_exact(pooled.len()) {
            for (slot, &i) in buf.iter_mut().zip(replicate) {
                *slot = pooled[i];
            }
            out.push(self.of(&buf));
        }
    }
}

impl<F: Fn(&[f64]) -> f64> Statistic for F {
    fn of(&self, xs: &[f64]) -> f64 {
        self(xs)
    }
}

/// [`mean`] as a bootstrap [`Statistic`]: eight replicates' sums at once, each in its draw order.
#[derive(Clone, Copy, Debug)]
pub struct Mean;

impl Statistic for Mean {
    fn of(&self, xs: &[f64]) -> f64 {
        mean(xs)
    }

    /// Each replicate's sum runs left to right over its draws, as [`mean`]'s does, from the
    /// value `Sum` starts from; eight replicates are summed side by side, so that their
    /// additions, each waiting on the one before in its own replicate, overlap.
    fn of_replicates(&self, pooled: &[f64], draws: &[usize], out: &mut Vec<f64>) {
        const SIDE_BY_SIDE: usize = 8;
        let n = pooled.len();
        let start = std::iter::empty::<f64>().sum::<f64>();
        let mut groups = draws.chunks_exact(SIDE_BY_SIDE * n);
        for group in &mut groups {
            let mut sums = [start; SIDE_BY_SIDE];
            for j in 0..n {
                for (r, sum) in sums.iter_mut().enumerate() {
                    *sum += pooled[group[r * n + j]];
                }
            }
            out.extend(sums.map(|s| s / n as f64));
        }
        for replicate in groups.remainder().chunks_exact(n) {
            out.push(replicate.iter().map(|&i| pooled[i]).sum::<f64>() / n as f64);
        }
    }
}

/// [`median`] as a bootstrap [`Statistic`]: each replicate sorted by counting its draws of
/// each rank of the pooled sample, sorted once (`sort_replicates`), instead of by comparison.
#[derive(Clone, Copy, Debug)]
pub struct Median;

impl Statistic for Median {
    fn of(&self, xs: &[f64]) -> f64 {
        median(xs)
    }

    fn of_replicates(&self, pooled: &[f64], draws: &[usize], out: &mut Vec<f64>) {
        sort_replicates(pooled, draws, |sorted| out.push(median_sorted(sorted)));
    }
}

/// [`iqm`] as a bootstrap [`Statistic`]: each replicate sorted by counting its draws of each
/// rank of the pooled sample, sorted once (`sort_replicates`), instead of by comparison.
#[derive(Clone, Copy, Debug)]
pub struct Iqm;

impl Statistic for Iqm {
    fn of(&self, xs: &[f64]) -> f64 {
        iqm(xs)
    }

    fn of_replicates(&self, pooled: &[f64], draws: &[usize], out: &mut Vec<f64>) {
        sort_replicates(pooled, draws, |sorted| out.push(iqm_sorted(sorted)));
    }
}

/// Calls `each` with every replicate of `draws` (as in [`Statistic::of_replicates`]) sorted
/// ascending with [`f64::total_cmp`], the order [`median`] and [`iqm`] sort a copy into.
///
/// The pooled sample is sorted once; a replicate is then the count of draws of each of its
/// ranks, written out rank by rank. Values that `total_cmp` finds equal have the same bits, so
/// this is the replicate's sorted copy bit for bit, in `O(n)` instead of `O(n log n)`.
fn sort_replicates(pooled: &[f64], draws: &[usize], mut each: impl FnMut(&[f64])) {
    let n = pooled.len();
    let mut by_rank: Vec<usize> = (0..n).collect();
    by_rank.sort_unstable_by(|&a, &b| pooled[a].total_cmp(&pooled[b]));
    let mut rank = vec![0; n];
    for (r, &i) in by_rank.iter().enumerate() {
        rank[i] = r;
    }
    let mut count = vec![0u32; n];
    let mut sorted = Vec::with_capacity(n);
    for replicate in draws.chunks_exact(n) {
        for &i in replicate {
            count[rank[i]] += 1;
        }
        sorted.clear();
        for (c, &i) in count.iter_mut().zip(&by_rank) {
            sorted.extend(std::iter::repeat_n(pooled[i], *c as usize));
            *c = 0;
        }
        each(&sorted);
    }
}

/// Percentile bootstrap CI over one sample.
///
/// Each of `cfg.reps` replicates resamples `n = xs.len()` values with replacement
/// (indices `rng.random_range(0..n)`, in order) and applies `stat` (a [`Statistic`]: [`Mean`],
/// [`Median`], [`Iqm`] or any `Fn(&[f64]) -> f64`); the CI is
/// `[quantile(r, (1 - level) / 2), quantile(r, (1 + level) / 2)]` of the sorted
/// replicate statistics `r` (see [`quantile`]); `point = stat(xs)`.
///
/// Edge cases: `n = 0` ⇒ `point`, `lo`, `hi` are `NaN`; `n = 1` or `reps = 0` ⇒
/// `lo = hi = point`, and **no random numbers are drawn** in these cases. Replicate
/// statistics may be infinite (kept; bounds may then be infinite); they are sorted
/// with [`f64::total_cmp`], so a NaN replicate statistic sorts above `+inf`.
/// NaN in `xs` or a level outside `[0, 1]` is a caller error (`debug_assert!`).
///
/// Allocations: the replicate vector and one block of resample indices, none per replicate
/// (apart from whatever `stat` itself allocates, e.g. the function [`median`] sorts a copy,
/// where [`Median`] counts).
///
/// ```
/// use qavoid::stats::{bootstrap_ci, mean, BootstrapConfig, Ci, Mean};
/// use rand::SeedableRng;
///
/// let cfg = BootstrapConfig::default(); // 2000 replicates, 95 %
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// // A constant sample: every replicate's mean is 5, so the interval is [5, 5].
/// assert_eq!(bootstrap_ci(&[5.0; 10], Mean, &cfg, &mut rng), Ci::degenerate(5.0, 0.95));
/// // Two values: replicate means lie in [1, 3] and the point is 2.
/// let ci = bootstrap_ci(&[1.0, 3.0], Mean, &cfg, &mut rng);
/// assert!(ci.point == 2.0 && 1.0 <= ci.lo && ci.lo < 2.0 && 2.0 < ci.hi && ci.hi <= 3.0);
/// // The function `mean` gives the same interval from the same draws, one replicate at a time.
/// let mut again = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// bootstrap_ci(&[5.0; 10], mean, &cfg, &mut again);
/// assert_eq!(bootstrap_ci(&[1.0, 3.0], mean, &cfg, &mut again), ci);
/// ```
pub fn bootstrap_ci(xs: &[f64], stat: impl Statistic, cfg: &BootstrapConfig, rng: &mut ChaCha8Rng) -> Ci {
    stratified_impl(std::slice::from_ref(&xs), stat, cfg, rng)
}

/// Stratified percentile bootstrap over a (seeds × conditions) matrix, rliable's
/// aggregate-over-tasks bootstrap.
///
/// `matrix[c]` is the vector of per-seed scores of condition/task `c`; lengths may
/// differ and empty strata are skipped. Each replicate resamples, independently
/// within each stratum `c` (in order `c = 0, 1, ...`), `matrix[c].len()` values with
/// replacement (indices `rng.random_range(0..n_c)`), all strata back to back, and applies
/// `stat` to that pooled replicate.
/// `point = stat(concatenation of all strata)`. The CI is the percentile interval of
/// the replicate statistics as in [`bootstrap_ci`].
///
/// With a single stratum this is exactly [`bootstrap_ci`] (same draws, same result
/// for the same RNG state). Edge cases: no values at all ⇒ `NaN` fields; every stratum
/// of size `<= 1` or `reps = 0` ⇒ `lo = hi = point` with no random numbers drawn.
pub fn stratified_bootstrap_ci(
    matrix: &[Vec<f64>],
    stat: impl Statistic,
    cfg: &BootstrapConfig,
    rng: &mut ChaCha8Rng,
) -> Ci {
    stratified_impl(matrix, stat, cfg, rng)
}

/// Where one draw of a replicate resamples from: the offset of its stratum in the pooled sample,
/// and the stratum's size.
#[derive(Clone, Copy, PartialEq)]
struct Source {
    offset: usize,
    size: u32,
}

/// The draws of one replicate, stratum by stratum: `matrix[c].len()` draws from stratum `c`.
/// Panics if a stratum holds more than `u32::MAX` values.
fn sources<S: AsRef<[f64]>>(matrix: &[S]) -> Vec<Source> {
    let mut offset = 0;
    let mut draws = Vec::new();
    for s in matrix {
        let n = s.as_ref().len();
        let size = u32::try_from(n).expect("a stratum of at most u32::MAX values");
        draws.extend(std::iter::repeat_n(Source { offset, size }, n));
        offset += n;
    }
    draws
}

/// Fills `out` with resample indices into the pooled sample: `out[d]` is `offset + i` of draw
/// `d`'s source (`replicate[d % replicate.len()]`), where `i` is `rng.random_range(0..size)`,
/// the same draw bit for bit, and the stream is left where those calls would leave it.
///
/// rand 0.9 draws such an index from one 32-bit word widened by `size`: the high half is the
/// index, and when the low half lands in the last `size − 1` values of the word, one more word
/// decides whether the index carries up by one. The words are fetched in bulk (`fill`, which
/// takes a ChaCha stream's words in the order `next_u32` would), as many as the draws left are
/// sure to take, one each: the library's call per draw kept the stream's position in memory and
/// was most of a summary's time. `words` is scratch space.
fn draw_indices(rng: &mut ChaCha8Rng, replicate: &[Source], out: &mut [usize], words: &mut Vec<u32>) {
    debug_assert!(!replicate.is_empty() && out.len().is_multiple_of(replicate.len()));
    // With one stratum every draw has the same source, and eight draws are widened at once.
    let one = replicate.iter().all(|s| *s == replicate[0]).then_some(replicate[0]);
    let (mut d, mut k) = (0, 0);
    // A draw whose second word is still to come: its source, index and low half.
    let mut waiting: Option<(Source, u32, u32)> = None;
    while d < out.len() {
        // As many words as the draws left take at the least: one each.
        words.resize(out.len() - d, 0);
        rng.fill(&mut words[..]);
        let mut at = 0;
        if let Some((source, hi, lo)) = waiting.take() {
            out[d] = source.offset + carry(hi, lo, source.size, words[0]);
            (d, k, at) = (d + 1, next_source(k, replicate.len()), 1);
        }
        loop {
            if let Some(source) = one {
                // Eight draws at a time while none of them needs a second word. (There are at
                // least as many draws left as words.)
                while let Some(eight) = words.get(at..at + 8) {
                    let mut index = [0; 8];
                    let mut second = false;
                    for (i, &word) in index.iter_mut().zip(eight) {
                        let wide = u64::from(word) * u64::from(source.size);
                        *i = source.offset + (wide >> 32) as usize;
                        second |= wide as u32 > source.size.wrapping_neg();
                    }
                    if second {
                        break;
                    }
                    out[d..d + 8].copy_from_slice(&index);
                    (d, at) = (d + 8, at + 8);
                }
            }
            // One draw.
            let Some(&word) = words.get(at) else { break };
            at += 1;
            let source = replicate[k];
            let wide = u64::from(word) * u64::from(source.size);
            let (hi, lo) = ((wide >> 32) as u32, wide as u32);
            out[d] = source.offset
                + if lo > source.size.wrapping_neg() {
                    let Some(&second) = words.get(at) else {
                        waiting = Some((source, hi, lo));
                        break;
                    };
                    at += 1;
                    carry(hi, lo, source.size, second)
                } else {
                    hi as usize
                };
            (d, k) = (d + 1, next_source(k, replicate.len()));
        }
    }
}

/// The index of a draw whose low half `lo` needed the second word `second`.
#[cold]
fn carry(hi: u32, lo: u32, size: u32, second: u32) -> usize {
    let carry = (u64::from(second) * u64::from(size)) >> 32;
    (hi + u32::from(lo.checked_add(carry as u32).is_none())) as usize
}

#[inline(always)]
fn next_source(k: usize, len: usize) -> usize {
    if k + 1 == len {
        0
    } else {
        k + 1
    }
}

/// Replicates drawn before their statistics are computed: whole replicates, a multiple of the
/// eight that [`Mean`] sums side by side, and few enough that their indices stay in the
/// nearest cache.
const REPLICATES_PER_BLOCK: usize = 64;

/// Draws `reps` replicates of `replicate`'s draws ([`draw_indices`]) a block of
/// [`REPLICATES_PER_BLOCK`] at a time, and hands each block to `each`: the same draws in the
/// same order as one replicate at a time.
fn in_blocks(rng: &mut ChaCha8Rng, replicate: &[Source], reps: usize, mut each: impl FnMut(&[usize])) {
    let (mut draws, mut words) = (Vec::new(), Vec::new());
    let mut done = 0;
    while done < reps {
        let block = REPLICATES_PER_BLOCK.min(reps - done);
        draws.resize(block * replicate.len(), 0);
        draw_indices(rng, replicate, &mut draws, &mut words);
        each(&draws);
        done += block;
    }
}

/// Shared implementation of [`bootstrap_ci`] and [`stratified_bootstrap_ci`] over any
/// slice of strata (so the one-sample case needs no copy of the data).
///
/// The replicates are drawn a block at a time ([`in_blocks`]), each replicate's indices stratum
/// by stratum as the functions above say, and each block is handed to
/// [`Statistic::of_replicates`].
fn stratified_impl<S: AsRef<[f64]>>(
    matrix: &[S],
    stat: impl Statistic,
    cfg: &BootstrapConfig,
    rng: &mut ChaCha8Rng,
) -> Ci {
    debug_assert_level(cfg.level);
    let total: usize = matrix.iter().map(|s| s.as_ref().len()).sum();
    if total == 0 {
        return Ci::nan(cfg.level);
    }
    let mut pooled = Vec::with_capacity(total);
    for s in matrix {
        debug_assert_no_nan(s.as_ref());
        pooled.extend_from_slice(s.as_ref());
    }
    let point = stat.of(&pooled);
    if cfg.reps == 0 || matrix.iter().all(|s| s.as_ref().len() <= 1) {
        return Ci::degenerate(point, cfg.level);
    }
    let mut replicates = Vec::with_capacity(cfg.reps);
    in_blocks(rng, &sources(matrix), cfg.reps, |draws| stat.of_replicates(&pooled, draws, &mut replicates));
    percentile_ci(point, &mut replicates, cfg.level)
}

/// Two-sample percentile bootstrap CI for a statistic of two independent samples,
/// e.g. [`probability_of_improvement`] (rliable resamples both algorithms'
/// runs independently for it).
///
/// Each replicate resamples `x` (indices `rng.random_range(0..x.len())`) and then
/// `y` in the same way, each with replacement into its own reusable buffer, and
/// applies `stat(x_resampled, y_resampled)`; `point = stat(x, y)`.
/// Edge cases: either sample empty ⇒ `NaN` fields; both of size `<= 1` or
/// `reps = 0` ⇒ `lo = hi = point` with no random numbers drawn.
pub fn two_sample_bootstrap_ci(
    x: &[f64],
    y: &[f64],
    stat: impl Fn(&[f64], &[f64]) -> f64,
    cfg: &BootstrapConfig,
    rng: &mut ChaCha8Rng,
) -> Ci {
    debug_assert_level(cfg.level);
    debug_assert_no_nan(x);
    debug_assert_no_nan(y);
    if x.is_empty() || y.is_empty() {
        return Ci::nan(cfg.level);
    }
    let point = stat(x, y);
    if cfg.reps == 0 || (x.len() <= 1 && y.len() <= 1) {
        return Ci::degenerate(point, cfg.level);
    }
    let pooled = [x, y].concat();
    let (mut bx, mut by) = (x.to_vec(), y.to_vec());
    let mut replicates = Vec::with_capacity(cfg.reps);
    in_blocks(rng, &sources(&[x, y]), cfg.reps, |draws| {
        for r in draws.chunks_exact(pooled.len()) {
            let (rx, ry) = r.split_at(x.len());
            bx.iter_mut().zip(rx).for_each(|(slot, &i)| *slot = pooled[i]);
            by.iter_mut().zip(ry).for_each(|(slot, &i)| *slot = pooled[i]);
            replicates.push(stat(&bx, &by));
        }
    });
    percentile_ci(point, &mut replicates, cfg.level)
}

/// Percentile interval from bootstrap replicate statistics (ordered in place with
/// [`f64::total_cmp`] as far as the quantiles read: the values near each end of the interval
/// sorted, the rest only on their side of them): `lo = quantile((1 - level) / 2)`,
/// `hi = quantile((1 + level) / 2)`, with each end's Monte-Carlo band from [`quantile_band`].
/// An empty `replicates` gives a degenerate interval at `point`.
///
/// ```
/// use qavoid::stats::percentile_ci;
///
/// // 41 replicates 0..=40 at 95 %: quantiles 0.025 and 0.975 fall at h = 1 and h = 39.
/// let mut r: Vec<f64> = (0..=40).rev().map(f64::from).collect();
/// let ci = percentile_ci(20.0, &mut r, 0.95);
/// assert!((ci.lo - 1.0).abs() < 1e-12 && (ci.hi - 39.0).abs() < 1e-12);
/// assert_eq!((ci.point, ci.level), (20.0, 0.95));
/// ```
pub fn percentile_ci(point: f64, replicates: &mut [f64], level: f64) -> Ci {
    debug_assert_level(level);
    if replicates.is_empty() {
        return Ci::degenerate(point, level);
    }
    let (qlo, qhi) = ((1.0 - level) / 2.0, (1.0 + level) / 2.0);
    let (lo_ranks, hi_ranks) = (ranks_read(replicates.len(), qlo), ranks_read(replicates.len(), qhi));
    #[cfg(debug_assertions)]
    let whole = sorted_copy(replicates);
    if lo_ranks.1 < hi_ranks.0 {
        let rest = sort_ranks(replicates, lo_ranks);
        sort_ranks(rest, (hi_ranks.0 - lo_ranks.1 - 1, hi_ranks.1 - lo_ranks.1 - 1));
    } else {
        replicates.sort_unstable_by(f64::total_cmp);
    }
    let ci = Ci {
        point,
        lo: quantile_unchecked(replicates, qlo),
        hi: quantile_unchecked(replicates, qhi),
        level,
        lo_band: quantile_band(replicates, qlo),
        hi_band: quantile_band(replicates, qhi),
    };
    #[cfg(debug_assertions)]
    {
        // Bits, since a replicate statistic may be NaN.
        let bits = |(a, b): (f64, f64)| (a.to_bits(), b.to_bits());
        let ends = |r: &[f64]| bits((quantile_unchecked(r, qlo), quantile_unchecked(r, qhi)));
        assert!(ends(&whole) == ends(replicates), "the interval's ends differ from a whole sort's");
        let bands = |r: &[f64]| (bits(quantile_band(r, qlo)), bits(quantile_band(r, qhi)));
        assert!(bands(&whole) == bands(replicates), "the bands differ from a whole sort's");
    }
    ci
}

/// The ranks, first and last, of a window of `n` sorted values that holds every rank
/// [`quantile`] and [`quantile_band`] read for quantile `q`: the band's ends, B·q ∓
/// 1.96·√(B·q·(1 − q)), widened by two, which holds the quantile's two neighbours at
/// (B − 1)·q and one above (debug builds check each interval against a whole sort).
fn ranks_read(n: usize, q: f64) -> (usize, usize) {
    let b = n as f64;
    let half = 1.96 * (b * q * (1.0 - q)).sqrt();
    let first = (b * q - half).floor() - 2.0;
    let last = (b * q + half).ceil() + 2.0;
    ((first.max(0.0) as usize).min(n - 1), (last.max(0.0) as usize).min(n - 1))
}

/// Puts in `v[first..=last]` what a whole sort with [`f64::total_cmp`] puts there (values it
/// finds equal have the same bits), and the rest below or above them; returns `v[last + 1..]`.
fn sort_ranks(v: &mut [f64], (first, last): (usize, usize)) -> &mut [f64] {
    let (_, _, above) = v.select_nth_unstable_by(first, f64::total_cmp);
    let within = last - first;
    if within > 0 {
        above.select_nth_unstable_by(within - 1, f64::total_cmp);
        above[..within - 1].sort_unstable_by(f64::total_cmp);
    }
    &mut v[last + 1..]
}

/// The Monte-Carlo band of the `q` quantile of `sorted` (B replicates): the order statistics at
/// ranks B·q ∓ 1.96·√(B·q·(1 − q)), clamped to the sample. The number of replicates below the
/// true quantile is binomial(B, q), so another draw of replicates puts the sample quantile inside
/// this band about 95 % of the time, whatever the distribution. `(NaN, NaN)` for an empty
/// slice; `q` is expected in [0, 1] (outside it the band collapses to `sorted[0]`).
///
/// ```
/// use qavoid::stats::quantile_band;
///
/// // B = 2000, q = 0.025: B·q = 50 and 1.96·√(2000 · 0.025 · 0.975) = 13.69, so the band runs
/// // from rank ⌊36.31⌋ = 36 to ⌈63.69⌉ = 64.
/// let sorted: Vec<f64> = (0..2000).map(f64::from).collect();
/// assert_eq!(quantile_band(&sorted, 0.025), (36.0, 64.0));
/// ```
pub fn quantile_band(sorted: &[f64], q: f64) -> (f64, f64) {
    let n = sorted.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let b = n as f64;
    let half = 1.96 * (b * q * (1.0 - q)).sqrt();
    let rank = |r: f64| (r.floor().max(0.0) as usize).min(n - 1);
    (sorted[rank(b * q - half)], sorted[rank((b * q + half).ceil())])
}

/// [`quantile`] without the NaN/sortedness debug checks: bootstrap replicate
/// statistics may legitimately be NaN (e.g. the mean of `-inf` and `+inf`); a NaN
/// neighbour then makes the interpolated value NaN.
fn quantile_unchecked(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    if n == 0 || q.is_nan() {
        return f64::NAN;
    }
    let q = q.clamp(0.0, 1.0);
    let h = (n - 1) as f64 * q;
    let i = (h.floor() as usize).min(n - 1);
    let t = h - i as f64;
    if t <= 0.0 || i + 1 >= n {
        return sorted[i];
    }
    let (a, b) = (sorted[i], sorted[i + 1]);
    if a == b {
        return a;
    }
    if a.is_nan() || b.is_nan() {
        return f64::NAN;
    }
    match (a.is_infinite(), b.is_infinite()) {
        (true, true) => f64::NAN, // a = -inf, b = +inf (they differ and are sorted)
        (true, false) => a,
        (false, true) => b,
        (false, false) => {
            let d = b - a;
            if t >= 0.5 {
                b - d * (1.0 - t)
            } else {
                a + d * t
            }
        }
    }
}

fn sorted_copy(xs: &[f64]) -> Vec<f64> {
    let mut v = xs.to_vec();
    v.sort_unstable_by(f64::total_cmp);
    v
}

#[inline]
fn debug_assert_no_nan(xs: &[f64]) {
    debug_assert!(xs.iter().all(|x| !x.is_nan()), "stats: NaN in input data (caller error)");
}

#[inline]
fn debug_assert_sorted(xs: &[f64]) {
    debug_assert!(
        xs.iter().all(|x| !x.is_nan()) && xs.windows(2).all(|w| w[0] <= w[1]),
        "stats: input must be sorted ascending and NaN-free"
    );
}

#[inline]
fn debug_assert_level(level: f64) {
    debug_assert!((0.0..=1.0).contains(&level), "stats: bootstrap level {level} outside [0, 1]");
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, RngCore, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::cmp::Ordering;

    /// The resampling loops' indices are `random_range(0..n)`'s, draw by draw, and leave the
    /// stream where `random_range` leaves it: small and large samples, one stratum (drawn eight
    /// at a time) and two, and `n` above 2³¹, where the second word is drawn often (so that the
    /// words fetched run out in the middle of a draw); runs of every length up to seven
    /// replicates, 20 and 20,000.
    #[test]
    fn resample_indices_are_random_range_draw_for_draw() {
        let big = u32::MAX;
        let mut words = Vec::new();
        for (k, n) in
            [1, 2, 3, 7, 30, 90, 1000, 65_537, 1 << 31, (1 << 31) + 1, big - 1, big].into_iter().enumerate()
        {
            let (one, other) = (Source { offset: 5, size: n }, Source { offset: 100, size: 3 });
            for (strata, len) in [vec![one], vec![one, other]]
                .iter()
                .flat_map(|s| (1..=7).chain([20, 20_000]).map(move |l| (s, l)))
            {
                let seed = (k * 100 + len) as u64;
                let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(seed), ChaCha8Rng::seed_from_u64(seed));
                let mut out = vec![0; len * strata.len()];
                let mut seconds = 0;
                draw_indices(&mut a, &strata, &mut out, &mut words);
                for (d, &got) in out.iter().enumerate() {
                    let source = strata[d % strata.len()];
                    let before = b.get_word_pos();
                    let want = source.offset + b.random_range(0..source.size as usize);
                    assert_eq!(got, want, "n {n}, {len} replicates, draw {d}");
                    seconds += usize::from(b.get_word_pos() - before > 1);
                }
                assert_eq!(a.next_u64(), b.next_u64(), "n {n}, {len} replicates: the streams part");
                // (A power of two never lands in the biased zone.)
                if n > 1 << 31 && len == 20_000 {
                    assert!(seconds > 1000, "n {n}: the second word drawn {seconds} times");
                }
            }
        }
    }

    /// The statistics that compute many replicates at once give the bits of their functions
    /// on each replicate copied out, over samples with ties, infinities and negative zeros
    /// (a sum starting from +0 instead of −0 would fail on the last), in blocks that end in a
    /// partial group of eight.
    #[test]
    fn mean_median_and_iqm_of_replicates_are_their_functions_bit_for_bit() {
        let samples: [Vec<f64>; 5] = [
            normalish(30, 4),
            vec![-0.0; 5],
            vec![1.0, 2.0, 2.0, INF, 0.5, -3.0, 2.0],
            vec![f64::NEG_INFINITY, 0.0, -0.0, 1e300, -1e300, 7.0],
            vec![3.0],
        ];
        for (k, xs) in samples.iter().enumerate() {
            let replicate = sources(&[xs]);
            let mut draws = vec![0; 21 * xs.len()];
            draw_indices(&mut ChaCha8Rng::seed_from_u64(k as u64), &replicate, &mut draws, &mut Vec::new());
            let stats: [(&dyn Fn(&[f64], &[usize], &mut Vec<f64>), fn(&[f64]) -> f64); 3] = [
                (&|p, d, o| Mean.of_replicates(p, d, o), mean),
                (&|p, d, o| Median.of_replicates(p, d, o), median),
                (&|p, d, o| Iqm.of_replicates(p, d, o), iqm),
            ];
            for (j, (fast, f)) in stats.into_iter().enumerate() {
                let mut got = Vec::new();
                fast(xs, &draws, &mut got);
                let mut want = Vec::new();
                f.of_replicates(xs, &draws, &mut want);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "sample {k}, statistic {j}");
            }
        }
    }

    const INF: f64 = f64::INFINITY;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn mean_by_hand() {
        // (1 + 2 + 3 + 4) / 4 = 2.5
        assert_eq!(mean(&[1.0, 2.0, 3.0, 4.0]), 2.5);
        assert_eq!(mean(&[-3.0]), -3.0);
        assert!(mean(&[]).is_nan());
        assert_eq!(mean(&[1.0, INF]), INF);
    }

    #[test]
    fn median_by_hand() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0); // sorted [1,2,3] -> 2
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5); // (2 + 3) / 2
        assert_eq!(median(&[7.0]), 7.0);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn median_with_infinities() {
        assert_eq!(median(&[1.0, INF, INF]), INF);
        assert_eq!(median(&[INF, 2.0, 1.0]), 2.0);
        assert_eq!(median(&[1.0, INF]), INF); // (1 + inf) / 2
        assert_eq!(median(&[INF, INF]), INF);
        assert_eq!(median(&[1.0, 2.0, INF, INF]), INF); // (2 + inf) / 2
        assert_eq!(median(&[1.0, 2.0, 3.0, INF]), 2.5);
    }

    #[test]
    fn iqm_by_hand() {
        // n = 8, k = 2: mean of [3, 4, 5, 6] = 4.5
        let v: Vec<f64> = (1..=8).map(f64::from).collect();
        assert_eq!(iqm(&v), 4.5);
        // n = 4, k = 1: mean of [2, 3] = 2.5
        assert_eq!(iqm(&[100.0, 3.0, 1.0, 2.0]), 2.5);
        // n = 3, k = 0: plain mean (1 + 2 + 9) / 3 = 4
        assert_eq!(iqm(&[1.0, 2.0, 9.0]), 4.0);
        // n = 5, k = 1: mean of [2, 3, 4] = 3
        assert_eq!(iqm(&[100.0, 4.0, 3.0, 2.0, 1.0]), 3.0);
        // n = 7, k = 1: mean of [1, 2, 3, 4, 5] = 3
        assert_eq!(iqm(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 1000.0]), 3.0);
        // n = 9, k = 2: mean of [3, 4, 5, 6, 7] = 5
        let v: Vec<f64> = (1..=9).map(f64::from).collect();
        assert_eq!(iqm(&v), 5.0);
        assert_eq!(iqm(&[5.0]), 5.0);
        assert!(iqm(&[]).is_nan());
        // Censored values in the top quarter are trimmed: n = 4, k = 1 -> mean [2, 3]
        assert_eq!(iqm(&[1.0, 2.0, 3.0, INF]), 2.5);
        // ... but not when they reach the middle half: mean [2, inf] = inf
        assert_eq!(iqm(&[1.0, 2.0, INF, INF]), INF);
    }

    #[test]
    fn quantile_linear_interpolation() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert_eq!(quantile(&v, 0.5), 2.5); // h = 1.5
        assert_eq!(quantile(&v, 0.25), 1.75); // h = 0.75 -> 1 + 0.75
        assert_eq!(quantile(&v, 0.75), 3.25); // h = 2.25 -> 3 + 0.25
        assert!(close(quantile(&v, 1.0 / 3.0), 2.0)); // h = 1
        assert_eq!(quantile(&[0.0, 10.0], 0.1), 1.0);
        assert_eq!(quantile(&[10.0], 0.3), 10.0);
        // q is clamped
        assert_eq!(quantile(&v, -0.5), 1.0);
        assert_eq!(quantile(&v, 1.5), 4.0);
        assert!(quantile(&[], 0.5).is_nan());
        // 41 values 0..=40, q = 0.025 -> h = 1, q = 0.975 -> h = 39
        let w: Vec<f64> = (0..=40).map(f64::from).collect();
        assert!(close(quantile(&w, 0.025), 1.0));
        assert!(close(quantile(&w, 0.975), 39.0));
    }

    #[test]
    fn quantile_with_infinities() {
        assert_eq!(quantile(&[1.0, INF], 0.0), 1.0);
        assert_eq!(quantile(&[1.0, INF], 0.5), INF);
        assert_eq!(quantile(&[1.0, INF], 1.0), INF);
        assert_eq!(quantile(&[-INF, 1.0], 0.5), -INF);
        assert_eq!(quantile(&[1.0, 2.0, INF], 0.5), 2.0); // h = 1 exactly
        assert_eq!(quantile(&[1.0, 2.0, INF], 0.25), 1.5); // h = 0.5
        assert_eq!(quantile(&[1.0, 2.0, INF], 0.75), INF); // h = 1.5
        assert_eq!(quantile(&[INF, INF], 0.3), INF);
        assert!(quantile(&[-INF, INF], 0.5).is_nan());
        assert_eq!(quantile(&[-INF, INF], 0.0), -INF);
    }

    #[test]
    fn fraction_by_hand() {
        assert_eq!(fraction(&[true, false, true, true]), 0.75);
        assert_eq!(fraction(&[false]), 0.0);
        assert!(fraction(&[]).is_nan());
    }

    #[test]
    fn probability_of_improvement_by_hand() {
        // x = [1, 2], y = [1, 3]: pairs (1,1) tie .5, (1,3) 0, (2,1) 1, (2,3) 0 -> 1.5 / 4
        assert_eq!(probability_of_improvement(&[1.0, 2.0], &[1.0, 3.0]), 0.375);
        // reversed: (1,1) .5, (1,2) 0, (3,1) 1, (3,2) 1 -> 2.5 / 4
        assert_eq!(probability_of_improvement(&[1.0, 3.0], &[1.0, 2.0]), 0.625);
        assert_eq!(probability_of_improvement(&[3.0], &[1.0, 2.0]), 1.0);
        assert_eq!(probability_of_improvement(&[0.0], &[1.0, 2.0]), 0.0);
        assert_eq!(probability_of_improvement(&[2.0, 2.0], &[2.0, 2.0, 2.0]), 0.5);
        // x = [inf], y = [inf, 1]: tie .5 + win 1 -> 1.5 / 2
        assert_eq!(probability_of_improvement(&[INF], &[INF, 1.0]), 0.75);
        // x = [1, 2, 3], y = [2]: 0 + .5 + 1 -> 1.5 / 3
        assert_eq!(probability_of_improvement(&[3.0, 1.0, 2.0], &[2.0]), 0.5);
        assert!(probability_of_improvement(&[], &[1.0]).is_nan());
        assert!(probability_of_improvement(&[1.0], &[]).is_nan());
    }

    #[test]
    fn poi_is_complementary() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let x: Vec<f64> = (0..17).map(|_| rng.random_range(0..5) as f64).collect();
        let y: Vec<f64> = (0..11).map(|_| rng.random_range(0..5) as f64).collect();
        let s = probability_of_improvement(&x, &y) + probability_of_improvement(&y, &x);
        assert!(close(s, 1.0));
        // Brute force over all pairs agrees.
        let mut u = 0.0;
        for &a in &x {
            for &b in &y {
                u += match a.partial_cmp(&b) {
                    Some(Ordering::Greater) => 1.0,
                    Some(Ordering::Equal) => 0.5,
                    _ => 0.0,
                };
            }
        }
        assert!(close(probability_of_improvement(&x, &y), u / (17.0 * 11.0)));
    }

    #[test]
    fn bootstrap_constant_sample_is_degenerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let xs = [5.0; 10];
        let ci = bootstrap_ci(&xs, mean, &BootstrapConfig::default(), &mut rng);
        assert_eq!(ci, Ci::degenerate(5.0, 0.95));
    }

    #[test]
    fn bootstrap_edge_cases() {
        let cfg = BootstrapConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let ci = bootstrap_ci(&[], mean, &cfg, &mut rng);
        assert!(ci.point.is_nan() && ci.lo.is_nan() && ci.hi.is_nan());
        assert_eq!(ci.level, 0.95);

        let ci = bootstrap_ci(&[2.5], mean, &cfg, &mut rng);
        assert_eq!(ci, Ci::degenerate(2.5, 0.95));

        let zero = BootstrapConfig { reps: 0, level: 0.9, ..BootstrapConfig::default() };
        let ci = bootstrap_ci(&[1.0, 2.0, 6.0], mean, &zero, &mut rng);
        assert_eq!(ci, Ci::degenerate(3.0, 0.9));

        // No random numbers were drawn by any of the above.
        let mut fresh = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(rng.random::<u64>(), fresh.random::<u64>());
    }

    fn normalish(n: usize, seed: u64) -> Vec<f64> {
        // Sum of 12 uniforms minus 6: approximately N(0, 1), shifted to mean 10.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| 4.0 + (0..12).map(|_| rng.random::<f64>()).sum::<f64>()).collect()
    }

    #[test]
    fn bootstrap_ci_contains_point() {
        let xs = normalish(50, 7);
        let cfg = BootstrapConfig::default();
        for stat in [mean as fn(&[f64]) -> f64, median, iqm] {
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            let ci = bootstrap_ci(&xs, stat, &cfg, &mut rng);
            assert!(ci.lo < ci.point && ci.point < ci.hi, "{ci:?}");
            assert!(ci.contains(10.0), "{ci:?}");
            // Standard error of the mean is ~1/sqrt(50) = 0.14; a 95 % CI is ~0.55 wide.
            assert!(ci.width() > 0.2 && ci.width() < 1.2, "{ci:?}");
        }
    }

    #[test]
    fn bootstrap_is_deterministic() {
        let xs = normalish(20, 5);
        let cfg = BootstrapConfig::default();
        let a = bootstrap_ci(&xs, iqm, &cfg, &mut ChaCha8Rng::seed_from_u64(42));
        let b = bootstrap_ci(&xs, iqm, &cfg, &mut ChaCha8Rng::seed_from_u64(42));
        assert_eq!(a, b);
        let c = bootstrap_ci(&xs, iqm, &cfg, &mut ChaCha8Rng::seed_from_u64(43));
        assert_eq!(a.point, c.point);
        assert_ne!((a.lo, a.hi), (c.lo, c.hi));
    }

    #[test]
    fn bootstrap_bernoulli_width_sanity() {
        // p = 0.8, n = 30: normal-approximation 95 % width = 2 * 1.96 * sqrt(0.16 / 30) ~ 0.286.
        let xs: Vec<f64> = (0..30).map(|i| if i < 24 { 1.0 } else { 0.0 }).collect();
        let cfg = BootstrapConfig::default();
        let ci = bootstrap_ci(&xs, mean, &cfg, &mut ChaCha8Rng::seed_from_u64(2024));
        assert!(close(ci.point, 0.8));
        assert!(ci.width() > 0.25 && ci.width() < 0.35, "{ci:?}");
        assert!(ci.lo > 0.55 && ci.hi <= 1.0, "{ci:?}");
    }

    #[test]
    fn bootstrap_keeps_infinite_replicates() {
        // Median is inf (3 of 5 censored); many replicates are inf too.
        let xs = [1.0, 2.0, INF, INF, INF];
        let cfg = BootstrapConfig::default();
        let ci = bootstrap_ci(&xs, median, &cfg, &mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!(ci.point, INF);
        assert_eq!(ci.hi, INF);
        assert!(!ci.lo.is_nan() && ci.lo <= ci.hi);
        assert!(ci.lo < INF, "replicates with a finite median must occur: {ci:?}");
    }

    #[test]
    fn percentile_ci_by_hand() {
        // Replicates 0..=40 (41 values): 95 % -> quantiles 0.025 and 0.975 -> h = 1 and 39.
        let mut r: Vec<f64> = (0..=40).rev().map(f64::from).collect();
        let ci = percentile_ci(20.0, &mut r, 0.95);
        assert!(close(ci.lo, 1.0) && close(ci.hi, 39.0), "{ci:?}");
        // Level 0.5 over [1, 2, 3, 4, 5]: quantiles 0.25 / 0.75 -> 2 and 4.
        let mut r = [5.0, 1.0, 4.0, 2.0, 3.0];
        let c = percentile_ci(3.0, &mut r, 0.5);
        assert_eq!((c.point, c.lo, c.hi, c.level), (3.0, 2.0, 4.0, 0.5));
    }

    #[test]
    fn stratified_with_one_stratum_equals_plain() {
        let xs = normalish(25, 8);
        let cfg = BootstrapConfig { reps: 500, level: 0.9, ..BootstrapConfig::default() };
        for stat in [mean as fn(&[f64]) -> f64, median, iqm] {
            let mut r1 = ChaCha8Rng::seed_from_u64(77);
            let mut r2 = ChaCha8Rng::seed_from_u64(77);
            let plain = bootstrap_ci(&xs, stat, &cfg, &mut r1);
            let strat = stratified_bootstrap_ci(std::slice::from_ref(&xs), stat, &cfg, &mut r2);
            assert_eq!(plain, strat);
            // Same number of draws consumed.
            assert_eq!(r1.random::<u64>(), r2.random::<u64>());
            // Empty strata are skipped and change nothing.
            let mut r3 = ChaCha8Rng::seed_from_u64(77);
            let with_empty = stratified_bootstrap_ci(&[vec![], xs.clone(), vec![]], stat, &cfg, &mut r3);
            assert_eq!(plain, with_empty);
        }
    }

    #[test]
    fn stratification_holds_strata_fixed() {
        // Two constant strata of equal size: every stratified replicate pools three 1s and
        // three 3s, so the pooled mean is always 2 and the CI is degenerate. (An
        // unstratified bootstrap of the pooled six values would not be.)
        let m = vec![vec![1.0; 3], vec![3.0; 3]];
        let cfg = BootstrapConfig::default();
        let ci = stratified_bootstrap_ci(&m, mean, &cfg, &mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(ci, Ci::degenerate(2.0, 0.95));
        let pooled: Vec<f64> = m.concat();
        let plain = bootstrap_ci(&pooled, mean, &cfg, &mut ChaCha8Rng::seed_from_u64(5));
        assert!(plain.width() > 0.5, "{plain:?}");
        // Unequal strata lengths: point is the statistic of the concatenation, (1 + 3 + 3) / 3.
        let m = [vec![1.0], vec![3.0, 3.0]];
        let ci = stratified_bootstrap_ci(&m, mean, &cfg, &mut ChaCha8Rng::seed_from_u64(5));
        assert!(close(ci.point, 7.0 / 3.0) && close(ci.lo, ci.point) && close(ci.hi, ci.point));
    }

    #[test]
    fn stratified_edge_cases() {
        let cfg = BootstrapConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let empty: [Vec<f64>; 0] = [];
        assert!(stratified_bootstrap_ci(&empty, mean, &cfg, &mut rng).point.is_nan());
        let ci = stratified_bootstrap_ci(&[vec![], vec![]], mean, &cfg, &mut rng);
        assert!(ci.point.is_nan() && ci.lo.is_nan() && ci.hi.is_nan());
        // All strata of size one: degenerate, no draws.
        let ci = stratified_bootstrap_ci(&[vec![1.0], vec![4.0]], mean, &cfg, &mut rng);
        assert_eq!(ci, Ci::degenerate(2.5, 0.95));
        let mut fresh = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(rng.random::<u64>(), fresh.random::<u64>());
    }

    #[test]
    fn two_sample_bootstrap_poi() {
        let cfg = BootstrapConfig::default();
        // Every x beats every y, in every resample: degenerate at 1.
        let x = [5.0, 6.0, 7.0];
        let y = [1.0, 2.0];
        let ci = two_sample_bootstrap_ci(
            &x,
            &y,
            probability_of_improvement,
            &cfg,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert_eq!(ci, Ci::degenerate(1.0, 0.95));
        // Overlapping samples: point = PoI, CI brackets it, deterministic.
        let a = normalish(20, 1);
        let b: Vec<f64> = normalish(20, 2).iter().map(|v| v - 0.5).collect();
        let run = |seed| {
            two_sample_bootstrap_ci(
                &a,
                &b,
                probability_of_improvement,
                &cfg,
                &mut ChaCha8Rng::seed_from_u64(seed),
            )
        };
        let ci = run(3);
        assert_eq!(ci, run(3));
        assert_eq!(ci.point, probability_of_improvement(&a, &b));
        assert!(ci.lo < ci.point && ci.point < ci.hi && ci.lo >= 0.0 && ci.hi <= 1.0);
        let ci = two_sample_bootstrap_ci(
            &[],
            &y,
            probability_of_improvement,
            &cfg,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert!(ci.point.is_nan());
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "NaN")]
    fn nan_input_is_caller_error() {
        median(&[1.0, f64::NAN]);
    }

    #[test]
    fn quantile_band_hand_computed() {
        // B = 2000 replicates 0, 1, …, 1999; q = 0.025: B·q = 50, 1.96·√(2000·0.025·0.975) =
        // 13.69, so the band runs from rank ⌊36.31⌋ = 36 to ⌈63.69⌉ = 64.
        let sorted: Vec<f64> = (0..2000).map(f64::from).collect();
        assert_eq!(quantile_band(&sorted, 0.025), (36.0, 64.0));
        assert_eq!(quantile_band(&sorted, 0.975), (1936.0, 1964.0));
        // A decision inside the band is inconclusive, outside it is not.
        let c = Ci { lo_band: (0.49, 0.53), ..Ci::exact(0.7, 0.51, 0.9, 0.95) };
        assert_eq!(c.above(0.5), Decision::Inconclusive);
        assert_eq!(c.above(0.4), Decision::Yes);
        assert_eq!(c.above(0.6), Decision::No);
    }
}
