//! The crossing family demands a reaction: a route that does not look fails on most held-out
//! encounters, whichever route it is, while crossings aimed at the straight line (the other aim)
//! are dodged by a fixed detour; and the counterfactual evaluations change what the policy sees
//! of the obstacle, and nothing else.

mod common;

use qavoid::agent::controller::Controller;
use qavoid::experiment::ablation;
use qavoid::experiment::log::{Counterfactual, EpisodeStats};
use qavoid::experiment::run::{heldout_episode, run_seed, Policy};
use qavoid::experiment::spec::{self, Overrides, Plan};
use qavoid::sim::env::{Env, Outcome, Perception};

fn crossing(overrides: &Overrides) -> Plan {
    spec::load(&common::root().join("experiments/crossing.toml"), overrides).expect("validates")
}

/// The straight-aimed family: `ablation_crossing_aim`'s reference condition.
fn straight(overrides: &Overrides) -> Plan {
    let a =
        ablation::load(&common::root().join("experiments/ablation_crossing_aim.toml"), overrides).unwrap();
    a.conditions.into_iter().next().unwrap().1
}

/// A hand-made controller on every held-out encounter of `plan`.
fn on_heldout(plan: &Plan, c: &Controller) -> Vec<EpisodeStats> {
    let g = plan.generalisation.as_ref().expect("held-out encounters");
    let mut env = Env::new(plan.env.clone());
    g.heldout
        .iter()
        .map(|(k, l)| heldout_episode(&mut env, Policy::Controller(c), *k, l, None).unwrap())
        .collect()
}

fn failures(eps: &[EpisodeStats]) -> f64 {
    eps.iter().filter(|e| e.outcome != Outcome::Goal).count() as f64 / eps.len() as f64
}

/// Routes that look at nothing: straight at the target, and fixed detours that keep the target
/// 15°–45° to one side and curve in to it.
fn blind_routes() -> Vec<(f64, Controller)> {
    [0.0f64, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0]
        .into_iter()
        .map(|deg| (deg, Controller::Pursuit { offset: deg.to_radians() }))
        .collect()
}

#[test]
fn every_held_out_encounter_is_a_collision_course_for_the_robot_that_drives_straight() {
    let plan = crossing(&Overrides::default());
    let g = plan.generalisation.as_ref().unwrap();
    assert!(g.heldout.len() >= 100, "{} held-out encounters", g.heldout.len());
    let eps = on_heldout(&plan, &Controller::Pursuit { offset: 0.0 });
    let hits = eps.iter().filter(|e| e.outcome == Outcome::Collision && e.collided_with.is_some()).count();
    assert_eq!(hits, eps.len(), "the go-to-target robot collides on every encounter");
    assert!(eps.iter().all(|e| e.collided_with == Some(qavoid::sim::env::Body::Moving)));
}

#[test]
fn the_family_defeats_routes_that_do_not_look_and_the_straight_aim_does_not() {
    let course = crossing(&Overrides::default());
    let line = straight(&Overrides::default());
    let mut dodged_line = 0;
    for (deg, c) in blind_routes() {
        let on_course = failures(&on_heldout(&course, &c));
        assert!(
            on_course > 0.5,
            "a fixed route at {deg}° passes {:.2} of the course-aimed encounters",
            1.0 - on_course
        );
        if failures(&on_heldout(&line, &c)) < 0.5 {
            dodged_line += 1;
        }
    }
    // The test can fail: the straight-aimed crossings, timed against the straight drive, are
    // dodged by a fixed detour.
    assert!(dodged_line >= 2, "only {dodged_line} fixed detours dodge most straight-aimed crossings");
}

/// The straight-aimed family's blind learner: `ablation_crossing_aim`'s second condition.
fn straight_blind(overrides: &Overrides) -> Plan {
    let a =
        ablation::load(&common::root().join("experiments/ablation_crossing_aim.toml"), overrides).unwrap();
    let (name, plan) = a.conditions.into_iter().nth(1).unwrap();
    assert!(name.contains("blind"), "{name}");
    plan
}

/// A learner blind to the obstacle, trained on the family (reduced: 4 seeds, 400 epochs), fails on
/// most held-out encounters; on the straight-aimed family the same learner fails fewer.
#[test]
fn a_blind_learner_fails_the_family_but_not_the_straight_aim() {
    let o = Overrides { quick: false, seeds: Some(4) };
    let failed = |mut plan: Plan| -> f64 {
        assert_eq!(plan.env.perception, Perception::Constant);
        plan.epochs = 400;
        let eps: Vec<EpisodeStats> =
            (0..plan.seeds).flat_map(|s| run_seed(&plan, s, &|| ()).heldout).collect();
        failures(&eps)
    };
    let control = crossing(&o).variants.into_iter().find(|v| v.name == "blind to the obstacles").unwrap();
    let course = failed(control.plan);
    assert!(course > 0.5, "the blind learner passes {:.2} of the encounters", 1.0 - course);
    let line = failed(straight_blind(&o));
    assert!(line < course, "straight aim: the blind learner fails {line:.2}, course aim {course:.2}");
}

