//! Batched Q inference, two ways:
//! - the portable kernel ([`BatchMlp::q_values`], [`BatchMlp::greedy_and_max`],
//!   [`BatchMlp::forward`]): the per-sample forward pass of `agent::mlp` written across a batch,
//!   the same sums in the same order with the same `num` activations, so that a batched Q is the
//!   per-sample Q bit for bit, on every CPU. It runs in tiles of [`TILE`] states: a tile's sums
//!   for a few units at once stay in vector registers from the first input to the activation,
//!   and a tile's hidden layer stays in L1 cache until the output layer has read it. Everything
//!   that enters a result (held-out lockstep episodes, Q maps, replay minibatch targets) runs it;
//! - faer's matrix products ([`BatchMlp::forward_rows`], [`BatchMlp::forward_cols`]), a
//!   comparison the benches run beside the portable kernel, not bit-portable: faer picks its
//!   microkernels (and so its summation order and its use of fused multiply-adds) by CPU.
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

/// States per tile of the portable kernel: each tile's sums stay in vector registers (16 f32 are
/// one AVX-512 register or two AVX2 ones; 16 f64, two or four).
pub const TILE: usize = 16;

/// One value per state of a tile.
type Tile<T> = [T; TILE];

/// The network's weights in the per-sample layout (`Mlp`'s rows) and its activation: what the
/// portable kernel reads.
struct Rows<'a, T> {
    act: Activation,
    inputs: usize,
    /// hidden × inputs, row-major: unit j's weights at `j·inputs ..`.
    w1: &'a [T],
    b1: &'a [T],
    /// outputs × hidden, row-major.
    w2: &'a [T],
    b2: &'a [T],
}

/// `U` sums over a tile at once, sum u being Σᵢ w[u·stride + i]·xᵢ, each in index order: the
/// first product alone, then each next one added (the order of `lane::dot`, which
/// `Mlp::forward` sums in). Side by side, the U sums are independent chains of additions that
/// the CPU overlaps.
#[inline(always)]
fn dots<T: Real, const U: usize>(w: &[T], stride: usize, x: &[Tile<T>]) -> [Tile<T>; U] {
    let n = x.len();
    let rows: [&[T]; U] = std::array::from_fn(|u| &w[u * stride..u * stride + n]);
    let mut acc = [[T::ZERO; TILE]; U];
    for u in 0..U {
        let wu = rows[u][0];
        for l in 0..TILE {
            acc[u][l] = wu * x[0][l];
        }
    }
    for i in 1..n {
        let xi = &x[i];
        for u in 0..U {
            let wu = rows[u][i];
            for l in 0..TILE {
                acc[u][l] += wu * xi[l];
            }
        }
    }
    acc
}

/// Hidden units per group of [`dots`] in the hidden layer, and outputs per group in the output
/// layer: three sums of a tile of 16 f64 take 12 of the 16 AVX2 registers (four outputs, all 16).
/// Measured side by side on an AMD EPYC (AVX2), batch 4096, against faer's rows: 3 and 4 gave
/// 7-18-7 f32 1.00×, f64 1.14×; 6 and 7, 0.91× and 1.06×; 2 and 4, 0.91× and 1.11×.
const UNITS: usize = 3;
const OUTS: usize = 4;

/// One layer over one tile: `out[u]` = act(Σᵢ w[u·stride + i]·xᵢ + bias[u]) for each unit u of
/// `out` (no activation: the sum plus the bias), the sums [`dots`] of `G` units at a time and
/// the last few singly.
#[inline(always)]
fn layer<T: Real, const G: usize>(
    w: &[T],
    stride: usize,
    x: &[Tile<T>],
    out: &mut [Tile<T>],
    bias: &[T],
    act: Option<Activation>,
) {
    #[inline(always)]
    fn finish<T: Real>(act: Option<Activation>, mut z: Tile<T>, bias: T) -> Tile<T> {
        match act {
            Some(act) => map_body(act, &mut z, bias),
            None => z.iter_mut().for_each(|v| *v += bias),
        }
        z
    }
    let mut groups = out.chunks_exact_mut(G);
    let mut u0 = 0;
    for group in &mut groups {
        for (u, (o, z)) in group.iter_mut().zip(dots::<T, G>(&w[u0 * stride..], stride, x)).enumerate() {
            *o = finish(act, z, bias[u0 + u]);
        }
        u0 += G;
    }
    for (u, o) in groups.into_remainder().iter_mut().enumerate() {
        let [z] = dots::<T, 1>(&w[(u0 + u) * stride..], stride, x);
        *o = finish(act, z, bias[u0 + u]);
    }
}

