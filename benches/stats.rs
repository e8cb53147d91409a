//! Criterion benches of the bootstrap that every interval in the results comes from: one
//! learning curve point's interval (30 seeds, 2000 replicates) of the mean and of the median,
//! each through the statistic that computes many replicates at once (`Mean`, `Median`) beside
//! the same function called on each replicate copied out (`mean`, `median`): the same draws and
//! the same bits, so the pair is the ratio of the two routes. The 60,000 ChaCha words such an
//! interval draws are measured alone too: the floor of every route. Quick mode:
//! `cargo bench --bench stats -- --quick`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use qavoid::stats::{bootstrap_ci, mean, median, BootstrapConfig, Mean, Median};

const SEEDS: usize = 30;

fn sample() -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..SEEDS).map(|_| rng.random::<f64>()).collect()
}

fn bootstrap(c: &mut Criterion) {
    let xs = sample();
    let cfg = BootstrapConfig::default();
    let mut g = c.benchmark_group("bootstrap_30_seeds_2000_replicates");
    g.throughput(Throughput::Elements((cfg.reps * SEEDS) as u64));
    let run = |stat: &dyn Fn(&mut ChaCha8Rng) -> f64| {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        stat(&mut rng)
    };
    g.bench_function("mean_many_at_once", |b| b.iter(|| run(&|r| bootstrap_ci(&xs, Mean, &cfg, r).lo)));
    g.bench_function("mean_one_by_one", |b| b.iter(|| run(&|r| bootstrap_ci(&xs, mean, &cfg, r).lo)));
    g.bench_function("median_many_at_once", |b| b.iter(|| run(&|r| bootstrap_ci(&xs, Median, &cfg, r).lo)));
    g.bench_function("median_one_by_one", |b| b.iter(|| run(&|r| bootstrap_ci(&xs, median, &cfg, r).lo)));
    g.bench_function("chacha_words_alone", |b| {
        let mut words = vec![0u32; cfg.reps * SEEDS];
        b.iter(|| {
            ChaCha8Rng::seed_from_u64(1).fill(&mut words[..]);
            words[0]
        })
    });
    g.finish();
}

criterion_group!(benches, bootstrap);
criterion_main!(benches);
