//! Classic planners beside the learned policies, on the same scenarios with the same metrics.
//! A baselines file names scenarios (experiment files) and controllers. On each scenario every
//! controller meets the same evaluation episodes: on the scenario's own layout, `episodes`
//! episodes whose mover phases come from their own streams; on a scenario with generalisation,
//! its held-out layouts. The learned policy is the scenario's NN-Q learner, trained seed by seed
//! through the one loop, then run greedily on the same episodes.

use crate::seed::{Stat, Streams, MAX_CONTROLLERS, MUST_REACT};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::generalisation::{episode_metrics, mean_metric, HeldoutMetric};
use super::log::{Diverged, EpisodeStats, SeedLog, Trace};
use super::run::{episode, heldout_episode, run_seed, seed_keys, seeds_together, Mode, Policy};
use super::spec::{self, Overrides, Plan, SpecError, VariantKind};
use crate::agent::controller::Controller;
use crate::agent::nnq::{NnQ, NnQConfig};
use crate::agent::planners::{Dwa, Planner, PotentialField, Vfh};
use crate::agent::Learner;
use crate::seed::{stream, Purpose};
use crate::sim::env::{Env, Outcome};
use crate::sim::layout::Layout;
use crate::stats::{Ci, Comparison};
use crate::work::{self as units, compute_all, UnitKey, Work};
use rayon::prelude::*;

/// A baselines file as written.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BaselinesSpec {
    /// The comparison's id: the name of its folder under `results/`.
    pub id: String,
    /// A one-line title for the report and the figures.
    pub title: String,
    /// The question the comparison answers.
    pub question: String,
    /// Experiment files, relative to this file.
    pub scenarios: Vec<String>,
    /// Evaluation episodes on a scenario's own layout (each with its own mover phases).
    pub episodes: u32,
    /// The controllers compared, in output order (1 to [`MAX_CONTROLLERS`], names unique).
    pub controllers: Vec<ControllerSpec>,
    /// Controllers (by name) whose success on each held-out crossing encounter is drawn against
    /// the encounter's draw (`draws_<scenario>.png`), on every scenario with a crossing family.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub draws_figure: Vec<String>,
}

/// One controller as written; `kind` selects it.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControllerSpec {
    /// The scenario's own learner, trained, then greedy; with `control`, the learner of the
    /// scenario's control of that name instead (on the scenarios that have one).
    Learned {
        /// The name in the outputs, unique within the file.
        name: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        /// The name of a control of the scenario (`[[control]]`) whose learner runs instead.
        control: Option<String>,
    },
    /// Drives straight at the target and looks at nothing ([`Controller::Pursuit`] without
    /// offset): what a route that does not look achieves.
    GoToTarget {
        /// The name in the outputs.
        name: String,
    },
    /// An artificial potential field on the sonar readings ([`PotentialField`]).
    PotentialField {
        /// The name in the outputs.
        name: String,
        /// k_att: the attractive force's magnitude (> 0).
        attract: f64,
        /// k_rep: the repulsive gain (m, > 0).
        repulse: f64,
        /// ρ0: the distance of influence (m, > 0); obstacles farther away do not repel.
        influence: f64,
        /// Command the force's direction (clamped to the largest turn) instead of the nearest basic
        /// action.
        continuous: bool,
    },
    /// The vector field histogram on the sonar readings ([`Vfh`]).
    Vfh {
        /// The name in the outputs.
        name: String,
        /// Distance (m, > 0) at which a reading stops counting as an obstacle.
        window: f64,
        /// τ in (0, 1): sectors whose obstacle density is below it are free.
        threshold: f64,
        /// s_max ≥ 1: valleys of at least this many free sectors are wide.
        wide_valley: usize,
    },
    /// The dynamic window approach: rolls each candidate turn forward and scores it ([`Dwa`]).
    Dwa {
        /// The name in the outputs.
        name: String,
        /// How far ahead each arc is rolled (s, > 0).
        horizon: f64,
        /// The rollout's time step (s, > 0).
        rollout_step: f64,
        /// Candidates over the window in continuous mode, in [2, 1000].
        samples: usize,
        /// Weight of the target-heading term (> 0).
        heading_weight: f64,
        /// Weight of the clearance term (> 0).
        clearance_weight: f64,
        /// Clearances beyond this (m, > 0) score as this.
        clearance_cap: f64,
        /// Candidates whose clearance is not above this (m, ≥ 0) are inadmissible.
        safety: f64,
        /// Sample the window evenly and command the chosen turn itself, instead of choosing among the
        /// basic actions.
        continuous: bool,
    },
    /// The paper's basic behaviours under a fixed arbitration.
    Behaviours {
        /// The name in the outputs.
        name: String,
        /// Obstacle Avoidance takes over when a sonar reading is below this (m, > 0).
        avoid_range: f64,
    },
}

