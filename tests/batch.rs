//! The batched paths serve users: lockstep evaluation gives what one-by-one evaluation gives, and
//! the Q maps hold what the network says at each cell.

mod common;

use qavoid::agent::Learner;
use qavoid::experiment::qmap::{self, Frozen};
use qavoid::experiment::run::{heldout_envs, heldout_episode, lockstep_greedy, train_seed, Mode, Policy};
use qavoid::experiment::spec::{load, Overrides};
use qavoid::seed::{stream, Purpose};
use qavoid::sim::env::Env;
use qavoid::sim::geometry::V2;
use qavoid::sim::robot::Pose;

#[test]
fn lockstep_evaluation_equals_one_by_one() {
    let path = common::root().join("experiments/generalise_combined.toml");
    let plan = load(&path, &Overrides { quick: true, seeds: Some(2) }).unwrap();
    let g = plan.generalisation.as_ref().unwrap();
    let (_, mut agent) = train_seed(&plan, 1, &|| ());
    let mut env = Env::new(plan.env.clone());
    let mut rng = stream(plan.master_seed, 1, Purpose::Behaviour);
    let one_by_one: Vec<_> = g
        .heldout
        .iter()
        .map(|(seed, l)| {
            let policy =
                Policy::Learner { agent: &mut agent, behaviours: None, mode: Mode::Greedy { rng: &mut rng } };
            heldout_episode(&mut env, policy, *seed, l, None).expect("a trained fig7 network is finite")
        })
        .collect();
    let Learner::Nn(q) = &agent else { panic!("fig7's learner is a network") };
    let lockstep = lockstep_greedy(
        &mut heldout_envs(&env, &g.heldout, &|_| qavoid::sim::env::Perception::Seen),
        q.net(),
    );
    assert_eq!(lockstep.len(), 100);
    assert_eq!(lockstep, one_by_one);
}

#[test]
fn q_maps_hold_the_networks_greedy_choice_and_value() {
    let plan = common::fig7(&Overrides { quick: true, seeds: Some(1) });
    let (log, mut agent) = train_seed(&plan, 0, &|| ());
    let maps = &log.q_maps;
    assert_eq!(maps.len(), qmap::HEADINGS_DEG.len());
    let (phases, time) = qmap::frozen_moment(&plan, &log);
    let again = qmap::compute(&plan, &mut agent, Frozen { phases: &phases, time });
    // NaN ≠ NaN, so compare bits.
    let bits = |ms: &[qavoid::experiment::log::QMap]| -> Vec<u64> {
        ms.iter().flat_map(|m| m.greedy.iter().chain(&m.max_q).map(|v| v.to_bits())).collect()
    };
    assert!(bits(&again) == bits(maps), "the maps are a pure function of the network");
    let m = &maps[1];
    assert_eq!((m.nx, m.ny), (256, 256), "fig7's 8 m × 8 m arena in 3.125 cm cells");
    let cell = 8.0 / 256.0;
    let mut env = Env::new(plan.env.clone());
    let mut obs = vec![0.0; env.obs_dim()];
    let mut checked = 0;
    for (i, j) in [(3, 3), (40, 200), (128, 128), (200, 60), (250, 250), (32, 32)] {
        let pos = V2::new((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
        let k = j * m.nx + i;
        if plan.env.world.collides(pos, plan.env.robot.radius) {
            assert!(
                m.greedy[k].is_nan() && m.max_q[k].is_nan(),
                "({i}, {j}) is inside an obstacle or a wall"
            );
            continue;
        }
        env.place(Pose { pos, heading: m.heading }, 0.0);
        env.observe(&mut obs);
        let q = agent.q_values(&obs).to_vec();
        let best = qavoid::agent::explore::greedy(&q);
        assert_eq!(m.greedy[k], best as f64, "({i}, {j})");
        assert_eq!(m.max_q[k].to_bits(), q[best].to_bits(), "({i}, {j}): the per-sample Q, bit for bit");
        checked += 1;
    }
    assert!(checked >= 3, "{checked} free cells checked");
    // Masked exactly where the disc would touch something.
    let masked = m.greedy.iter().filter(|v| v.is_nan()).count();
    let touching = (0..m.nx * m.ny)
        .filter(|k| {
            let pos = V2::new((k % m.nx) as f64 * cell + cell / 2.0, (k / m.nx) as f64 * cell + cell / 2.0);
            plan.env.world.collides(pos, plan.env.robot.radius)
        })
        .count();
    assert_eq!(masked, touching);
}
