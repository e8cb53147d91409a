//! From a run's data to the numbers a reader checks: each paper claim measured with a bootstrap
//! CI over seeds, and the learning curves behind the plots. Pure: no I/O.

use serde::{Deserialize, Serialize};

use super::run::{RunLog, SeedLog};
use super::spec::Plan;
use crate::seed::{stream, Purpose};
use crate::sim::env::Outcome;
use crate::stats::{bootstrap_ci, mean, median, Ci};

/// Width of the trailing window over which training collisions are averaged for the curve.
pub const TRAIN_WINDOW: u32 = 10;

/// The last stretch of training over which the stability of the greedy policy is measured.
pub const LATE_WINDOW: u32 = 50;

/// One measured claim. Non-finite values (a median of seeds that never succeeded) are `None`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    pub id: String,
    /// What the paper says, in its words.
    pub paper: String,
    /// What we measure for it, and over what.
    pub measure: String,
    pub value: Option<f64>,
    pub ci_lo: Option<f64>,
    pub ci_hi: Option<f64>,
    /// Number of seeds.
    pub n: u32,
    /// The pass criterion, when the claim has one.
    pub criterion: Option<String>,
    pub met: Option<bool>,
    pub detail: Option<String>,
}

/// A point of a curve over seeds: mean with its CI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub epoch: u32,
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
}

/// The run's summary, written as `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub id: String,
    pub title: String,
    pub master_seed: u64,
    pub seeds: u32,
    pub epochs: u32,
    pub eval_every: u32,
    pub ci_method: String,
    pub ci_level: f64,
    pub bootstrap_reps: usize,
    pub claims: Vec<Claim>,
    /// Greedy success rate over seeds at each evaluated epoch.
    pub greedy_success_curve: Vec<CurvePoint>,
    /// Fraction of seeds whose greedy episode collided, at each evaluated epoch.
    pub greedy_collision_curve: Vec<CurvePoint>,
}

/// Rounds to 6 decimals so that the JSON reads cleanly (the CSVs keep the raw values).
fn r6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then(|| r6(x))
}

/// Bootstrap CIs draw from their own stream per statistic `k`, so adding a statistic never
/// shifts another's interval.
fn ci(plan: &Plan, k: u64, xs: &[f64], stat: impl Fn(&[f64]) -> f64) -> Ci {
    let mut rng = stream(plan.master_seed, k, Purpose::Bootstrap);
    bootstrap_ci(xs, stat, &plan.bootstrap, &mut rng)
}