impl ControllerSpec {
    /// The controller's name as written (`name = …`), whatever its kind.
    pub fn name(&self) -> &str {
        match self {
            ControllerSpec::Learned { name, .. }
            | ControllerSpec::GoToTarget { name }
            | ControllerSpec::PotentialField { name, .. }
            | ControllerSpec::Vfh { name, .. }
            | ControllerSpec::Dwa { name, .. }
            | ControllerSpec::Behaviours { name, .. } => name,
        }
    }
}

/// A validated controller: a learned policy (the scenario's learner, or its control's), or a
/// hand-made one.
#[derive(Clone, Debug, PartialEq)]
pub enum Contender {
    /// A learner trained through the one loop, then run greedily.
    Learned {
        /// `None`: the scenario's own learner; `Some(name)`: the learner of its control `name`.
        control: Option<String>,
    },
    /// A hand-made controller: needs no training, never diverges.
    Fixed(Controller),
}

impl Contender {
    /// The plan this contender trains on `scenario`: the scenario's own, or its control's;
    /// `None` for a hand-made controller or a control the scenario lacks.
    pub fn plan<'a>(&self, scenario: &'a Plan) -> Option<&'a Plan> {
        match self {
            Contender::Learned { control: None } => Some(scenario),
            Contender::Learned { control: Some(name) } => scenario
                .variants
                .iter()
                .find(|v| v.kind == VariantKind::Control && &v.name == name)
                .map(|v| &v.plan),
            Contender::Fixed(_) => None,
        }
    }

    /// Whether the contender runs on `scenario`: a control's learner only where it exists.
    pub(crate) fn runs_on(&self, scenario: &Plan) -> bool {
        matches!(self, Contender::Fixed(_)) || self.plan(scenario).is_some()
    }
}

/// A validated baselines file.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselinesPlan {
    /// The comparison's id (its results folder).
    pub id: String,
    /// The comparison's one-line title.
    pub title: String,
    /// The question it answers.
    pub question: String,
    /// Evaluation episodes on a scenario's own layout, in [1, 100 000].
    pub episodes: u32,
    /// Each scenario's file stem and plan.
    pub scenarios: Vec<(String, Plan)>,
    /// Each controller's name and validated form, in the file's order.
    pub controllers: Vec<(String, Contender)>,
    /// The file as written.
    pub spec: BaselinesSpec,
}

/// Whether the file at `path` is a baselines file (it names `controllers`).
pub fn is_baselines(path: &Path) -> bool {
    spec::read_table(path).map(|t| t.contains_key("controllers")).unwrap_or(false)
}

/// Reads and validates a baselines file; errors name the file and the key.
pub fn load(path: &Path, overrides: &Overrides) -> Result<BaselinesPlan, SpecError> {
    from_table(spec::read_table(path)?, path, overrides)
}

