//! Generalisation metrics: how the final greedy policy does on held-out generated layouts, whose
//! seeds never overlap the training layouts' (as in CrowdNav's test split). Each metric is first
//! a per-seed value over the held-out episodes, then a mean over seeds with a bootstrap CI.

use serde::{Deserialize, Serialize};

use super::log::{EpisodeStats, RunLog};
use super::run::{heldout_episode, Policy};
use super::spec::Plan;
use crate::agent::controller::Controller;
use crate::seed::{Stat, Streams};
use crate::sim::env::Env;
use crate::sim::env::Outcome;
use crate::stats::{bootstrap_ci, mean, BootstrapConfig, Ci, Mean};

/// One metric over seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldoutMetric {
    /// The metric's key in the outputs: `success`, `collision`, `timeout`, `time_to_goal_s`,
    /// `path_length_m`, `min_clearance_m` (and `success_must_react` in a baselines row).
    pub name: String,
    /// What a seed's value is.
    pub measure: String,
    /// Units (seeds, or a controller's episodes) with a value: one without a successful episode
    /// has no time to goal.
    pub seeds: usize,
    /// Mean over those units (rounded to 6 decimals), the point of a percentile-bootstrap CI;
    /// `None` without any unit.
    pub mean: Option<f64>,
    /// Lower end of the CI (rounded to 6 decimals); `None` without any unit.
    pub ci_lo: Option<f64>,
    /// Upper end of the CI (rounded to 6 decimals); `None` without any unit.
    pub ci_hi: Option<f64>,
    /// The interval unrounded, with its ends' Monte-Carlo bands, for decisions made when it is
    /// computed (not written out).
    #[serde(skip)]
    pub ci: Option<Ci>,
}

/// The held-out evaluation of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldoutSummary {
    /// What the held-out episodes are: "generated layouts" or "crossing encounters".
    pub kind: String,
    /// "fixed" (trained on the experiment's own layout) or "generated" for generated layouts;
    /// "a fresh encounter every episode" for crossing encounters.
    pub train: String,
    /// Training layout seeds `0 .. train_layouts` (0 when training on the own layout).
    pub train_layouts: usize,
    /// Held-out layout seeds `first_seed .. first_seed + layouts`.
    pub first_seed: u64,
    /// Number of held-out layouts (or crossing encounters), each evaluated once per seed.
    pub layouts: usize,
    /// The episode metrics of [`episode_metrics`], in its order.
    pub metrics: Vec<HeldoutMetric>,
}

impl HeldoutSummary {
    /// The metric called `name`.
    pub fn metric(&self, name: &str) -> Option<&HeldoutMetric> {
        self.metrics.iter().find(|m| m.name == name)
    }
}

/// The robot that drives straight at the target and looks at nothing ([`Controller::Pursuit`]
/// with no offset) on every held-out layout, in order: the draws on which it collides are the
/// ones that demand a reaction.
pub fn go_to_target(plan: &Plan) -> Vec<EpisodeStats> {
    let Some(g) = &plan.generalisation else { return Vec::new() };
    let controller = Controller::Pursuit { offset: 0.0 };
    let mut env = Env::new(plan.env.clone());
    g.heldout
        .iter()
        .map(|(seed, l)| {
            heldout_episode(&mut env, Policy::Controller(&controller), *seed, l, None)
                .expect("a controller never diverges")
        })
        .collect()
}

/// Per-seed held-out success rate: the generalisation score of an ablation.
pub fn success_rates(log: &RunLog) -> Vec<f64> {
    log.seeds.iter().map(|s| fraction(&s.heldout, |e| e.outcome == Outcome::Goal)).collect()
}

fn fraction(eps: &[EpisodeStats], pred: impl Fn(&EpisodeStats) -> bool) -> f64 {
    eps.iter().filter(|e| pred(e)).count() as f64 / eps.len() as f64
}

/// Mean of `f` over the episodes that reached the target; NaN when none did.
fn over_successes(eps: &[EpisodeStats], f: impl Fn(&EpisodeStats) -> f64) -> f64 {
    let xs: Vec<f64> = eps.iter().filter(|e| e.outcome == Outcome::Goal).map(f).collect();
    if xs.is_empty() {
        f64::NAN
    } else {
        mean(&xs)
    }
}

