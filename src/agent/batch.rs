//! Batched Q inference, two ways:
//! - the portable kernel ([`BatchMlp::q_values`], [`BatchMlp::greedy_and_max`]): the per-sample
//!   forward pass of `agent::mlp` written across a batch, the same sums in the same order with
//!   the same `num` activations, so that a batched Q is the per-sample Q bit for bit, on every
//!   CPU. Everything that enters a result (held-out lockstep episodes, Q maps, replay minibatch
//!   targets) runs it;
//! - faer's matrix products ([`BatchMlp::forward_rows`], [`BatchMlp::forward_cols`]), faster at
//!   large batches but not bit-portable: faer picks its microkernels (and so its summation order
//!   and its use of fused multiply-adds) by CPU. The benches run both.
//!
//! The vectorised loops are compiled three times (AVX-512, AVX2, baseline SSE2) and picked at run
//! time, so the crate needs no `target-cpu` flag; none fuses a multiply-add, so all three give
//! the same bits ([`Kernel`], and `QAVOID_KERNEL` in the CLI to force one).

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::agent::mlp::{Activation, Mlp};
use crate::num::{self, Float};

/// A float type the batch path runs in: f32 or f64.
pub trait Real: faer::traits::RealField + Float + Default + std::fmt::Debug + 'static {
    /// `x` rounded to this type (exact for f64).
    fn from_f64(x: f64) -> Self;
    /// The value as an f64 (exact).
    fn to_f64(self) -> f64;
}

impl Real for f32 {
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl Real for f64 {
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

pub use crate::lane::Kernel;

/// z ← act(z + bias) over a slice; `bias` is one value for the whole slice.
#[inline(always)]
fn map_body<T: Real>(act: Activation, z: &mut [T], bias: T) {
    match act {
        Activation::Sigmoid => z.iter_mut().for_each(|v| *v = num::sigmoid(*v + bias)),
        Activation::Tanh => z.iter_mut().for_each(|v| *v = num::tanh(*v + bias)),
        Activation::Relu => z.iter_mut().for_each(|v| {
            let s = *v + bias;
            *v = if s > T::ZERO { s } else { T::ZERO }
        }),
    }
}

/// z ← exp(z) over a slice.
#[inline(always)]
fn exp_body<T: Real>(z: &mut [T]) {
    z.iter_mut().for_each(|v| *v = num::exp(*v));
}

/// acc ← acc + w·x over a slice (one input's contribution to one unit across the batch).
#[inline(always)]
fn axpy_body<T: Real>(acc: &mut [T], w: T, x: &[T]) {
    acc.iter_mut().zip(x).for_each(|(a, &v)| *a += w * v);
}

/// acc ← w·x over a slice (the first term of a sum).
#[inline(always)]
fn scale_body<T: Real>(acc: &mut [T], w: T, x: &[T]) {
    acc.iter_mut().zip(x).for_each(|(a, &v)| *a = w * v);
}

// The loops, each compiled for AVX-512, for AVX2 and for the baseline, as one dispatching
// function per loop.
crate::lane::dispatch_kernels! {
    fn map_with<T: Real>(act: Activation, z: &mut [T], bias: T) => map_body;
    fn exp_with<T: Real>(z: &mut [T]) => exp_body;
    fn axpy_with<T: Real>(acc: &mut [T], w: T, x: &[T]) => axpy_body;
    fn scale_with<T: Real>(acc: &mut [T], w: T, x: &[T]) => scale_body;
}

/// z ← act(z + bias) in place with the given kernel. Panics if the CPU lacks `kernel`.
pub fn activate_with<T: Real>(kernel: Kernel, act: Activation, z: &mut [T], bias: T) {
    map_with(kernel, act, z, bias)
}

/// z ← act(z) in place with the current kernel.
pub fn activate<T: Real>(act: Activation, z: &mut [T]) {
    activate_with(Kernel::current(), act, z, T::ZERO)
}

/// z ← e^z in place (arguments clamped as in [`Float::exp`]) with the given kernel.
pub fn exp_in_place_with<T: Real>(kernel: Kernel, z: &mut [T]) {
    exp_with(kernel, z)
}

/// Clears the upper halves of the vector registers after a faer matmul. faer's x86 kernels
/// (private-gemm-x86) leave them dirty, and then every non-VEX SSE instruction that follows, in
/// this file's baseline loops and in the caller's code (glibc `exp`), pays the AVX–SSE
/// transition penalty: measured ~70× on glibc's exp, ~5× on the bias loops here.
#[inline]
fn clear_upper_state() {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx")]
        fn vzeroupper() {
            std::arch::x86_64::_mm256_zeroupper()
        }
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX.
            unsafe { vzeroupper() }
        }
    }
}