fn indicator(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// The first evaluated epoch whose greedy episode reached the target (∞ if none did).
pub fn first_success_epoch(seed: &SeedLog) -> f64 {
    seed.eval
        .iter()
        .find(|e| e.stats.outcome == Outcome::Goal)
        .map_or(f64::INFINITY, |e| f64::from(e.epoch))
}

/// Per evaluated epoch, the fraction of seeds whose greedy episode ended in `outcome`, with CIs.
pub fn greedy_curve(
    plan: &Plan,
    log: &RunLog,
    outcome: Outcome,
    stream_base: u64,
) -> Vec<CurvePoint> {
    plan.eval_epochs()
        .iter()
        .enumerate()
        .map(|(i, &epoch)| {
            let xs: Vec<f64> = log
                .seeds
                .iter()
                .map(|s| indicator(s.eval_at(epoch).is_some_and(|e| e.stats.outcome == outcome)))
                .collect();
            let c = ci(plan, stream_base + i as u64, &xs, mean);
            CurvePoint {
                epoch,
                mean: r6(c.point),
                lo: r6(c.lo),
                hi: r6(c.hi),
            }
        })
        .collect()
}

/// Per training epoch, the fraction of training episodes in the trailing `TRAIN_WINDOW` epochs
/// that ended in `outcome`, averaged over seeds, with CIs over seeds.
pub fn training_curve(
    plan: &Plan,
    log: &RunLog,
    outcome: Outcome,
    stream_base: u64,
) -> Vec<CurvePoint> {
    (1..=plan.epochs)
        .map(|epoch| {
            let lo = epoch.saturating_sub(TRAIN_WINDOW) as usize;
            let xs: Vec<f64> = log
                .seeds
                .iter()
                .map(|s| {
                    let w = &s.train[lo..epoch as usize];
                    w.iter().filter(|e| e.outcome == outcome).count() as f64 / w.len() as f64
                })
                .collect();
            let c = ci(plan, stream_base + u64::from(epoch), &xs, mean);
            CurvePoint {
                epoch,
                mean: r6(c.point),
                lo: r6(c.lo),
                hi: r6(c.hi),
            }
        })
        .collect()
}

/// Measures the paper's claims for a run.
pub fn summarize(plan: &Plan, log: &RunLog) -> Summary {
    let n = plan.seeds;
    let last = plan.epochs;
    let claim_spec = &plan.spec.claim;
    let mut claims = Vec::new();

    // The headline: greedy success after the last training epoch.
    let success: Vec<f64> = log
        .seeds
        .iter()
        .map(|s| {
            indicator(
                s.eval_at(last)
                    .is_some_and(|e| e.stats.outcome == Outcome::Goal),
            )
        })
        .collect();
    let c = ci(plan, 0, &success, mean);
    let target = claim_spec.success_target;
    claims.push(Claim {
        id: "final_greedy_success".into(),
        paper: claim_spec.quote.clone(),
        measure: format!("fraction of seeds whose greedy episode after {last} training epochs reaches the target without collision"),
        value: finite(c.point),
        ci_lo: finite(c.lo),
        ci_hi: finite(c.hi),
        n,
        criterion: Some(format!("≥ {target}")),
        met: Some(c.point >= target),
        detail: Some(format!("{} of {n} seeds", success.iter().filter(|&&x| x > 0.0).count())),
    });

    // Whether the learned policy stays learned: every greedy evaluation in the last stretch.
    let from = last.saturating_sub(LATE_WINDOW);
    let late: Vec<f64> = log
        .seeds
        .iter()
        .map(|s| {
            let evals: Vec<_> = s.eval.iter().filter(|e| e.epoch >= from).collect();
            evals
                .iter()
                .filter(|e| e.stats.outcome == Outcome::Goal)
                .count() as f64
                / evals.len() as f64
        })
        .collect();
    let n_late = log
        .seeds
        .first()
        .map_or(0, |s| s.eval.iter().filter(|e| e.epoch >= from).count());
    let c = ci(plan, 4, &late, mean);
    claims.push(Claim {
        id: "late_greedy_success".into(),
        paper: claim_spec.quote.clone(),
        measure: format!(
            "fraction of the {n_late} greedy evaluations in epochs {from}–{last} that reach the target, mean over seeds"
        ),
        value: finite(c.point),
        ci_lo: finite(c.lo),
        ci_hi: finite(c.hi),
        n,
        criterion: Some(format!("≥ {target}")),
        met: Some(c.point >= target),
        detail: None,
    });

    // How long learning takes: the first greedy success.
    let first: Vec<f64> = log.seeds.iter().map(first_success_epoch).collect();
    let never = first.iter().filter(|x| x.is_infinite()).count();
    let c = ci(plan, 1, &first, median);
    claims.push(Claim {
        id: "epochs_to_first_greedy_success".into(),
        paper: claim_spec.quote.clone(),
        measure: format!(
            "median over seeds of the first evaluated epoch (every {}) whose greedy episode reaches the target; seeds that never do count as infinite",
            plan.eval_every
        ),
        value: finite(c.point),
        ci_lo: finite(c.lo),
        ci_hi: finite(c.hi),
        n,
        criterion: Some(format!("≤ {last}")),
        met: Some(c.point <= f64::from(last)),
        detail: Some(format!("{never} of {n} seeds never reached the target greedily within {last} epochs")),
    });

    // Before learning: "the robot often collides with obstacles without arriving at the target".
    let early = TRAIN_WINDOW.min(last);
    let early_collisions: Vec<f64> = log
        .seeds
        .iter()
        .map(|s| {
            s.train[..early as usize]
                .iter()
                .filter(|e| e.outcome == Outcome::Collision)
                .count() as f64
                / f64::from(early)
        })
        .collect();
    let c = ci(plan, 2, &early_collisions, mean);
    claims.push(Claim {
        id: "early_training_collisions".into(),
        paper: "At the beginning of the experiments the robot moves randomly because the Q values are initialized at random. Thus the robot often collides with obstacles without arriving at the target point.".into(),
        measure: format!("fraction of the first {early} training episodes that end in a collision, mean over seeds"),
        value: finite(c.point),
        ci_lo: finite(c.lo),
        ci_hi: finite(c.hi),
        n,
        criterion: Some("≥ 0.5 (\"often\")".into()),
        met: Some(c.point >= 0.5),
        detail: None,
    });

    // After learning, the failures that remain: collisions vs timeouts of the greedy policy.
    let final_collision: Vec<f64> = log
        .seeds
        .iter()
        .map(|s| {
            indicator(
                s.eval_at(last)
                    .is_some_and(|e| e.stats.outcome == Outcome::Collision),
            )
        })
        .collect();
    let c = ci(plan, 3, &final_collision, mean);
    claims.push(Claim {
        id: "final_greedy_collision".into(),
        paper: "... the robot can avoid obstacles ...".into(),
        measure: format!("fraction of seeds whose greedy episode after {last} training epochs ends in a collision"),
        value: finite(c.point),
        ci_lo: finite(c.lo),
        ci_hi: finite(c.hi),
        n,
        criterion: None,
        met: None,
        detail: None,
    });

    Summary {
        id: plan.id.clone(),
        title: plan.title.clone(),
        master_seed: plan.master_seed,
        seeds: n,
        epochs: last,
        eval_every: plan.eval_every,
        ci_method: "percentile bootstrap over seeds".into(),
        ci_level: plan.bootstrap.level,
        bootstrap_reps: plan.bootstrap.reps,
        claims,
        greedy_success_curve: greedy_curve(plan, log, Outcome::Goal, 1_000_000),
        greedy_collision_curve: greedy_curve(plan, log, Outcome::Collision, 2_000_000),
    }
}
