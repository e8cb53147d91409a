//! A study: one file of `experiments/`, of any kind (an experiment, an ablation, the baselines),
//! behind one type. It is read and parsed once and tells its kind from the file; it gives its id,
//! its title and its work units; and its finished units summarise into one [`Finished`], which
//! [`output::write`](crate::output::write) writes whatever the kind.

use std::path::Path;

use super::ablation::{self, AblationPlan, AblationSummary};
use super::baselines::{self, BaselinesPlan, BaselinesSummary, Outcomes};
use super::log::{RunLog, SeedLog};
use super::spec::{self, Overrides, Plan, SpecError};
use super::summary::{summarize, Summary};
use crate::work::{UnitKey, Work};

/// The kind of a study file, told from its keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// One experiment (`fig7.toml`): a plan, trained and evaluated over seeds.
    Experiment,
    /// An ablation (`ablation_of = "..."`): conditions that override some keys of a base.
    Ablation,
    /// The baselines (`controllers = [...]`): scenarios × controllers.
    Baselines,
}

impl Kind {
    /// The kind of a parsed file: an ablation names `ablation_of`, a baselines file lists
    /// `controllers`, anything else is an experiment.
    pub fn of(table: &toml::Table) -> Kind {
        if table.contains_key("ablation_of") {
            Kind::Ablation
        } else if table.contains_key("controllers") {
            Kind::Baselines
        } else {
            Kind::Experiment
        }
    }
}

/// A validated study of any kind.
#[derive(Clone, Debug)]
pub enum Study {
    /// An experiment; boxed, as a plan is much larger than the other variants' headers.
    Experiment(Box<Plan>),
    /// An ablation.
    Ablation(AblationPlan),
    /// The baselines.
    Baselines(BaselinesPlan),
}

impl From<Plan> for Study {
    fn from(plan: Plan) -> Study {
        Study::Experiment(Box::new(plan))
    }
}

impl From<AblationPlan> for Study {
    fn from(plan: AblationPlan) -> Study {
        Study::Ablation(plan)
    }
}

impl From<BaselinesPlan> for Study {
    fn from(plan: BaselinesPlan) -> Study {
        Study::Baselines(plan)
    }
}

impl Study {
    /// Reads, parses and validates the file at `path` (once), telling its kind from its keys.
    pub fn load(path: &Path, overrides: &Overrides) -> Result<Study, SpecError> {
        let table = spec::read_table(path)?;
        Ok(match Kind::of(&table) {
            Kind::Ablation => Study::Ablation(ablation::from_table(table, path, overrides)?),
            Kind::Baselines => Study::Baselines(baselines::from_table(table, path, overrides)?),
            Kind::Experiment => Study::from(spec::plan_from_table(table, path, overrides)?),
        })
    }

    /// Its kind.
    pub fn kind(&self) -> Kind {
        match self {
            Study::Experiment(_) => Kind::Experiment,
            Study::Ablation(_) => Kind::Ablation,
            Study::Baselines(_) => Kind::Baselines,
        }
    }

    /// Its id (`reproduce <id>`; the output folder's name).
    pub fn id(&self) -> &str {
        match self {
            Study::Experiment(p) => &p.id,
            Study::Ablation(p) => &p.id,
            Study::Baselines(p) => &p.id,
        }
    }

    /// How its seeds train, in one line (`lockstep::describe`): in seed lanes, or one seed at a
    /// time and why, for the experiment, each condition of an ablation, or each scenario whose
    /// learned seeds the baselines train (none when every controller is hand-made).
    pub fn training(&self) -> Option<String> {
        let plans: Vec<(&str, &Plan)> = match self {
            Study::Experiment(p) => vec![("", p)],
            Study::Ablation(a) => a.conditions.iter().map(|(n, p)| (n.as_str(), p)).collect(),
            Study::Baselines(b) => {
                if !b.controllers.iter().any(|(_, c)| matches!(c, baselines::Contender::Learned { .. })) {
                    return None;
                }
                b.scenarios.iter().map(|(n, p)| (n.as_str(), p)).collect()
            }
        };
        Some(super::lockstep::describe(&plans))
    }

    /// Its title.
    pub fn title(&self) -> &str {
        match self {
            Study::Experiment(p) => &p.title,
            Study::Ablation(p) => &p.title,
            Study::Baselines(p) => &p.title,
        }
    }

    /// Summarises every finished unit (in unit order) into the study's results.
    pub fn finish(&self, units: Vec<SeedLog>) -> Finished {
        match self {
            Study::Experiment(plan) => Finished::experiment(plan, units),
            Study::Ablation(plan) => Finished::ablation(plan, units),
            Study::Baselines(plan) => Finished::baselines(plan, &units),
        }
    }
}