/// The episode metrics over units (a unit is a trained seed's list of evaluation episodes, or
/// one episode of a controller that needs no training): each unit's value, then the mean over
/// units with a percentile-bootstrap CI. Metric `k` (its index in the list) draws on stream
/// `stat(k)` of `s`.
pub fn episode_metrics(
    plan: &Plan,
    s: &Streams,
    units: &[&[EpisodeStats]],
    stat: impl Fn(u32) -> Stat,
) -> Vec<HeldoutMetric> {
    let dt = plan.env.robot.control_step;
    type PerUnit = Box<dyn Fn(&[EpisodeStats]) -> f64>;
    let defs: [(&str, &str, PerUnit); 6] = [
        (
            "success",
            "fraction of the episodes that reach the target without collision",
            Box::new(|e| fraction(e, |x| x.outcome == Outcome::Goal)),
        ),
        (
            "collision",
            "fraction of the episodes that end in a collision",
            Box::new(|e| fraction(e, |x| x.outcome == Outcome::Collision)),
        ),
        (
            "timeout",
            "fraction of the episodes that end at the step limit",
            Box::new(|e| fraction(e, |x| x.outcome == Outcome::Timeout)),
        ),
        (
            "time_to_goal_s",
            "mean simulated time to the target over the successful episodes (s)",
            Box::new(move |e| over_successes(e, |x| f64::from(x.steps) * dt)),
        ),
        (
            "path_length_m",
            "mean path length over the successful episodes (m)",
            Box::new(|e| over_successes(e, |x| x.path_length)),
        ),
        (
            "min_clearance_m",
            "mean over the episodes of the smallest gap to any wall, obstacle or mover (m; 0 on collision)",
            Box::new(|e| mean(&e.iter().map(|x| x.min_clearance.min(x.min_moving_gap)).collect::<Vec<_>>())),
        ),
    ];
    defs.iter()
        .enumerate()
        .map(|(k, (name, measure, f))| {
            let xs: Vec<f64> = units.iter().map(|u| f(u)).collect();
            // Success decides the comparisons: it gets the decision replicates.
            let cfg = if *name == "success" { plan.bootstrap.for_decisions() } else { plan.bootstrap };
            mean_metric(s, &cfg, name, measure, &xs, stat(k as u32))
        })
        .collect()
}

/// One metric from each unit's value (non-finite values left out: a unit without a successful
/// episode has no time to goal): their mean with a percentile-bootstrap CI from stream `stat`
/// of `s`.
pub fn mean_metric(
    s: &Streams,
    cfg: &BootstrapConfig,
    name: &str,
    measure: &str,
    values: &[f64],
    stat: Stat,
) -> HeldoutMetric {
    let xs: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let r6 = |x: f64| x.is_finite().then(|| (x * 1e6).round() / 1e6);
    let ci = (!xs.is_empty()).then(|| bootstrap_ci(&xs, Mean, cfg, &mut s.rng(stat)));
    HeldoutMetric {
        name: name.into(),
        measure: measure.into(),
        seeds: xs.len(),
        mean: ci.and_then(|c| r6(c.point)),
        ci_lo: ci.and_then(|c| r6(c.lo)),
        ci_hi: ci.and_then(|c| r6(c.hi)),
        ci,
    }
}

/// The held-out metrics of a run (units: the seeds); `None` without generalisation.
/// Metric `k` draws on stream `stat(k)` of `s`.
pub fn summarize(
    plan: &Plan,
    s: &Streams,
    log: &RunLog,
    stat: impl Fn(u32) -> Stat,
) -> Option<HeldoutSummary> {
    let g = plan.generalisation.as_ref()?;
    let units: Vec<&[EpisodeStats]> = log.seeds.iter().map(|s| &s.heldout[..]).collect();
    let (kind, train) = match (&plan.spec.generalisation, &plan.crossing) {
        (Some(s), _) => ("generated layouts", s.train.as_str().to_owned()),
        (None, _) => ("crossing encounters", "a fresh encounter every episode".to_owned()),
    };
    Some(HeldoutSummary {
        kind: kind.into(),
        train,
        train_layouts: g.train.len(),
        first_seed: g.heldout.first().map_or(0, |(k, _)| *k),
        layouts: g.heldout.len(),
        metrics: episode_metrics(plan, s, &units, stat),
    })
}
