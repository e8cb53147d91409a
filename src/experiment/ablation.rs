//! Ablations as data: one base experiment (the paper's configuration as we run it) and conditions
//! that override only the knobs they study. Every condition is validated into an ordinary `Plan`
//! and runs through the one loop, on the same seeds (common random numbers); the comparison uses
//! `stats` on the (seeds × conditions) matrix of per-seed scores.

use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::generalisation::{self, success_rates, HeldoutSummary};
use super::log::{RunLog, SeedLog};
use super::run::run_seed;
use super::spec::{self, ExperimentSpec, Overrides, Plan, SpecError};
use super::summary::{first_success_epoch, greedy_curve, training_curve, CurvePoint, LATE_WINDOW};
use crate::seed::{ConditionCurveStat, ConditionStat, Stat, Streams, MAX_CONDITIONS};
use crate::sim::env::Outcome;
use crate::stats::{
    bootstrap_ci, mean, median, probability_of_improvement, stratified_bootstrap_ci, two_sample_bootstrap_ci,
    Ci, Comparison, Iqm, Mean, Median,
};
use crate::work::{self as units, compute_all, UnitKey, Work};

/// An ablation file as written.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AblationSpec {
    /// The ablation's id: the name of its folder under `results/`.
    pub id: String,
    /// A one-line title for the report and the figures.
    pub title: String,
    /// The experiment every condition starts from, relative to this file.
    pub ablation_of: String,
    /// The question the ablation answers, in a sentence.
    pub question: String,
    /// The condition the others are compared with (by name): the paper's configuration.
    pub reference: String,
    /// The conditions compared, in output order (2 to [`MAX_CONDITIONS`], names unique).
    pub conditions: Vec<ConditionSpec>,
}

/// One condition: a name and the keys it changes (a partial experiment file).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ConditionSpec {
    /// The condition's name, unique within the file.
    pub name: String,
    #[serde(default)]
    /// Keys of the base experiment it overrides, merged over it table by table (a key here
    /// replaces the base's; tables merge key by key); empty: the base itself.
    pub set: toml::Table,
}

/// A validated ablation.
#[derive(Clone, Debug, PartialEq)]
pub struct AblationPlan {
    /// The ablation's id (its results folder).
    pub id: String,
    /// The ablation's one-line title.
    pub title: String,
    /// The question it answers, in a sentence.
    pub question: String,
    /// Index of the reference condition.
    pub reference: usize,
    /// Each condition's name and plan.
    pub conditions: Vec<(String, Plan)>,
    /// The file as written (kept for the resolved `config.toml`).
    pub spec: AblationSpec,
}

/// Whether the file at `path` is an ablation (it names `ablation_of`).
pub fn is_ablation(path: &Path) -> bool {
    spec::read_table(path).map(|t| t.contains_key("ablation_of")).unwrap_or(false)
}

/// Reads and validates an ablation file. Errors name the file, the condition and the key.
pub fn load(path: &Path, overrides: &Overrides) -> Result<AblationPlan, SpecError> {
    from_table(spec::read_table(path)?, path, overrides)
}

/// Validates an ablation file already parsed into `table` (read from `path`).
pub(crate) fn from_table(
    table: toml::Table,
    path: &Path,
    overrides: &Overrides,
) -> Result<AblationPlan, SpecError> {
    let key_error =
        |key: &str, message: String| SpecError::Key { file: path.to_owned(), key: key.into(), message };
    let a: AblationSpec = spec::deserialize(table, path)?;
    if a.conditions.len() < 2 || a.conditions.len() > MAX_CONDITIONS {
        return Err(key_error(
            "conditions",
            format!("needs 2 to {MAX_CONDITIONS} conditions (got {})", a.conditions.len()),
        ));
    }
    let base_path = path.parent().unwrap_or(Path::new(".")).join(&a.ablation_of);
    // A condition is the base experiment itself, without its confirmation run and controls.
    let base = spec::without_variants(spec::read_table(&base_path)?);
    let mut conditions = Vec::new();
    for (i, c) in a.conditions.iter().enumerate() {
        if a.conditions[..i].iter().any(|o| o.name == c.name) {
            return Err(key_error(&format!("conditions[{i}].name"), format!("{:?} is used twice", c.name)));
        }
        let mut t = base.clone();
        spec::merge(&mut t, c.set.clone());
        let plan = spec::plan_from_table(t, path, overrides).map_err(|e| match e {
            SpecError::Key { file, key, message } => {
                SpecError::Key { file, key: format!("conditions[{i}] ({}): {key}", c.name), message }
            }
            other => other,
        })?;
        conditions.push((c.name.clone(), plan));
    }
    let reference = a
        .conditions
        .iter()
        .position(|c| c.name == a.reference)
        .ok_or_else(|| key_error("reference", format!("names no condition ({:?})", a.reference)))?;
    // The conditions are compared on one scope of bootstrap streams (paired): they share the
    // reference's master seed and statistics settings.
    let same = |p: &Plan, r: &Plan| p.master_seed == r.master_seed && p.spec.stats == r.spec.stats;
    if let Some(i) = conditions.iter().position(|(_, p)| !same(p, &conditions[reference].1)) {
        return Err(key_error(
            &format!("conditions[{i}] ({})", conditions[i].0),
            "a condition may not change run.master_seed or [stats]: the conditions are compared on the same seeds and bootstrap streams".into(),
        ));
    }
    // Compared on held-out layouts, every condition must meet the same ones.
    let heldout = |p: &Plan| p.generalisation.as_ref().map(|g| g.heldout.clone());
    let want = heldout(&conditions[reference].1);
    if let Some(i) = conditions.iter().position(|(_, p)| heldout(p) != want) {
        return Err(key_error(
            &format!("conditions[{i}] ({}): generalisation", conditions[i].0),
            "every condition must be evaluated on the reference's held-out layouts".into(),
        ));
    }
    Ok(AblationPlan {
        id: a.id.clone(),
        title: a.title.clone(),
        question: a.question.clone(),
        reference,
        conditions,
        spec: a,
    })
}