/// The forward pass of `x.len() / inputs` tiles: tile t's input i is `x[t·inputs + i]`, and its
/// output k goes to `q[t·outputs + k]`. Per state, `Mlp::forward`'s arithmetic in its order:
/// hⱼ = act(Σ w1·x + b1), q = Σ w2·h + b2, each sum as [`dots`]; a tile's hidden layer stays
/// in `h` (hidden tiles, a few KiB) between the two layers.
#[inline(always)]
fn tiles_body<T: Real>(net: &Rows<'_, T>, x: &[Tile<T>], h: &mut [Tile<T>], q: &mut [Tile<T>]) {
    let (ni, nh, no) = (net.inputs, net.b1.len(), net.b2.len());
    let h = &mut h[..nh];
    for (xt, qt) in x.chunks_exact(ni).zip(q.chunks_exact_mut(no)) {
        layer::<T, UNITS>(net.w1, ni, xt, h, net.b1, Some(net.act));
        layer::<T, OUTS>(net.w2, nh, h, qt, net.b2, None);
    }
}

// The loops, each compiled for AVX-512, for AVX2 and for the baseline, as one dispatching
// function per loop.
crate::lane::dispatch_kernels! {
    fn map_with<T: Real>(act: Activation, z: &mut [T], bias: T) => map_body;
    fn exp_with<T: Real>(z: &mut [T]) => exp_body;
    fn tiles_with<T: Real>(net: &Rows<'_, T>, x: &[Tile<T>], h: &mut [Tile<T>], q: &mut [Tile<T>]) => tiles_body;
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

/// Grows `v` to at least `len` elements, new ones zero (`Default`: 0.0 for f32 and f64, and a
/// tile of them); never shrinks, so a smaller batch allocates nothing.
fn ensure_len<V: Clone + Default>(v: &mut Vec<V>, len: usize) {
    if v.len() < len {
        v.resize(len, V::default());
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

/// States per block of a faer forward pass: the hidden buffer (hidden × BLOCK) stays in L2 cache
/// (18 × 4096 f64 = 576 KiB), and the buffers never grow past it.
const BLOCK: usize = 4096;

/// States per call of the portable kernel: the block's input and output tiles (512 × 7 values
/// each for the 7-18-7 net, 28 KiB in f64) stay in cache, and the buffers never grow past it.
const TILED_BLOCK: usize = 32 * TILE;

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
    /// Hidden activations of the last faer batch, contiguous column-major (no padding).
    hid: Vec<T>,
    /// The portable kernel's tiles: the states of the block being run (tile t's input i at
    /// `t·inputs + i`), one tile's hidden layer, and the block's Q (tile t's output k at
    /// `t·outputs + k`).
    xt: Vec<Tile<T>>,
    ht: Vec<Tile<T>>,
    qt: Vec<Tile<T>>,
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
            xt: Vec::new(),
            ht: vec![[T::ZERO; TILE]; nh],
            qt: Vec::new(),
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
        let (ni, no) = (self.inputs(), self.outputs());
        assert!(q.len() >= n * no, "q needs n × outputs slots");
        for (b0, len) in blocks(n, TILED_BLOCK) {
            self.run_rows(&states[b0 * ni..(b0 + len) * ni], len);
            for (j, q) in q[b0 * no..(b0 + len) * no].chunks_exact_mut(no).enumerate() {
                q.iter_mut().zip(self.block_q(j)).for_each(|(q, v)| *q = v);
            }
        }
    }

    /// The portable forward pass, states as rows: `states` is n × inputs (row j = state j), and
    /// `out` gets n × outputs Q. The same arithmetic as [`q_values`](Self::q_values), so in f64
    /// each row is `Mlp::forward`'s Q bit for bit, and in f32 the same bits on every CPU and at
    /// every kernel level; the layout the benches give faer's [`forward_rows`](Self::forward_rows).
    /// Column-major `states` and `out` (each input's and each output's values contiguous over
    /// the batch) are copied a tile at a time.
    pub fn forward(&mut self, states: MatRef<'_, T>, mut out: MatMut<'_, T>) {
        let (ni, no, n) = (self.inputs(), self.outputs(), states.nrows());
        assert_eq!(states.ncols(), ni, "states must be n × inputs");
        assert_eq!((out.nrows(), out.ncols()), (n, no), "out must be n × outputs");
        for (b0, len) in blocks(n, TILED_BLOCK) {
            let tiles = len.div_ceil(TILE);
            ensure_len(&mut self.xt, tiles * ni);
            for i in 0..ni {
                let col = states.col(i).subrows(b0, len);
                for (t, x) in self.xt[..tiles * ni].iter_mut().skip(i).step_by(ni).enumerate() {
                    let part = col.subrows(t * TILE, TILE.min(len - t * TILE));
                    match part.try_as_col_major() {
                        Some(c) => x[..part.nrows()].copy_from_slice(c.as_slice()),
                        None => x.iter_mut().zip(part.iter()).for_each(|(x, &v)| *x = v),
                    }
                    x[part.nrows()..].fill(T::ZERO);
                }
            }
            self.run_tiles(len);
            for k in 0..no {
                let mut col = out.as_mut().col_mut(k).subrows_mut(b0, len);
                for (t, q) in self.qt.iter().skip(k).step_by(no).take(tiles).enumerate() {
                    let rows = TILE.min(len - t * TILE);
                    let mut part = col.as_mut().subrows_mut(t * TILE, rows);
                    match part.as_mut().try_as_col_major_mut() {
                        Some(c) => c.as_slice_mut().copy_from_slice(&q[..rows]),
                        None => part.iter_mut().zip(q).for_each(|(o, &v)| *o = v),
                    }
                }
            }
        }
    }

    /// The portable kernel over `len` ≤ [`TILED_BLOCK`] row-major f64 states: Q into `qt`, read
    /// back per state by [`block_q`](Self::block_q).
    fn run_rows(&mut self, states: &[f64], len: usize) {
        self.tiles_from_rows(states, len);
        self.run_tiles(len);
    }

    /// State j's Q (of the block last run), output by output, in f64 (exact from f32).
    fn block_q(&self, j: usize) -> impl Iterator<Item = f64> + '_ {
        let no = self.outputs();
        self.qt[j / TILE * no..][..no].iter().map(move |t| t[j % TILE].to_f64())
    }

    /// The tiles of `len` ≤ [`TILED_BLOCK`] row-major f64 states (n × inputs), rounded to T; the
    /// last tile's lanes past the last state hold 0.
    fn tiles_from_rows(&mut self, states: &[f64], len: usize) {
        let ni = self.inputs();
        assert_eq!(states.len(), len * ni, "states must hold n × inputs values");
        let tiles = len.div_ceil(TILE);
        ensure_len(&mut self.xt, tiles * ni);
        for (t, x) in self.xt[..tiles * ni].chunks_exact_mut(ni).enumerate() {
            for (l, s) in states[t * TILE * ni..].chunks_exact(ni).take(TILE).enumerate() {
                x.iter_mut().zip(s).for_each(|(x, &v)| x[l] = T::from_f64(v));
            }
            let filled = TILE.min(len - t * TILE);
            x.iter_mut().for_each(|x| x[filled..].fill(T::ZERO));
        }
    }

    /// The portable kernel over the tiles of `len` states in `xt`: Q into `qt`.
    fn run_tiles(&mut self, len: usize) {
        let (ni, nh, no) = (self.inputs(), self.hidden(), self.outputs());
        assert!(ni > 0 && nh > 0 && no > 0, "the network needs inputs, hidden units and outputs");
        let tiles = len.div_ceil(TILE);
        ensure_len(&mut self.qt, tiles * no);
        let net = Rows {
            act: self.activation,
            inputs: ni,
            w1: &self.w1t.data,
            b1: &self.b1,
            w2: &self.w2t.data,
            b2: &self.b2,
        };
        tiles_with(self.kernel, &net, &self.xt[..tiles * ni], &mut self.ht, &mut self.qt[..tiles * no]);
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
        let ni = self.inputs();
        assert!(actions.len() >= n && max_q.len() >= n, "actions and max_q need n slots");
        for (b0, len) in blocks(n, TILED_BLOCK) {
            self.run_rows(&states[b0 * ni..(b0 + len) * ni], len);
            // explore::greedy's choice, over each state's Q-values as they come. (f32 → f64 is
            // exact, so comparing in f64 orders exactly as in T.)
            for (j, (a, m)) in actions[b0..b0 + len].iter_mut().zip(&mut max_q[b0..b0 + len]).enumerate() {
                (*a, *m) = crate::agent::explore::greedy_and_max(self.block_q(j));
            }
        }
    }
}

/// `(first state, length)` of each block of at most `block` states of a batch of `n`.
fn blocks(n: usize, block: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..n).step_by(block).map(move |b0| (b0, block.min(n - b0)))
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
                    for n in [1, 5, TILE, TILE + 1, 64, TILED_BLOCK + 3] {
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

    /// The portable `forward` over a faer matrix gives `q_values`' bits, from column-major and
    /// row-major (strided) states, across tiles and blocks; and in f32 the same bits at every
    /// kernel level (and `Mlp::forward`'s Q to f32's precision).
    fn forward_is_q_values<T: Real>() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for act in ACTS {
            for (ni, nh, no) in SHAPES {
                let m = Mlp::new(ni, nh, no, act, 2.0, &mut rng);
                for n in [1, TILE - 1, TILE + 1, TILED_BLOCK + 5] {
                    let s = states(&mut rng, n, ni);
                    let mut want: Option<Vec<u64>> = None;
                    for kernel in Kernel::available() {
                        let mut b = BatchMlp::<T>::from_mlp(&m);
                        b.set_kernel(kernel);
                        let mut q = vec![0.0; n * no];
                        b.q_values(&s, n, &mut q);
                        let bits: Vec<u64> = q.iter().map(|v| v.to_bits()).collect();
                        let cols = Mat::from_fn(n, ni, |j, i| T::from_f64(s[j * ni + i]));
                        let rows: Vec<T> = s.iter().map(|&v| T::from_f64(v)).collect();
                        let rows = MatRef::from_row_major_slice(&rows, n, ni);
                        let (mut a, mut c) = (Mat::<T>::zeros(n, no), Mat::<T>::zeros(no, n));
                        b.forward(cols.as_ref(), a.as_mut());
                        b.forward(rows, c.as_mut().transpose_mut());
                        for j in 0..n {
                            for k in 0..no {
                                let (x, y) = (a[(j, k)].to_f64().to_bits(), c[(k, j)].to_f64().to_bits());
                                assert!(
                                    x == bits[j * no + k] && y == x,
                                    "{kernel:?} {act:?} n {n} state {j} q{k}"
                                );
                            }
                        }
                        match &want {
                            None => want = Some(bits),
                            Some(w) => {
                                assert!(*w == bits, "{kernel:?} {act:?} {ni}-{nh}-{no} n {n}: other bits")
                            }
                        }
                    }
                    let reference = reference(&m, &s, n);
                    let got: Vec<f64> = want.unwrap().into_iter().map(f64::from_bits).collect();
                    for (g, r) in got.iter().zip(&reference) {
                        assert!(
                            (g - r).abs() <= 1e-3 * r.abs().max(1.0),
                            "{act:?} {ni}-{nh}-{no}: {g} vs {r}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn portable_forward_is_q_values_in_both_layouts_and_precisions() {
        forward_is_q_values::<f64>();
        forward_is_q_values::<f32>();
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
