//! No decision depends on the bootstrap's resampling draw: rerun with other draws, a claim's
//! verdict and an ablation's or the baselines' comparison never turn into their opposite. A
//! decision whose CI end lies within Monte-Carlo error of its threshold says "inconclusive".

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use qavoid::experiment::ablation;
use qavoid::experiment::run::run;
use qavoid::experiment::spec::{self, Overrides, Plan};
use qavoid::experiment::summary::summarize;
use qavoid::seed::{ClaimStat, Stat, Streams};
use qavoid::stats::{
    probability_of_improvement, two_sample_bootstrap_ci, BootstrapConfig, Comparison, Decision,
};

const DRAWS: u64 = 8;

/// Decisive outcomes (not `Inconclusive`) agree: at most one distinct value.
fn agree<T: PartialEq + std::fmt::Debug + Copy>(values: &[T], inconclusive: T, what: &str) {
    let decisive: Vec<T> = values.iter().copied().filter(|v| *v != inconclusive).collect();
    assert!(decisive.windows(2).all(|w| w[0] == w[1]), "{what} flips with the resampling draw: {values:?}");
}

/// Two samples whose probability-of-improvement CI has its lower end at ½ within Monte-Carlo
/// error: the naive decision `lo > ½` flips between resampling draws (so this test could fail),
/// the robust one never contradicts itself.
#[test]
fn a_ci_end_at_the_threshold_is_inconclusive_not_a_coin_flip() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut normalish = || (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
    let y: Vec<f64> = (0..30).map(|_| normalish()).collect();
    let x0: Vec<f64> = (0..30).map(|_| normalish()).collect();
    let cfg = BootstrapConfig::default();
    // Shift x up until the naive verdict flips across draws.
    for shift in 0..2000 {
        let x: Vec<f64> = x0.iter().map(|v| v + f64::from(shift) * 0.001).collect();
        let cis: Vec<_> = (0..DRAWS)
            .map(|r| {
                let mut rng = Streams::new(1, r + 1).rng(Stat::Claim(ClaimStat::FirstSuccess));
                two_sample_bootstrap_ci(&x, &y, probability_of_improvement, &cfg, &mut rng)
            })
            .collect();
        let naive: Vec<bool> = cis.iter().map(|c| c.lo > 0.5).collect();
        if naive.iter().any(|&b| b) && naive.iter().any(|&b| !b) {
            let robust: Vec<Decision> = cis.iter().map(|c| c.above(0.5)).collect();
            agree(&robust, Decision::Inconclusive, "the robust decision");
            assert!(robust.contains(&Decision::Inconclusive), "{robust:?}");
            return;
        }
    }
    panic!("no shift put the CI end at ½");
}

fn with_draw(plan: &Plan, draw: u64) -> Plan {
    let mut p = plan.clone();
    p.bootstrap.resampling = draw;
    for v in &mut p.variants {
        v.plan.bootstrap.resampling = draw;
    }
    p
}

#[test]
fn claims_never_flip_with_the_resampling_draw() {
    let file = common::root().join("experiments/crossing.toml");
    let plan = spec::load(&file, &Overrides { quick: true, seeds: Some(6) }).unwrap();
    let log = run(&plan, &|| ());
    let summaries: Vec<_> = (0..DRAWS).map(|r| summarize(&with_draw(&plan, r), &log)).collect();
    for (k, c) in summaries[0].claims.iter().enumerate() {
        // (met, inconclusive) per draw: inconclusive ones may differ, decisive ones may not.
        let verdicts: Vec<Option<Option<bool>>> =
            summaries.iter().map(|s| (!s.claims[k].inconclusive).then_some(s.claims[k].met)).collect();
        agree(&verdicts, None, &c.id);
    }
}

#[test]
fn ablation_comparisons_never_flip_with_the_resampling_draw() {
    let file = common::root().join("experiments/ablation_sensitivity_fig7.toml");
    let plan = ablation::load(&file, &Overrides { quick: true, seeds: Some(8) }).unwrap();
    let logs = ablation::run_all(&plan, &|| ());
    let summaries: Vec<_> = (0..DRAWS)
        .map(|r| {
            let mut p = plan.clone();
            p.conditions.iter_mut().for_each(|(_, c)| c.bootstrap.resampling = r);
            ablation::summarize(&p, &logs)
        })
        .collect();
    for (k, c) in summaries[0].conditions.iter().enumerate() {
        let v: Vec<Option<Comparison>> = summaries.iter().map(|s| s.conditions[k].vs_reference).collect();
        agree(&v, Some(Comparison::Inconclusive), &c.name);
    }
}