/// Grows `v` to at least `len` elements (never shrinks, so a smaller batch allocates nothing).
fn ensure_len<T: Real>(v: &mut Vec<T>, len: usize) {
    if v.len() < len {
        v.resize(len, T::ZERO);
    }
}

/// A column-major matrix in a tight buffer (column stride = rows). Not a faer `Mat`: `Mat` pads
/// each column to the SIMD width and leaves the padding uninitialised, and faer's microkernels
/// multiply the padding rows of the left operand into discarded lanes. Measured here: padding
/// holding subnormal garbage (3e-41) made a 7×18 · 18×4096 f32 product take 2.9 ms instead of
/// 31 µs (subnormal assists), varying from run to run with what the allocator handed back.
#[derive(Clone, Debug)]
struct Dense<T> {
    data: Vec<T>,
    nrows: usize,
    ncols: usize,
}

impl<T: Real> Dense<T> {
    fn from_fn(nrows: usize, ncols: usize, f: impl Fn(usize, usize) -> T) -> Self {
        let data = (0..ncols).flat_map(|j| (0..nrows).map(move |i| (i, j))).map(|(i, j)| f(i, j)).collect();
        Dense { data, nrows, ncols }
    }
    fn view(&self) -> MatRef<'_, T> {
        MatRef::from_column_major_slice(&self.data, self.nrows, self.ncols)
    }
}

/// States per block of a forward pass: the hidden buffer (hidden × BLOCK) stays in L2 cache
/// (18 × 4096 f64 = 576 KiB), and the buffers never grow past it.
const BLOCK: usize = 4096;

/// The network's weights copied into faer matrices in precision T, for batched forward passes.
#[derive(Clone, Debug)]
pub struct BatchMlp<T: Real> {
    activation: Activation,
    kernel: Kernel,
    /// hidden × inputs, and its transpose stored column-major (faer picks kernels by stride).
    w1: Dense<T>,
    w1t: Dense<T>,
    b1: Vec<T>,
    /// outputs × hidden, and its transpose.
    w2: Dense<T>,
    w2t: Dense<T>,
    b2: Vec<T>,
    /// Hidden activations of the last batch, contiguous column-major (no padding).
    hid: Vec<T>,
    /// States and Q values of the last `greedy_and_max` call (cols layout).
    xbuf: Vec<T>,
    qbuf: Vec<T>,
}

impl<T: Real> BatchMlp<T> {
    /// A batched copy of `m`, its weights rounded to `T`, running the kernel detected for this
    /// CPU (`Kernel::current`).
    pub fn from_mlp(m: &Mlp) -> Self {
        let c = T::from_f64;
        let (ni, nh, no) = (m.inputs, m.hidden, m.outputs);
        BatchMlp {
            activation: m.activation,
            kernel: Kernel::current(),
            w1: Dense::from_fn(nh, ni, |j, i| c(m.w1[j * ni + i])),
            w1t: Dense::from_fn(ni, nh, |i, j| c(m.w1[j * ni + i])),
            b1: m.b1.iter().map(|&b| c(b)).collect(),
            w2: Dense::from_fn(no, nh, |k, j| c(m.w2[k * nh + j])),
            w2t: Dense::from_fn(nh, no, |j, k| c(m.w2[k * nh + j])),
            b2: m.b2.iter().map(|&b| c(b)).collect(),
            hid: Vec::new(),
            xbuf: Vec::new(),
            qbuf: Vec::new(),
        }
    }

