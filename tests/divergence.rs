//! A learner that diverges is reported, not crashed: its seed stops training, is marked
//! `diverged` in the CSVs and the summary, and the run goes on with the other seeds.

mod common;

use qavoid::experiment::run::run;
use qavoid::experiment::spec::{parse, Overrides, Plan};
use qavoid::experiment::study::{Finished, Study};
use qavoid::experiment::summary::summarize;
use qavoid::output::{self, tables};

/// fig7 (without its confirmation run and control) with a tanh network started from huge weights,
/// a large step size and γ near 1: in the quick run, seed 1's weights leave the finite numbers at
/// epoch 17, seed 0's stay finite (found by a scan of activations, initial ranges, step sizes and
/// discounts; the only such setting among 72).
fn unstable() -> Plan {
    let text = common::fig7_text_without_variants()
        .replace("learning_rate = 0.1", "learning_rate = 1")
        .replace("activation = \"sigmoid\"", "activation = \"tanh\"")
        .replace("init_range = 0.5", "init_range = 100")
        .replace("gamma = 0.7", "gamma = 0.99");
    parse(&text, std::path::Path::new("unstable.toml"), &Overrides { quick: true, seeds: Some(2) }).unwrap()
}

#[test]
fn a_diverged_seed_is_marked_and_the_run_goes_on() {
    let plan = unstable();
    let log = run(&plan, &|| ());
    let (healthy, diverged) = (&log.seeds[0], &log.seeds[1]);
    assert_eq!(healthy.diverged, None);
    assert_eq!(healthy.train.len(), plan.epochs as usize, "the other seed trains to the end");
    let at = diverged.diverged.expect("seed 1 diverges");
    assert!(at > 0 && at < plan.epochs, "diverged at epoch {at}");
    // Training stopped where it diverged: nothing after, no Q maps of nonsense.
    assert!(diverged.train.len() <= at as usize);
    assert!(diverged
        .eval
        .iter()
        .all(|e| e.epoch < at || (e.epoch == at && diverged.train.len() == at as usize)));
    assert!(diverged.q_maps.is_empty());
    assert_eq!(log.diverged(), vec![1]);

    // The summary is over the healthy seed and names the diverged one.
    let summary = summarize(&plan, &log);
    assert_eq!(summary.diverged, vec![1]);
    assert_eq!(summary.seeds, 1);
    assert!(summary.claims.iter().all(|c| c.n == 1));

    // Each CSV ends the seed with a `diverged` row at that epoch.
    let episodes = String::from_utf8(tables::episodes_csv(&log).unwrap()).unwrap();
    let marker = format!("1,{at},,,diverged,,,,");
    assert_eq!(episodes.lines().filter(|l| l.starts_with(&marker)).count(), 1, "{marker} in episodes.csv");
    assert_eq!(episodes.lines().last().unwrap(), marker);
    let eval = String::from_utf8(tables::eval_csv(&log).unwrap()).unwrap();
    assert!(eval.lines().any(|l| l == format!("1,{at},,,,,diverged,,,,")), "eval.csv marks it");
    assert!(!episodes.contains("NaN") && !episodes.contains("inf"), "no non-finite number reaches a CSV");

    // And every output is still written.
    let dir = common::scratch("divergence");
    let finished = Finished::Experiment { log, summary: Box::new(summary) };
    output::write(&dir, &Study::from(plan), &finished, "qavoid run unstable.toml --quick --seeds 2", None)
        .unwrap();
    let json = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(json.contains("\"diverged\": [\n    1\n  ]"), "{json}");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("diverged"), "the report says so");
}

/// Even a run in which every seed diverged summarises and writes its outputs: the statistics
/// are then over no seed, and say so.
#[test]
fn a_run_whose_every_seed_diverged_still_writes_its_outputs() {
    let plan = unstable();
    let mut log = run(&plan, &|| ());
    for s in &mut log.seeds {
        s.diverged.get_or_insert(3);
    }
    let summary = summarize(&plan, &log);
    assert_eq!(summary.seeds, 0);
    assert_eq!(summary.diverged, vec![0, 1]);
    let dir = common::scratch("divergence-all");
    let finished = Finished::Experiment { log, summary: Box::new(summary) };
    output::write(&dir, &Study::from(plan), &finished, "qavoid run unstable.toml --quick --seeds 2", None)
        .unwrap();
    assert!(dir.join("summary.json").is_file());
}