/// Validates a baselines file already parsed into `table` (read from `path`).
pub(crate) fn from_table(
    table: toml::Table,
    path: &Path,
    overrides: &Overrides,
) -> Result<BaselinesPlan, SpecError> {
    let fail =
        |key: &str, message: String| SpecError::Key { file: path.to_owned(), key: key.into(), message };
    let b: BaselinesSpec = spec::deserialize(table, path)?;
    if b.scenarios.is_empty() {
        return Err(fail("scenarios", "needs at least one scenario".into()));
    }
    if b.controllers.is_empty() || b.controllers.len() > MAX_CONTROLLERS {
        return Err(fail(
            "controllers",
            format!("needs 1 to {MAX_CONTROLLERS} controllers (got {})", b.controllers.len()),
        ));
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
            ControllerSpec::Learned { control, .. } => Contender::Learned { control: control.clone() },
            ControllerSpec::GoToTarget { .. } => Contender::Fixed(Controller::Pursuit { offset: 0.0 }),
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
        if !scenarios.iter().any(|(_, p)| contender.runs_on(p)) {
            return Err(fail(&key("control"), "names a control that no scenario has".into()));
        }
        // A trained seed keeps its network (`SeedLog::policy`), not a table.
        if let Some((stem, _)) =
            scenarios.iter().find(|(_, s)| contender.plan(s).is_some_and(|p| p.learner.nn().is_none()))
        {
            return Err(fail(
                &key("kind"),
                format!("a learned contender needs an NN-Q learner, and scenario {stem:?} trains a table"),
            ));
        }
        controllers.push((c.name().to_owned(), contender));
    }
    for (i, name) in b.draws_figure.iter().enumerate() {
        if !controllers.iter().any(|(n, _)| n == name) {
            return Err(fail(&format!("draws_figure[{i}]"), format!("names no controller ({name:?})")));
        }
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
    /// The controller's index in the plan.
    pub controller: usize,
    /// Per unit, its evaluation episodes in order: every episode for a trained seed, one for a
    /// hand-made controller.
    pub units: Vec<Vec<EpisodeStats>>,
    /// The first unit's first episode, step by step (empty when every seed diverged).
    pub first_trace: Trace,
    /// Indices of the learned contender's seeds that diverged (empty for a planner).
    pub diverged: Vec<u32>,
}

/// One trained seed of the learned contender on one scenario: the greedy policy's evaluation
/// episodes and the trace of its first. A seed whose learner diverged has none.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnedSeed {
    /// The epoch at which the learner diverged (as
    /// [`SeedLog::diverged`](super::log::SeedLog::diverged)); `None` if it did not.
    pub diverged: Option<u32>,
    /// The greedy policy's evaluation episodes, in order (empty when diverged).
    pub stats: Vec<EpisodeStats>,
    /// The first evaluation episode, step by step (empty when diverged).
    pub first: Trace,
}

