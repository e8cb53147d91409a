//! Classic planners beside the learned policies, on the same scenarios with the same metrics.
//! A baselines file names scenarios (experiment files) and controllers. On each scenario every
//! controller meets the same evaluation episodes: on the scenario's own layout, `episodes`
//! episodes whose mover phases come from their own streams; on a scenario with generalisation,
//! its held-out layouts. The learned policy is the scenario's NN-Q learner, trained seed by seed
//! through the one loop, then run greedily on the same episodes.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::generalisation::{episode_metrics, HeldoutMetric};
use super::run::{episode, heldout_episode, train_seed, Diverged, EpisodeStats, Mode, Policy, Trace};
use super::spec::{self, Overrides, Plan, SpecError};
use super::units::{self, compute_all, plan_fingerprint, UnitKey, Work};
use crate::agent::controller::Controller;
use crate::agent::planners::{Dwa, Planner, PotentialField, Vfh};
use crate::seed::{stream, Purpose};
use crate::sim::env::Env;
use crate::sim::layout::Layout;

/// A baselines file as written.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BaselinesSpec {
    pub id: String,
    pub title: String,
    /// The question the comparison answers.
    pub question: String,
    /// Experiment files, relative to this file.
    pub scenarios: Vec<String>,
    /// Evaluation episodes on a scenario's own layout (each with its own mover phases).
    pub episodes: u32,
    pub controllers: Vec<ControllerSpec>,
}

/// One controller as written; `kind` selects it.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControllerSpec {
    /// The scenario's own learner, trained, then greedy.
    Learned {
        name: String,
    },
    PotentialField {
        name: String,
        attract: f64,
        repulse: f64,
        influence: f64,
        continuous: bool,
    },
    Vfh {
        name: String,
        window: f64,
        threshold: f64,
        wide_valley: usize,
    },
    Dwa {
        name: String,
        horizon: f64,
        rollout_step: f64,
        samples: usize,
        heading_weight: f64,
        clearance_weight: f64,
        clearance_cap: f64,
        safety: f64,
        continuous: bool,
    },
    /// The paper's basic behaviours under a fixed arbitration.
    Behaviours {
        name: String,
        avoid_range: f64,
    },
}

impl ControllerSpec {
    pub fn name(&self) -> &str {
        match self {
            ControllerSpec::Learned { name }
            | ControllerSpec::PotentialField { name, .. }
            | ControllerSpec::Vfh { name, .. }
            | ControllerSpec::Dwa { name, .. }
            | ControllerSpec::Behaviours { name, .. } => name,
        }
    }
}

/// A validated controller: the learned policy, or a hand-made one.
#[derive(Clone, Debug, PartialEq)]
pub enum Contender {
    Learned,
    Fixed(Controller),
}

/// A validated baselines file.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselinesPlan {
    pub id: String,
    pub title: String,
    pub question: String,
    pub episodes: u32,
    /// Each scenario's file stem and plan.
    pub scenarios: Vec<(String, Plan)>,
    pub controllers: Vec<(String, Contender)>,
    pub spec: BaselinesSpec,
}

/// Whether the file at `path` is a baselines file (it names `controllers`).
pub fn is_baselines(path: &Path) -> bool {
    spec::read_table(path).map(|t| t.contains_key("controllers")).unwrap_or(false)
}