/// The counterfactual views change what the observation shows of the obstacle, and nothing of
/// the world: a controller (which decides on the real percepts) meets the same episodes.
#[test]
fn counterfactuals_change_the_view_of_the_obstacle_and_nothing_else() {
    let plan = crossing(&Overrides::default());
    let g = plan.generalisation.as_ref().unwrap();
    let dwa = qavoid::experiment::baselines::load(
        &common::root().join("experiments/baselines.toml"),
        &Overrides::default(),
    )
    .unwrap()
    .controllers
    .into_iter()
    .find_map(|(n, c)| match (n.as_str(), c) {
        ("DWA", qavoid::experiment::baselines::Contender::Fixed(c)) => Some(c),
        _ => None,
    })
    .unwrap();
    let seen = on_heldout(&plan, &dwa);
    for kind in Counterfactual::ALL {
        let mut env = Env::new(plan.env.clone());
        let views: Vec<EpisodeStats> = g
            .heldout
            .iter()
            .enumerate()
            .map(|(k, (seed, l))| {
                env.set_perception(kind.perception(&g.heldout, k));
                heldout_episode(&mut env, Policy::Controller(&dwa), *seed, l, None).unwrap()
            })
            .collect();
        assert_eq!(views, seen, "{}: the world changed", kind.as_str());
    }

    // What the observation shows, step by step, on one encounter driven straight ahead.
    let (k, (seed, layout)) = (0, &g.heldout[0]);
    let observe = |perception: Perception| -> Vec<Vec<f64>> {
        let mut env = Env::new(plan.env.clone());
        env.set_layout(layout);
        env.set_perception(perception);
        env.reset(&mut qavoid::seed::stream(*seed, 0, qavoid::seed::Purpose::Eval));
        let mut rows = Vec::new();
        loop {
            let mut obs = vec![0.0; env.obs_dim()];
            env.observe(&mut obs);
            rows.push(obs);
            if env.step(0).outcome.is_some() {
                return rows;
            }
        }
    };
    // Inputs: d_rd, θ_rd, θ_rt. Before the obstacle comes into view, every view shows none.
    let real = observe(Perception::Seen);
    let none = [1.0, 0.0];
    let appear = real.iter().position(|o| o[..2] != none).expect("the obstacle comes into view");
    assert!(appear > 0);
    // Blind: never anything; the target's bearing as in the real view.
    let blind = observe(Perception::Constant);
    assert!(blind.iter().all(|o| o[..2] == none));
    assert!(blind.iter().zip(&real).all(|(b, r)| b[2] == r[2]));
    // Frozen: held at the first view of it, from then on.
    let frozen = observe(Perception::Frozen);
    assert!(frozen[..appear].iter().all(|o| o[..2] == none));
    assert!(frozen[appear..].iter().all(|o| o[..2] == real[appear][..2]));
    assert!(real[appear..].iter().any(|o| o[..2] != real[appear][..2]), "the real view changes");
    // Another draw's obstacle: what the next encounter's obstacle would look like from here.
    let ghost = observe(Counterfactual::OtherDraw.perception(&g.heldout, k));
    let mut other = Env::new(plan.env.clone());
    other.set_layout(&g.heldout[1].1);
    other.reset(&mut qavoid::seed::stream(*seed, 0, qavoid::seed::Purpose::Eval));
    let mut want = Vec::new();
    // Driven the same way (straight) until the real encounter's episode ends.
    for _ in 0..ghost.len() {
        let mut obs = vec![0.0; other.obs_dim()];
        other.observe(&mut obs);
        want.push(obs);
        if other.step(0).outcome.is_some() {
            break;
        }
    }
    let n = want.len().min(ghost.len());
    assert!(n > appear);
    for (a, b) in ghost[..n].iter().zip(&want[..n]) {
        assert_eq!(a[..2], b[..2], "the ghost's view is the other encounter's");
    }
    assert_ne!(ghost, real);
}

/// On a small trained run the policy that sees the obstacle does worse when it sees another
/// draw's obstacle instead: the drop the claims measure.
#[test]
fn a_trained_policy_does_worse_when_it_sees_another_encounter() {
    let plan = crossing(&Overrides { quick: false, seeds: Some(3) });
    let mut plan = plan;
    plan.epochs = 600;
    assert!(plan.counterfactuals());
    let (mut real, mut other) = (0, 0);
    for s in 0..plan.seeds {
        let log = run_seed(&plan, s, &|| ());
        real += log.heldout.iter().filter(|e| e.outcome == Outcome::Goal).count();
        let cf = log.counterfactuals.iter().find(|c| c.kind == Counterfactual::OtherDraw).unwrap();
        other += cf.heldout.iter().filter(|e| e.outcome == Outcome::Goal).count();
    }
    assert!(other < real, "seeing another encounter: {other} successes, its own: {real}");
}
