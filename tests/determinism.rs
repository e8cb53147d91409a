//! Determinism: the same experiment twice, and on 1 vs 2 threads, gives identical bytes in every
//! output file.

mod common;

use qavoid::experiment::run::run;
use qavoid::experiment::spec::Overrides;
use qavoid::experiment::summary::summarize;
use qavoid::output::write_run;

fn run_into(name: &str, threads: usize) -> Vec<(String, Vec<u8>)> {
    let plan = common::fig7(&Overrides { quick: true, seeds: Some(6) });
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let log = pool.install(|| run(&plan, &|| ()));
    let summary = summarize(&plan, &log);
    let dir = common::scratch(name);
    write_run(&dir, &plan, &log, &summary, "qavoid reproduce fig7 --quick --seeds 6", None).unwrap();
    common::files(&dir)
}

#[test]
fn same_seed_same_bytes_on_one_and_two_threads() {
    let a = run_into("det-a-1", 1);
    let b = run_into("det-b-1", 1);
    let c = run_into("det-c-2", 2);
    let names: Vec<&str> = a.iter().map(|(n, _)| n.as_str()).collect();
    for expected in
        ["episodes.csv", "eval.csv", "summary.json", "config.toml", "manifest.json", "trajectory.png"]
    {
        assert!(names.contains(&expected), "{expected} missing from {names:?}");
    }
    for ((na, ba), ((nb, bb), (nc, bc))) in a.iter().zip(b.iter().zip(c.iter())) {
        assert_eq!(na, nb);
        assert_eq!(na, nc);
        assert!(ba == bb, "{na} differs between two identical runs");
        assert!(ba == bc, "{na} differs between 1 and 2 threads");
    }
}

#[test]
fn a_different_master_seed_changes_the_run() {
    let plan = common::fig7(&Overrides { quick: true, seeds: Some(2) });
    let mut other = plan.clone();
    other.master_seed += 1;
    assert_ne!(run(&plan, &|| ()), run(&other, &|| ()));
}