    /// Copies the weights of `m` (of the same shape) in, reusing the buffers: no allocation.
    pub fn load(&mut self, m: &Mlp) {
        let (ni, nh, no) = (m.inputs, m.hidden, m.outputs);
        assert_eq!((self.inputs(), self.hidden(), self.outputs()), (ni, nh, no), "same shape");
        let c = T::from_f64;
        for j in 0..nh {
            for i in 0..ni {
                self.w1.data[i * nh + j] = c(m.w1[j * ni + i]);
                self.w1t.data[j * ni + i] = c(m.w1[j * ni + i]);
            }
        }
        for k in 0..no {
            for j in 0..nh {
                self.w2.data[j * no + k] = c(m.w2[k * nh + j]);
                self.w2t.data[k * nh + j] = c(m.w2[k * nh + j]);
            }
        }
        self.b1.iter_mut().zip(&m.b1).for_each(|(d, &v)| *d = c(v));
        self.b2.iter_mut().zip(&m.b2).for_each(|(d, &v)| *d = c(v));
        self.activation = m.activation;
    }

    /// Q of `n` row-major states into `q` (n × outputs, row-major, in f64), by the portable
    /// kernel: in f64, each row is `Mlp::forward`'s Q bit for bit.
    pub fn q_values(&mut self, states: &[f64], n: usize, q: &mut [f64]) {
        let no = self.outputs();
        assert!(q.len() >= n * no, "q needs n × outputs slots");
        for (b0, len) in blocks(n) {
            self.portable_block(&states[b0 * self.inputs()..(b0 + len) * self.inputs()], len);
            for j in 0..len {
                for k in 0..no {
                    q[(b0 + j) * no + k] = self.qbuf[k * len + j].to_f64();
                }
            }
        }
    }

    /// The portable forward pass of `m` ≤ [`BLOCK`] row-major f64 states: `Mlp::forward` across
    /// the batch, the same sums in the same order (each unit's first product, then the others
    /// added in input order, then the bias; the `num` activation), vectorised along the batch.
    /// Leaves Q in `qbuf`, output k over the batch at `k·m ..`.
    fn portable_block(&mut self, states: &[f64], m: usize) {
        let (ni, nh, no) = (self.inputs(), self.hidden(), self.outputs());
        assert_eq!(states.len(), m * ni, "states must hold n × inputs values");
        assert!(ni > 0 && nh > 0 && no > 0, "the network needs inputs, hidden units and outputs");
        ensure_len(&mut self.xbuf, m * ni);
        ensure_len(&mut self.hid, m * nh);
        ensure_len(&mut self.qbuf, m * no);
        for (j, s) in states.chunks_exact(ni).enumerate() {
            for (i, &v) in s.iter().enumerate() {
                self.xbuf[i * m + j] = T::from_f64(v);
            }
        }
        let kernel = self.kernel;
        let (x, hid, q) = (&self.xbuf[..m * ni], &mut self.hid[..m * nh], &mut self.qbuf[..m * no]);
        for (j, h) in hid.chunks_exact_mut(m).enumerate() {
            let w = |i: usize| self.w1.data[i * nh + j];
            scale_with(kernel, h, w(0), &x[..m]);
            for i in 1..ni {
                axpy_with(kernel, h, w(i), &x[i * m..(i + 1) * m]);
            }
            map_with(kernel, self.activation, h, self.b1[j]);
        }
        for (k, out) in q.chunks_exact_mut(m).enumerate() {
            let w = |j: usize| self.w2.data[j * no + k];
            scale_with(kernel, out, w(0), &hid[..m]);
            for j in 1..nh {
                axpy_with(kernel, out, w(j), &hid[j * m..(j + 1) * m]);
            }
            let b = self.b2[k];
            out.iter_mut().for_each(|v| *v += b);
        }
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.w1.ncols
    }
    /// Hidden units.
    pub fn hidden(&self) -> usize {
        self.w1.nrows
    }
    /// Outputs (Q-values per state).
    pub fn outputs(&self) -> usize {
        self.w2.nrows
    }

