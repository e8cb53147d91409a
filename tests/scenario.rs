//! The fig7 layout makes the task real: the straight path from start to target is blocked, and a
//! controller that only turns toward the target collides.

mod common;

use qavoid::experiment::spec::Overrides;
use qavoid::sim::env::{Env, Outcome};

#[test]
fn the_straight_segment_from_start_to_target_crosses_an_obstacle() {
    let plan = common::fig7(&Overrides::default());
    let env = &plan.env;
    let (a, b) = (env.start.pos, env.target);
    // Swept by the robot's disc: some obstacle is nearer to the segment than the robot's radius.
    let blocking: Vec<f64> = env.world.obstacles.iter().map(|s| s.segment_distance(a, b)).collect();
    assert!(blocking.iter().any(|&d| d < env.robot.radius), "segment distances {blocking:?}");
    // In fact the first circle's centre lies on it.
    assert_eq!(blocking[0], 0.0);
}

#[test]
fn a_controller_that_only_turns_toward_the_target_collides() {
    let plan = common::fig7(&Overrides::default());
    let mut env = Env::new(plan.env.clone());
    let (outcome, _) = seek_target(&mut env, &[]);
    assert_eq!(outcome, Outcome::Collision, "after {} steps", env.steps());
    // It hits the circle on the diagonal, not a wall: the robot is about its radius from the
    // circle's surface, near (4, 4) − 0.95·(1, 1)/√2.
    let p = env.pose().pos;
    assert!((p.x - p.y).abs() < 0.05 && (p.x - (4.0 - 0.95 / 2f64.sqrt())).abs() < 0.05, "{p:?}");
}

fn load(id: &str) -> qavoid::experiment::spec::Plan {
    qavoid::experiment::spec::load(
        &common::root().join(format!("experiments/{id}.toml")),
        &Overrides::default(),
    )
    .expect("validates")
}

/// Drives the target-seeking controller (nearest turn to θ_rt) with the mover phases given.
fn seek_target(env: &mut Env, phases: &[f64]) -> (Outcome, Option<qavoid::sim::env::Body>) {
    env.reset_with_phases(phases);
    let actions = env.config().actions.clone();
    loop {
        let bearing = env.theta_rt();
        let a = (0..actions.len())
            .min_by(|&i, &j| (actions[i] - bearing).abs().total_cmp(&(actions[j] - bearing).abs()))
            .unwrap();
        let r = env.step(a);
        if let Some(o) = r.outcome {
            return (o, r.collided_with);
        }
    }
}

#[test]
fn the_moving_obstacle_crosses_the_straight_path_at_every_phase() {
    let plan = load("fig8");
    let mut env = Env::new(plan.env.clone());
    let jitter = plan.env.movers[0].phase_jitter;
    // Every phase the episode can draw, in steps of 0.1 s: a target-seeking controller hits the
    // moving obstacle.
    let n = (2.0 * jitter / 0.1).round() as i32;
    for k in 0..=n {
        let phase = -jitter + f64::from(k) * 0.1;
        let (outcome, with) = seek_target(&mut env, &[phase]);
        assert_eq!(
            (outcome, with),
            (Outcome::Collision, Some(qavoid::sim::env::Body::Moving)),
            "phase {phase:.1} s"
        );
    }
}

#[test]
fn fig9_is_fig8_shown_at_the_arrival() {
    let (a, b) = (load("fig8"), load("fig9"));
    assert_eq!(a.env, b.env);
    assert_eq!((a.seeds, a.epochs, a.master_seed), (b.seeds, b.epochs, b.master_seed));
    assert_eq!(a.learner, b.learner);
    assert_ne!(a.spec.plot, b.spec.plot);
}

#[test]
fn the_combined_scenario_blocks_the_straight_path_twice() {
    let plan = load("combined");
    let env = &plan.env;
    let (a, b) = (env.start.pos, env.target);
    // A static obstacle lies on the straight segment...
    assert!(env.world.obstacles.iter().any(|s| s.segment_distance(a, b) < env.robot.radius));
    // ...and the moving obstacle's beat crosses it: its line x = 5.3 spans the whole arena height.
    let m = &env.movers[0];
    let ys: Vec<f64> = (0..1030).map(|k| m.state(&env.world.arena, f64::from(k) * 0.1).pos.y).collect();
    let (lo, hi) = ys.iter().fold((f64::MAX, f64::MIN), |(l, h), &y| (l.min(y), h.max(y)));
    assert!(lo < a.y.min(b.y) - 1.0 && hi > a.y.max(b.y) + 1.0, "{lo}..{hi}");
    assert!((m.state(&env.world.arena, 12.3).pos.x - 5.3).abs() < 1e-12);
}

/// The hand-made behaviours are capable: with a fixed arbitration (avoid when something is near,
/// else go to the target) they reach the target in every episode of fig7, fig8 and combined,
/// over 20 mover phases each. What a learner selecting among them fails to do is its own doing.
#[test]
fn the_behaviours_under_a_fixed_arbitration_solve_every_figure() {
    use qavoid::agent::behaviour::{fixed_arbitration, Behaviour, BehaviourSet};
    use rand::SeedableRng;
    let range = 1.0;
    let set =
        BehaviourSet { choices: Behaviour::ALL.to_vec(), avoid_range: range, wander_turn_probability: 0.3 };
    for id in ["fig7", "fig8", "combined"] {
        let plan = load(id);
        let mut env = Env::new(plan.env.clone());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for episode in 0..20 {
            env.reset(&mut rng);
            let outcome = loop {
                let p = env.percepts();
                let choice = set.choices.iter().position(|&b| b == fixed_arbitration(&p, range)).unwrap();
                let action = set.action(choice, &p, &plan.env.actions, &mut rng);
                if let Some(o) = env.step(action).outcome {
                    break o;
                }
            };
            assert_eq!(outcome, Outcome::Goal, "{id} episode {episode} after {} steps", env.steps());
        }
    }
}
