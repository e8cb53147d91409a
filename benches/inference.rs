//! Criterion benches of Q inference over a batch of states: the per-sample loop (f64) of one
//! seed's learner (`mlp::forward_one`, compiled for the CPU's kernel and unrolled for the
//! paper's shapes) against the batched paths (`BatchMlp`, f32 and f64): faer's products with
//! states as columns or as rows, and the project's portable kernel (`portable`, states as
//! rows), and the activation pass alone right after a matmul (catches the AVX upper-state trap
//! of DEPENDENCIES.md: glibc `exp` ran ~70× slower after a faer matmul).
//!
//! Full run: `cargo bench --no-default-features --bench inference`.
//! Quick mode: `cargo bench --no-default-features --bench inference -- --quick`.
//! Smoke test (each bench once): `cargo test --no-default-features --benches`.
//! Throughput is reported in states per second (`Throughput::Elements(batch)`).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use qavoid::agent::batch::{activate_with, BatchMlp, Kernel, Real};
use qavoid::agent::mlp::{forward_one, Activation, Mlp};

const SHAPES: [(usize, usize, usize); 2] = [(7, 18, 7), (3, 10, 3)];
const BATCHES: [usize; 5] = [1, 64, 1024, 4096, 65536];

fn net(shape: (usize, usize, usize)) -> Mlp {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    Mlp::new(shape.0, shape.1, shape.2, Activation::Sigmoid, 0.5, &mut rng)
}

/// n states, row-major n × inputs, uniform in [0, 1] like normalised sonar ranges.
fn states(n: usize, inputs: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    (0..n * inputs).map(|_| rng.random_range(0.0..=1.0)).collect()
}

fn config(g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    g.measurement_time(Duration::from_millis(1500)).warm_up_time(Duration::from_millis(500)).sample_size(20);
}

fn name(shape: (usize, usize, usize)) -> String {
    format!("{}-{}-{}", shape.0, shape.1, shape.2)
}

fn per_sample(c: &mut Criterion) {
    for shape in SHAPES {
        let (m, kernel) = (net(shape), Kernel::current());
        let mut g = c.benchmark_group(format!("per_sample_f64/{}", name(shape)));
        config(&mut g);
        for n in BATCHES {
            let s = states(n, shape.0);
            let (mut h, mut q) = (vec![0.0; shape.1], vec![0.0; shape.2]);
            g.throughput(Throughput::Elements(n as u64));
            g.bench_function(BenchmarkId::from_parameter(n), |b| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for x in black_box(&s).chunks_exact(shape.0) {
                        forward_one(kernel, &m, x, &mut h, &mut q);
                        acc += q[0];
                    }
                    acc
                })
            });
        }
        g.finish();
    }
}

fn batched<T: Real>(c: &mut Criterion, precision: &str) {
    for shape in SHAPES {
        let m = net(shape);
        let mut bm = BatchMlp::<T>::from_mlp(&m);
        let (ni, no) = (shape.0, shape.2);
        for layout in ["cols", "rows", "portable"] {
            let mut g = c.benchmark_group(format!("{layout}_{precision}/{}", name(shape)));
            config(&mut g);
            for n in BATCHES {
                let s = states(n, ni);
                g.throughput(Throughput::Elements(n as u64));
                if layout == "cols" {
                    let x = Mat::from_fn(ni, n, |i, j| T::from_f64(s[j * ni + i]));
                    let mut q = Mat::<T>::zeros(no, n);
                    g.bench_function(BenchmarkId::from_parameter(n), |b| {
                        b.iter(|| bm.forward_cols(black_box(x.as_ref()), q.as_mut()))
                    });
                } else {
                    let x = Mat::from_fn(n, ni, |j, i| T::from_f64(s[j * ni + i]));
                    let mut q = Mat::<T>::zeros(n, no);
                    let portable = layout == "portable";
                    g.bench_function(BenchmarkId::from_parameter(n), |b| {
                        b.iter(|| {
                            if portable {
                                bm.forward(black_box(x.as_ref()), q.as_mut())
                            } else {
                                bm.forward_rows(black_box(x.as_ref()), q.as_mut())
                            }
                        })
                    });
                }
            }
            g.finish();
        }
    }
}

