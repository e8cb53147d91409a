//! The γ tuning table in REPRODUCTION.md is what `experiments/tuning/` gives. Slow (twelve full
//! runs), so it runs only with QAVOID_SLOW=1 (CI sets it).

mod common;

use qavoid::experiment::run::run;
use qavoid::experiment::spec::{load, Overrides};
use qavoid::experiment::summary::summarize;

#[test]
fn the_gamma_table_is_what_the_tuning_runs_give() {
    if std::env::var_os("QAVOID_SLOW").is_none() {
        eprintln!("skipped: set QAVOID_SLOW=1 to rerun the tuning table");
        return;
    }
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
            let path = common::root().join(format!("experiments/tuning/{task}_gamma_{gamma}.toml"));
            let plan = load(&path, &Overrides::default()).unwrap();
            let summary = summarize(&plan, &run(&plan, &|| ()));
            let value =
                summary.claims.iter().find(|c| c.id == "final_greedy_success").unwrap().value.unwrap();
            assert_eq!(&format!("{value:.3}"), cell.trim_matches('*'), "{task} γ = {gamma}");
        }
    }
}
