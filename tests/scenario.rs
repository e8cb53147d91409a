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
    let blocking: Vec<f64> = env
        .world
        .obstacles
        .iter()
        .map(|s| s.segment_distance(a, b))
        .collect();
    assert!(
        blocking.iter().any(|&d| d < env.robot.radius),
        "segment distances {blocking:?}"
    );
    // In fact the first circle's centre lies on it.
    assert_eq!(blocking[0], 0.0);
}

#[test]
fn a_controller_that_only_turns_toward_the_target_collides() {
    let plan = common::fig7(&Overrides::default());
    let mut env = Env::new(plan.env.clone());
    let actions = plan.env.actions.clone();
    let outcome = loop {
        // The action whose turn is nearest to the target bearing.
        let bearing = env.theta_rt();
        let a = (0..actions.len())
            .min_by(|&i, &j| {
                (actions[i] - bearing)
                    .abs()
                    .total_cmp(&(actions[j] - bearing).abs())
            })
            .unwrap();
        if let Some(o) = env.step(a).outcome {
            break o;
        }
    };
    assert_eq!(outcome, Outcome::Collision, "after {} steps", env.steps());
    // It hits the circle on the diagonal, not a wall: the robot is about its radius from the
    // circle's surface, near (4, 4) − 0.95·(1, 1)/√2.
    let p = env.pose().pos;
    assert!(
        (p.x - p.y).abs() < 0.05 && (p.x - (4.0 - 0.95 / 2f64.sqrt())).abs() < 0.05,
        "{p:?}"
    );
}