/// The resolved ablation, as `config.toml` holds it: every condition's full experiment.
#[derive(Clone, Debug, Serialize)]
pub struct ResolvedAblation<'a> {
    /// The ablation's id.
    pub id: &'a str,
    /// The ablation's title.
    pub title: &'a str,
    /// The question it answers.
    pub question: &'a str,
    /// The reference condition's name.
    pub reference: &'a str,
    /// Every condition, in the plan's order.
    pub conditions: Vec<ResolvedCondition<'a>>,
}

/// One condition of a [`ResolvedAblation`]: its name and the full experiment it runs.
#[derive(Clone, Debug, Serialize)]
pub struct ResolvedCondition<'a> {
    /// The condition's name.
    pub name: &'a str,
    /// The base experiment with the condition's keys merged in and the command-line overrides applied.
    pub experiment: &'a ExperimentSpec,
}

impl AblationPlan {
    /// The ablation as it ran, every condition spelled out in full, for `config.toml`.
    pub fn resolved(&self) -> ResolvedAblation<'_> {
        ResolvedAblation {
            id: &self.id,
            title: &self.title,
            question: &self.question,
            reference: &self.conditions[self.reference].0,
            conditions: self
                .conditions
                .iter()
                .map(|(name, p)| ResolvedCondition { name, experiment: &p.spec })
                .collect(),
        }
    }
}

/// Runs every condition through the one loop (all their seeds in parallel; the result does not
/// depend on the thread count).
pub fn run_all(plan: &AblationPlan, progress: &(dyn Fn() + Sync)) -> Vec<RunLog> {
    plan.logs(compute_all(plan, progress))
}

/// An ablation's work units: every seed of every condition, condition by condition.
impl Work for AblationPlan {
    type Unit = SeedLog;
    fn units(&self) -> Vec<UnitKey> {
        self.conditions.iter().flat_map(|(_, p)| p.units()).collect()
    }
    fn episodes(&self, u: usize) -> u64 {
        u64::from(self.conditions[self.locate(u).0].1.epochs)
    }
    fn compute(&self, u: usize, progress: &(dyn Fn() + Sync)) -> SeedLog {
        let (c, seed) = self.locate(u);
        run_seed(&self.conditions[c].1, seed, progress)
    }
    fn together(&self, u: usize) -> Option<(usize, usize)> {
        let c = self.locate(u).0;
        super::lockstep::laneable(&self.conditions[c].1).then_some((c, crate::lane::WIDTH))
    }
    fn compute_together(&self, us: &[usize], progress: &(dyn Fn() + Sync)) -> Vec<SeedLog> {
        let seeds = us.iter().map(|&u| self.locate(u)).map(|(c, seed)| (&self.conditions[c].1, seed));
        super::run::seeds_together(seeds, progress)
    }
}

impl AblationPlan {
    /// The condition and seed of unit `u`.
    fn locate(&self, u: usize) -> (usize, u32) {
        units::locate(self.conditions.iter().map(|(_, p)| p.seeds), u)
    }

