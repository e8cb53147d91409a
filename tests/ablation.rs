//! Ablations: every shipped file validates, a bad override names its condition and key, and a
//! small ablation writes every output, identically on 1 and 2 threads.

mod common;

use qavoid::experiment::ablation;
use qavoid::experiment::spec::Overrides;

fn shipped() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(common::root().join("experiments"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("ablation_")))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_ablation_validates() {
    let files = shipped();
    assert!(files.len() >= 4, "{files:?}");
    for f in files {
        assert!(ablation::is_ablation(&f));
        let plan = ablation::load(&f, &Overrides::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(plan.conditions.len() >= 2);
        assert!(plan.conditions.iter().all(|(_, p)| p.seeds >= 30), "≥ 30 seeds per condition");
        // Every condition runs the same seeds as the reference (common random numbers).
        let reference = &plan.conditions[plan.reference].1;
        assert!(plan.conditions.iter().all(|(_, p)| p.master_seed == reference.master_seed));
    }
}

#[test]
fn a_bad_override_names_the_condition_and_the_key() {
    let dir = common::scratch("ablation-bad");
    std::fs::copy(common::root().join("experiments/fig7.toml"), dir.join("fig7.toml")).unwrap();
    let text = std::fs::read_to_string(common::root().join("experiments/ablation_network.toml"))
        .unwrap()
        .replace("hidden = 36", "hidden = 0");
    let path = dir.join("ablation_network.toml");
    std::fs::write(&path, text).unwrap();
    let msg = ablation::load(&path, &Overrides::default()).unwrap_err().to_string();
    assert!(msg.contains("conditions[3] (36 sigmoid)") && msg.contains("learner.hidden"), "{msg}");
    let missing = "id = \"x\"\ntitle = \"x\"\nablation_of = \"fig7.toml\"\nquestion = \"q\"\nreference = \"nope\"\n[[conditions]]\nname = \"a\"\n[[conditions]]\nname = \"b\"\n";
    std::fs::write(dir.join("x.toml"), missing).unwrap();
    let msg = ablation::load(&dir.join("x.toml"), &Overrides::default()).unwrap_err().to_string();
    assert!(msg.contains("`reference`") && msg.contains("nope"), "{msg}");
}

fn quick_into(name: &str, threads: usize) -> Vec<(String, Vec<u8>)> {
    let path = common::root().join("experiments/ablation_network.toml");
    let plan = ablation::load(&path, &Overrides { quick: true, seeds: Some(4) }).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let (logs, summary) = pool.install(|| {
        let logs = ablation::run_all(&plan, &|| ());
        let summary = ablation::summarize(&plan, &logs);
        (logs, summary)
    });
    let reference = summary.conditions.iter().filter(|c| c.reference).count();
    assert_eq!(reference, 1);
    for c in &summary.conditions {
        assert_eq!(c.poi_vs_reference.is_none(), c.reference);
        if let Some(p) = c.poi_vs_reference {
            let v = p.point.unwrap();
            assert!((0.0..=1.0).contains(&v));
        }
    }
    let dir = common::scratch(name);
    let study = qavoid::experiment::study::Study::from(plan);
    let finished = qavoid::experiment::study::Finished::Ablation { logs, summary };
    qavoid::output::write(&dir, &study, &finished, "test", None).unwrap();
    common::files(&dir)
}

#[test]
fn a_small_ablation_writes_every_file_identically_on_one_and_two_threads() {
    let a = quick_into("ablation-1", 1);
    let b = quick_into("ablation-2", 2);
    let names: Vec<&str> = a.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "config.toml",
            "intervals.png",
            "intervals.svg",
            "learning_curve.png",
            "learning_curve.svg",
            "long.csv",
            "manifest.json",
            "report.md",
            "summary.json"
        ]
    );
    for ((n, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{n} differs between 1 and 2 threads");
    }
    let long = String::from_utf8(a.iter().find(|(n, _)| n == "long.csv").unwrap().1.clone()).unwrap();
    assert!(long.starts_with("condition,seed,epoch,success,collision,"));
    // 6 conditions × 4 seeds × (40 / 10 + 1) evaluations, plus the header.
    assert_eq!(long.lines().count(), 6 * 4 * 5 + 1);
}

/// Why `ablation_generalisation_fig7`'s behaviour condition gives every seed the same held-out
/// outcomes: its trained greedy policy selects Move To Target in every state it meets, so each
/// held-out episode is the go-to-target robot's, step for step (here on 3 seeds).
#[test]
fn the_behaviour_learner_on_generated_layouts_learns_to_only_move_to_the_target() {
    use qavoid::agent::controller::Controller;
    use qavoid::experiment::run::{heldout_episode, run_seed, Policy};
    let file = common::root().join("experiments/ablation_generalisation_fig7.toml");
    let plan = ablation::load(&file, &Overrides { quick: false, seeds: Some(3) }).unwrap();
    let (name, p) = plan.conditions.iter().find(|(n, _)| n.contains("behaviour")).unwrap();
    let g = p.generalisation.as_ref().unwrap();
    let mut env = qavoid::sim::env::Env::new(p.env.clone());
    let straight = Controller::Pursuit { offset: 0.0 };
    let go_to_target: Vec<_> = g
        .heldout
        .iter()
        .map(|(k, l)| heldout_episode(&mut env, Policy::Controller(&straight), *k, l, None).unwrap())
        .collect();
    for seed in 0..p.seeds {
        let log = run_seed(p, seed, &|| ());
        assert_eq!(log.heldout, go_to_target, "{name}, seed {seed}");
    }
}
