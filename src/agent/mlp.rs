//! The small multilayer perceptron that approximates Q: inputs → one hidden layer → one linear
//! output per action, with per-sample forward and back-propagation.
//!
//! The arithmetic is written once, over [`Lane`]: `Mlp` (`Mlp<f64>`) is one network, and
//! `Mlp<F64x8>` is eight networks of one shape side by side, lane `l` of every weight belonging
//! to network `l` (eight seeds trained in lockstep). Each lane rounds exactly as the one network
//! does (a unit test compares them bit for bit).

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::lane::{dot, F64x8, Lane, Mask, WIDTH};

/// Hidden-layer activation, written in experiment files as `"sigmoid"`, `"tanh"` or `"relu"`.
/// The paper uses the sigmoid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// σ(z) = 1 / (1 + e^{−z}), in (0, 1): the paper's.
    Sigmoid,
    /// tanh z, in (−1, 1).
    Tanh,
    /// max(z, 0).
    Relu,
}

impl Activation {
    /// The activation of a hidden unit's net input `z` (through the portable `num` functions),
    /// lane by lane.
    #[inline(always)]
    pub fn apply<L: Lane>(self, z: L) -> L {
        match self {
            Activation::Sigmoid => crate::num::sigmoid_lanes(z),
            Activation::Tanh => crate::num::tanh_lanes(z),
            Activation::Relu => z.max(L::splat(0.0)),
        }
    }
    /// Derivative expressed through the activation's output `y`.
    #[inline(always)]
    pub fn derivative_from_output<L: Lane>(self, y: L) -> L {
        match self {
            Activation::Sigmoid => y * (L::splat(1.0) - y),
            Activation::Tanh => L::splat(1.0) - y * y,
            Activation::Relu => L::select(y.gt(L::splat(0.0)), L::splat(1.0), L::splat(0.0)),
        }
    }
}

/// A one-hidden-layer MLP. Weights are row-major: `w1[j * inputs + i]` from input `i` to hidden
/// unit `j`, `w2[k * hidden + j]` from hidden unit `j` to output `k`. With `L = F64x8`, eight
/// networks of this shape, one per lane ([`Mlp::from_lanes`]). One network serialises (a trained
/// seed's policy is kept in its log, [`crate::experiment::log::SeedLog::policy`]).
#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub struct Mlp<L = f64> {
    /// Input width (the observation's length).
    pub inputs: usize,
    /// Hidden units.
    pub hidden: usize,
    /// Outputs: one Q-value per action (or behaviour).
    pub outputs: usize,
    /// The hidden layer's activation; the outputs are linear.
    pub activation: Activation,
    /// Input → hidden weights, `hidden × inputs`, row-major.
    pub w1: Vec<L>,
    /// Hidden biases.
    pub b1: Vec<L>,
    /// Hidden → output weights, `outputs × hidden`, row-major.
    pub w2: Vec<L>,
    /// Output biases.
    pub b2: Vec<L>,
}

impl<L: Clone> Clone for Mlp<L> {
    fn clone(&self) -> Self {
        Mlp {
            inputs: self.inputs,
            hidden: self.hidden,
            outputs: self.outputs,
            activation: self.activation,
            w1: self.w1.clone(),
            b1: self.b1.clone(),
            w2: self.w2.clone(),
            b2: self.b2.clone(),
        }
    }

    /// Into `self`'s own buffers: a target network's sync allocates nothing.
    fn clone_from(&mut self, o: &Self) {
        (self.inputs, self.hidden, self.outputs, self.activation) =
            (o.inputs, o.hidden, o.outputs, o.activation);
        self.w1.clone_from(&o.w1);
        self.b1.clone_from(&o.b1);
        self.w2.clone_from(&o.w2);
        self.b2.clone_from(&o.b2);
    }
}

impl Mlp {
    /// Weights and biases drawn uniformly from [−`init_range`, `init_range`].
    pub fn new(
        inputs: usize,
        hidden: usize,
        outputs: usize,
        activation: Activation,
        init_range: f64,
        rng: &mut impl Rng,
    ) -> Self {
        let mut draw =
            |n: usize| -> Vec<f64> { (0..n).map(|_| rng.random_range(-init_range..=init_range)).collect() };
        Mlp {
            inputs,
            hidden,
            outputs,
            activation,
            w1: draw(hidden * inputs),
            b1: draw(hidden),
            w2: draw(outputs * hidden),
            b2: draw(outputs),
        }
    }