/// The greedy policy of a trained seed of `plan` (its log, [`SeedLog::policy`]) on the
/// scenario's `episodes` evaluation episodes.
///
/// # Panics
/// If the seed did not diverge and its log holds no policy (the plan's learner is not NN-Q:
/// [`from_table`] refuses such a file).
fn evaluate_learned(plan: &Plan, episodes: u32, log: &SeedLog) -> LearnedSeed {
    let diverged = |at| LearnedSeed { diverged: Some(at), stats: Vec::new(), first: Trace::default() };
    if let Some(at) = log.diverged {
        return diverged(at);
    }
    let (Some(net), Some(cfg)) = (&log.policy, plan.learner.nn()) else {
        panic!("a learned contender's seed that did not diverge keeps its NN-Q policy")
    };
    // Greedy: the network alone (no replay buffer or target network to build).
    let cfg = NnQConfig { replay: None, target: None, ..cfg.clone() };
    let mut agent = Learner::Nn(Box::new(NnQ::with_net(net.clone(), &cfg)));
    let mut rng = stream(plan.master_seed, u64::from(log.index), Purpose::Behaviour);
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
pub(crate) fn evaluate_fixed(plan: &Plan, episodes: u32, controller: &Controller) -> Outcomes {
    evaluate_fixed_as(plan, episodes, controller, 0)
}

fn evaluate_fixed_as(plan: &Plan, episodes: u32, controller: &Controller, index: usize) -> Outcomes {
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
    Outcomes { controller: index, units, first_trace: first, diverged: Vec::new() }
}

/// A learned contender's outcomes from its trained seeds, in seed order.
pub(crate) fn learned_outcomes(controller: usize, seeds: &[LearnedSeed]) -> Outcomes {
    let healthy = || seeds.iter().filter(|s| s.diverged.is_none());
    Outcomes {
        controller,
        units: healthy().map(|s| s.stats.clone()).collect(),
        first_trace: healthy().next().map(|s| s.first.clone()).unwrap_or_default(),
        diverged: (0..).zip(seeds).filter(|(_, s)| s.diverged.is_some()).map(|(i, _)| i).collect(),
    }
}

/// The baselines' work units: for every scenario, every seed of each learned contender that runs
/// on it, scenario by scenario, contender by contender. Each is the trained seed of the
/// scenario's plan (or its control's), the very unit that plan's experiment computes
/// (`run::seed_keys`): a run that has one reuses it for the other. The greedy evaluation runs when
/// the units are assembled.
impl Work for BaselinesPlan {
    type Unit = SeedLog;
    fn units(&self) -> Vec<UnitKey> {
        self.learned().flat_map(seed_keys).collect()
    }
    fn episodes(&self, u: usize) -> u64 {
        u64::from(self.locate(u).0.epochs)
    }
    fn compute(&self, u: usize, progress: &(dyn Fn() + Sync)) -> SeedLog {
        let (p, seed) = self.locate(u);
        run_seed(p, seed, progress)
    }
    fn together(&self, u: usize) -> Option<(usize, usize)> {
        let (k, _) = units::locate(self.learned().map(|p| p.seeds), u);
        super::lockstep::laneable(self.locate(u).0).then_some((k, crate::lane::WIDTH))
    }
    fn compute_together(&self, us: &[usize], progress: &(dyn Fn() + Sync)) -> Vec<SeedLog> {
        seeds_together(us.iter().map(|&u| self.locate(u)), progress)
    }
}

impl BaselinesPlan {
    /// The plans the learned contenders train, in unit order: per scenario, per contender that
    /// runs on it.
    fn learned(&self) -> impl Iterator<Item = &Plan> {
        self.scenarios.iter().flat_map(|(_, s)| self.controllers.iter().filter_map(move |(_, c)| c.plan(s)))
    }

    /// The plan and seed of learned unit `u`.
    fn locate(&self, u: usize) -> (&Plan, u32) {
        let (k, seed) = units::locate(self.learned().map(|p| p.seeds), u);
        (self.learned().nth(k).expect("located"), seed)
    }

    /// Every controller's outcomes on every scenario it runs on (in controller order), from the
    /// learned contenders' trained seeds (in unit order), each run greedily here (the seeds in
    /// parallel); the controllers that need no training run here too.
    pub(crate) fn assemble(&self, learned: &[SeedLog]) -> Vec<Vec<Outcomes>> {
        let mut next = 0;
        self.scenarios
            .iter()
            .map(|(_, p)| {
                self.controllers
                    .iter()
                    .enumerate()
                    .filter(|(_, (_, c))| c.runs_on(p))
                    .map(|(i, (_, c))| match c {
                        Contender::Learned { .. } => {
                            let plan = c.plan(p).expect("runs on it");
                            let n = plan.seeds as usize;
                            next += n;
                            let seeds: Vec<LearnedSeed> = learned[next - n..next]
                                .par_iter()
                                .map(|log| evaluate_learned(plan, self.episodes, log))
                                .collect();
                            learned_outcomes(i, &seeds)
                        }
                        Contender::Fixed(c) => evaluate_fixed_as(p, self.episodes, c, i),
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
    /// The scenario's file stem.
    pub scenario: String,
    /// The controller's name.
    pub controller: String,
    /// What a unit is: "seed" (a trained seed's mean over the episodes) or "episode".
    pub unit: String,
    /// The units measured (a diverged seed is not one).
    pub units: usize,
    /// The learned contender's seeds whose learner diverged (none for a planner).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub diverged: Vec<u32>,
    /// Each metric's mean over the units with a bootstrap CI: success first, then success on the
    /// episodes that demand a reaction, then the rest of the episode metrics.
    pub metrics: Vec<HeldoutMetric>,
}

/// The comparison, written as `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BaselinesSummary {
    /// The comparison's id.
    pub id: String,
    /// The comparison's title.
    pub title: String,
    /// The question it answers.
    pub question: String,
    /// Confidence level of every interval (the first scenario's).
    pub ci_level: f64,
    /// Bootstrap replicates behind the intervals other than success's.
    pub bootstrap_reps: usize,
    /// Replicates behind the success intervals (they decide the answers).
    pub decision_reps: usize,
    /// Each scenario: its id and what its evaluation episodes are.
    pub scenarios: Vec<(String, String)>,
    /// One row per (scenario, controller that runs on it), scenario by scenario.
    pub rows: Vec<Row>,
    /// One sentence per scenario, generated from the numbers.
    pub answers: Vec<String>,
    /// Success on each held-out crossing encounter against its draw, for the controllers of
    /// `draws_figure`, on the scenarios with a crossing family.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub draws: Vec<DrawScores>,
}

/// One controller's success on each held-out crossing encounter of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrawScores {
    /// The scenario's file stem.
    pub scenario: String,
    /// The controller's name.
    pub controller: String,
    /// Per encounter, in the plan's order: when the obstacle comes into view (s, or for a
    /// straight aim the fraction of the way), its arrival offset as a fraction of the collision
    /// window, and the fraction of units (trained seeds, or the one episode) that reach the
    /// target without collision.
    pub points: Vec<(f64, f64, f64)>,
}

/// Summarises the outcomes: every metric over units with a bootstrap CI (keyed per scenario
/// and controller under the scenario's master seed).
pub fn summarize(plan: &BaselinesPlan, outcomes: &[Vec<Outcomes>]) -> BaselinesSummary {
    let mut rows = Vec::new();
    let mut scenarios = Vec::new();
    let mut answers = Vec::new();
    let mut draws = Vec::new();
    for (si, ((id, p), per_controller)) in plan.scenarios.iter().zip(outcomes).enumerate() {
        let what = match &p.generalisation {
            Some(g) if p.crossing.is_some() => format!("{} held-out crossing encounters", g.heldout.len()),
            Some(g) => format!("{} held-out generated layouts", g.heldout.len()),
            None => format!("{} episodes on its own layout", plan.episodes),
        };
        scenarios.push((id.clone(), what));
        // Each scenario resamples under its own plan's master seed.
        let st = super::summary::streams(p);
        let first = rows.len();
        // The episodes on which a robot that drives straight at the target collides: those that
        // demand a reaction.
        let reference = evaluate_fixed(p, plan.episodes, &Controller::Pursuit { offset: 0.0 });
        let must: Vec<bool> = reference.units.iter().map(|u| u[0].outcome == Outcome::Collision).collect();
        for o in per_controller {
            let ci = o.controller;
            let (name, contender) = &plan.controllers[ci];
            let units: Vec<&[EpisodeStats]> = o.units.iter().map(|u| &u[..]).collect();
            let (scenario, controller) = (si as u32, ci as u32);
            let stat = |metric: u32| Stat::Baseline { scenario, controller, metric };
            let mut metrics = episode_metrics(p, &st, &units, stat);
            metrics.insert(1, must_react_success(p, &st, contender, &o.units, &must, stat(MUST_REACT)));
            rows.push(Row {
                scenario: id.clone(),
                controller: name.clone(),
                unit: match contender {
                    Contender::Learned { .. } => "seed".into(),
                    Contender::Fixed(_) => "episode".into(),
                },
                units: units.len(),
                diverged: o.diverged.clone(),
                metrics,
            });
        }
        answers.push(answer(id, &rows[first..]));
        if let Some(g) = &p.generalisation {
            let shown = per_controller
                .iter()
                .filter(|o| plan.spec.draws_figure.contains(&plan.controllers[o.controller].0));
            for o in shown.filter(|_| !g.draws.is_empty()) {
                // A trained seed's unit holds every encounter in order; a hand-made controller's
                // unit is the one episode of encounter k.
                let success_on = |k: usize| -> f64 {
                    let goal = |e: &EpisodeStats| e.outcome == Outcome::Goal;
                    match plan.controllers[o.controller].1 {
                        Contender::Learned { .. } => {
                            o.units.iter().filter(|u| goal(&u[k])).count() as f64
                                / o.units.len().max(1) as f64
                        }
                        Contender::Fixed(_) => f64::from(u8::from(goal(&o.units[k][0]))),
                    }
                };
                let points =
                    g.draws.iter().enumerate().map(|(k, c)| (c.at, c.timing, success_on(k))).collect();
                draws.push(DrawScores {
                    scenario: id.clone(),
                    controller: plan.controllers[o.controller].0.clone(),
                    points,
                });
            }
        }
    }
    let reference = &plan.scenarios[0].1;
    BaselinesSummary {
        id: plan.id.clone(),
        title: plan.title.clone(),
        question: plan.question.clone(),
        ci_level: reference.bootstrap.level,
        bootstrap_reps: reference.bootstrap.reps,
        decision_reps: reference.bootstrap.decision_reps,
        scenarios,
        rows,
        answers,
        draws,
    }
}

/// Success on the evaluation episodes on which the go-to-target robot collides (`must`): for a
/// trained seed, the fraction of those of its episodes; for a single episode, whether it reached
/// the target, if it is one of them (the others are not units of this metric).
fn must_react_success(
    plan: &Plan,
    st: &Streams,
    contender: &Contender,
    units: &[Vec<EpisodeStats>],
    must: &[bool],
    stat: Stat,
) -> HeldoutMetric {
    let n_must = must.iter().filter(|&&m| m).count();
    let values: Vec<f64> = match contender {
        Contender::Learned { .. } => units
            .iter()
            .map(|u| {
                u.iter().zip(must).filter(|(e, &m)| m && e.outcome == Outcome::Goal).count() as f64
                    / n_must as f64
            })
            .collect(),
        Contender::Fixed(_) => units
            .iter()
            .zip(must)
            .filter(|(_, &m)| m)
            .map(|(u, _)| if u[0].outcome == Outcome::Goal { 1.0 } else { 0.0 })
            .collect(),
    };
    let measure = format!(
        "fraction of the {n_must} of {} evaluation episodes on which a robot driving straight at the target collides that reach the target without collision",
        must.len()
    );
    let values = if n_must == 0 { Vec::new() } else { values };
    mean_metric(st, &plan.bootstrap, "success_must_react", &measure, &values, stat)
}

/// The success of a row: its mean, and its interval with the Monte-Carlo bands of its ends.
fn success(r: &Row) -> (f64, Ci) {
    let m = r.metrics.iter().find(|m| m.name == "success").expect("success is always measured");
    (m.mean.unwrap_or(f64::NAN), m.ci.unwrap_or_else(|| Ci::nan(0.95)))
}

/// The generated answer for one scenario: "On `scenario`, the learned policy (success …) beats
/// …; is beaten by …; cannot be told apart from …; is too close to call against …", comparing its
/// success interval with each other row's: intervals that do not overlap count as a difference,
/// and an interval end within Monte-Carlo error of the other's decides nothing.
pub(crate) fn answer(scenario: &str, rows: &[Row]) -> String {
    let Some(learned) = rows.iter().find(|r| r.unit == "seed") else {
        return format!("On {scenario} no learned policy was run.");
    };
    let (lm, lci) = success(learned);
    let diverged = match learned.diverged.len() {
        0 => String::new(),
        k => format!(" ({k} of {} trained seeds diverged and are left out)", k + learned.units),
    };
    let mut better = Vec::new();
    let mut worse = Vec::new();
    let mut same = Vec::new();
    let mut close = Vec::new();
    for r in rows.iter().filter(|r| !std::ptr::eq(*r, learned)) {
        let (m, ci) = success(r);
        let name = format!("{} ({m:.3})", r.controller);
        match Comparison::of_intervals(&lci, &ci) {
            Comparison::Better => better.push(name),
            Comparison::Worse => worse.push(name),
            Comparison::Indistinguishable => same.push(name),
            Comparison::Inconclusive => close.push(name),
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
    if !close.is_empty() {
        parts.push(format!(
            "is too close to call against {} (an interval end within Monte-Carlo error of the other's)",
            close.join(", ")
        ));
    }
    format!("On {scenario}, the learned policy (success {lm:.3}){diverged} {}.", parts.join("; "))
}
