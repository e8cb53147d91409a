//! Loads an experiment file, trains one seed through the library's one loop and prints the
//! seed's claims, as `qavoid reproduce` would summarise them (with one seed, every interval is
//! a single point).
//!
//! ```text
//! cargo run --example train_one_seed                       # experiments/fig7.toml, --quick
//! cargo run --example train_one_seed -- experiments/fig8.toml
//! cargo run --release --example train_one_seed -- experiments/fig7.toml --full
//! ```

use qavoid::experiment::spec::Overrides;
use qavoid::experiment::study::{Finished, Study};
use qavoid::sim::env::Outcome;
use qavoid::work::{compute_all, Work};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let full = args.iter().any(|a| a == "--full");
    let path =
        args.iter().find(|a| !a.starts_with("--")).map(std::path::PathBuf::from).unwrap_or_else(|| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/fig7.toml")
        });
    // One seed; `--quick` (the plan's reduced budget) unless `--full`.
    let study = Study::load(&path, &Overrides { quick: !full, seeds: Some(1) })?;
    let Study::Experiment(plan) = &study else {
        return Err(format!("{} is an ablation or the baselines, not an experiment", path.display()).into());
    };
    println!("{}: {} ({} epochs, {} work units)", plan.id, plan.title, plan.epochs, study.units().len());
    // Every unit of the plan: the seed, and its confirmation run and controls if it has them.
    let units = compute_all(&study, &|| ());
    let Finished::Experiment { log, summary } = study.finish(units) else {
        unreachable!("an experiment finishes as one")
    };
    let seed = &log.seeds[0];
    let goals = seed.train.iter().filter(|e| e.outcome == Outcome::Goal).count();
    println!("seed 0: {} training episodes, {goals} reached the target", seed.train.len());
    for claim in &summary.claims {
        let value = claim.value.map_or("—".to_owned(), |v| format!("{v:.3}"));
        let verdict = match (claim.met, claim.inconclusive) {
            (_, true) => "inconclusive",
            (Some(true), _) => "met",
            (Some(false), _) => "not met",
            (None, _) => "measured",
        };
        println!("  {:<32} {value:>8}  {verdict}", claim.id);
    }
    Ok(())
}
