//! The paper's learner: Q-learning with an MLP as the Q-function, trained online by
//! back-propagating the TD error of each transition toward the target of eq. 5.

use rand::Rng;

use super::mlp::{Activation, Mlp};

/// The learner's knobs (all named in the experiment file).
#[derive(Clone, Debug, PartialEq)]
pub struct NnQConfig {
    pub hidden: usize,
    pub activation: Activation,
    /// Step size of the gradient step on the squared TD error (the α of eq. 4).
    pub learning_rate: f64,
    /// Discount γ of eq. 3–5.
    pub gamma: f64,
    /// Initial weights are uniform in [−init_range, init_range].
    pub init_range: f64,
}

/// One transition (s_t, a_t, r_{t+1}, s_{t+1}) and whether s_{t+1} is terminal.
#[derive(Clone, Copy, Debug)]
pub struct Transition<'a> {
    pub state: &'a [f64],
    pub action: usize,
    pub reward: f64,
    pub next_state: &'a [f64],
    /// Goal or collision: the target does not bootstrap. A truncated episode is not terminal.
    pub terminated: bool,
}

/// NN-Q: the MLP and scratch buffers, so that acting and learning allocate nothing.
#[derive(Clone, Debug)]
pub struct NnQ {
    pub net: Mlp,
    cfg: NnQConfig,
    h: Vec<f64>,
    q: Vec<f64>,
}

impl NnQ {
    /// A network with `inputs` inputs and `actions` outputs, weights drawn from `rng` (Step 1 of
    /// the paper's algorithm).
    pub fn new(inputs: usize, actions: usize, cfg: &NnQConfig, rng: &mut impl Rng) -> Self {
        let net = Mlp::new(inputs, cfg.hidden, actions, cfg.activation, cfg.init_range, rng);
        NnQ { h: vec![0.0; cfg.hidden], q: vec![0.0; actions], net, cfg: cfg.clone() }
    }

    /// Q(s, ·) for every action.
    pub fn q_values(&mut self, state: &[f64]) -> &[f64] {
        self.net.forward(state, &mut self.h, &mut self.q);
        &self.q
    }

    /// Step 4 of the paper's algorithm for one transition; returns the TD error before the step.
    pub fn update(&mut self, t: &Transition) -> f64 {
        // eq. 5: Q_target(s_t, a_t) = r_{t+1} + γ · max_{a'} Q(s_{t+1}, a'); no bootstrap from a
        // terminal state (goal or collision).
        let target = if t.terminated {
            t.reward
        } else {
            let next_max = self.q_values(t.next_state).iter().copied().fold(f64::NEG_INFINITY, f64::max);
            t.reward + self.cfg.gamma * next_max
        };
        // Forward s_t again (the weights have not changed since the action was chosen).
        self.net.forward(t.state, &mut self.h, &mut self.q);
        // eq. 4 as a gradient step: Q(s_t, a_t) ← Q(s_t, a_t) + α·(target − Q(s_t, a_t)),
        // back-propagated through the network.
        let error = target - self.q[t.action];
        self.net.backprop_output(t.state, &self.h, t.action, error, self.cfg.learning_rate);
        error
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn cfg() -> NnQConfig {
        NnQConfig {
            hidden: 18,
            activation: Activation::Sigmoid,
            learning_rate: 0.1,
            gamma: 0.9,
            init_range: 0.5,
        }
    }

    #[test]
    fn td_update_moves_q_toward_its_target() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut agent = NnQ::new(7, 7, &cfg(), &mut rng);
        let s = [0.2, 0.4, 1.0, 1.0, 0.6, 0.3, -0.25];
        let s2 = [0.1, 0.4, 1.0, 1.0, 0.6, 0.3, -0.2];
        for terminated in [false, true] {
            let before = agent.q_values(&s)[2];
            let target = if terminated {
                -1.2
            } else {
                -1.2 + 0.9 * agent.q_values(&s2).iter().copied().fold(f64::MIN, f64::max)
            };
            let t = Transition { state: &s, action: 2, reward: -1.2, next_state: &s2, terminated };
            let err = agent.update(&t);
            assert!((err - (target - before)).abs() < 1e-12);
            let after = agent.q_values(&s)[2];
            assert!((after - target).abs() < (before - target).abs(), "{before} -> {after}, target {target}");
        }
    }

    #[test]
    fn repeated_updates_converge_on_a_terminal_target() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut agent = NnQ::new(3, 3, &NnQConfig { hidden: 10, ..cfg() }, &mut rng);
        let s = [0.5, -0.5, 0.1];
        let t = Transition { state: &s, action: 0, reward: 0.8, next_state: &s, terminated: true };
        for _ in 0..500 {
            agent.update(&t);
        }
        assert!((agent.q_values(&s)[0] - 0.8).abs() < 1e-3);
    }
}