    /// Whether every weight and bias is finite (a diverged learner's are not).
    pub fn is_finite(&self) -> bool {
        [&self.w1, &self.b1, &self.w2, &self.b2].iter().all(|v| v.iter().all(|x| x.is_finite()))
    }

    /// One gradient-descent step on ½·(target − q_k)² for the single output `k`, given the input
    /// `x` and the hidden activations `h` of its forward pass. `error` = target − q_k.
    #[inline(always)]
    pub fn backprop_output(&mut self, x: &[f64], h: &[f64], k: usize, error: f64, lr: f64) {
        self.backprop_masked((self.inputs, self.hidden, self.outputs), x, h, k, error, lr, true);
    }
}

impl<L: Lane> Mlp<L> {
    /// Forward pass for one input: writes hidden activations to `h` and outputs to `q`.
    #[inline(always)]
    pub fn forward(&self, x: &[L], h: &mut [L], q: &mut [L]) {
        self.forward_shaped::<1>((self.inputs, self.hidden, self.outputs), x, h, q);
    }

    /// [`Mlp::forward`], given the network's (inputs, hidden, outputs): a caller that passes
    /// constants lets the compiler unroll the loops for that shape. Each layer's sums run `G`
    /// units at a time ([`layer`]; the same values for every `G`).
    #[inline(always)]
    fn forward_shaped<const G: usize>(
        &self,
        (ni, nh, no): (usize, usize, usize),
        x: &[L],
        h: &mut [L],
        q: &mut [L],
    ) {
        debug_assert_eq!((ni, nh, no), (self.inputs, self.hidden, self.outputs));
        let (x, h, q) = (&x[..ni], &mut h[..nh], &mut q[..no]);
        let (w1, b1, w2, b2) = (&self.w1[..nh * ni], &self.b1[..nh], &self.w2[..no * nh], &self.b2[..no]);
        // The batch kernels (`agent::batch`) compute these sums in this order, bit for bit.
        // All the sums first, then the activations (the same values): in lanes, the sigmoids'
        // long chains of dependent operations then overlap from one unit to the next; for one
        // network, the compiler runs several units' activations at once in vector registers
        // (measured in `benches/sim.rs`: `nnq_7_18_7_x8`, `nnq_7_18_7`).
        layer::<L, G>(w1, b1, x, h);
        for hj in h.iter_mut() {
            *hj = self.activation.apply(*hj);
        }
        layer::<L, G>(w2, b2, h, q);
    }

    /// [`Mlp::backprop_output`] lane by lane: each lane's network steps its own output `k`
    /// (one per lane), and only the lanes where `learn` holds change.
    #[inline(always)]
    pub fn backprop_chosen(&mut self, x: &[L], h: &[L], k: L::Index, error: L, lr: f64, learn: L::Mask) {
        // When every lane learns, a copy whose mask is a constant: its selects fold away (the
        // same values either way). About a third of a `reproduce all`'s laned updates take it;
        // the others mask a lane in a greedy evaluation, or past the last seed of a group of
        // fewer than eight. Both copies unroll the paper's shapes: with the loops kept, the
        // compiler vectorised the masked step's inner loop across the inputs, transposing the
        // lanes there and back, and the masked forward and step took 1.5× the unmasked ones'
        // time (`benches/sim.rs`' `nnq_7_18_7_x8` on an AVX2 host); unrolled, about 1.15×.
        unrolled(
            (self.inputs, self.hidden, self.outputs),
            #[inline(always)]
            |shape| match learn.all() {
                true => self.backprop_masked(shape, x, h, k, error, lr, L::Mask::splat(true)),
                false => self.backprop_masked(shape, x, h, k, error, lr, learn),
            },
        );
    }