/// Every study's work units, through its kind's own [`Work`].
impl Work for Study {
    type Unit = SeedLog;
    fn units(&self) -> Vec<UnitKey> {
        match self {
            Study::Experiment(p) => p.units(),
            Study::Ablation(p) => p.units(),
            Study::Baselines(p) => p.units(),
        }
    }
    fn episodes(&self, u: usize) -> u64 {
        match self {
            Study::Experiment(p) => p.episodes(u),
            Study::Ablation(p) => p.episodes(u),
            Study::Baselines(p) => p.episodes(u),
        }
    }
    fn compute(&self, u: usize, progress: &(dyn Fn() + Sync)) -> SeedLog {
        match self {
            Study::Experiment(p) => p.compute(u, progress),
            Study::Ablation(p) => p.compute(u, progress),
            Study::Baselines(p) => p.compute(u, progress),
        }
    }
    fn together(&self, u: usize) -> Option<(usize, usize)> {
        match self {
            Study::Experiment(p) => p.together(u),
            Study::Ablation(p) => p.together(u),
            Study::Baselines(p) => p.together(u),
        }
    }
    fn compute_together(&self, us: &[usize], progress: &(dyn Fn() + Sync)) -> Vec<SeedLog> {
        match self {
            Study::Experiment(p) => p.compute_together(us, progress),
            Study::Ablation(p) => p.compute_together(us, progress),
            Study::Baselines(p) => p.compute_together(us, progress),
        }
    }
}

/// A study's results: the data its files hold and its summary.
#[derive(Clone, Debug)]
pub enum Finished {
    /// An experiment's run log and summary.
    Experiment {
        /// Every seed's log (and its variants').
        log: RunLog,
        /// The claims and curves.
        summary: Box<Summary>,
    },
    /// An ablation's per-condition logs and summary.
    Ablation {
        /// One run log per condition, in condition order.
        logs: Vec<RunLog>,
        /// The comparison and its answer.
        summary: AblationSummary,
    },
    /// The baselines' outcomes and summary.
    Baselines {
        /// Per scenario, every controller's outcomes on it.
        outcomes: Vec<Vec<Outcomes>>,
        /// The table and its answers.
        summary: BaselinesSummary,
    },
}

impl Finished {
    /// An experiment's results from its seeds' logs (in unit order).
    pub fn experiment(plan: &Plan, seeds: Vec<SeedLog>) -> Finished {
        let log = plan.log(seeds);
        let summary = Box::new(summarize(plan, &log));
        Finished::Experiment { log, summary }
    }

    /// An ablation's results from its conditions' seeds (in unit order).
    pub fn ablation(plan: &AblationPlan, seeds: Vec<SeedLog>) -> Finished {
        let logs = plan.logs(seeds);
        let summary = ablation::summarize(plan, &logs);
        Finished::Ablation { logs, summary }
    }

    /// The baselines' results from the learned contenders' trained seeds (in unit order), run
    /// greedily here; the controllers that need no training run here too.
    pub fn baselines(plan: &BaselinesPlan, learned: &[SeedLog]) -> Finished {
        let outcomes = plan.assemble(learned);
        let summary = baselines::summarize(plan, &outcomes);
        Finished::Baselines { outcomes, summary }
    }

    /// The summary alone, as `summary.json` holds it.
    pub fn summary(&self) -> StudySummary {
        match self {
            Finished::Experiment { summary, .. } => StudySummary::Experiment(summary.clone()),
            Finished::Ablation { summary, .. } => StudySummary::Ablation(summary.clone()),
            Finished::Baselines { summary, .. } => StudySummary::Baselines(summary.clone()),
        }
    }
}

/// The summary of a study of any kind: what `summary.json` holds, and what the report and the
/// terminal lines are made from.
#[derive(Clone, Debug)]
pub enum StudySummary {
    /// An experiment's claims.
    Experiment(Box<Summary>),
    /// An ablation's comparison.
    Ablation(AblationSummary),
    /// The baselines' table.
    Baselines(BaselinesSummary),
}

impl StudySummary {
    /// The study's id.
    pub fn id(&self) -> &str {
        match self {
            StudySummary::Experiment(s) => &s.id,
            StudySummary::Ablation(s) => &s.id,
            StudySummary::Baselines(s) => &s.id,
        }
    }

    /// Reads `summary.json` text, telling its kind from which summary it parses as (an
    /// experiment's, an ablation's, then the baselines'; the last one's error if none).
    pub fn from_json(text: &str) -> Result<StudySummary, serde_json::Error> {
        if let Ok(s) = serde_json::from_str::<Summary>(text) {
            return Ok(StudySummary::Experiment(Box::new(s)));
        }
        if let Ok(s) = serde_json::from_str::<AblationSummary>(text) {
            return Ok(StudySummary::Ablation(s));
        }
        serde_json::from_str(text).map(StudySummary::Baselines)
    }
}