    /// Each condition's run log, from every unit in unit order.
    pub fn logs(&self, units: Vec<SeedLog>) -> Vec<RunLog> {
        let mut units = units.into_iter();
        self.conditions
            .iter()
            .map(|(_, p)| RunLog {
                seeds: units.by_ref().take(p.seeds as usize).collect(),
                variants: Vec::new(),
            })
            .collect()
    }
}

/// One condition's numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionSummary {
    /// The condition's name.
    pub name: String,
    /// Whether this is the reference condition.
    pub reference: bool,
    /// Seeds whose learner diverged: left out of every number of the condition.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub diverged: Vec<u32>,
    /// Interquartile mean of the per-seed score, with a stratified-bootstrap CI.
    pub iqm: Interval,
    /// Mean of the per-seed score (rounded to 6 decimals).
    pub mean: f64,
    /// Median of the per-seed score (rounded to 6 decimals).
    pub median: f64,
    /// P(this condition's score > the reference's) over seed pairs, with a CI; `None` for the
    /// reference itself.
    pub poi_vs_reference: Option<Interval>,
    /// What that CI says, against ½: better, worse, indistinguishable, or inconclusive when a CI
    /// end lies within Monte-Carlo error of ½; `None` for the reference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vs_reference: Option<Comparison>,
    /// Greedy success after the last epoch: fraction of seeds, with a CI.
    pub final_success: Interval,
    /// Median first evaluated epoch with a greedy success (∞ = never), with a CI.
    pub epochs_to_first_success: Interval,
    /// Seeds with no greedy success at any evaluation.
    pub never_succeeded: usize,
    /// The final policy on held-out generated layouts, when the experiment has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heldout: Option<HeldoutSummary>,
}

/// The ablation's summary, written as `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AblationSummary {
    /// The ablation's id.
    pub id: String,
    /// The ablation's title.
    pub title: String,
    /// The question it answers.
    pub question: String,
    /// What the per-seed score is.
    pub score: String,
    /// Seeds per condition (the reference's count; every condition runs the same seeds).
    pub seeds: u32,
    /// Confidence level of every interval (e.g. 0.95).
    pub ci_level: f64,
    /// Bootstrap replicates behind the intervals other than the probabilities of improvement.
    pub bootstrap_reps: usize,
    /// Replicates behind the probabilities of improvement (they decide the answer).
    pub decision_reps: usize,
    /// One summary per condition, in the plan's order.
    pub conditions: Vec<ConditionSummary>,
    /// One sentence, generated from the numbers: which conditions differ from the reference.
    pub answer: String,
    /// Greedy success curve of each condition, in condition order.
    pub curves: Vec<Vec<CurvePoint>>,
    /// Each condition's training collisions per epoch, mean over seeds with CIs: the learning
    /// curve's lower panel (not in `summary.json`: only the figure draws it).
    #[serde(skip)]
    pub training_collision_curves: Vec<Vec<CurvePoint>>,
}

/// The per-seed score: the fraction of greedy evaluations in the last `LATE_WINDOW` epochs that
/// reach the target.
pub(crate) fn late_success(log: &RunLog, epochs: u32) -> Vec<f64> {
    let from = epochs.saturating_sub(LATE_WINDOW);
    log.seeds
        .iter()
        .map(|s| {
            let evals: Vec<_> = s.eval.iter().filter(|e| e.epoch >= from).collect();
            evals.iter().filter(|e| e.stats.outcome == Outcome::Goal).count() as f64 / evals.len() as f64
        })
        .collect()
}

/// A CI as JSON holds it: numbers rounded to 6 decimals; `None` for a value that is not finite
/// (a median over seeds that mostly never succeeded, or an unbounded upper end).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// The statistic on the observed (not resampled) data.
    pub point: Option<f64>,
    /// The lower end: the `(1 − level)/2` quantile of the bootstrap replicates.
    pub lo: Option<f64>,
    /// The upper end: the `(1 + level)/2` quantile (`None` when unbounded, e.g. a median epoch
    /// of ∞).
    pub hi: Option<f64>,
}

fn r6(c: Ci) -> Interval {
    let r = |x: f64| x.is_finite().then(|| (x * 1e6).round() / 1e6);
    Interval { point: r(c.point), lo: r(c.lo), hi: r(c.hi) }
}