    /// [`Mlp::backprop_chosen`]'s step, written once for both of its masks, given the network's
    /// (inputs, hidden, outputs) as [`Mlp::forward_shaped`] is.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn backprop_masked(
        &mut self,
        (ni, nh, _): (usize, usize, usize),
        x: &[L],
        h: &[L],
        k: L::Index,
        error: L,
        lr: f64,
        learn: L::Mask,
    ) {
        debug_assert_eq!((ni, nh), (self.inputs, self.hidden));
        let (x, h) = (&x[..ni], &h[..nh]);
        let step = L::splat(lr) * error;
        for (j, &hj) in h.iter().enumerate() {
            let w2 = L::gather(&self.w2, k, nh, j);
            // Hidden delta uses the output weight before its own update.
            let delta = step * w2 * self.activation.derivative_from_output(hj);
            L::scatter(&mut self.w2, k, nh, j, L::select(learn, w2 + step * hj, w2));
            let row = &mut self.w1[j * ni..(j + 1) * ni];
            for (w, &xi) in row.iter_mut().zip(x) {
                *w = L::select(learn, *w + delta * xi, *w);
            }
            self.b1[j] = L::select(learn, self.b1[j] + delta, self.b1[j]);
        }
        let b2 = L::gather(&self.b2, k, 1, 0);
        L::scatter(&mut self.b2, k, 1, 0, L::select(learn, b2 + step, b2));
    }
}

impl Mlp<F64x8> {
    /// The networks `nets` side by side, lane `l` holding `nets[l]`; lanes past the last hold
    /// copies of the last. Panics unless there are 1 to 8 networks, all of one shape.
    pub fn from_lanes(nets: &[&Mlp]) -> Self {
        assert!((1..=WIDTH).contains(&nets.len()), "{} networks for {WIDTH} lanes", nets.len());
        let first = nets[0];
        for n in nets {
            let shape = |m: &Mlp| (m.inputs, m.hidden, m.outputs, m.activation);
            assert_eq!(shape(n), shape(first), "the networks of the lanes differ in shape");
        }
        let lanes = |field: fn(&Mlp) -> &Vec<f64>| -> Vec<F64x8> {
            (0..field(first).len())
                .map(|i| F64x8::from_array(std::array::from_fn(|l| field(nets[l.min(nets.len() - 1)])[i])))
                .collect()
        };
        Mlp {
            inputs: first.inputs,
            hidden: first.hidden,
            outputs: first.outputs,
            activation: first.activation,
            w1: lanes(|m| &m.w1),
            b1: lanes(|m| &m.b1),
            w2: lanes(|m| &m.w2),
            b2: lanes(|m| &m.b2),
        }
    }

    /// Whether every weight and bias of lane `l`'s network is finite ([`Mlp::is_finite`] of
    /// [`Mlp::lane`], without the copy).
    pub fn lane_is_finite(&self, l: usize) -> bool {
        [&self.w1, &self.b1, &self.w2, &self.b2].iter().all(|v| v.iter().all(|x| x.get(l).is_finite()))
    }

    /// Copies lane `l`'s network from `from` (of the same shape), leaving the other lanes: a
    /// target network's sync in one lane.
    pub fn copy_lane(&mut self, l: usize, from: &Mlp<F64x8>) {
        let only = crate::lane::M8::from_array(std::array::from_fn(|k| k == l));
        for (to, from) in [
            (&mut self.w1, &from.w1),
            (&mut self.b1, &from.b1),
            (&mut self.w2, &from.w2),
            (&mut self.b2, &from.b2),
        ] {
            assert_eq!(to.len(), from.len(), "copy_lane between networks of different shapes");
            for (t, &f) in to.iter_mut().zip(from) {
                *t = F64x8::select(only, f, *t);
            }
        }
    }

    /// Lane `l`'s network.
    pub fn lane(&self, l: usize) -> Mlp {
        let one = |v: &Vec<F64x8>| v.iter().map(|x| x.get(l)).collect();
        Mlp {
            inputs: self.inputs,
            hidden: self.hidden,
            outputs: self.outputs,
            activation: self.activation,
            w1: one(&self.w1),
            b1: one(&self.b1),
            w2: one(&self.w2),
            b2: one(&self.b2),
        }
    }
}

