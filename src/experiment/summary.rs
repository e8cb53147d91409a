//! From a run's data to the numbers a reader checks: each paper claim measured with a bootstrap
//! CI over seeds, and the learning curves behind the plots. Pure: no I/O.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::generalisation::{self, HeldoutSummary};
use super::log::{Counterfactual, EpisodeStats, RunLog, SeedLog};
use super::qmap;
use super::spec::{Plan, VariantKind};
use crate::seed::{ClaimStat, CurveStat, Stat, Streams};
use crate::sim::env::{Body, Outcome};
use crate::sim::geometry::V2;
use crate::stats::{bootstrap_ci, mean, Ci, Decision, Mean, Median, Statistic};

/// Width of the trailing window over which training outcomes are averaged for the curve.
pub const TRAIN_WINDOW: u32 = 10;

/// The last stretch of training over which the stability of the greedy policy is measured.
pub const LATE_WINDOW: u32 = 50;

/// One measured claim. Non-finite values (a median of seeds that never succeeded) are `None`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// A stable key for the claim (e.g. `final_greedy_success`, `plateau_epoch`), used by the
    /// report and the regression tests.
    pub id: String,
    /// What the paper says, in its words.
    pub paper: String,
    /// What we measure for it, and over what.
    pub measure: String,
    /// The statistic on the observed seeds (rounded to 6 decimals).
    pub value: Option<f64>,
    /// Lower end of its bootstrap CI (rounded to 6 decimals).
    pub ci_lo: Option<f64>,
    /// Upper end of its bootstrap CI (rounded to 6 decimals; `None` when unbounded).
    pub ci_hi: Option<f64>,
    /// Number of seeds.
    pub n: u32,
    /// The pass criterion, when the claim has one.
    pub criterion: Option<String>,
    /// Whether the criterion holds, decided on the CI; `None` without a criterion.
    pub met: Option<bool>,
    /// The criterion falls on a CI end within its Monte-Carlo error (another resampling draw
    /// could decide either way): `met` is then false, and the report says "inconclusive".
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub inconclusive: bool,
    /// Further numbers behind the claim, in words, when it has any.
    pub detail: Option<String>,
}

/// A point of a curve over seeds: mean with its CI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// The epoch the point stands for: training epochs completed at a greedy evaluation, the
    /// (1-based) training epoch on a training curve, a tenth's last epoch by tenth.
    pub epoch: u32,
    /// The mean over seeds (a fraction, for the success and collision curves).
    pub mean: f64,
    /// Lower end of the percentile-bootstrap CI over seeds.
    pub lo: f64,
    /// Upper end of the percentile-bootstrap CI over seeds.
    pub hi: f64,
}

/// The run's summary, written as `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The experiment's id: the name of its folder under `results/`.
    pub id: String,
    /// The experiment's one-line title.
    pub title: String,
    /// The run's master seed: every stream of the run derives from it.
    pub master_seed: u64,
    /// The seeds the statistics are over: every seed run but those that diverged.
    pub seeds: u32,
    /// Seeds whose learner diverged (non-finite weights or Q-values): training stopped there,
    /// and they are left out of every statistic.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub diverged: Vec<u32>,
    /// Training epochs per seed (one episode each).
    pub epochs: u32,
    /// Greedy evaluations ran after every `eval_every` epochs (and after the last).
    pub eval_every: u32,
    /// How the intervals are computed, in words ("percentile bootstrap over seeds").
    pub ci_method: String,
    /// Confidence level of every interval (e.g. 0.95).
    pub ci_level: f64,
    /// Bootstrap replicates behind the intervals that decide no criterion.
    pub bootstrap_reps: usize,
    /// Replicates behind the statistics that decide a criterion.
    pub decision_reps: usize,
    /// The paper's claims as measured on this run, in report order.
    pub claims: Vec<Claim>,
    /// Greedy success rate over seeds at each evaluated epoch.
    pub greedy_success_curve: Vec<CurvePoint>,
    /// Fraction of seeds whose greedy episode collided, at each evaluated epoch.
    pub greedy_collision_curve: Vec<CurvePoint>,
    /// With a moving obstacle: per tenth of training, the fraction of its training episodes
    /// that end in a collision with it (mean over seeds, CI); `epoch` is the tenth's last epoch.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moving_collisions_by_tenth: Vec<CurvePoint>,
    /// The final policy on held-out generated layouts, when the experiment has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heldout: Option<HeldoutSummary>,
    /// The same claims measured on the confirmation run and on each control.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variants: Vec<VariantSummary>,
    /// The learning curve's lower panel (not in `summary.json`: only the figure draws it).
    #[serde(skip)]
    pub training: TrainingCurves,
    /// Where the Q-map figure freezes each mover (world frame, m): empty without movers or
    /// without Q maps (not in `summary.json`).
    #[serde(skip)]
    pub q_map_movers: Vec<V2>,
}