/// Compares the conditions, each over its seeds that did not diverge (the others are listed in
/// the condition's `diverged`).
pub fn summarize(plan: &AblationPlan, runs: &[RunLog]) -> AblationSummary {
    let healthy: Vec<_> = runs.iter().map(RunLog::healthy).collect();
    let logs = &healthy[..];
    let reference = &plan.conditions[plan.reference].1;
    let cfg = reference.bootstrap;
    // One scope of streams: the conditions share the reference's master seed and statistics
    // settings (`load` refuses a condition that changes them).
    let st = Streams::new(reference.master_seed, cfg.resampling);
    // With held-out layouts the question is generalisation, and the score is the held-out
    // success rate; otherwise late greedy success on the experiment's own layout.
    let heldout = reference.generalisation.is_some();
    let scores: Vec<Vec<f64>> = plan
        .conditions
        .iter()
        .zip(logs)
        .map(|((_, p), log)| if heldout { success_rates(log) } else { late_success(log, p.epochs) })
        .collect();
    let ref_scores = &scores[plan.reference];
    // Each condition on streams of its own: measured side by side, the same bytes.
    let conditions: Vec<ConditionSummary> = plan
        .conditions
        .par_iter()
        .zip(logs)
        .zip(&scores)
        .enumerate()
        .map(|(k, (((name, p), log), xs))| {
            let condition = k as u32;
            let stat = |stat: ConditionStat| Stat::Condition { condition, stat };
            let mut rng = st.rng(stat(ConditionStat::Iqm));
            let iqm_ci = stratified_bootstrap_ci(std::slice::from_ref(xs), Iqm, &cfg, &mut rng);
            let poi = (k != plan.reference).then(|| {
                let mut rng = st.rng(stat(ConditionStat::Improvement));
                two_sample_bootstrap_ci(
                    xs,
                    ref_scores,
                    probability_of_improvement,
                    &cfg.for_decisions(),
                    &mut rng,
                )
            });
            let fin: Vec<f64> = log
                .seeds
                .iter()
                .map(|s| {
                    if s.eval_at(p.epochs).is_some_and(|e| e.stats.outcome == Outcome::Goal) {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect();
            let mut rng = st.rng(stat(ConditionStat::FinalSuccess));
            let final_success = bootstrap_ci(&fin, Mean, &cfg, &mut rng);
            let first: Vec<f64> = log.seeds.iter().map(first_success_epoch).collect();
            let mut rng = st.rng(stat(ConditionStat::FirstSuccess));
            let epochs_ci = bootstrap_ci(&first, Median, &cfg, &mut rng);
            ConditionSummary {
                name: name.clone(),
                reference: k == plan.reference,
                iqm: r6(iqm_ci),
                mean: (mean(xs) * 1e6).round() / 1e6,
                median: (median(xs) * 1e6).round() / 1e6,
                poi_vs_reference: poi.map(r6),
                vs_reference: poi.map(|c| Comparison::of(c.above(0.5), c.below(0.5))),
                final_success: r6(final_success),
                epochs_to_first_success: r6(epochs_ci),
                never_succeeded: first.iter().filter(|x| x.is_infinite()).count(),
                heldout: generalisation::summarize(p, &st, log, |m| stat(ConditionStat::Heldout(m))),
                diverged: runs[k].diverged(),
            }
        })
        .collect();
    let curves = plan
        .conditions
        .iter()
        .zip(logs)
        .enumerate()
        .map(|(k, ((_, p), log))| {
            let (condition, curve) = (k as u32, ConditionCurveStat::GreedySuccess);
            greedy_curve(
                p,
                &st,
                log,
                |e| e.outcome == Outcome::Goal,
                |point| Stat::ConditionCurve { condition, curve, point },
            )
        })
        .collect();
    // The lower panel of the learning-curve figure.
    let training_collision_curves = plan
        .conditions
        .iter()
        .zip(logs)
        .enumerate()
        .map(|(k, ((_, p), log))| {
            let (condition, curve) = (k as u32, ConditionCurveStat::TrainCollisions);
            training_curve(
                p,
                &st,
                log,
                |e| e.outcome == Outcome::Collision,
                |point| Stat::ConditionCurve { condition, curve, point },
            )
        })
        .collect();
    let answer = answer(&conditions);
    AblationSummary {
        id: plan.id.clone(),
        title: plan.title.clone(),
        question: plan.question.clone(),
        score: if heldout {
            format!(
                "per seed: the fraction of the {} held-out generated layouts that the final greedy policy reaches without collision",
                reference.generalisation.as_ref().map_or(0, |g| g.heldout.len())
            )
        } else {
            format!(
                "per seed: the fraction of greedy evaluations in the last {LATE_WINDOW} training epochs that reach the target without collision"
            )
        },
        seeds: reference.seeds,
        ci_level: cfg.level,
        bootstrap_reps: cfg.reps,
        decision_reps: cfg.decision_reps,
        conditions,
        answer,
        curves,
        training_collision_curves,
    }
}

/// The generated one-sentence answer: the conditions whose probability of improvement over the
/// reference has a CI that excludes ½, better or worse, and those too close to call (a CI end
/// within Monte-Carlo error of ½), so that no word depends on the resampling draw.
pub(crate) fn answer(conditions: &[ConditionSummary]) -> String {
    let reference = conditions.iter().find(|c| c.reference).map_or("the reference", |c| c.name.as_str());
    let named = |want: Comparison| -> Vec<&str> {
        conditions.iter().filter(|c| c.vs_reference == Some(want)).map(|c| c.name.as_str()).collect()
    };
    let (better, worse, close) =
        (named(Comparison::Better), named(Comparison::Worse), named(Comparison::Inconclusive));
    let list = |v: &[&str]| v.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
    let others = conditions.len() - 1 - better.len() - worse.len() - close.len();
    let rest = match (others > 0, close.is_empty()) {
        (true, true) => "; the others are indistinguishable from it".to_owned(),
        (true, false) => format!(
            "; too close to call at this number of resamples (a CI end within Monte-Carlo error of ½): {}; the others are indistinguishable from it",
            list(&close)
        ),
        (false, false) => format!(
            "; too close to call at this number of resamples (a CI end within Monte-Carlo error of ½): {}",
            list(&close)
        ),
        (false, true) => String::new(),
    };
    let diverged: Vec<String> = conditions
        .iter()
        .filter(|c| !c.diverged.is_empty())
        .map(|c| format!("`{}` ({})", c.name, c.diverged.len()))
        .collect();
    let comparison = match (better.is_empty(), worse.is_empty()) {
        (true, true) if close.is_empty() => format!(
            "No condition differs from `{reference}` at this number of seeds: every probability-of-improvement CI contains ½."
        ),
        (true, true) => format!("No condition is shown to differ from `{reference}`{rest}."),
        (false, true) => format!("Better than `{reference}`: {}{rest}.", list(&better)),
        (true, false) => format!("Worse than `{reference}`: {}{rest}.", list(&worse)),
        (false, false) => format!("Better than `{reference}`: {}; worse: {}{rest}.", list(&better), list(&worse)),
    };
    if diverged.is_empty() {
        comparison
    } else {
        format!("{comparison} Seeds that diverged and are left out: {}.", diverged.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cond(name: &str, poi: Option<(f64, f64)>) -> ConditionSummary {
        let ci = |p: f64| Interval { point: Some(p), lo: Some(p), hi: Some(p) };
        ConditionSummary {
            name: name.into(),
            reference: poi.is_none(),
            iqm: ci(0.5),
            mean: 0.5,
            median: 0.5,
            poi_vs_reference: poi.map(|(lo, hi)| Interval {
                point: Some(0.5 * (lo + hi)),
                lo: Some(lo),
                hi: Some(hi),
            }),
            vs_reference: poi.map(|(lo, hi)| {
                let c = Ci::exact(0.5 * (lo + hi), lo, hi, 0.95);
                Comparison::of(c.above(0.5), c.below(0.5))
            }),
            final_success: ci(0.5),
            epochs_to_first_success: ci(10.0),
            never_succeeded: 0,
            heldout: None,
            diverged: Vec::new(),
        }
    }

    #[test]
    fn the_answer_names_only_conditions_whose_poi_ci_excludes_a_half() {
        let cs = vec![
            cond("paper", None),
            cond("a", Some((0.55, 0.9))),
            cond("b", Some((0.1, 0.45))),
            cond("c", Some((0.4, 0.7))),
        ];
        assert_eq!(
            answer(&cs),
            "Better than `paper`: `a`; worse: `b`; the others are indistinguishable from it."
        );
        let cs = vec![cond("paper", None), cond("c", Some((0.4, 0.7)))];
        assert!(answer(&cs).starts_with("No condition differs from `paper`"));
        let cs = vec![cond("paper", None), cond("b", Some((0.1, 0.45)))];
        assert_eq!(answer(&cs), "Worse than `paper`: `b`.");
        // A CI end whose Monte-Carlo band straddles ½ decides nothing.
        let mut close = cond("d", Some((0.51, 0.8)));
        let c = Ci { lo_band: (0.49, 0.53), ..Ci::exact(0.65, 0.51, 0.8, 0.95) };
        close.vs_reference = Some(Comparison::of(c.above(0.5), c.below(0.5)));
        assert_eq!(close.vs_reference, Some(Comparison::Inconclusive));
        let cs = vec![cond("paper", None), cond("a", Some((0.55, 0.9))), close];
        assert_eq!(
            answer(&cs),
            "Better than `paper`: `a`; too close to call at this number of resamples (a CI end within Monte-Carlo error of ½): `d`."
        );
    }
}