crate::lane::dispatch_kernels! {
    /// [`Mlp::forward`] of one network, compiled for `kernel`: the same bits at every level,
    /// its activations two, four or eight at a time (the baseline's SSE2 holds two f64).
    pub fn forward_one(net: &Mlp, x: &[f64], h: &mut [f64], q: &mut [f64]) => forward_one_body;
    /// [`Mlp::backprop_output`] of one network, compiled for `kernel`.
    pub fn backprop_one(net: &mut Mlp, x: &[f64], h: &[f64], k: usize, error: f64, lr: f64) => backprop_one_body;
    /// [`Mlp::forward`] of eight networks, compiled for `kernel`.
    pub fn forward_lanes(net: &Mlp<F64x8>, x: &[F64x8], h: &mut [F64x8], q: &mut [F64x8]) => forward_body;
    /// [`Mlp::backprop_chosen`] of eight networks, compiled for `kernel`.
    pub fn backprop_lanes(
        net: &mut Mlp<F64x8>, x: &[F64x8], h: &[F64x8], k: [usize; WIDTH], error: F64x8, lr: f64, learn: crate::lane::M8
    ) => backprop_body;
}

/// The paper's two shapes (7-18-7 static, 3-10-3 dynamic) with their sizes known to the
/// compiler, which unrolls the loops of one network: 1.3–1.7× faster in a side-by-side loop on
/// an AVX2 host. In lanes the unrolled forward ran slower, 0.6–0.9× (`forward_body` keeps the
/// loops), and the unrolled backprop step faster ([`Mlp::backprop_chosen`]).
const UNROLLED: [(usize, usize, usize); 2] = [(7, 18, 7), (3, 10, 3)];

/// `run(shape)`, with `shape` a constant where it is one of [`UNROLLED`]. Callers mark `run`
/// `#[inline(always)]`: a closure the compiler leaves out of line is compiled for the baseline,
/// not for the calling kernel.
#[inline(always)]
fn unrolled<R>(shape: (usize, usize, usize), run: impl FnOnce((usize, usize, usize)) -> R) -> R {
    match shape {
        s if s == UNROLLED[0] => run(UNROLLED[0]),
        s if s == UNROLLED[1] => run(UNROLLED[1]),
        s => run(s),
    }
}

#[inline(always)]
fn forward_one_body(net: &Mlp, x: &[f64], h: &mut [f64], q: &mut [f64]) {
    unrolled(
        (net.inputs, net.hidden, net.outputs),
        #[inline(always)]
        |s| net.forward_shaped::<1>(s, x, h, q),
    );
}

#[inline(always)]
fn backprop_one_body(net: &mut Mlp, x: &[f64], h: &[f64], k: usize, error: f64, lr: f64) {
    let shape = (net.inputs, net.hidden, net.outputs);
    unrolled(
        shape,
        #[inline(always)]
        |s| net.backprop_masked(s, x, h, k, error, lr, true),
    );
}

/// In lanes, three units' sums side by side: 1.08× the forward and backprop step of eight
/// 7-18-7 networks with one (`benches/sim.rs`' `nnq_7_18_7_x8`, side by side on an AVX2 host),
/// 1.02× fig7 in lanes; six units, no better. One network, whose paper shapes unroll, keeps one.
#[inline(always)]
fn forward_body(net: &Mlp<F64x8>, x: &[F64x8], h: &mut [F64x8], q: &mut [F64x8]) {
    net.forward_shaped::<3>((net.inputs, net.hidden, net.outputs), x, h, q);
}

/// out[u] = bias[u] + Σᵢ w[u·n + i]·xᵢ (n = x.len()), each sum in [`dot`]'s order: `G` units at
/// a time, their chains of additions side by side for the CPU to overlap, the last few (all of
/// them when `G` is 1) one by one.
#[inline(always)]
fn layer<L: Lane, const G: usize>(w: &[L], bias: &[L], x: &[L], out: &mut [L]) {
    let n = x.len();
    let grouped = if G > 1 && n > 0 { out.len() / G * G } else { 0 };
    for u0 in (0..grouped).step_by(G) {
        let rows: [&[L]; G] = std::array::from_fn(|g| &w[(u0 + g) * n..(u0 + g + 1) * n]);
        let mut acc: [L; G] = std::array::from_fn(|g| rows[g][0] * x[0]);
        for i in 1..n {
            for g in 0..G {
                acc[g] = acc[g] + rows[g][i] * x[i];
            }
        }
        for g in 0..G {
            out[u0 + g] = bias[u0 + g] + acc[g];
        }
    }
    for u in grouped..out.len() {
        out[u] = bias[u] + dot(&w[u * n..(u + 1) * n], x);
    }
}