fn batched_f32(c: &mut Criterion) {
    batched::<f32>(c, "f32");
}

fn batched_f64(c: &mut Criterion) {
    batched::<f64>(c, "f64");
}

/// `greedy_and_max` from a flat f64 slice: the convenience path with its conversion and argmax.
fn greedy(c: &mut Criterion) {
    let shape = (7, 18, 7);
    let m = net(shape);
    let mut g = c.benchmark_group("greedy_and_max/7-18-7");
    config(&mut g);
    for n in [64, 4096] {
        let s = states(n, shape.0);
        let (mut a, mut mq) = (vec![0; n], vec![0.0; n]);
        g.throughput(Throughput::Elements(n as u64));
        let mut b32 = BatchMlp::<f32>::from_mlp(&m);
        g.bench_function(BenchmarkId::new("f32", n), |b| {
            b.iter(|| b32.greedy_and_max(&s, n, &mut a, &mut mq))
        });
        let mut b64 = BatchMlp::<f64>::from_mlp(&m);
        g.bench_function(BenchmarkId::new("f64", n), |b| {
            b.iter(|| b64.greedy_and_max(&s, n, &mut a, &mut mq))
        });
    }
    g.finish();
}

/// The 18 × 4096 sigmoid pass of the 7-18-7 net, timed alone and right after the first matmul,
/// for every compiled kernel and for glibc's `exp`. A gap between "after_matmul" and "alone"
/// beyond the matmul's own time is the trap.
fn sigmoid_after_matmul(c: &mut Criterion) {
    let (ni, nh, n) = (7, 18, 4096);
    let s = states(n, ni);
    let mut g = c.benchmark_group("sigmoid_after_matmul/18x4096");
    config(&mut g);
    g.throughput(Throughput::Elements(n as u64));
    let m = net((ni, nh, 7));
    // Tight buffers, not faer `Mat`s: a `Mat`'s uninitialised column padding can hold
    // subnormals that faer's microkernel multiplies in (see `Dense` in src/agent/batch.rs).
    let w1: Vec<f32> = (0..ni * nh).map(|p| m.w1[(p % nh) * ni + p / nh] as f32).collect();
    let x: Vec<f32> = s.iter().map(|&v| v as f32).collect();
    let mut hbuf = vec![0.0f32; nh * n];
    let mm = |hbuf: &mut [f32]| {
        let h = MatMut::from_column_major_slice_mut(hbuf, nh, n);
        let (w1, x) =
            (MatRef::from_column_major_slice(&w1, nh, ni), MatRef::from_column_major_slice(&x, ni, n));
        matmul(h, Accum::Replace, w1, x, 1.0, Par::Seq);
    };
    mm(&mut hbuf);
    let z = hbuf.clone();
    g.bench_function("matmul_only_f32", |b| b.iter(|| mm(&mut hbuf)));
    for kernel in Kernel::available() {
        g.bench_function(format!("{kernel:?}_alone_f32"), |b| {
            b.iter(|| {
                hbuf.copy_from_slice(&z);
                activate_with(kernel, Activation::Sigmoid, &mut hbuf, 0.0)
            })
        });
        g.bench_function(format!("{kernel:?}_after_matmul_f32"), |b| {
            b.iter(|| {
                mm(&mut hbuf);
                activate_with(kernel, Activation::Sigmoid, &mut hbuf, 0.0)
            })
        });
    }
    let libm = |h: &mut [f32]| h.iter_mut().for_each(|v| *v = 1.0 / (1.0 + (-*v).exp()));
    g.bench_function("libm_alone_f32", |b| {
        b.iter(|| {
            hbuf.copy_from_slice(&z);
            libm(&mut hbuf)
        })
    });
    g.bench_function("libm_after_matmul_f32", |b| {
        b.iter(|| {
            mm(&mut hbuf);
            libm(&mut hbuf)
        })
    });
    g.finish();
}

criterion_group!(benches, per_sample, batched_f32, batched_f64, greedy, sigmoid_after_matmul);
criterion_main!(benches);
