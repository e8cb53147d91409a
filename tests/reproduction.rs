//! The committed results are what the code computes, and REPRODUCTION.md shows what they say.

mod common;

use qavoid::experiment::run::run;
use qavoid::experiment::spec::Overrides;
use qavoid::experiment::summary::{summarize, Summary};
use qavoid::output::{report, write_run};

/// Re-runs the default `reproduce fig7` and compares every committed output byte for byte
/// (`manifest.json` records the git revision, so only its other fields are compared).
#[test]
fn committed_fig7_results_are_what_the_code_computes() {
    let committed = common::root().join("results/fig7");
    let plan = common::fig7(&Overrides::default());
    let log = run(&plan, &|| ());
    let summary = summarize(&plan, &log);
    let dir = common::scratch("reproduce-fig7");
    write_run(&dir, &plan, &log, &summary, "qavoid reproduce fig7", None).unwrap();
    for (name, bytes) in common::files(&dir) {
        let path = committed.join(&name);
        let old =
            std::fs::read(&path).unwrap_or_else(|_| panic!("{} is not committed", path.display()));
        if name == "manifest.json" {
            let mut a: serde_json::Value = serde_json::from_slice(&old).unwrap();
            let mut b: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            a["git_revision"] = serde_json::Value::Null;
            b["git_revision"] = serde_json::Value::Null;
            assert_eq!(a, b, "manifest.json differs");
        } else {
            assert!(
                old == bytes,
                "results/fig7/{name} is stale: rerun `cargo run --release -- reproduce fig7` and `cargo run --release -- report`"
            );
        }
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
        let summary: Summary = serde_json::from_str(&text).unwrap();
        let block = report::extract(&doc, &summary.id)
            .unwrap_or_else(|| panic!("REPRODUCTION.md has no generated block for {}", summary.id));
        assert_eq!(
            block,
            report::claims_table(&summary),
            "REPRODUCTION.md is stale: run `cargo run --release -- report`"
        );
        checked += 1;
    }
    assert!(checked >= 1, "no committed summaries found");
}