#[inline(always)]
fn backprop_body(
    net: &mut Mlp<F64x8>,
    x: &[F64x8],
    h: &[F64x8],
    k: [usize; WIDTH],
    error: F64x8,
    lr: f64,
    learn: crate::lane::M8,
) {
    net.backprop_chosen(x, h, k, error, lr, learn);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn forward_hand_computed() {
        // 2-2-1 net: h = σ([0.5·1 − 0.25·2 + 0, 1·1 + 0·2 − 1]) = σ([0, 0]) = [0.5, 0.5];
        // q = 2·0.5 − 1·0.5 + 0.25 = 0.75.
        let net = Mlp {
            inputs: 2,
            hidden: 2,
            outputs: 1,
            activation: Activation::Sigmoid,
            w1: vec![0.5, -0.25, 1.0, 0.0],
            b1: vec![0.0, -1.0],
            w2: vec![2.0, -1.0],
            b2: vec![0.25],
        };
        let (mut h, mut q) = ([0.0; 2], [0.0; 1]);
        net.forward(&[1.0, 2.0], &mut h, &mut q);
        assert_eq!(h, [0.5, 0.5]);
        assert!((q[0] - 0.75).abs() < 1e-15);
    }

    /// Eight networks in lanes train exactly as each alone: forward passes and backprop steps
    /// with a different output and input per lane, on some steps every lane learning and on the
    /// others not all, at every kernel; half the networks alone through the one-network kernels
    /// at that level, half through the generic code.
    #[test]
    fn lanes_train_bit_for_bit_as_each_network_alone() {
        use crate::lane::{Kernel, M8};
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // The two shapes the one-network kernels unroll, and one they do not.
        let shapes = [UNROLLED[0], UNROLLED[1], (4, 5, 2)];
        for ((ni, nh, no), act) in shapes
            .into_iter()
            .flat_map(|s| [Activation::Sigmoid, Activation::Tanh, Activation::Relu].map(|a| (s, a)))
        {
            // Weights big enough to saturate the sigmoid and to zero some ReLUs.
            let mut alone: Vec<Mlp> = (0..WIDTH).map(|_| Mlp::new(ni, nh, no, act, 3.0, &mut rng)).collect();
            for kernel in Kernel::available() {
                let refs: Vec<&Mlp> = alone.iter().collect();
                let mut lanes = Mlp::<F64x8>::from_lanes(&refs);
                let (mut h, mut q) = (vec![F64x8::splat(0.0); nh], vec![F64x8::splat(0.0); no]);
                let (mut h1, mut q1) = (vec![0.0; nh], vec![0.0; no]);
                let mut alone_now = alone.clone();
                for step in 0..40 {
                    let xs: Vec<Vec<f64>> =
                        (0..WIDTH).map(|_| (0..ni).map(|_| rng.random_range(-2.0..2.0)).collect()).collect();
                    let x: Vec<F64x8> =
                        (0..ni).map(|i| F64x8::from_array(std::array::from_fn(|l| xs[l][i]))).collect();
                    let k: [usize; WIDTH] = std::array::from_fn(|_| rng.random_range(0..no));
                    // Every third step all lanes learn (the step whose mask is a constant).
                    let learn: [bool; WIDTH] = std::array::from_fn(|l| step % 3 == 0 || (l + step) % 5 != 0);
                    let error = F64x8::from_array(std::array::from_fn(|_| rng.random_range(-1.0..1.0)));
                    forward_lanes(kernel, &lanes, &x, &mut h, &mut q);
                    let mask = M8::from_array(learn);
                    backprop_lanes(kernel, &mut lanes, &x, &h, k, error, 0.3, mask);
                    for (l, net) in alone_now.iter_mut().enumerate() {
                        // The even lanes' networks alone step through the one-network kernels.
                        if l % 2 == 0 {
                            forward_one(kernel, net, &xs[l], &mut h1, &mut q1);
                        } else {
                            net.forward(&xs[l], &mut h1, &mut q1);
                        }
                        for (a, b) in q1.iter().zip(&q) {
                            assert_eq!(
                                a.to_bits(),
                                b.to_array()[l].to_bits(),
                                "{ni}-{nh}-{no} {act:?} {kernel:?} step {step}"
                            );
                        }
                        if learn[l] && l % 2 == 0 {
                            backprop_one(kernel, net, &xs[l], &h1, k[l], error.to_array()[l], 0.3);
                        } else if learn[l] {
                            net.backprop_output(&xs[l], &h1, k[l], error.to_array()[l], 0.3);
                        }
                    }
                }
                for (l, net) in alone_now.iter().enumerate() {
                    let bits = |m: &Mlp| -> Vec<u64> {
                        [&m.w1, &m.b1, &m.w2, &m.b2]
                            .iter()
                            .flat_map(|v| v.iter().map(|x| x.to_bits()))
                            .collect()
                    };
                    assert_eq!(bits(&lanes.lane(l)), bits(net), "{ni}-{nh}-{no} {act:?} {kernel:?} lane {l}");
                }
                assert!(M8::splat(true).all());
            }
            alone.rotate_left(1);
        }
    }

    #[test]
    fn from_lanes_fills_missing_lanes_and_lane_gives_each_back() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let nets: Vec<Mlp> = (0..3).map(|_| Mlp::new(3, 10, 3, Activation::Sigmoid, 1.0, &mut rng)).collect();
        let lanes = Mlp::<F64x8>::from_lanes(&nets.iter().collect::<Vec<_>>());
        for l in 0..WIDTH {
            assert_eq!(lanes.lane(l), nets[l.min(2)]);
        }
        // A NaN in lane 1's second layer: only that lane is not finite.
        let mut broken = lanes.clone();
        let mut w = broken.w2[4].to_array();
        w[1] = f64::NAN;
        broken.w2[4] = F64x8::from_array(w);
        for l in 0..WIDTH {
            assert_eq!(broken.lane_is_finite(l), l != 1, "lane {l}");
            assert_eq!(broken.lane_is_finite(l), broken.lane(l).is_finite());
        }
        // Copying lane 5 from other networks changes lane 5 alone.
        let others: Vec<Mlp> =
            (0..8).map(|_| Mlp::new(3, 10, 3, Activation::Sigmoid, 1.0, &mut rng)).collect();
        let others = Mlp::<F64x8>::from_lanes(&others.iter().collect::<Vec<_>>());
        let mut synced = lanes.clone();
        synced.copy_lane(5, &others);
        for l in 0..WIDTH {
            assert_eq!(synced.lane(l), if l == 5 { others.lane(5) } else { lanes.lane(l) }, "lane {l}");
        }
    }

    #[test]
    fn backprop_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for act in [Activation::Sigmoid, Activation::Tanh] {
            let net = Mlp::new(3, 4, 2, act, 0.8, &mut rng);
            let x = [0.3, -0.7, 0.9];
            let (mut h, mut q) = (vec![0.0; 4], vec![0.0; 2]);
            net.forward(&x, &mut h, &mut q);
            let k = 1;
            let target = 2.0;
            let loss = |n: &Mlp| {
                let (mut h, mut q) = (vec![0.0; 4], vec![0.0; 2]);
                n.forward(&x, &mut h, &mut q);
                0.5 * (target - q[k]).powi(2)
            };
            // A tiny step moves every weight by −lr·∂L/∂w; compare with central differences.
            let lr = 1e-6;
            let mut stepped = net.clone();
            stepped.backprop_output(&x, &h, k, target - q[k], lr);
            let eps = 1e-6;
            for idx in 0..net.w1.len() {
                let (mut p, mut m) = (net.clone(), net.clone());
                p.w1[idx] += eps;
                m.w1[idx] -= eps;
                let grad = (loss(&p) - loss(&m)) / (2.0 * eps);
                let moved = (stepped.w1[idx] - net.w1[idx]) / lr;
                assert!((moved + grad).abs() < 1e-5, "w1[{idx}] {moved} vs {grad}");
            }
            for idx in 0..net.w2.len() {
                let (mut p, mut m) = (net.clone(), net.clone());
                p.w2[idx] += eps;
                m.w2[idx] -= eps;
                let grad = (loss(&p) - loss(&m)) / (2.0 * eps);
                let moved = (stepped.w2[idx] - net.w2[idx]) / lr;
                assert!((moved + grad).abs() < 1e-5, "w2[{idx}] {moved} vs {grad}");
            }
        }
    }
}
