//! The committed results are what the code computes, and REPRODUCTION.md shows what they say.

mod common;

use qavoid::experiment::run::run;
use qavoid::experiment::spec::{self, Overrides};
use qavoid::experiment::study::{Finished, Study, StudySummary};
use qavoid::experiment::summary::summarize;
use qavoid::output::{self, report};

/// Re-runs the default `reproduce <id>` of every committed result and compares every file byte
/// for byte (`manifest.json` records the git revision, so only its other fields are compared).
#[test]
fn committed_results_are_what_the_code_computes() {
    let mut checked = Vec::new();
    for entry in std::fs::read_dir(common::root().join("results")).unwrap() {
        let committed = entry.unwrap().path();
        let id = committed.file_name().unwrap().to_string_lossy().into_owned();
        let file = common::root().join("experiments").join(format!("{id}.toml"));
        if !file.is_file()
            || qavoid::experiment::ablation::is_ablation(&file)
            || qavoid::experiment::baselines::is_baselines(&file)
        {
            continue;
        }
        let plan = spec::load(&file, &Overrides::default()).unwrap();
        let log = run(&plan, &|| ());
        let summary = summarize(&plan, &log);
        let dir = common::scratch(&format!("reproduce-{id}"));
        let finished = Finished::Experiment { log, summary: Box::new(summary) };
        output::write(&dir, &Study::from(plan), &finished, &format!("qavoid reproduce {id}"), None).unwrap();
        assert_same_outputs(&committed, &dir, &id, cfg!(feature = "rerun"));
        checked.push(id);
    }
    checked.sort();
    for id in ["combined", "fig7", "fig8", "fig9"] {
        assert!(checked.iter().any(|c| c == id), "results/{id} is not committed (checked {checked:?})");
    }
}

#[test]
fn reproduction_md_tables_match_the_committed_summaries() {
    let doc = std::fs::read_to_string(common::root().join("REPRODUCTION.md")).unwrap();
    let mut checked = 0;
    for entry in std::fs::read_dir(common::root().join("results")).unwrap() {
        let dir = entry.unwrap().path();
        let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else {
            continue;
        };
        let summary = StudySummary::from_json(&text).unwrap();
        let (id, table) = (summary.id().to_owned(), report::block(&summary));
        let block = report::extract(&doc, &id)
            .unwrap_or_else(|| panic!("REPRODUCTION.md has no generated block for {id}"));
        assert_eq!(block, table, "REPRODUCTION.md is stale for {id}: run `cargo run --release -- report`");
        checked += 1;
    }
    assert!(checked >= 1, "no committed summaries found");
}

/// A fresh `reproduce all` by a built binary equals every committed result byte for byte, the
/// ablations and the baselines included, which take too long in the test profile in process.
/// Made by `.ci/fresh-results.sh BIN DIR` and read from `QAVOID_FRESH_RESULTS=DIR`; CI runs it
/// with the release binary. Skipped without the variable.
#[test]
fn a_fresh_run_of_every_study_equals_the_committed_results() {
    let Some(fresh) = common::fresh_results() else {
        eprintln!("skipped: run `.ci/fresh-results.sh BIN DIR` and set QAVOID_FRESH_RESULTS=DIR");
        return;
    };
    let fresh = fresh.join("results");
    // A binary built without the `rerun` feature writes no recording.
    let recorded = fresh.join("fig7").join("fig7.rrd").is_file();
    let mut checked = Vec::new();
    for entry in std::fs::read_dir(common::root().join("results")).unwrap() {
        let committed = entry.unwrap().path();
        let id = committed.file_name().unwrap().to_string_lossy().into_owned();
        if !common::root().join("experiments").join(format!("{id}.toml")).is_file() {
            continue;
        }
        let dir = fresh.join(&id);
        assert!(dir.is_dir(), "{} holds no run of {id}", fresh.display());
        assert_same_outputs(&committed, &dir, &id, recorded);
        checked.push(id);
    }
    for entry in std::fs::read_dir(&fresh).unwrap() {
        let id = entry.unwrap().file_name().to_string_lossy().into_owned();
        // Hidden entries are the runs' folder locks.
        assert!(id.starts_with('.') || checked.contains(&id), "{id} was run but has no committed result");
    }
    let kinds = |f: fn(&std::path::Path) -> bool| {
        checked.iter().filter(|id| f(&common::root().join(format!("experiments/{id}.toml")))).count()
    };
    assert!(kinds(qavoid::experiment::ablation::is_ablation) >= 4, "{checked:?}");
    assert_eq!(kinds(qavoid::experiment::baselines::is_baselines), 1, "{checked:?}");
}

/// Recordings committed (the others are written by every run but not committed: .gitignore).
const COMMITTED_RECORDINGS: [&str; 2] = ["fig7.rrd", "crossing.rrd"];

/// Every file of a fresh run in `dir` equals its committed copy, byte for byte (but
/// `manifest.json` for its git revision, and, unless the run was `recorded`, for the recording
/// a build without the `rerun` feature does not write); recordings are compared where they are
/// committed.
fn assert_same_outputs(committed: &std::path::Path, dir: &std::path::Path, id: &str, recorded: bool) {
    for (name, bytes) in common::files(dir) {
        let path = committed.join(&name);
        if name.ends_with(".rrd") && !COMMITTED_RECORDINGS.contains(&name.as_str()) {
            continue;
        }
        assert!(path.is_file(), "{} is not committed", path.display());
        let old = common::content(&path);
        if name == "manifest.json" {
            let mut a: serde_json::Value = serde_json::from_slice(&old).unwrap();
            let mut b: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            for m in [&mut a, &mut b] {
                m["git_revision"] = serde_json::Value::Null;
                if !recorded {
                    if let Some(files) = m["files"].as_array_mut() {
                        files.retain(|f| !f.as_str().is_some_and(|n| n.ends_with(".rrd")));
                    }
                }
            }
            assert_eq!(a, b, "results/{id}/manifest.json differs");
        } else {
            assert!(
                old == bytes,
                "results/{id}/{name} is stale: rerun `cargo run --release -- reproduce {id}` and `cargo run --release -- report`"
            );
        }
    }
}