    /// Runs the activation loops with `kernel` instead of the detected one (tests, benches).
    /// Panics if the CPU lacks it.
    pub fn set_kernel(&mut self, kernel: Kernel) {
        kernel.assert_available();
        self.kernel = kernel;
    }

    /// States as columns: `states` is inputs × n (column j = state j; a row-major n × inputs
    /// slice is exactly this); writes outputs × n Q into `out`. Reuses its buffers: no allocation
    /// when n does not grow (nor ever past 4096 states: longer batches run in blocks).
    pub fn forward_cols(&mut self, states: MatRef<'_, T>, mut out: MatMut<'_, T>) {
        let (ni, no, n) = (self.inputs(), self.outputs(), states.ncols());
        assert_eq!(states.nrows(), ni, "states must be inputs × n");
        assert_eq!((out.nrows(), out.ncols()), (no, n), "out must be outputs × n");
        for j0 in (0..n).step_by(BLOCK) {
            let len = BLOCK.min(n - j0);
            self.cols_block(states.subcols(j0, len), out.as_mut().subcols_mut(j0, len));
        }
    }

    fn cols_block(&mut self, states: MatRef<'_, T>, mut out: MatMut<'_, T>) {
        let (nh, n) = (self.hidden(), states.ncols());
        ensure_len(&mut self.hid, nh * n);
        let mut h = MatMut::from_column_major_slice_mut(&mut self.hid[..nh * n], nh, n);
        // H = W1·X, then H ← act(H + b1) one hidden unit (row) at a time would be strided;
        // instead the bias is added per column and the activation runs over the whole buffer.
        matmul(h.as_mut(), Accum::Replace, self.w1.view(), states, T::ONE, Par::Seq);
        clear_upper_state();
        for col in self.hid[..nh * n].chunks_exact_mut(nh) {
            col.iter_mut().zip(&self.b1).for_each(|(v, &b)| *v += b);
        }
        activate_with(self.kernel, self.activation, &mut self.hid[..nh * n], T::ZERO);
        let h = MatRef::from_column_major_slice(&self.hid[..nh * n], nh, n);
        matmul(out.as_mut(), Accum::Replace, self.w2.view(), h, T::ONE, Par::Seq);
        clear_upper_state();
        for mut col in out.col_iter_mut() {
            match col.as_mut().try_as_col_major_mut() {
                Some(c) => c.as_slice_mut().iter_mut().zip(&self.b2).for_each(|(v, &b)| *v += b),
                None => col.iter_mut().zip(&self.b2).for_each(|(v, &b)| *v += b),
            }
        }
    }

    /// States as rows: `states` is n × inputs (row j = state j); writes n × outputs Q into `out`.
    /// Reuses its buffers like [`forward_cols`](Self::forward_cols). The faster layout (f32 7-18-7
    /// at 4096 states: ~63 M states/s against ~35 M for cols): faer's kernels run along the long
    /// batch dimension, and each hidden unit's bias is one scalar fused into the activation loop.
    pub fn forward_rows(&mut self, states: MatRef<'_, T>, mut out: MatMut<'_, T>) {
        let (ni, no, n) = (self.inputs(), self.outputs(), states.nrows());
        assert_eq!(states.ncols(), ni, "states must be n × inputs");
        assert_eq!((out.nrows(), out.ncols()), (n, no), "out must be n × outputs");
        for j0 in (0..n).step_by(BLOCK) {
            let len = BLOCK.min(n - j0);
            self.rows_block(states.subrows(j0, len), out.as_mut().subrows_mut(j0, len));
        }
    }

    fn rows_block(&mut self, states: MatRef<'_, T>, mut out: MatMut<'_, T>) {
        let (nh, n) = (self.hidden(), states.nrows());
        ensure_len(&mut self.hid, nh * n);
        let mut h = MatMut::from_column_major_slice_mut(&mut self.hid[..nh * n], n, nh);
        // H = X·W1ᵀ: column j of H is hidden unit j over the batch, so its bias is one scalar.
        matmul(h.as_mut(), Accum::Replace, states, self.w1t.view(), T::ONE, Par::Seq);
        clear_upper_state();
        if n > 0 {
            for (col, &b) in self.hid[..nh * n].chunks_exact_mut(n).zip(&self.b1) {
                activate_with(self.kernel, self.activation, col, b);
            }
        }
        let h = MatRef::from_column_major_slice(&self.hid[..nh * n], n, nh);
        matmul(out.as_mut(), Accum::Replace, h, self.w2t.view(), T::ONE, Par::Seq);
        clear_upper_state();
        for (mut col, &b) in out.col_iter_mut().zip(&self.b2) {
            match col.as_mut().try_as_col_major_mut() {
                Some(c) => c.as_slice_mut().iter_mut().for_each(|v| *v += b),
                None => col.iter_mut().for_each(|v| *v += b),
            }
        }
    }