/// Per training epoch, the fraction of the trailing [`TRAIN_WINDOW`] training episodes that end
/// each way, mean over seeds with CIs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainingCurves {
    /// Reaching the target.
    pub goals: Vec<CurvePoint>,
    /// Any collision.
    pub collisions: Vec<CurvePoint>,
    /// A collision with a moving obstacle (empty without movers).
    pub moving: Vec<CurvePoint>,
}

/// The claims of one variant of the experiment (its confirmation run, or a control).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantSummary {
    /// The variant's name in the experiment file.
    pub name: String,
    /// A confirmation run (a master seed never used while choosing parameters) or a control
    /// (the experiment changed so that its claims should fail).
    pub kind: VariantKind,
    /// What it is for.
    pub why: String,
    /// The variant's own master seed.
    pub master_seed: u64,
    /// The seeds its statistics are over (those that did not diverge).
    pub seeds: u32,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    /// Its seeds whose learner diverged, left out of its numbers.
    pub diverged: Vec<u32>,
    /// The same claims as the experiment's, measured on the variant.
    pub claims: Vec<Claim>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Its final policy on the held-out layouts, when the experiment has them.
    pub heldout: Option<HeldoutSummary>,
}

/// Rounds to 6 decimals so that the JSON reads cleanly (the CSVs keep the raw values).
fn r6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then(|| r6(x))
}

/// The bootstrap streams of a summary of `plan`: one per statistic ([`Stat`]), so adding a
/// statistic never shifts another's interval.
pub(crate) fn streams(plan: &Plan) -> Streams {
    Streams::new(plan.master_seed, plan.bootstrap.resampling)
}

/// The bootstrap CI of `f` over `xs`, on statistic `k`'s stream.
fn ci(plan: &Plan, s: &Streams, k: Stat, xs: &[f64], f: impl Statistic) -> Ci {
    bootstrap_ci(xs, f, &plan.bootstrap, &mut s.rng(k))
}

/// `ci` with the replicates of a statistic that decides a criterion (`stats.decision_reps`).
fn decided_ci(plan: &Plan, s: &Streams, k: Stat, xs: &[f64], f: impl Statistic) -> Ci {
    bootstrap_ci(xs, f, &plan.bootstrap.for_decisions(), &mut s.rng(k))
}