/// Reads and validates a baselines file; errors name the file and the key.
pub fn load(path: &Path, overrides: &Overrides) -> Result<BaselinesPlan, SpecError> {
    let table = spec::read_table(path)?;
    let fail =
        |key: &str, message: String| SpecError::Key { file: path.to_owned(), key: key.into(), message };
    let b: BaselinesSpec = spec::deserialize(table, path)?;
    if b.scenarios.is_empty() {
        return Err(fail("scenarios", "needs at least one scenario".into()));
    }
    if b.controllers.is_empty() {
        return Err(fail("controllers", "needs at least one controller".into()));
    }
    if b.episodes == 0 || b.episodes > 100_000 {
        return Err(fail("episodes", format!("must lie in [1, 100000] (got {})", b.episodes)));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut scenarios = Vec::new();
    for s in &b.scenarios {
        let p = dir.join(s);
        let plan = spec::load(&p, overrides)?;
        let stem = p.file_stem().map_or(s.clone(), |x| x.to_string_lossy().into_owned());
        scenarios.push((stem, plan));
    }
    let positive = |key: String, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(fail(&key, format!("must be a finite number > 0 (got {v})")))
        }
    };
    let mut controllers = Vec::new();
    for (i, c) in b.controllers.iter().enumerate() {
        let key = |k: &str| format!("controllers[{i}].{k}");
        if b.controllers[..i].iter().any(|o| o.name() == c.name()) {
            return Err(fail(&key("name"), format!("{:?} is used twice", c.name())));
        }
        let contender = match c {
            ControllerSpec::Learned { .. } => Contender::Learned,
            ControllerSpec::PotentialField { attract, repulse, influence, continuous, .. } => {
                Contender::Fixed(Controller::Planner(Planner::PotentialField(PotentialField {
                    attract: positive(key("attract"), *attract)?,
                    repulse: positive(key("repulse"), *repulse)?,
                    influence: positive(key("influence"), *influence)?,
                    continuous: *continuous,
                })))
            }
            ControllerSpec::Vfh { window, threshold, wide_valley, .. } => {
                let threshold = positive(key("threshold"), *threshold)?;
                if threshold >= 1.0 {
                    return Err(fail(&key("threshold"), format!("must lie in (0, 1) (got {threshold})")));
                }
                if *wide_valley == 0 {
                    return Err(fail(&key("wide_valley"), "must be ≥ 1".into()));
                }
                Contender::Fixed(Controller::Planner(Planner::Vfh(Vfh {
                    window: positive(key("window"), *window)?,
                    threshold,
                    wide_valley: *wide_valley,
                })))
            }
            ControllerSpec::Dwa {
                horizon,
                rollout_step,
                samples,
                heading_weight,
                clearance_weight,
                clearance_cap,
                safety,
                continuous,
                ..
            } => {
                if !(2..=1000).contains(samples) {
                    return Err(fail(&key("samples"), format!("must lie in [2, 1000] (got {samples})")));
                }
                if !(safety.is_finite() && *safety >= 0.0) {
                    return Err(fail(&key("safety"), format!("must be a finite number ≥ 0 (got {safety})")));
                }
                Contender::Fixed(Controller::Planner(Planner::Dwa(Dwa {
                    horizon: positive(key("horizon"), *horizon)?,
                    rollout_step: positive(key("rollout_step"), *rollout_step)?,
                    samples: *samples,
                    heading_weight: positive(key("heading_weight"), *heading_weight)?,
                    clearance_weight: positive(key("clearance_weight"), *clearance_weight)?,
                    clearance_cap: positive(key("clearance_cap"), *clearance_cap)?,
                    safety: *safety,
                    continuous: *continuous,
                })))
            }
            ControllerSpec::Behaviours { avoid_range, .. } => Contender::Fixed(Controller::FixedBehaviours {
                avoid_range: positive(key("avoid_range"), *avoid_range)?,
            }),
        };
        controllers.push((c.name().to_owned(), contender));
    }
    Ok(BaselinesPlan {
        id: b.id.clone(),
        title: b.title.clone(),
        question: b.question.clone(),
        episodes: b.episodes,
        scenarios,
        controllers,
        spec: b,
    })
}

/// One evaluation episode of a scenario.
#[derive(Clone, Copy, Debug)]
enum EvalEpisode<'a> {
    /// Episode `index` on the scenario's own layout; its mover phases come from stream `index`.
    Own(u64),
    /// A held-out generated layout.
    Heldout(u64, &'a Layout),
}

/// The scenario's evaluation episodes: its held-out layouts if it has them, else `episodes`
/// episodes on its own layout.
fn evaluation_episodes(plan: &Plan, episodes: u32) -> Vec<EvalEpisode<'_>> {
    match &plan.generalisation {
        Some(g) => g.heldout.iter().map(|(k, l)| EvalEpisode::Heldout(*k, l)).collect(),
        None => (0..u64::from(episodes)).map(EvalEpisode::Own).collect(),
    }
}

/// Plays one evaluation episode. `env` must hold the scenario's own layout for `Own` episodes
/// (a held-out episode replaces the layout, so `Own` and `Heldout` never mix in one env).
fn play(
    env: &mut Env,
    plan: &Plan,
    ep: EvalEpisode,
    policy: Policy,
    trace: Option<&mut Trace>,
) -> Result<EpisodeStats, Diverged> {
    match ep {
        EvalEpisode::Own(k) => {
            episode(env, policy, &mut stream(plan.master_seed, k, Purpose::Baseline), trace)
        }
        EvalEpisode::Heldout(seed, layout) => heldout_episode(env, policy, seed, layout, trace),
    }
}

/// What one controller did on one scenario: its units (a trained seed's episodes, or a single
/// episode of a controller that needs no training) and the trace of the first unit's first
/// episode. The learned contender's diverged seeds have no episodes: they are listed apart.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcomes {
    pub units: Vec<Vec<EpisodeStats>>,
    pub first_trace: Trace,
    pub diverged: Vec<u32>,
}

