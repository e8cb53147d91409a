//! Many greedy episodes stepped in lockstep through the batched forward pass.
//!
//! Trains one seed of `combined` (static obstacles and a moving one, with a phase drawn per
//! episode) on its quick budget, then runs its greedy policy on 256 episodes at once:
//! `run::lockstep_greedy` observes every running environment, computes all their Q-values in one
//! batched pass (`agent::batch`), steps each, and drops the ones that ended. The same episodes
//! are then run one at a time with the per-sample forward pass; the outcomes agree bit for bit,
//! because the batch kernel performs the same sums in the same order.
//!
//! ```text
//! cargo run --example lockstep
//! ```

use qavoid::agent::explore::greedy;
use qavoid::agent::Learner;
use qavoid::experiment::log::EpisodeStats;
use qavoid::experiment::run::{lockstep_greedy, train_seed};
use qavoid::experiment::spec::{self, Overrides};
use qavoid::seed::{stream, Purpose};
use qavoid::sim::env::{Env, Outcome};

const EPISODES: usize = 256;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/combined.toml");
    let plan = spec::load(&path, &Overrides { quick: true, seeds: Some(1) })?;
    let (_, learner) = train_seed(&plan, 0, &|| ());
    let Learner::Nn(nnq) = learner else { return Err("combined trains a network".into()) };
    let net = nnq.net();

    // 256 environments, each reset with its own draw of mover phases from one evaluation stream.
    let mut rng = stream(plan.master_seed, 0, Purpose::Eval);
    let mut envs: Vec<Env> = (0..EPISODES)
        .map(|_| {
            let mut env = Env::new(plan.env.clone());
            env.reset(&mut rng);
            env
        })
        .collect();
    let phases: Vec<Vec<f64>> = envs.iter().map(|e| e.phases().to_vec()).collect();
    let together = lockstep_greedy(&mut envs, net);

    // The same episodes one at a time, with the per-sample forward pass and eq. 2's argmax.
    let mut env = Env::new(plan.env.clone());
    let (mut x, mut h, mut q) = (vec![0.0; net.inputs], vec![0.0; net.hidden], vec![0.0; net.outputs]);
    let mut alone = Vec::with_capacity(EPISODES);
    for p in &phases {
        env.reset_with_phases(p);
        let (mut steps, mut ret) = (0u32, 0.0);
        let outcome = loop {
            env.observe(&mut x);
            net.forward(&x, &mut h, &mut q);
            let r = env.step(greedy(&q));
            steps += 1;
            ret += r.reward;
            if let Some(o) = r.outcome {
                break o;
            }
        };
        alone.push((outcome, steps, ret));
    }

    let same = together.iter().zip(&alone).all(|(t, &(o, s, r)): (&EpisodeStats, _)| {
        t.outcome == o && t.steps == s && t.ret.to_bits() == r.to_bits()
    });
    let count = |o: Outcome| together.iter().filter(|e| e.outcome == o).count();
    println!(
        "{EPISODES} greedy episodes in lockstep: {} reached the target, {} collided, {} timed out",
        count(Outcome::Goal),
        count(Outcome::Collision),
        count(Outcome::Timeout)
    );
    println!("one at a time, the same outcomes, steps and returns bit for bit: {same}");
    if !same {
        return Err("the lockstep and the one-at-a-time episodes differ".into());
    }
    Ok(())
}