    /// For a flat row-major slice of n states (n × inputs), by the portable kernel: writes the
    /// greedy action (lowest index among ties, as `explore::greedy`) and the max Q per state. In
    /// f64 these are what `Mlp::forward` and `explore::greedy` give, bit for bit.
    pub fn greedy_and_max(&mut self, states: &[f64], n: usize, actions: &mut [usize], max_q: &mut [f64]) {
        let (ni, no) = (self.inputs(), self.outputs());
        assert!(actions.len() >= n && max_q.len() >= n, "actions and max_q need n slots");
        for (b0, len) in blocks(n) {
            self.portable_block(&states[b0 * ni..(b0 + len) * ni], len);
            // Column-wise running argmax; `>` keeps the lowest index among ties, as
            // explore::greedy. (f32 → f64 is exact, so comparing in f64 orders exactly as in T.)
            let (actions, max_q) = (&mut actions[b0..b0 + len], &mut max_q[b0..b0 + len]);
            actions.fill(0);
            max_q.iter_mut().zip(&self.qbuf[..len]).for_each(|(m, &v)| *m = v.to_f64());
            for (k, col) in self.qbuf[..len * no].chunks_exact(len).enumerate().skip(1) {
                for ((a, m), &v) in actions.iter_mut().zip(max_q.iter_mut()).zip(col) {
                    let v = v.to_f64();
                    if v > *m {
                        *m = v;
                        *a = k;
                    }
                }
            }
        }
    }
}

