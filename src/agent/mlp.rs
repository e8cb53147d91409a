//! The small multilayer perceptron that approximates Q: inputs → one hidden layer → one linear
//! output per action, with per-sample forward and back-propagation.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::num::dot;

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
    /// The activation of a hidden unit's net input `z` (through the portable `num` functions).
    #[inline]
    pub fn apply(self, z: f64) -> f64 {
        match self {
            Activation::Sigmoid => crate::num::sigmoid(z),
            Activation::Tanh => crate::num::tanh(z),
            Activation::Relu => z.max(0.0),
        }
    }
    /// Derivative expressed through the activation's output `y`.
    #[inline]
    pub fn derivative_from_output(self, y: f64) -> f64 {
        match self {
            Activation::Sigmoid => y * (1.0 - y),
            Activation::Tanh => 1.0 - y * y,
            Activation::Relu => {
                if y > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// A one-hidden-layer MLP. Weights are row-major: `w1[j * inputs + i]` from input `i` to hidden
/// unit `j`, `w2[k * hidden + j]` from hidden unit `j` to output `k`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// Input width (the observation's length).
    pub inputs: usize,
    /// Hidden units.
    pub hidden: usize,
    /// Outputs: one Q-value per action (or behaviour).
    pub outputs: usize,
    /// The hidden layer's activation; the outputs are linear.
    pub activation: Activation,
    /// Input → hidden weights, `hidden × inputs`, row-major.
    pub w1: Vec<f64>,
    /// Hidden biases.
    pub b1: Vec<f64>,
    /// Hidden → output weights, `outputs × hidden`, row-major.
    pub w2: Vec<f64>,
    /// Output biases.
    pub b2: Vec<f64>,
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

    /// Forward pass for one input: writes hidden activations to `h` and outputs to `q`.
    pub fn forward(&self, x: &[f64], h: &mut [f64], q: &mut [f64]) {
        debug_assert_eq!(x.len(), self.inputs);
        // The batch kernels (`agent::batch`) compute these sums in this order, bit for bit.
        for (j, hj) in h.iter_mut().enumerate() {
            let row = &self.w1[j * self.inputs..(j + 1) * self.inputs];
            *hj = self.activation.apply(self.b1[j] + dot(row, x));
        }
        for (k, qk) in q.iter_mut().enumerate() {
            let row = &self.w2[k * self.hidden..(k + 1) * self.hidden];
            *qk = self.b2[k] + dot(row, h);
        }
    }

    /// One gradient-descent step on ½·(target − q_k)² for the single output `k`, given the input
    /// `x` and the hidden activations `h` of its forward pass. `error` = target − q_k.
    pub fn backprop_output(&mut self, x: &[f64], h: &[f64], k: usize, error: f64, lr: f64) {
        let step = lr * error;
        for (j, &hj) in h.iter().enumerate() {
            let w2 = &mut self.w2[k * self.hidden + j];
            // Hidden delta uses the output weight before its own update.
            let delta = step * *w2 * self.activation.derivative_from_output(hj);
            *w2 += step * hj;
            let row = &mut self.w1[j * self.inputs..(j + 1) * self.inputs];
            for (w, &xi) in row.iter_mut().zip(x) {
                *w += delta * xi;
            }
            self.b1[j] += delta;
        }
        self.b2[k] += step;
    }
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
