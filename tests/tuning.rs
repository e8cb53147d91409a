//! The γ tuning table in REPRODUCTION.md is what `experiments/tuning/` gives. Twelve full runs
//! are too slow in the test profile, so the test reads the runs a built binary made
//! (`.ci/fresh-results.sh BIN DIR`, then `QAVOID_FRESH_RESULTS=DIR`; CI does this with the
//! release binary), and is skipped without them.

mod common;

use qavoid::experiment::study::StudySummary;

#[test]
fn the_gamma_table_is_what_the_tuning_runs_give() {
    let Some(fresh) = common::fresh_results() else {
        eprintln!("skipped: run `.ci/fresh-results.sh BIN DIR` and set QAVOID_FRESH_RESULTS=DIR");
        return;
    };
    let doc = std::fs::read_to_string(common::root().join("REPRODUCTION.md")).unwrap();
    let begin = doc.find("<!-- BEGIN TUNING TABLE -->").expect("tuning table markers");
    let end = doc.find("<!-- END TUNING TABLE -->").expect("tuning table markers");
    let rows: Vec<Vec<String>> = doc[begin..end]
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            l.split('|').map(|c| c.trim().trim_matches('`').to_owned()).filter(|c| !c.is_empty()).collect()
        })
        .collect();
    assert_eq!(rows.len(), 3, "{rows:?}");
    for row in rows {
        let task = &row[0];
        for (gamma, cell) in ["0p5", "0p7", "0p9", "0p95"].iter().zip(&row[1..]) {
            let path = fresh.join(format!("tuning/{task}_gamma_{gamma}/summary.json"));
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let StudySummary::Experiment(summary) = StudySummary::from_json(&text).unwrap() else {
                panic!("{} is not an experiment's summary", path.display());
            };
            let value =
                summary.claims.iter().find(|c| c.id == "final_greedy_success").unwrap().value.unwrap();
            assert_eq!(&format!("{value:.3}"), cell.trim_matches('*'), "{task} γ = {gamma}");
        }
    }
}
