//! CSV tables of a run: one row per training episode (`episodes.csv`) and one per greedy
//! evaluation (`eval.csv`). Numbers are written with fixed precision so the bytes are stable.

use anyhow::Result;

use crate::experiment::run::{EpisodeStats, RunLog};

fn to_bytes(header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for row in rows {
        w.write_record(&row)?;
    }
    w.into_inner()
        .map_err(|e| anyhow::anyhow!("csv buffer: {e}"))
}

fn episode_fields(e: &EpisodeStats) -> [String; 5] {
    [
        e.steps.to_string(),
        format!("{:.6}", e.ret),
        e.outcome.as_str().to_owned(),
        format!("{:.6}", e.path_length),
        format!("{:.6}", e.min_clearance),
    ]
}

/// `episodes.csv`: seed, epoch (1-based), steps, return, outcome, path_length, min_clearance.
pub fn episodes_csv(log: &RunLog) -> Result<Vec<u8>> {
    let rows = log.seeds.iter().flat_map(|s| {
        s.train.iter().enumerate().map(move |(i, e)| {
            let mut row = vec![s.index.to_string(), (i + 1).to_string()];
            row.extend(episode_fields(e));
            row
        })
    });
    to_bytes(
        &[
            "seed",
            "epoch",
            "steps",
            "return",
            "outcome",
            "path_length",
            "min_clearance",
        ],
        rows,
    )
}

/// `eval.csv`: seed, epoch (training epochs completed), success, collision, steps, path_length,
/// min_clearance, return, outcome.
pub fn eval_csv(log: &RunLog) -> Result<Vec<u8>> {
    let rows = log.seeds.iter().flat_map(|s| {
        s.eval.iter().map(move |r| {
            let e = &r.stats;
            let [steps, ret, outcome, path, clearance] = episode_fields(e);
            let flag = |o| if e.outcome == o { "1" } else { "0" }.to_owned();
            vec![
                s.index.to_string(),
                r.epoch.to_string(),
                flag(crate::sim::env::Outcome::Goal),
                flag(crate::sim::env::Outcome::Collision),
                steps,
                path,
                clearance,
                ret,
                outcome,
            ]
        })
    });
    to_bytes(
        &[
            "seed",
            "epoch",
            "success",
            "collision",
            "steps",
            "path_length",
            "min_clearance",
            "return",
            "outcome",
        ],
        rows,
    )
}
