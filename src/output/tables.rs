//! CSV tables of a run: one row per training episode (`episodes.csv`) and one per greedy
//! evaluation (`eval.csv`). Numbers are written with fixed precision so the bytes are stable.

/// A table that could not be written (the CSV writer's error).
type Result<T> = std::result::Result<T, csv::Error>;

use crate::experiment::log::{EpisodeStats, RunLog};
use crate::sim::env::Outcome;

fn to_bytes(header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for row in rows {
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// The columns every episode row ends with.
const EPISODE_COLUMNS: [&str; 7] =
    ["steps", "return", "outcome", "collision_with", "path_length", "min_clearance", "min_moving_distance"];

fn episode_fields(e: &EpisodeStats) -> [String; 7] {
    [
        e.steps.to_string(),
        format!("{:.6}", e.ret),
        e.outcome.as_str().to_owned(),
        e.collided_with.map_or(String::new(), |b| b.as_str().to_owned()),
        format!("{:.6}", e.path_length),
        format!("{:.6}", e.min_clearance),
        // Empty without a moving obstacle.
        if e.min_moving_gap.is_finite() { format!("{:.6}", e.min_moving_gap) } else { String::new() },
    ]
}

fn header(first: &[&'static str]) -> Vec<&'static str> {
    first.iter().copied().chain(EPISODE_COLUMNS).collect()
}

/// `episodes.csv`: seed, epoch (1-based), then the episode columns. A seed whose learner
/// diverged ends with one row at the epoch it diverged in, whose outcome is `diverged` and whose
/// other columns are empty.
pub fn episodes_csv(log: &RunLog) -> Result<Vec<u8>> {
    let rows = log.seeds.iter().flat_map(|s| {
        let trained = s.train.iter().enumerate().map(move |(i, e)| {
            let mut row = vec![s.index.to_string(), (i + 1).to_string()];
            row.extend(episode_fields(e));
            row
        });
        trained.chain(s.diverged.map(|epoch| diverged_row(s.index, epoch, 0)))
    });
    to_bytes(&header(&["seed", "epoch"]), rows)
}

/// The columns of `eval.csv`.
pub fn eval_header() -> Vec<&'static str> {
    header(&["seed", "epoch", "success", "collision"])
}

/// One `eval.csv` row per (seed, evaluated epoch); a seed whose learner diverged ends with a
/// row at the epoch it diverged in, whose outcome is `diverged` and whose other columns are empty.
pub fn eval_rows(log: &RunLog) -> impl Iterator<Item = Vec<String>> + '_ {
    log.seeds.iter().flat_map(|s| {
        let evaluated = s.eval.iter().map(move |r| {
            let e = &r.stats;
            let flag = |o| if e.outcome == o { "1" } else { "0" }.to_owned();
            let mut row =
                vec![s.index.to_string(), r.epoch.to_string(), flag(Outcome::Goal), flag(Outcome::Collision)];
            row.extend(episode_fields(e));
            row
        });
        evaluated.chain(s.diverged.map(|epoch| diverged_row(s.index, epoch, 2)))
    })
}

/// The row that marks a diverged seed: seed, epoch, `blanks` empty columns, then the episode
/// columns with `diverged` as the outcome and the rest empty.
fn diverged_row(seed: u32, epoch: u32, blanks: usize) -> Vec<String> {
    let mut row = vec![seed.to_string(), epoch.to_string()];
    row.extend(std::iter::repeat_n(String::new(), blanks));
    row.extend(EPISODE_COLUMNS.map(|c| if c == "outcome" { "diverged" } else { "" }.to_owned()));
    row
}

/// `eval.csv`: seed, epoch (training epochs completed), success and collision as 0/1, then the
/// episode columns.
pub fn eval_csv(log: &RunLog) -> Result<Vec<u8>> {
    to_bytes(&eval_header(), eval_rows(log))
}

/// An ablation's `long.csv`: `eval.csv` of every condition, with the condition first.
pub fn long_csv(conditions: &[(&str, &RunLog)]) -> Result<Vec<u8>> {
    let head: Vec<&str> = std::iter::once("condition").chain(eval_header()).collect();
    let rows = conditions.iter().flat_map(|&(name, log)| {
        eval_rows(log).map(move |r| std::iter::once(name.to_owned()).chain(r).collect::<Vec<String>>())
    });
    to_bytes(&head, rows)
}

/// `heldout.csv` (an ablation's has the condition first): one row per (seed, held-out layout)
/// for the final greedy policy, then the episode columns.
pub fn heldout_csv(
    plan_layouts: &[u64],
    conditions: &[(&str, &RunLog)],
    with_condition: bool,
) -> Result<Vec<u8>> {
    let first: &[&str] =
        if with_condition { &["condition", "seed", "layout_seed"] } else { &["seed", "layout_seed"] };
    let rows = conditions.iter().flat_map(|&(name, log)| {
        log.seeds.iter().flat_map(move |s| {
            s.heldout.iter().zip(plan_layouts).map(move |(e, k)| {
                let mut row = if with_condition { vec![name.to_owned()] } else { Vec::new() };
                row.extend([s.index.to_string(), k.to_string()]);
                row.extend(episode_fields(e));
                row
            })
        })
    });
    to_bytes(&header(first), rows)
}

/// `counterfactuals.csv`: one row per (view, seed, held-out layout) for the final greedy policy
/// with its view of the mover replaced (`frozen`, `other_draw`), then the episode columns.
pub fn counterfactuals_csv(plan_layouts: &[u64], log: &RunLog) -> Result<Vec<u8>> {
    let rows = log.seeds.iter().flat_map(|s| {
        s.counterfactuals.iter().flat_map(move |c| {
            c.heldout.iter().zip(plan_layouts).map(move |(e, k)| {
                let mut row = vec![c.kind.as_str().to_owned(), s.index.to_string(), k.to_string()];
                row.extend(episode_fields(e));
                row
            })
        })
    });
    to_bytes(&header(&["view", "seed", "layout_seed"]), rows)
}

/// `reproduce baselines`' `episodes.csv`: one row per (scenario, controller, unit, evaluation
/// episode); a unit is a trained seed for the learned policy and the episode itself otherwise.
pub fn baselines_csv(
    plan: &crate::experiment::baselines::BaselinesPlan,
    outcomes: &[Vec<crate::experiment::baselines::Outcomes>],
) -> Result<Vec<u8>> {
    let rows = plan.scenarios.iter().zip(outcomes).flat_map(|((id, _), per)| {
        per.iter().flat_map(move |o| {
            let name = &plan.controllers[o.controller].0;
            let single = o.units.iter().all(|u| u.len() == 1);
            o.units.iter().enumerate().flat_map(move |(u, eps)| {
                eps.iter().enumerate().map(move |(k, e)| {
                    let episode = if single { u } else { k };
                    let mut row = vec![id.clone(), name.clone(), u.to_string(), episode.to_string()];
                    row.extend(episode_fields(e));
                    row
                })
            })
        })
    });
    to_bytes(&header(&["scenario", "controller", "unit", "episode"]), rows)
}
