//! Learning: a small seeded run of the paper's method beats its own epoch-0 (untrained) policy.

mod common;

use qavoid::experiment::run::run;
use qavoid::experiment::spec::Overrides;
use qavoid::sim::env::Outcome;

#[test]
fn a_short_seeded_run_beats_the_untrained_policy() {
    let mut plan = common::fig7(&Overrides { quick: false, seeds: Some(8) });
    plan.epochs = 150;
    let log = run(&plan, &|| ());
    let rate = |epoch: u32| {
        log.seeds.iter().filter(|s| s.eval_at(epoch).unwrap().stats.outcome == Outcome::Goal).count() as f64
            / log.seeds.len() as f64
    };
    let before = rate(0);
    let after = rate(150);
    assert!(before <= 0.125, "untrained greedy policies should rarely reach the target: {before}");
    assert!(after >= 0.75, "after 150 epochs at least 6 of 8 seeds should reach the target: {after}");
    // Training collisions fall: the first 10 episodes vs the last 10.
    let collisions = |range: std::ops::Range<usize>| {
        log.seeds
            .iter()
            .map(|s| s.train[range.clone()].iter().filter(|e| e.outcome == Outcome::Collision).count())
            .sum::<usize>() as f64
            / (8 * range.len()) as f64
    };
    assert!(
        collisions(0..10) > 0.9 && collisions(140..150) < 0.2,
        "{} -> {}",
        collisions(0..10),
        collisions(140..150)
    );
}

#[test]
fn the_dynamic_learner_learns_to_pass_the_moving_obstacle() {
    let path = common::root().join("experiments/fig8.toml");
    let mut plan =
        qavoid::experiment::spec::load(&path, &Overrides { quick: false, seeds: Some(8) }).unwrap();
    plan.epochs = 600;
    let log = run(&plan, &|| ());
    let reached = |lo: u32| {
        log.seeds
            .iter()
            .flat_map(|s| s.eval.iter().filter(move |e| e.epoch >= lo))
            .filter(|e| e.stats.outcome == Outcome::Goal)
            .count() as f64
            / log.seeds.iter().map(|s| s.eval.iter().filter(|e| e.epoch >= lo).count()).sum::<usize>() as f64
    };
    let untrained = log.seeds.iter().filter(|s| s.eval_at(0).unwrap().stats.outcome == Outcome::Goal).count();
    assert_eq!(untrained, 0, "an untrained greedy policy does not pass the obstacle");
    // Over the greedy evaluations of epochs 500–600, most reach the target.
    assert!(reached(500) >= 0.7, "{}", reached(500));
}

/// Behaviour-level selection learns the dynamic task: the learner picks Obstacle Avoidance, Move
/// To Target or Wander each step (its Q-network has three outputs), and after 600 epochs most
/// greedy evaluations reach the target, none before training does.
#[test]
fn behaviour_selection_learns_the_dynamic_task() {
    let path = common::root().join("experiments/fig8.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[behaviours]\nchoices = [\"obstacle_avoidance\", \"move_to_target\", \"wander\"]\n\
           avoid_range = 1.0\nwander_turn_probability = 0.3\n";
    let mut plan =
        qavoid::experiment::spec::parse(&text, &path, &Overrides { quick: false, seeds: Some(8) }).unwrap();
    plan.epochs = 600;
    let log = run(&plan, &|| ());
    let late: Vec<_> = log.seeds.iter().flat_map(|s| s.eval.iter().filter(|e| e.epoch >= 550)).collect();
    let reached = late.iter().filter(|e| e.stats.outcome == Outcome::Goal).count() as f64 / late.len() as f64;
    assert!(reached >= 0.7, "{reached}");
}
