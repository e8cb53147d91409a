//! Determinism: the same experiment run twice, once on one thread and once on two, gives
//! identical bytes in every output file. (Two runs on different thread counts catch whatever two
//! runs on the same count would: a hash order, a clock, an uninitialised byte, and also a result
//! that depends on how seeds are scheduled.)

mod common;

use qavoid::experiment::run::run;
use qavoid::experiment::spec::Overrides;
use qavoid::experiment::study::{Finished, Study};
use qavoid::experiment::summary::summarize;
use qavoid::output;

fn run_into(id: &str, name: &str, threads: usize) -> Vec<(String, Vec<u8>)> {
    let path = common::root().join(format!("experiments/{id}.toml"));
    let plan = qavoid::experiment::spec::load(&path, &Overrides { quick: true, seeds: Some(6) }).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let log = pool.install(|| run(&plan, &|| ()));
    let summary = summarize(&plan, &log);
    let dir = common::scratch(name);
    let finished = Finished::Experiment { log, summary: Box::new(summary) };
    output::write(
        &dir,
        &Study::from(plan),
        &finished,
        &format!("qavoid reproduce {id} --quick --seeds 6"),
        None,
    )
    .unwrap();
    common::files(&dir)
}

/// fig7 (static), combined (static and a moving obstacle with per-episode phases) and
/// generalise_combined (training on generated layouts, evaluation on held-out ones).
#[test]
fn same_seed_same_bytes_on_one_and_two_threads() {
    for id in ["fig7", "combined", "generalise_combined"] {
        same_bytes(id);
    }
}

fn same_bytes(id: &str) {
    let a = run_into(id, &format!("det-{id}-a-1"), 1);
    let c = run_into(id, &format!("det-{id}-c-2"), 2);
    let names: Vec<&str> = a.iter().map(|(n, _)| n.as_str()).collect();
    for expected in
        ["episodes.csv", "eval.csv", "summary.json", "config.toml", "manifest.json", "trajectory.png"]
    {
        assert!(names.contains(&expected), "{expected} missing from {names:?}");
    }
    if id.starts_with("generalise") {
        assert!(names.contains(&"heldout.csv"), "heldout.csv missing from {names:?}");
    }
    assert_eq!(a.len(), c.len(), "{id}: the two runs wrote different numbers of files");
    for ((na, ba), (nc, bc)) in a.iter().zip(c.iter()) {
        assert_eq!(na, nc);
        assert!(ba == bc, "{id}: {na} differs between the runs on 1 and on 2 threads");
    }
}

#[test]
fn a_different_master_seed_changes_the_run() {
    let plan = common::fig7(&Overrides { quick: true, seeds: Some(2) });
    let mut other = plan.clone();
    other.master_seed += 1;
    assert_ne!(run(&plan, &|| ()), run(&other, &|| ()));
}

/// Every file under `dir`, recursively, by its path relative to `dir`.
fn tree(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// Every experiment, ablation and the baselines at their reduced size (`reproduce all --quick`)
/// through the command line: a run on one thread and a run on two (`RAYON_NUM_THREADS`) write
/// the same bytes in every file (recordings included), and so do their caches of finished seeds.
#[test]
fn every_experiment_gives_the_same_bytes_twice_and_on_one_or_two_threads() {
    let root = common::scratch("det-all");
    let runs: Vec<_> = [("a", "1"), ("c", "2")]
        .iter()
        .map(|(name, threads)| {
            let out = root.join(name);
            let o = std::process::Command::new(env!("CARGO_BIN_EXE_qavoid"))
                .args(["reproduce", "all", "--quick", "--out"])
                .arg(&out)
                .current_dir(common::root())
                .env("RAYON_NUM_THREADS", threads)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            (format!("{name} ({threads} thread(s))"), tree(&out))
        })
        .collect();
    let (first, reference) = &runs[0];
    let experiments = std::fs::read_dir(common::root().join("experiments"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "toml"))
        .count();
    let summaries = reference.iter().filter(|(n, _)| n.ends_with("summary.json")).count();
    assert_eq!(summaries, experiments, "every experiment ran");
    for (name, files) in &runs[1..] {
        let names = |f: &[(String, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
        assert_eq!(names(reference), names(files), "{first} vs {name}: different files");
        for ((n, a), (_, b)) in reference.iter().zip(files) {
            assert!(a == b, "{n} differs between {first} and {name}");
        }
    }
}