fn indicator(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Fraction of `episodes` for which `pred` holds.
fn rate(episodes: &[EpisodeStats], pred: impl Fn(&EpisodeStats) -> bool) -> f64 {
    episodes.iter().filter(|e| pred(e)).count() as f64 / episodes.len() as f64
}

fn is_goal(e: &EpisodeStats) -> bool {
    e.outcome == Outcome::Goal
}

fn hit_moving(e: &EpisodeStats) -> bool {
    e.collided_with == Some(Body::Moving)
}

/// The greedy evaluation after the last epoch `last`.
fn final_stats(s: &SeedLog, last: u32) -> Option<EpisodeStats> {
    s.eval_at(last).map(|e| e.stats)
}

/// The first evaluated epoch whose greedy episode reached the target (∞ if none did).
pub(crate) fn first_success_epoch(seed: &SeedLog) -> f64 {
    seed.eval.iter().find(|e| is_goal(&e.stats)).map_or(f64::INFINITY, |e| f64::from(e.epoch))
}

/// Per evaluated epoch, the fraction of seeds whose greedy episode satisfies `pred`, with CIs.
/// Point `i` draws on stream `stat(i)`, so the points are computed on every thread of the pool
/// with the same bytes as on one.
pub(crate) fn greedy_curve(
    plan: &Plan,
    s: &Streams,
    log: &RunLog,
    pred: impl Fn(&EpisodeStats) -> bool + Sync,
    stat: impl Fn(u32) -> Stat + Sync,
) -> Vec<CurvePoint> {
    plan.eval_epochs()
        .par_iter()
        .enumerate()
        .map(|(i, &epoch)| {
            let xs: Vec<f64> = log
                .seeds
                .iter()
                .map(|s| indicator(s.eval_at(epoch).is_some_and(|e| pred(&e.stats))))
                .collect();
            let c = ci(plan, s, stat(i as u32), &xs, Mean);
            CurvePoint { epoch, mean: r6(c.point), lo: r6(c.lo), hi: r6(c.hi) }
        })
        .collect()
}

/// Per training epoch, the fraction of training episodes in the trailing [`TRAIN_WINDOW`] epochs
/// that satisfy `pred`, averaged over seeds, with CIs over seeds.
/// The point of epoch `e` draws on stream `stat(e)` (computed in parallel, as [`greedy_curve`]).
pub(crate) fn training_curve(
    plan: &Plan,
    s: &Streams,
    log: &RunLog,
    pred: impl Fn(&EpisodeStats) -> bool + Sync,
    stat: impl Fn(u32) -> Stat + Sync,
) -> Vec<CurvePoint> {
    (1..=plan.epochs)
        .into_par_iter()
        .map(|epoch| {
            let lo = epoch.saturating_sub(TRAIN_WINDOW) as usize;
            let xs: Vec<f64> = log.seeds.iter().map(|s| rate(&s.train[lo..epoch as usize], &pred)).collect();
            let c = ci(plan, s, stat(epoch), &xs, Mean);
            CurvePoint { epoch, mean: r6(c.point), lo: r6(c.lo), hi: r6(c.hi) }
        })
        .collect()
}

/// Evaluations per window of the plateau test.
pub const PLATEAU_WINDOW: usize = 5;
/// How far below the final level a window's mean may lie and still count as the plateau.
pub const PLATEAU_TOLERANCE: f64 = 0.1;

/// The level of a learning curve over its last fifth, and the first epoch from which every
/// [`PLATEAU_WINDOW`]-point moving average falls no more than [`PLATEAU_TOLERANCE`] below it
/// (`None` if the curve is too short or never settles).
pub(crate) fn plateau(curve: &[CurvePoint]) -> (f64, Option<u32>) {
    let n = curve.len();
    let tail = (n / 5).max(1);
    let level = curve[n - tail..].iter().map(|p| p.mean).sum::<f64>() / tail as f64;
    if n < PLATEAU_WINDOW {
        return (level, None);
    }
    let ok: Vec<bool> = curve
        .windows(PLATEAU_WINDOW)
        .map(|w| w.iter().map(|p| p.mean).sum::<f64>() / PLATEAU_WINDOW as f64 >= level - PLATEAU_TOLERANCE)
        .collect();
    // The first window from which all later windows pass.
    let first = ok.iter().rposition(|&b| !b).map_or(0, |i| i + 1);
    (level, (first < ok.len()).then(|| curve[first].epoch))
}

/// Builds claims with their shared fields.
struct Claims<'a> {
    /// The seeds measured: those that did not diverge.
    n: u32,
    list: Vec<Claim>,
    /// The summary's bootstrap streams.
    streams: &'a Streams,
}

impl Claims<'_> {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        id: &str,
        paper: &str,
        measure: String,
        c: Ci,
        criterion: Option<String>,
        met: impl Into<Met>,
        detail: Option<String>,
    ) {
        let met = met.into();
        self.list.push(Claim {
            id: id.into(),
            paper: paper.into(),
            measure,
            value: finite(c.point),
            ci_lo: finite(c.lo),
            ci_hi: finite(c.hi),
            n: self.n,
            criterion,
            met: met.0,
            inconclusive: met.1,
            detail,
        });
    }
}

/// A claim's verdict: met or not (or no criterion), and whether that is within Monte-Carlo
/// error of the resampling.
struct Met(Option<bool>, bool);

impl From<Option<bool>> for Met {
    fn from(m: Option<bool>) -> Met {
        Met(m, false)
    }
}

impl From<Decision> for Met {
    fn from(d: Decision) -> Met {
        match d {
            Decision::Yes => Met(Some(true), false),
            Decision::No => Met(Some(false), false),
            Decision::Inconclusive => Met(Some(false), true),
        }
    }
}

