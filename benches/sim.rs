//! Criterion benches of the per-sample hot paths: an env step on the fig7 layout, the 7-18-7
//! forward pass, one online NN-Q update, and one whole fig7 seed. Batched inference benches
//! (faer) belong to the performance work and will sit beside these.

use std::path::Path;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use qavoid::agent::nnq::{NnQ, Transition};
use qavoid::experiment::run::run_seed;
use qavoid::experiment::spec::{load, Overrides, Plan};
use qavoid::sim::env::Env;

fn fig7() -> Plan {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/fig7.toml");
    load(&path, &Overrides::default()).expect("fig7 validates")
}

fn env_step(c: &mut Criterion) {
    let plan = fig7();
    let mut g = c.benchmark_group("env_step");
    g.throughput(Throughput::Elements(1));
    g.bench_function("fig7_static_6_sonars", |b| {
        let mut env = Env::new(plan.env.clone());
        let mut k = 0usize;
        b.iter(|| {
            // Cycle through the actions so the robot wanders; restart when an episode ends.
            k = (k + 1) % 7;
            if env.step(std::hint::black_box(k)).outcome.is_some() {
                env.reset_with_phases(&[]);
            }
        })
    });
    g.finish();
}

fn network(c: &mut Criterion) {
    let plan = fig7();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut agent = NnQ::new(7, 7, &plan.learner, &mut rng);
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

fn whole_seed(c: &mut Criterion) {
    let plan = fig7();
    let mut g = c.benchmark_group("fig7_seed");
    g.sample_size(10);
    g.throughput(Throughput::Elements(u64::from(plan.epochs)));
    g.bench_function("300_epochs", |b| {
        b.iter_batched(|| (), |()| run_seed(&plan, 0, &|| ()), BatchSize::SmallInput)
    });
    g.finish();
}

criterion_group!(benches, env_step, network, whole_seed);
criterion_main!(benches);