/// `(first state, length)` of each block of at most [`BLOCK`] states of a batch of `n`.
fn blocks(n: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..n).step_by(BLOCK).map(move |b0| (b0, BLOCK.min(n - b0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const ACTS: [Activation; 3] = [Activation::Sigmoid, Activation::Tanh, Activation::Relu];
    const SHAPES: [(usize, usize, usize); 3] = [(7, 18, 7), (3, 10, 3), (9, 24, 7)];
    const BATCHES: [usize; 4] = [1, 5, 64, 1000];

    /// Per-sample reference Q, row-major n × outputs.
    fn reference(m: &Mlp, states: &[f64], n: usize) -> Vec<f64> {
        reference_with_magnitude(m, states, n).0
    }

    /// Reference Q and, per Q, the magnitude of its output sum |b2_k| + Σ_j |w2_kj·h_j|: the
    /// scale of the rounding error of that sum (its condition), which a near-zero Q hides.
    fn reference_with_magnitude(m: &Mlp, states: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
        let (mut h, mut q) = (vec![0.0; m.hidden], vec![0.0; m.outputs]);
        let (mut all, mut mag) = (Vec::with_capacity(n * m.outputs), Vec::with_capacity(n * m.outputs));
        for s in states.chunks_exact(m.inputs) {
            m.forward(s, &mut h, &mut q);
            all.extend_from_slice(&q);
            for k in 0..m.outputs {
                let row = &m.w2[k * m.hidden..(k + 1) * m.hidden];
                mag.push(m.b2[k].abs() + row.iter().zip(&h).map(|(w, h)| (w * h).abs()).sum::<f64>());
            }
        }
        (all, mag)
    }

    fn states(rng: &mut ChaCha8Rng, n: usize, inputs: usize) -> Vec<f64> {
        (0..n * inputs).map(|_| rng.random_range(-1.0..=1.0)).collect()
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1e-3)
    }

    /// Largest relative error of both layouts against the per-sample forward, over every
    /// activation, shape, batch size, both weight scales and every kernel the CPU runs. The
    /// scale is max(|a|, |b|, 1e-3), and with `conditioned` also the output sum's magnitude:
    /// f32 cannot meet 1e-5 of a Q that is near zero only by cancellation (terms ~0.3 each,
    /// rounding ~6e-8 each), so f32 is held to 1e-5 of what its sum's terms add up to.
    fn max_batch_error<T: Real>(conditioned: bool) -> f64 {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        for kernel in Kernel::available() {
            for act in ACTS {
                for (ni, nh, no) in SHAPES {
                    for init in [0.5, 3.0] {
                        let m = Mlp::new(ni, nh, no, act, init, &mut rng);
                        let mut b = BatchMlp::<T>::from_mlp(&m);
                        b.set_kernel(kernel);
                        for n in BATCHES {
                            let s = states(&mut rng, n, ni);
                            let (want, mag) = reference_with_magnitude(&m, &s, n);
                            let cols_in = Mat::from_fn(ni, n, |i, j| T::from_f64(s[j * ni + i]));
                            let rows_in = Mat::from_fn(n, ni, |j, i| T::from_f64(s[j * ni + i]));
                            let mut cols_out = Mat::<T>::zeros(no, n);
                            let mut rows_out = Mat::<T>::zeros(n, no);
                            b.forward_cols(cols_in.as_ref(), cols_out.as_mut());
                            b.forward_rows(rows_in.as_ref(), rows_out.as_mut());
                            for j in 0..n {
                                for k in 0..no {
                                    let w = want[j * no + k];
                                    let (c, r) = (cols_out[(k, j)].to_f64(), rows_out[(j, k)].to_f64());
                                    let floor = if conditioned { mag[j * no + k] } else { 1e-3 };
                                    let scale = w.abs().max(c.abs()).max(r.abs()).max(1e-3).max(floor);
                                    let e = (c - w).abs().max((r - w).abs()) / scale;
                                    assert!(
                                        e < 1e-5,
                                        "{kernel:?} {act:?} {ni}-{nh}-{no} init {init} n {n} \
                                         state {j} q{k}: cols {c} rows {r} want {w}"
                                    );
                                    worst = worst.max(e);
                                }
                            }
                        }
                    }
                }
            }
        }
        worst
    }

    /// The portable kernel is `Mlp::forward`, bit for bit, at every kernel level, every shape,
    /// activation and batch size (across a block boundary too).
    #[test]
    fn portable_q_is_the_per_sample_q_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for kernel in Kernel::available() {
            for act in ACTS {
                for (ni, nh, no) in SHAPES {
                    let m = Mlp::new(ni, nh, no, act, 2.0, &mut rng);
                    let mut b = BatchMlp::<f64>::from_mlp(&m);
                    b.set_kernel(kernel);
                    for n in [1, 5, 64, BLOCK + 3] {
                        let s = states(&mut rng, n, ni);
                        let want = reference(&m, &s, n);
                        let mut got = vec![0.0; n * no];
                        b.q_values(&s, n, &mut got);
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert!(bits(&got) == bits(&want), "{kernel:?} {act:?} {ni}-{nh}-{no} n {n}");
                        let (mut a, mut mq) = (vec![0; n], vec![0.0; n]);
                        b.greedy_and_max(&s, n, &mut a, &mut mq);
                        for (j, q) in want.chunks_exact(no).enumerate() {
                            let g = crate::agent::explore::greedy(q);
                            assert_eq!((a[j], mq[j].to_bits()), (g, q[g].to_bits()));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn batch_forward_matches_per_sample_f64() {
        let worst = max_batch_error::<f64>(false);
        assert!(worst < 1e-10, "f64 should agree far inside 1e-5: {worst:e}");
    }

    #[test]
    fn batch_forward_matches_per_sample_f32() {
        let worst = max_batch_error::<f32>(true);
        eprintln!("f32 worst conditioned relative error {worst:e}");
    }

    #[test]
    fn row_major_slice_views_work_in_both_layouts() {
        // A flat row-major n × inputs slice is the cols layout as is, and the rows layout as a
        // row-major view (strided): both must give the per-sample Q.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let m = Mlp::new(7, 18, 7, Activation::Sigmoid, 0.5, &mut rng);
        let n = 37;
        let s = states(&mut rng, n, 7);
        let want = reference(&m, &s, n);
        let mut b = BatchMlp::<f64>::from_mlp(&m);
        let mut q = vec![0.0; n * 7];
        b.forward_cols(
            MatRef::from_column_major_slice(&s, 7, n),
            MatMut::from_column_major_slice_mut(&mut q, 7, n),
        );
        let mut q2 = Mat::<f64>::zeros(n, 7);
        b.forward_rows(MatRef::from_row_major_slice(&s, n, 7), q2.as_mut());
        for j in 0..n {
            for k in 0..7 {
                assert!(rel(q[j * 7 + k], want[j * 7 + k]) < 1e-12);
                assert!(rel(q2[(j, k)], want[j * 7 + k]) < 1e-12);
            }
        }
    }

    #[test]
    fn batches_longer_than_a_block() {
        // 2·BLOCK + 37 states: three blocks, the last one short.
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let m = Mlp::new(7, 18, 7, Activation::Tanh, 0.5, &mut rng);
        let n = 2 * BLOCK + 37;
        let s = states(&mut rng, n, 7);
        let want = reference(&m, &s, n);
        let mut b = BatchMlp::<f64>::from_mlp(&m);
        let mut qc = Mat::<f64>::zeros(7, n);
        b.forward_cols(MatRef::from_column_major_slice(&s, 7, n), qc.as_mut());
        let mut qr = Mat::<f64>::zeros(n, 7);
        b.forward_rows(MatRef::from_row_major_slice(&s, n, 7), qr.as_mut());
        let (mut a, mut mq) = (vec![0; n], vec![0.0; n]);
        b.greedy_and_max(&s, n, &mut a, &mut mq);
        for j in 0..n {
            let q = &want[j * 7..(j + 1) * 7];
            for k in 0..7 {
                assert!(rel(qc[(k, j)], q[k]) < 1e-10 && rel(qr[(j, k)], q[k]) < 1e-10, "state {j}");
            }
            assert_eq!(a[j], crate::agent::explore::greedy(q), "state {j}");
        }
    }

    #[test]
    fn exp_relative_error_f64() {
        for kernel in Kernel::available() {
            let xs: Vec<f64> = (0..=160_000).map(|i| -80.0 + i as f64 * 1e-3).collect();
            let mut ys = xs.clone();
            exp_in_place_with(kernel, &mut ys);
            let worst = xs.iter().zip(&ys).map(|(x, y)| ((y - x.exp()) / x.exp()).abs()).fold(0.0, f64::max);
            eprintln!("{kernel:?} f64 exp worst relative error {worst:e}");
            assert!(worst < 1e-14, "{kernel:?}: {worst:e}");
        }
    }

    #[test]
    fn exp_relative_error_f32() {
        for kernel in Kernel::available() {
            let xs: Vec<f32> = (0..=160_000).map(|i| -80.0 + i as f32 * 1e-3).collect();
            let mut ys = xs.clone();
            exp_in_place_with(kernel, &mut ys);
            let worst = xs
                .iter()
                .zip(&ys)
                .map(|(&x, &y)| {
                    let e = (x as f64).exp();
                    ((y as f64 - e) / e).abs()
                })
                .fold(0.0, f64::max);
            eprintln!("{kernel:?} f32 exp worst relative error {worst:e}");
            assert!(worst < 2e-7, "{kernel:?}: {worst:e}");
        }
    }

    #[test]
    fn exp_clamps_instead_of_overflowing() {
        // Finite everywhere: e^88 / e^709 above the range, 0 below it (never a subnormal).
        for kernel in Kernel::available() {
            let mut a = [-1e6f32, 1e6, f32::MAX, f32::MIN, 88.0, -87.0];
            exp_in_place_with(kernel, &mut a);
            assert!(a.iter().all(|v| v.is_finite() && (*v == 0.0 || v.is_normal())), "{kernel:?} {a:?}");
            assert_eq!((a[0], a[3]), (0.0, 0.0));
            assert!(a[5] > 0.0);
            let mut b = [-1e6f64, 1e6, f64::MAX, f64::MIN, 709.0, -708.0];
            exp_in_place_with(kernel, &mut b);
            assert!(b.iter().all(|v| v.is_finite() && (*v == 0.0 || v.is_normal())), "{kernel:?} {b:?}");
            assert_eq!((b[0], b[3]), (0.0, 0.0));
            assert!(b[5] > 0.0);
        }
    }

    #[test]
    fn sigmoid_exact_at_zero_and_saturates() {
        for kernel in Kernel::available() {
            let mut a = [0.0f32, 1e6, -1e6, f32::MAX, f32::MIN];
            activate_with(kernel, Activation::Sigmoid, &mut a, 0.0);
            assert_eq!(a[0], 0.5);
            assert_eq!(a[1], 1.0);
            assert!(a[2] >= 0.0 && a[2] < 1e-30, "{a:?}");
            assert!(a.iter().all(|v| !v.is_nan()));
            let mut b = [0.0f64, 1e6, -1e6, f64::MAX, f64::MIN];
            activate_with(kernel, Activation::Sigmoid, &mut b, 0.0);
            assert_eq!(b[0], 0.5);
            assert_eq!(b[1], 1.0);
            assert!(b[2] >= 0.0 && b[2] < 1e-300, "{b:?}");
            assert!(b.iter().all(|v| !v.is_nan()));
            let mut t = [0.0f64, 1e6, -1e6];
            activate_with(kernel, Activation::Tanh, &mut t, 0.0);
            assert_eq!(t, [0.0, 1.0, -1.0]);
        }
    }

    #[test]
    fn greedy_and_max_match_per_sample_argmax() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for (ni, nh, no) in SHAPES {
            let m = Mlp::new(ni, nh, no, Activation::Sigmoid, 3.0, &mut rng);
            let mut b = BatchMlp::<f64>::from_mlp(&m);
            // A larger batch first, then smaller ones: the reused buffers must not leak.
            for n in [1000, 64, 5, 1] {
                let s = states(&mut rng, n, ni);
                let want = reference(&m, &s, n);
                let (mut a, mut mq) = (vec![usize::MAX; n], vec![f64::NAN; n]);
                b.greedy_and_max(&s, n, &mut a, &mut mq);
                for j in 0..n {
                    let q = &want[j * no..(j + 1) * no];
                    let best = crate::agent::explore::greedy(q);
                    assert_eq!(a[j], best, "state {j}: {q:?}");
                    assert!(rel(mq[j], q[best]) < 1e-12);
                }
            }
        }
    }

    #[test]
    fn load_and_q_values_match_a_fresh_network() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let a = Mlp::new(7, 18, 7, Activation::Sigmoid, 0.5, &mut rng);
        let b = Mlp::new(7, 18, 7, Activation::Sigmoid, 0.5, &mut rng);
        let states: Vec<f64> = (0..5 * 7).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut batch = BatchMlp::<f64>::from_mlp(&a);
        batch.load(&b);
        let mut q = vec![0.0; 5 * 7];
        batch.q_values(&states, 5, &mut q);
        let want = reference(&b, &states, 5);
        for (x, y) in q.iter().zip(&want) {
            assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{x} vs {y}");
        }
    }

    #[test]
    fn greedy_ties_pick_the_lowest_index() {
        // Zero output weights: every action's Q is its bias, with a tie between actions 1 and 3.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut m = Mlp::new(3, 4, 5, Activation::Sigmoid, 0.5, &mut rng);
        m.w2.iter_mut().for_each(|w| *w = 0.0);
        m.b2 = vec![0.1, 0.7, -0.2, 0.7, 0.3];
        let mut b = BatchMlp::<f64>::from_mlp(&m);
        let s = states(&mut rng, 4, 3);
        let (mut a, mut mq) = (vec![0; 4], vec![0.0; 4]);
        b.greedy_and_max(&s, 4, &mut a, &mut mq);
        assert_eq!(a, [1; 4]);
        assert_eq!(mq, [0.7; 4]);
    }
}