/// Measures the paper's claims for a run, and every number its figures draw. The statistics are
/// over the seeds whose learner did not diverge; the others are listed in `diverged`.
pub fn summarize(plan: &Plan, run: &RunLog) -> Summary {
    let st = streams(plan);
    let mut summary = measure(plan, run, &st);
    let healthy = run.healthy();
    let log: &RunLog = &healthy;
    let curve = |pred: fn(&EpisodeStats) -> bool, c: CurveStat| {
        training_curve(plan, &st, log, pred, |e| Stat::Curve(c, e))
    };
    summary.training = TrainingCurves {
        goals: curve(is_goal, CurveStat::TrainGoals),
        collisions: curve(|e| e.outcome == Outcome::Collision, CurveStat::TrainCollisions),
        moving: if plan.env.movers.is_empty() {
            Vec::new()
        } else {
            curve(hit_moving, CurveStat::TrainMoving)
        },
    };
    summary.q_map_movers = match run.seeds.first() {
        Some(seed0) if !seed0.q_maps.is_empty() => qmap::frozen_movers(plan, seed0),
        _ => Vec::new(),
    };
    summary
}

/// The claims, curves and held-out numbers of `summary.json`, on the streams `st`.
fn measure(plan: &Plan, run: &RunLog, st: &Streams) -> Summary {
    let healthy = run.healthy();
    let log: &RunLog = &healthy;
    let n = log.seeds.len() as u32;
    let last = plan.epochs;
    let quote = plan.spec.claim.quote.as_str();
    let target = plan.spec.claim.success_target;
    let s = st;
    let mut claims = Claims { n, list: Vec::new(), streams: s };
    let final_eval = |s: &SeedLog| final_stats(s, last);

    // The headline: greedy success after the last training epoch.
    // The learning curves' last points are the final greedy evaluation: the two final-epoch claims
    // take their numbers from there rather than bootstrapping the same fractions again.
    let greedy_success_curve =
        greedy_curve(plan, s, log, is_goal, |i| Stat::Curve(CurveStat::GreedySuccess, i));
    let greedy_collision_curve = greedy_curve(
        plan,
        s,
        log,
        |e| e.outcome == Outcome::Collision,
        |i| Stat::Curve(CurveStat::GreedyCollision, i),
    );
    let at_last = |curve: &[CurvePoint]| {
        let p = curve.last().expect("the last epoch is always evaluated");
        debug_assert_eq!(p.epoch, last);
        Ci::exact(p.mean, p.lo, p.hi, plan.bootstrap.level)
    };
    let successes = log.seeds.iter().filter(|s| final_eval(s).is_some_and(|e| is_goal(&e))).count();
    let c = at_last(&greedy_success_curve);
    claims.push(
        "final_greedy_success",
        quote,
        format!(
            "fraction of seeds whose greedy episode after {last} training epochs reaches the target without collision"
        ),
        c,
        Some(format!("≥ {target}")),
        Some(c.point >= target),
        Some(format!("{successes} of {n} seeds")),
    );

    // Whether the learned policy stays learned: every greedy evaluation in the last stretch.
    let from = last.saturating_sub(LATE_WINDOW);
    let late_evals = |s: &SeedLog| -> Vec<EpisodeStats> {
        s.eval.iter().filter(|e| e.epoch >= from).map(|e| e.stats).collect()
    };
    let late: Vec<f64> = log.seeds.iter().map(|s| rate(&late_evals(s), is_goal)).collect();
    let n_late = log.seeds.first().map_or(0, |s| late_evals(s).len());
    let c = ci(plan, claims.streams, Stat::Claim(ClaimStat::LateSuccess), &late, Mean);
    claims.push(
        "late_greedy_success",
        quote,
        format!(
            "fraction of the {n_late} greedy evaluations in epochs {from}–{last} that reach the target, mean over seeds"
        ),
        c,
        Some(format!("≥ {target}")),
        Some(c.point >= target),
        None,
    );

    // How long learning takes: the first greedy success.
    let first: Vec<f64> = log.seeds.iter().map(first_success_epoch).collect();
    let never = first.iter().filter(|x| x.is_infinite()).count();
    let c = ci(plan, claims.streams, Stat::Claim(ClaimStat::FirstSuccess), &first, Median);
    claims.push(
        "epochs_to_first_greedy_success",
        quote,
        format!(
            "median over seeds of the first evaluated epoch (every {}) whose greedy episode reaches the target; seeds that never do count as infinite",
            plan.eval_every
        ),
        c,
        None,
        None,
        Some(format!("{never} of {n} seeds never reached the target greedily within {last} epochs")),
    );

    // How long learning takes, as the paper counts it: until the learned policy works for most
    // seeds, not until one lucky success.
    let c = epochs_to_level(plan, claims.streams, log, target);
    let (criterion, met) = match plan.spec.claim.paper_epochs {
        Some(e) => (format!("CI's upper end ≤ {e} (the paper's figure)"), c.at_most(f64::from(e))),
        None => (format!("CI's upper end ≤ {last} (within the training budget)"), c.at_most(f64::from(last))),
    };
    claims.push(
        "epochs_to_success_target",
        match plan.spec.claim.paper_epochs {
            Some(_) => "After about 300 epochs of learning, the robot can avoid obstacles and get to the target point.",
            None => "After a long period of learning, the robot can successfully get to the target point.",
        },
        format!(
            "first evaluated epoch (every {}) at which the mean greedy success over seeds, averaged over that evaluation and the {} before it, reaches {target}; never = infinite",
            plan.eval_every,
            LEVEL_WINDOW - 1
        ),
        c,
        Some(criterion),
        met,
        None,
    );

    // Before learning: "the robot often collides ... without arriving at the target".
    let early = TRAIN_WINDOW.min(last) as usize;
    let early_collisions: Vec<f64> =
        log.seeds.iter().map(|s| rate(&s.train[..early], |e| e.outcome == Outcome::Collision)).collect();
    let c = ci(plan, claims.streams, Stat::Claim(ClaimStat::EarlyCollisions), &early_collisions, Mean);
    claims.push(
        "early_training_collisions",
        "At the beginning ... the robot moves randomly because the Q values are initialized at random. Thus the robot often collides with obstacles without arriving at the target point.",
        format!("fraction of the first {early} training episodes that end in a collision, mean over seeds"),
        c,
        Some("≥ 0.5 (\"often\")".into()),
        Some(c.point >= 0.5),
        None,
    );

    // After learning, the failures that remain.
    let c = at_last(&greedy_collision_curve);
    claims.push(
        "final_greedy_collision",
        "... the robot can avoid obstacles ...",
        format!("fraction of seeds whose greedy episode after {last} training epochs ends in a collision"),
        c,
        None,
        None,
        None,
    );

    let moving_collisions_by_tenth =
        if plan.env.movers.is_empty() { Vec::new() } else { moving_claims(plan, log, &mut claims) };
    if plan.crossing.is_some() {
        crossing_claims(plan, log, &mut claims);
    }

    let (level, plateau) = plateau(&greedy_success_curve);
    claims.push(
        "plateau_epoch",
        "(the epoch budget) \"after a long period of learning\"",
        format!(
            "first evaluated epoch from which every window of {PLATEAU_WINDOW} evaluations of the mean greedy success curve falls no more than {PLATEAU_TOLERANCE} below its level over the last fifth of training ({level:.3})"
        ),
        Ci::exact(plateau.map_or(f64::INFINITY, f64::from), f64::NAN, f64::NAN, plan.bootstrap.level),
        None,
        None,
        Some("a point value: no CI; it describes the curve and tests nothing".into()),
    );

    Summary {
        id: plan.id.clone(),
        title: plan.title.clone(),
        master_seed: plan.master_seed,
        seeds: n,
        diverged: run.diverged(),
        epochs: last,
        eval_every: plan.eval_every,
        ci_method: "percentile bootstrap over seeds".into(),
        ci_level: plan.bootstrap.level,
        bootstrap_reps: plan.bootstrap.reps,
        decision_reps: plan.bootstrap.decision_reps,
        claims: claims.list,
        greedy_success_curve,
        greedy_collision_curve,
        moving_collisions_by_tenth,
        heldout: generalisation::summarize(plan, s, log, Stat::Heldout),
        training: TrainingCurves::default(),
        q_map_movers: Vec::new(),
        // Each variant on streams of its own: measured side by side, the same bytes.
        variants: plan
            .variants
            .par_iter()
            .zip(&run.variants)
            .map(|(v, vlog)| {
                let s = measure(&v.plan, vlog, &streams(&v.plan));
                VariantSummary {
                    name: v.name.clone(),
                    kind: v.kind,
                    why: v.why.clone(),
                    master_seed: s.master_seed,
                    seeds: s.seeds,
                    diverged: s.diverged,
                    claims: s.claims,
                    heldout: s.heldout,
                }
            })
            .collect(),
    }
}