/// One trained seed of the learned contender on one scenario: the greedy policy's evaluation
/// episodes and the trace of its first. A seed whose learner diverged has none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnedSeed {
    pub diverged: Option<u32>,
    pub stats: Vec<EpisodeStats>,
    pub first: Trace,
}

/// Trains seed `seed` of `plan` through the one loop, then runs its greedy policy on the
/// scenario's evaluation episodes.
pub fn learned_seed(plan: &Plan, episodes: u32, seed: u32, progress: &(dyn Fn() + Sync)) -> LearnedSeed {
    let (log, mut agent) = train_seed(plan, seed, progress);
    let diverged = |at| LearnedSeed { diverged: Some(at), stats: Vec::new(), first: Trace::default() };
    if let Some(at) = log.diverged {
        return diverged(at);
    }
    let mut rng = stream(plan.master_seed, u64::from(seed), Purpose::Behaviour);
    let mut env = Env::new(plan.env.clone());
    let mut first = Trace::default();
    let mut stats = Vec::new();
    for (k, ep) in evaluation_episodes(plan, episodes).into_iter().enumerate() {
        let mode = Mode::Greedy { rng: &mut rng };
        let policy = Policy::Learner { agent: &mut agent, behaviours: plan.behaviours.as_ref(), mode };
        match play(&mut env, plan, ep, policy, (k == 0).then_some(&mut first)) {
            Ok(s) => stats.push(s),
            Err(_) => return diverged(plan.epochs),
        }
    }
    LearnedSeed { diverged: None, stats, first }
}

/// Runs a controller that needs no training on one scenario's evaluation episodes.
pub fn evaluate_fixed(plan: &Plan, episodes: u32, controller: &Controller) -> Outcomes {
    let mut env = Env::new(plan.env.clone());
    let mut first = Trace::default();
    let units = evaluation_episodes(plan, episodes)
        .into_iter()
        .enumerate()
        .map(|(k, ep)| {
            let policy = Policy::Controller(controller);
            vec![play(&mut env, plan, ep, policy, (k == 0).then_some(&mut first))
                .expect("a controller never diverges")]
        })
        .collect();
    Outcomes { units, first_trace: first, diverged: Vec::new() }
}

/// The learned contender's outcomes from its trained seeds, in seed order.
pub fn learned_outcomes(seeds: &[LearnedSeed]) -> Outcomes {
    let healthy = || seeds.iter().filter(|s| s.diverged.is_none());
    Outcomes {
        units: healthy().map(|s| s.stats.clone()).collect(),
        first_trace: healthy().next().map(|s| s.first.clone()).unwrap_or_default(),
        diverged: (0..).zip(seeds).filter(|(_, s)| s.diverged.is_some()).map(|(i, _)| i).collect(),
    }
}

/// The baselines' work units: every seed of every scenario, when a learned contender runs.
impl Work for BaselinesPlan {
    type Unit = LearnedSeed;
    fn units(&self) -> Vec<UnitKey> {
        if !self.controllers.iter().any(|(_, c)| matches!(c, Contender::Learned)) {
            return Vec::new();
        }
        let kind = format!("learned greedy evaluation, {} episodes", self.episodes);
        self.scenarios
            .iter()
            .flat_map(|(_, p)| {
                let fingerprint = plan_fingerprint(p, &kind);
                (0..p.seeds).map(move |seed| UnitKey { fingerprint, seed })
            })
            .collect()
    }
    fn episodes(&self, u: usize) -> u64 {
        u64::from(self.scenarios[self.locate(u).0].1.epochs)
    }
    fn compute(&self, u: usize, progress: &(dyn Fn() + Sync)) -> LearnedSeed {
        let (s, seed) = self.locate(u);
        learned_seed(&self.scenarios[s].1, self.episodes, seed, progress)
    }
}

impl BaselinesPlan {
    /// The scenario and seed of learned unit `u`.
    fn locate(&self, u: usize) -> (usize, u32) {
        units::locate(self.scenarios.iter().map(|(_, p)| p.seeds), u)
    }

    /// Every controller's outcomes on every scenario, from the learned units (in unit order);
    /// the controllers that need no training run here.
    pub fn assemble(&self, learned: &[LearnedSeed]) -> Vec<Vec<Outcomes>> {
        let mut next = 0;
        self.scenarios
            .iter()
            .map(|(_, p)| {
                let has_learned = !learned.is_empty();
                let seeds = if has_learned { &learned[next..next + p.seeds as usize] } else { &[][..] };
                if has_learned {
                    next += p.seeds as usize;
                }
                self.controllers
                    .iter()
                    .map(|(_, c)| match c {
                        Contender::Learned => learned_outcomes(seeds),
                        Contender::Fixed(c) => evaluate_fixed(p, self.episodes, c),
                    })
                    .collect()
            })
            .collect()
    }
}

