//! Seed lanes: seeds trained in lockstep, one per lane (`experiment::lockstep`), give each
//! seed's log and network exactly as the seed trained alone (`run::train_seed`), on every kind
//! of experiment a network learner runs: static obstacles, a moving obstacle, both, a crossing
//! family, generated layouts with held-out evaluation, behaviours, and the learner's variants
//! (experience replay, a target network, double Q). Tabular Q cannot be laned, and the test
//! checks that `laneable` says so, and that a study says which of its seeds train in lanes.

mod common;

use qavoid::agent::Learner;
use qavoid::experiment::lockstep::{laneable, train_seeds};
use qavoid::experiment::run::train_seed;
use qavoid::experiment::spec::{load, Overrides, Plan};

/// The bytes of a seed's log and of its learner's weights (the target network's after the
/// online network's, when it has one).
fn bytes(log: &qavoid::experiment::log::SeedLog, agent: &Learner) -> (Vec<u8>, Vec<u64>) {
    let Learner::Nn(q) = agent else { panic!("a laned learner is a network") };
    let weights = std::iter::once(q.net())
        .chain(q.target_net())
        .flat_map(|net| [&net.w1, &net.b1, &net.w2, &net.b2])
        .flat_map(|v| v.iter().map(|x| x.to_bits()))
        .collect();
    (serde_json::to_vec(log).unwrap(), weights)
}

/// Trains `seeds` of `plan` in lanes and one by one, and compares every seed.
fn same_as_alone(name: &str, plan: &Plan, seeds: &[u32]) {
    assert!(laneable(plan), "{name} is laneable");
    let laned = train_seeds(plan, seeds, &|| ());
    assert_eq!(laned.len(), seeds.len());
    for (&seed, (log, agent)) in seeds.iter().zip(&laned) {
        let (alone_log, alone_agent) = train_seed(plan, seed, &|| ());
        assert_eq!(log.index, seed);
        let (a, b) = (bytes(log, agent), bytes(&alone_log, &alone_agent));
        assert!(a.0 == b.0, "{name}: seed {seed}'s log differs in lanes");
        assert!(a.1 == b.1, "{name}: seed {seed}'s network differs in lanes");
    }
}

fn quick(id: &str, seeds: u32) -> Plan {
    let path = common::root().join(format!("experiments/{id}.toml"));
    load(&path, &Overrides { quick: true, seeds: Some(seeds) }).unwrap()
}

#[test]
fn eight_static_seeds_in_lanes_are_each_seed_alone() {
    // Seed 0 traces its training episodes and draws the Q maps.
    same_as_alone("fig7", &quick("fig7", 8), &(0..8).collect::<Vec<_>>());
}

#[test]
fn moving_and_combined_seeds_in_lanes_are_each_seed_alone() {
    same_as_alone("fig8", &quick("fig8", 5), &[0, 1, 2, 3, 4]);
    same_as_alone("combined", &quick("combined", 3), &[2, 0, 5]);
}

#[test]
fn crossing_and_generalisation_seeds_in_lanes_are_each_seed_alone() {
    same_as_alone("crossing", &quick("crossing", 3), &[0, 1, 2]);
    same_as_alone("generalise_fig7", &quick("generalise_fig7", 2), &[0, 1]);
}

#[test]
fn behaviour_seeds_in_lanes_are_each_seed_alone() {
    let path = common::root().join("experiments/ablation_behaviours_fig7.toml");
    let ablation =
        qavoid::experiment::ablation::load(&path, &Overrides { quick: true, seeds: Some(3) }).unwrap();
    let (name, plan) =
        ablation.conditions.iter().find(|(_, p)| p.behaviours.is_some()).expect("a behaviours condition");
    same_as_alone(name, plan, &[0, 1, 2]);
}

/// Experience replay (each lane its own buffer and minibatch draws), a target network with
/// and without replay (each lane syncing its own), and double Q: the conditions of
/// `ablation_learner`, and the target network and double Q on the online update, syncing often.
#[test]
fn replay_and_target_network_seeds_in_lanes_are_each_seed_alone() {
    use qavoid::agent::nnq::TargetNet;
    use qavoid::agent::LearnerConfig;
    let path = common::root().join("experiments/ablation_learner.toml");
    let ablation =
        qavoid::experiment::ablation::load(&path, &Overrides { quick: true, seeds: Some(3) }).unwrap();
    let mut with_target = 0;
    for (name, plan) in &ablation.conditions {
        with_target += usize::from(plan.learner.nn().is_some_and(|c| c.target.is_some()));
        same_as_alone(name, plan, &[0, 1, 2]);
    }
    assert_eq!(with_target, 2, "ablation_learner has two conditions with a target network");
    let (_, online) = &ablation.conditions[0];
    for double in [false, true] {
        let mut plan = online.clone();
        let LearnerConfig::Nn(c) = &mut plan.learner else { panic!("fig8 learns with a network") };
        c.target = Some(TargetNet { sync: 37.try_into().unwrap(), double });
        same_as_alone(&format!("online, target network (double {double})"), &plan, &[4, 1]);
    }
}

#[test]
fn tabular_learners_are_not_laneable_and_networks_are() {
    let path = common::root().join("experiments/ablation_learner.toml");
    let ablation =
        qavoid::experiment::ablation::load(&path, &Overrides { quick: true, seeds: Some(1) }).unwrap();
    assert!(ablation.conditions.iter().all(|(_, p)| laneable(p)), "every NN-Q variant is laneable");
    let path = common::root().join("experiments/ablation_tabular_fig7.toml");
    let tabular =
        qavoid::experiment::ablation::load(&path, &Overrides { quick: true, seeds: Some(1) }).unwrap();
    assert!(tabular.conditions.iter().any(|(_, p)| !laneable(p) && p.learner.nn().is_none()));
}

/// The study says how its seeds train (the run prints it): in lanes, or one at a time and why,
/// naming each condition.
#[test]
fn a_study_says_which_seeds_train_in_lanes() {
    use qavoid::experiment::study::Study;
    let says = |id: &str| {
        let path = common::root().join(format!("experiments/{id}.toml"));
        Study::load(&path, &Overrides { quick: true, seeds: Some(1) }).unwrap().training()
    };
    assert_eq!(says("fig7").as_deref(), Some("seeds train in lanes of up to 8"));
    let learner = says("ablation_learner").unwrap();
    assert_eq!(
        learner,
        "seeds train in lanes of up to 8: `online (paper)`, `replay (10 000, batch 4)`, \
         `replay + target network (sync 500)`, `replay + target network + double Q`"
    );
    let tabular = says("ablation_tabular_fig7").unwrap();
    assert!(tabular.contains("` (tabular Q)"), "{tabular}");
    assert!(says("baselines").unwrap().starts_with("seeds train in lanes of up to 8: "));
}