/// Evaluations averaged by `epochs_to_level`: one greedy episode per seed and evaluation is a
/// noisy bit, and a level crossed by one lucky evaluation is not a level reached.
pub const LEVEL_WINDOW: usize = 5;

/// The first evaluated epoch at which the mean greedy success over `log`'s seeds, averaged over
/// that evaluation and the [`LEVEL_WINDOW`] − 1 before it, reaches `level` (∞ if it never does),
/// with a bootstrap CI over seeds.
fn epochs_to_level(plan: &Plan, s: &Streams, log: &RunLog, level: f64) -> Ci {
    let epochs = plan.eval_epochs();
    // Whether each seed's evaluation at each evaluated epoch reached the goal, looked up once:
    // the statistic runs once per bootstrap replicate.
    let goal: Vec<Vec<bool>> = log
        .seeds
        .iter()
        .map(|seed| epochs.iter().map(|&e| seed.eval_at(e).is_some_and(|x| is_goal(&x.stats))).collect())
        .collect();
    // The curve is built epoch by epoch and the search stops at the first window that reaches
    // the level: the epochs after it do not change the answer.
    let reached = |seeds: &[f64]| -> f64 {
        let mut curve = Vec::with_capacity(epochs.len());
        for (k, &epoch) in epochs.iter().enumerate() {
            let hits = seeds.iter().filter(|&&i| goal[i as usize][k]).count();
            curve.push(hits as f64 / seeds.len() as f64);
            if curve.len() >= LEVEL_WINDOW && mean(&curve[curve.len() - LEVEL_WINDOW..]) >= level {
                return f64::from(epoch);
            }
        }
        f64::INFINITY
    };
    let index: Vec<f64> = (0..log.seeds.len()).map(|i| i as f64).collect();
    decided_ci(plan, s, Stat::Claim(ClaimStat::EpochsToLevel), &index, reached)
}

