//! Criterion benches of the simulator and the online learner: an env step on the static (fig7),
//! dynamic (fig8) and combined scenarios, the 7-18-7 per-sample forward pass, one online NN-Q
//! update, eight 7-18-7 networks stepped one by one against the same eight in lanes, and one
//! whole fig7 seed and one fig8 seed in env steps per second, each beside eight seeds in lanes.
//! Batched inference is in
//! `benches/inference.rs`. Quick mode: `cargo bench --bench sim -- --quick`.

use std::path::Path;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use qavoid::agent::mlp::{backprop_lanes, forward_lanes, Activation, Mlp};
use qavoid::agent::nnq::{NnQ, Transition};
use qavoid::experiment::lockstep::train_seeds;
use qavoid::experiment::run::run_seed;
use qavoid::experiment::spec::{load, Overrides, Plan};
use qavoid::lane::{F64x8, Kernel, Lane, Mask, M8, WIDTH};
use qavoid::sim::env::Env;

fn load_plan(id: &str) -> Plan {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("experiments/{id}.toml"));
    load(&path, &Overrides::default()).expect("experiment validates")
}

fn fig7() -> Plan {
    load_plan("fig7")
}

/// One env step (sonar, kinematics, collision checks, reward) on each scenario, cycling through
/// the actions so the robot wanders; an ended episode restarts (the restart is amortised).
fn env_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("env_step");
    g.throughput(Throughput::Elements(1));
    for (id, name) in [("fig7", "static_fig7"), ("fig8", "dynamic_fig8"), ("combined", "combined")] {
        let plan = load_plan(id);
        let n_actions = plan.env.actions.len();
        let phases = vec![0.0; plan.env.movers.len()];
        g.bench_function(name, |b| {
            let mut env = Env::new(plan.env.clone());
            let mut k = 0usize;
            b.iter(|| {
                k = (k + 1) % n_actions;
                if env.step(std::hint::black_box(k)).outcome.is_some() {
                    env.reset_with_phases(&phases);
                }
            })
        });
    }
    g.finish();
}

fn network(c: &mut Criterion) {
    let plan = fig7();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut agent = NnQ::new(7, 7, plan.learner.nn().expect("fig7's learner is a network"), &mut rng);
    let s = [0.2, 0.4, 1.0, 1.0, 0.6, 0.3, -0.25];
    let s2 = [0.1, 0.4, 1.0, 1.0, 0.6, 0.3, -0.2];
    let mut g = c.benchmark_group("nnq_7_18_7");
    g.throughput(Throughput::Elements(1));
    g.bench_function("forward_per_sample_f64", |b| b.iter(|| agent.q_values(std::hint::black_box(&s))[0]));
    g.bench_function("online_update", |b| {
        b.iter(|| {
            let t = Transition { state: &s, action: 3, reward: -0.3, next_state: &s2, terminated: false };
            agent.update(&t, &mut rng)
        })
    });
    g.finish();
}