/// Runs every controller on every scenario (the learned seeds in parallel; the result does not
/// depend on the thread count).
pub fn run_all(plan: &BaselinesPlan, progress: &(dyn Fn() + Sync)) -> Vec<Vec<Outcomes>> {
    plan.assemble(&compute_all(plan, progress))
}

/// One controller's numbers on one scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub scenario: String,
    pub controller: String,
    /// What a unit is: "seed" (a trained seed's mean over the episodes) or "episode".
    pub unit: String,
    /// The units measured (a diverged seed is not one).
    pub units: usize,
    /// The learned contender's seeds whose learner diverged (none for a planner).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub diverged: Vec<u32>,
    pub metrics: Vec<HeldoutMetric>,
}

/// The comparison, written as `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BaselinesSummary {
    pub id: String,
    pub title: String,
    pub question: String,
    pub ci_level: f64,
    pub bootstrap_reps: usize,
    /// Each scenario: its id and what its evaluation episodes are.
    pub scenarios: Vec<(String, String)>,
    pub rows: Vec<Row>,
    /// One sentence per scenario, generated from the numbers.
    pub answers: Vec<String>,
}

/// Summarises the outcomes: every metric over units with a bootstrap CI (keyed per scenario
/// and controller under the scenario's master seed).
pub fn summarize(plan: &BaselinesPlan, outcomes: &[Vec<Outcomes>]) -> BaselinesSummary {
    let mut rows = Vec::new();
    let mut scenarios = Vec::new();
    let mut answers = Vec::new();
    for (si, ((id, p), per_controller)) in plan.scenarios.iter().zip(outcomes).enumerate() {
        let what = match &p.generalisation {
            Some(g) => format!("{} held-out generated layouts", g.heldout.len()),
            None => format!("{} episodes on its own layout", plan.episodes),
        };
        scenarios.push((id.clone(), what));
        let first = rows.len();
        for (ci, ((name, contender), o)) in plan.controllers.iter().zip(per_controller).enumerate() {
            let units: Vec<&[EpisodeStats]> = o.units.iter().map(|u| &u[..]).collect();
            let key = (1000 + 100 * si as u64 + ci as u64) * 16;
            rows.push(Row {
                scenario: id.clone(),
                controller: name.clone(),
                unit: match contender {
                    Contender::Learned => "seed".into(),
                    Contender::Fixed(_) => "episode".into(),
                },
                units: units.len(),
                diverged: o.diverged.clone(),
                metrics: episode_metrics(p, &units, key),
            });
        }
        answers.push(answer(id, &rows[first..]));
    }
    let reference = &plan.scenarios[0].1;
    BaselinesSummary {
        id: plan.id.clone(),
        title: plan.title.clone(),
        question: plan.question.clone(),
        ci_level: reference.bootstrap.level,
        bootstrap_reps: reference.bootstrap.reps,
        scenarios,
        rows,
        answers,
    }
}

/// The success interval of a row.
fn success(r: &Row) -> (f64, f64, f64) {
    let m = r.metrics.iter().find(|m| m.name == "success").expect("success is always measured");
    (m.mean.unwrap_or(f64::NAN), m.ci_lo.unwrap_or(f64::NAN), m.ci_hi.unwrap_or(f64::NAN))
}

/// "On <scenario>, <best> succeeds most (…); the learned policy is better than / worse than /
/// indistinguishable from each planner": CIs that do not overlap count as a difference.
pub fn answer(scenario: &str, rows: &[Row]) -> String {
    let Some(learned) = rows.iter().find(|r| r.unit == "seed") else {
        return format!("On {scenario} no learned policy was run.");
    };
    let (lm, llo, lhi) = success(learned);
    let diverged = match learned.diverged.len() {
        0 => String::new(),
        k => format!(" ({k} of {} trained seeds diverged and are left out)", k + learned.units),
    };
    let mut better = Vec::new();
    let mut worse = Vec::new();
    let mut same = Vec::new();
    for r in rows.iter().filter(|r| r.unit != "seed") {
        let (m, lo, hi) = success(r);
        let name = format!("{} ({m:.3})", r.controller);
        if llo > hi {
            better.push(name);
        } else if lhi < lo {
            worse.push(name);
        } else {
            same.push(name);
        }
    }
    let mut parts = Vec::new();
    if !better.is_empty() {
        parts.push(format!("beats {}", better.join(", ")));
    }
    if !worse.is_empty() {
        parts.push(format!("is beaten by {}", worse.join(", ")));
    }
    if !same.is_empty() {
        parts.push(format!("cannot be told apart from {}", same.join(", ")));
    }
    format!("On {scenario}, the learned policy (success {lm:.3}){diverged} {}.", parts.join("; "))
}