/// The least-squares slope of `ys` against 0, 1, 2, …: the change per step.
fn slope(ys: &[f64]) -> f64 {
    let n = ys.len() as f64;
    let xm = (n - 1.0) / 2.0;
    let ym = mean(ys);
    let (num, den) = ys.iter().enumerate().fold((0.0, 0.0), |(a, b), (i, &y)| {
        let dx = i as f64 - xm;
        (a + dx * (y - ym), b + dx * dx)
    });
    num / den
}

/// Tenths of training: each the epochs (`lo .. hi`, 0-based indices into `train`) of one tenth.
fn tenths(epochs: u32) -> Vec<(usize, usize)> {
    let n = epochs as usize;
    (0..10).map(|k| (k * n / 10, (k + 1) * n / 10)).filter(|(lo, hi)| hi > lo).collect()
}

/// The claims of the crossing family: what the final policy does on the held-out encounters
/// that demand a reaction, and whether it uses what it sees.
fn crossing_claims(plan: &Plan, log: &RunLog, claims: &mut Claims<'_>) {
    let target = plan.spec.claim.success_target;
    let reference = generalisation::go_to_target(plan);
    let must: Vec<bool> = reference.iter().map(|e| e.outcome == Outcome::Collision).collect();
    let n_must = must.iter().filter(|&&m| m).count();
    let on_must = |eps: &[EpisodeStats]| -> f64 {
        let hits = eps.iter().zip(&must).filter(|(e, &m)| m && is_goal(e)).count();
        hits as f64 / n_must.max(1) as f64
    };
    let xs: Vec<f64> = log.seeds.iter().map(|s| on_must(&s.heldout)).collect();
    let c = ci(plan, claims.streams, Stat::Claim(ClaimStat::AvoidsThenArrives), &xs, Mean);
    claims.push(
        "avoids_then_arrives",
        "When the mobile robot meets the dynamic obstacle on the way to the target, it avoids the obstacle at first (Fig. 8). After avoiding the dynamic obstacle, the robot moves to the target point (Fig. 9).",
        format!(
            "fraction of the held-out encounters on which a robot driving straight at the target collides ({n_must} of {}) that the final greedy policy passes without contact and ends at the target, mean over seeds",
            must.len()
        ),
        c,
        Some(format!("≥ {target}")),
        Some(n_must > 0 && c.point >= target),
        None,
    );
    // The causal test: the same policy on the same encounters, its view of the mover replaced.
    let real = xs;
    for (k, kind) in Counterfactual::ALL.into_iter().enumerate() {
        let drops: Option<Vec<f64>> = log
            .seeds
            .iter()
            .zip(&real)
            .map(|(s, r)| s.counterfactuals.iter().find(|c| c.kind == kind).map(|c| r - on_must(&c.heldout)))
            .collect();
        let Some(drops) = drops.filter(|d| !d.is_empty()) else { continue };
        let c = decided_ci(
            plan,
            claims.streams,
            Stat::Claim(ClaimStat::CounterfactualDrop(k as u32)),
            &drops,
            Mean,
        );
        let (what, paper) = match kind {
            Counterfactual::Frozen => (
                "held at what the camera saw when the obstacle came into view",
                "... it avoids the obstacle at first ... (the policy uses where the obstacle goes)",
            ),
            Counterfactual::OtherDraw => (
                "taken from another held-out encounter's obstacle",
                "... it avoids the obstacle at first ... (the policy uses what it sees of this obstacle)",
            ),
        };
        claims.push(
            &format!("{}_drop", kind.as_str()),
            paper,
            format!(
                "drop in `avoids_then_arrives` when the policy's obstacle percepts are {what} (the real obstacle moves as before), paired per seed, mean over seeds"
            ),
            c,
            Some("> 0 (CI above 0)".into()),
            c.above(0.0),
            None,
        );
    }
}