/// A forward pass and a backprop step of eight 7-18-7 networks (eight seeds' learners): one by
/// one, and as one `Mlp<F64x8>` at each kernel level. Throughput in network steps (8 per
/// iteration); each lane's error is 0.5 − its own Q-value, so the weights stay bounded.
fn network_lanes(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut nets: Vec<Mlp> =
        (0..WIDTH).map(|_| Mlp::new(7, 18, 7, Activation::Sigmoid, 0.5, &mut rng)).collect();
    let mut lanes = Mlp::<F64x8>::from_lanes(&nets.iter().collect::<Vec<_>>());
    let xs: Vec<[f64; 7]> =
        (0..WIDTH).map(|l| std::array::from_fn(|i| ((l * 7 + i) as f64 * 0.37).sin())).collect();
    let x: Vec<F64x8> = (0..7).map(|i| F64x8::from_array(std::array::from_fn(|l| xs[l][i]))).collect();
    let k: [usize; WIDTH] = std::array::from_fn(|l| l % 7);
    let lr = 0.05;
    let mut g = c.benchmark_group("nnq_7_18_7_x8");
    g.throughput(Throughput::Elements(WIDTH as u64));
    let (mut h, mut q) = (vec![0.0; 18], vec![0.0; 7]);
    g.bench_function("forward_and_backprop_one_by_one", |b| {
        b.iter(|| {
            for (l, net) in nets.iter_mut().enumerate() {
                net.forward(std::hint::black_box(&xs[l]), &mut h, &mut q);
                net.backprop_output(&xs[l], &h, k[l], 0.5 - q[k[l]], lr);
            }
        })
    });
    let (mut h, mut q) = (vec![F64x8::splat(0.0); 18], vec![F64x8::splat(0.0); 7]);
    // Every lane learning (about a third of a `reproduce all`'s laned updates), and all but one
    // (a lane in a greedy evaluation, or past a group's last seed: the masked step).
    let some = M8::from_array(std::array::from_fn(|l| l != WIDTH - 1));
    for kernel in Kernel::available() {
        for (learning, mask) in [("", M8::splat(true)), ("_7_of_8_learning", some)] {
            g.bench_function(format!("forward_and_backprop_in_lanes_{kernel:?}{learning}"), |b| {
                b.iter(|| {
                    forward_lanes(kernel, &lanes, std::hint::black_box(&x), &mut h, &mut q);
                    let error = F64x8::splat(0.5) - F64x8::gather(&q, k, 1, 0);
                    backprop_lanes(kernel, &mut lanes, &x, &h, k, error, lr, std::hint::black_box(mask));
                })
            });
        }
    }
    g.finish();
}

/// The env steps of a seed's logs: its training episodes and its greedy evaluations.
fn env_steps<'a>(logs: impl IntoIterator<Item = &'a qavoid::experiment::log::SeedLog>) -> u64 {
    logs.into_iter()
        .flat_map(|log| log.train.iter().chain(log.eval.iter().map(|e| &e.stats)))
        .map(|e| u64::from(e.steps))
        .sum()
}

/// One whole seed of `id` (its training epochs and the greedy evaluations), throughput in env
/// steps: online NN-Q training with the environment included, one seed at a time. Seed 1: seed 0
/// also draws the Q maps.
fn one_seed(c: &mut Criterion, id: &str) {
    let plan = load_plan(id);
    let steps = env_steps([&run_seed(&plan, 1, &|| ())]);
    let mut g = c.benchmark_group(format!("{id}_seed"));
    g.sample_size(10);
    g.throughput(Throughput::Elements(steps));
    g.bench_function(format!("{}_epochs_env_steps", plan.epochs), |b| {
        b.iter_batched(|| (), |()| run_seed(&plan, 1, &|| ()), BatchSize::SmallInput)
    });
    g.finish();
}

/// Eight seeds of `id` trained in lockstep, one per lane (`experiment::lockstep`), throughput in
/// env steps summed over the lanes: beside `{id}_seed`, the same training one seed at a time.
fn eight_lanes(c: &mut Criterion, id: &str) {
    let plan = load_plan(id);
    let seeds: Vec<u32> = (1..=8).collect();
    // The steps counted from one laned run (each seed's log is its one-seed log, bit for bit).
    let steps = env_steps(train_seeds(&plan, &seeds, &|| ()).iter().map(|(log, _)| log));
    let mut g = c.benchmark_group(format!("{id}_lanes"));
    g.sample_size(10);
    g.throughput(Throughput::Elements(steps));
    g.bench_function(format!("8_seeds_{}_epochs_env_steps", plan.epochs), |b| {
        b.iter_batched(|| (), |()| train_seeds(&plan, &seeds, &|| ()), BatchSize::SmallInput)
    });
    g.finish();
}

/// A fig7 seed alone (the static world).
fn whole_seed(c: &mut Criterion) {
    one_seed(c, "fig7");
}

/// Eight fig7 seeds in lanes.
fn lane_seeds(c: &mut Criterion) {
    eight_lanes(c, "fig7");
}

/// A fig8 seed alone (a moving obstacle), beside eight in lanes: each lane walks with its own
/// mover (`sim::movers`).
fn moving_seeds(c: &mut Criterion) {
    one_seed(c, "fig8");
    eight_lanes(c, "fig8");
}

criterion_group!(benches, env_step, network, network_lanes, whole_seed, lane_seeds, moving_seeds);
criterion_main!(benches);