/// The claims of the dynamic experiment (Fig. 8 and 9); returns the collisions with the moving
/// obstacle per tenth of training.
fn moving_claims(plan: &Plan, log: &RunLog, claims: &mut Claims<'_>) -> Vec<CurvePoint> {
    let last = plan.epochs;
    let n = claims.n;
    // Collisions with the moving obstacle, tenth by tenth of training, and their trend: the
    // least-squares slope over the tenths of each seed's rates. Early on the exploring robot
    // mostly hits a wall before it gets near the obstacle, so the curve may first rise; "less and
    // less" asks for a falling trend over the whole of training.
    let parts = tenths(last);
    let rates: Vec<Vec<f64>> = log
        .seeds
        .iter()
        .map(|s| {
            parts.iter().map(|&(lo, hi)| rate(&s.train[lo..hi.min(s.train.len())], hit_moving)).collect()
        })
        .collect();
    let by_tenth: Vec<CurvePoint> = parts
        .iter()
        .enumerate()
        .map(|(k, &(_, hi))| {
            let xs: Vec<f64> = rates.iter().map(|r| r[k]).collect();
            let c = ci(plan, claims.streams, Stat::Curve(CurveStat::MovingByTenth, k as u32), &xs, Mean);
            CurvePoint { epoch: hi as u32, mean: r6(c.point), lo: r6(c.lo), hi: r6(c.hi) }
        })
        .collect();
    let slopes: Vec<f64> = rates.iter().map(|r| slope(r)).collect();
    let c = decided_ci(plan, claims.streams, Stat::Claim(ClaimStat::MovingTrend), &slopes, Mean);
    let shown: Vec<String> = by_tenth.iter().map(|p| format!("{:.3}", p.mean)).collect();
    claims.push(
        "moving_collisions_fall",
        "With the learning goes on, the robot collides with the dynamic obstacles less and less.",
        format!(
            "trend of the fraction of training episodes ending in a collision with the moving obstacle over the {} tenths of training: least-squares slope per tenth, mean over seeds",
            parts.len()
        ),
        c,
        Some("< 0 (CI below 0)".into()),
        c.below(0.0),
        Some(format!("by tenth: {}", shown.join(", "))),
    );

    // Fig. 8 then Fig. 9. Arriving without a collision already implies passing the obstacle, and
    // a learner blind to it can learn a detour that misses it at most phases (experiments
    // fig8_blind), so arrival alone does not show avoidance. What the paper's sentence adds is the
    // encounter: the robot meets the obstacle, turns away, then goes on to the target.
    let target = plan.spec.claim.success_target;
    // How the learned robot avoids: by meeting the obstacle and turning away, as in Fig. 8 (it
    // comes within the range at which eq. 7 responds), or by a detour that never lets it near.
    let sense = plan.env.reward.dynamic_sense_range;
    let reach = sense - plan.env.robot.radius - plan.env.movers[0].radius;
    let final_eval = |s: &SeedLog| final_stats(s, last);
    let met: Vec<f64> = log
        .seeds
        .iter()
        .map(|s| indicator(final_eval(s).is_some_and(|e| is_goal(&e) && e.min_moving_gap <= reach)))
        .collect();
    let c = ci(plan, claims.streams, Stat::Claim(ClaimStat::MeetsAvoidsArrives), &met, Mean);
    claims.push(
        "meets_avoids_arrives",
        "When the mobile robot meets the dynamic obstacle on the way to the target, it avoids the obstacle at first (Fig. 8). After avoiding the dynamic obstacle, the robot moves to the target point (Fig. 9).",
        format!(
            "fraction of seeds whose greedy episode after {last} epochs comes within eq. 7's sensing range ({sense} m centre to centre) of the obstacle, passes it without contact, then reaches the target"
        ),
        c,
        Some(format!("≥ {target}")),
        Some(c.point >= target),
        Some(format!("{} of {n} seeds", met.iter().filter(|&&x| x > 0.0).count())),
    );

    // How close the learned robot passes: the closest approach of each final greedy episode that
    // reached the target.
    let gaps: Vec<f64> =
        log.seeds.iter().filter_map(final_eval).filter(is_goal).map(|e| e.min_moving_gap).collect();
    let c = ci(plan, claims.streams, Stat::Claim(ClaimStat::ClosestApproach), &gaps, Median);
    claims.push(
        "closest_approach",
        "... it avoids the obstacle at first ...",
        format!(
            "median gap (m) between the robot's and the obstacle's discs at their closest, over the final greedy episodes that reach the target ({} seeds)",
            gaps.len()
        ),
        c,
        None,
        None,
        None,
    );
    by_tenth
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(means: &[f64]) -> Vec<CurvePoint> {
        means
            .iter()
            .enumerate()
            .map(|(i, &m)| CurvePoint { epoch: 10 * i as u32, mean: m, lo: m, hi: m })
            .collect()
    }

    #[test]
    fn slope_and_tenths_hand_computed() {
        // y = 0.5 − 0.1·x over x = 0..4: slope −0.1 exactly; a rise then a fall of the same size
        // has slope 0.
        assert!((slope(&[0.5, 0.4, 0.3, 0.2, 0.1]) + 0.1).abs() < 1e-15);
        assert!(slope(&[0.0, 1.0, 0.0]).abs() < 1e-15);
        // 25 epochs in tenths: 2 or 3 epochs each, covering 0..25 without gaps.
        let t = tenths(25);
        assert_eq!(t.len(), 10);
        assert_eq!(t[0], (0, 2));
        assert_eq!(t[9], (22, 25));
        assert!(t.windows(2).all(|w| w[0].1 == w[1].0));
        // Fewer epochs than tenths: only the non-empty ones.
        assert_eq!(tenths(3), vec![(0, 1), (1, 2), (2, 3)]);
    }

    #[test]
    fn plateau_hand_computed() {
        // Ten points; the last fifth (2 points) averages 0.9. Windows of 5 from index 0: means
        // 0.2, 0.36, 0.52, 0.68, 0.84, 0.9: the first passing window (≥ 0.8) starts at index 4.
        let c = curve(&[0.0, 0.0, 0.0, 0.2, 0.8, 0.8, 1.0, 0.8, 0.9, 0.9]);
        let (level, p) = plateau(&c);
        assert!((level - 0.9).abs() < 1e-12);
        assert_eq!(p, Some(40));
        // A late dip moves the plateau past it: the level is 1.0 (threshold 0.9); every window that
        // holds one of the zeros at indices 6 and 7 averages ≤ 0.8, the last such starts at 7, so
        // the plateau starts at index 8.
        let c = curve(&[0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!(plateau(&c).1, Some(80));
        assert_eq!(plateau(&curve(&[0.5, 0.5])).1, None);
    }
}
