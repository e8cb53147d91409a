//! The paper's learner: Q-learning with an MLP as the Q-function, trained online by
//! back-propagating the TD error of each transition toward the target of eq. 5. Experience
//! replay, a target network and double Q are optional parts of the same learner (off in the
//! paper), each present or absent as a whole.

use std::num::{NonZeroU32, NonZeroUsize};

use rand::Rng;

use super::batch::BatchMlp;
use super::mlp::{backprop_one, forward_one, Activation, Mlp};
use crate::lane::Kernel;

/// The learner's knobs (all named in the experiment file's `[learner]`).
#[derive(Clone, Debug, PartialEq)]
pub struct NnQConfig {
    /// Hidden units (18 in the paper).
    pub hidden: usize,
    /// The hidden layer's activation (the sigmoid in the paper).
    pub activation: Activation,
    /// Step size α of the gradient step on the squared TD error (eq. 4).
    pub learning_rate: f64,
    /// Discount γ of eq. 3–5, in (0, 1).
    pub gamma: f64,
    /// Initial weights and biases are uniform in [−init_range, init_range].
    pub init_range: f64,
    /// Experience replay (not in the paper): each step stores its transition and learns from a
    /// minibatch drawn uniformly from the buffer. `None` = the paper's online update.
    pub replay: Option<Replay>,
    /// A target network (not in the paper) supplies the bootstrap of eq. 5. `None` = bootstrap
    /// from the online network, as in the paper.
    pub target: Option<TargetNet>,
}

/// Experience replay's knobs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Replay {
    /// Transitions kept (the oldest are overwritten).
    pub capacity: NonZeroUsize,
    /// Transitions learned from per step, each as its own gradient step.
    pub batch: NonZeroUsize,
}

/// The target network's knobs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TargetNet {
    /// The target network is copied from the online network every `sync` updates.
    pub sync: NonZeroU32,
    /// Double Q: the online network picks the next action, the target network values it.
    pub double: bool,
}

/// eq. 5, the TD target of one transition: Q_target(s_t, a_t) = r_{t+1} + γ · max_{a'}
/// Q(s_{t+1}, a'), where `max_next_q` gives max_{a'} Q(s_{t+1}, a') (however the learner
/// bootstraps). A terminal s_{t+1} (goal or collision) does not bootstrap: the target is
/// r_{t+1} alone, and `max_next_q` is not called. A truncated episode is not terminal.
///
/// The one place eq. 5 is written: NN-Q's online and minibatch updates and the tabular update
/// all call it.
///
/// ```
/// use qavoid::agent::nnq::td_target;
/// // r = −1, γ = 0.5, max Q(s', ·) = 3: −1 + 0.5·3 = 0.5.
/// assert_eq!(td_target(-1.0, 0.5, false, || 3.0), 0.5);
/// // Terminal: r alone, no bootstrap.
/// assert_eq!(td_target(-1.0, 0.5, true, || unreachable!()), -1.0);
/// ```
#[inline]
pub fn td_target(reward: f64, gamma: f64, terminated: bool, max_next_q: impl FnOnce() -> f64) -> f64 {
    if terminated {
        reward
    } else {
        reward + gamma * max_next_q()
    }
}

/// A ring buffer of transitions with states stored flat, allocated once.
#[derive(Clone, Debug)]
struct ReplayBuffer {
    dim: usize,
    capacity: usize,
    len: usize,
    next: usize,
    states: Vec<f64>,
    next_states: Vec<f64>,
    actions: Vec<usize>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
}

impl ReplayBuffer {
    fn new(dim: usize, capacity: usize) -> Self {
        ReplayBuffer {
            dim,
            capacity,
            len: 0,
            next: 0,
            states: vec![0.0; dim * capacity],
            next_states: vec![0.0; dim * capacity],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            terminated: vec![false; capacity],
        }
    }

    fn push(&mut self, t: &Transition) {
        let (i, d) = (self.next, self.dim);
        self.states[i * d..(i + 1) * d].copy_from_slice(t.state);
        self.next_states[i * d..(i + 1) * d].copy_from_slice(t.next_state);
        self.actions[i] = t.action;
        self.rewards[i] = t.reward;
        self.terminated[i] = t.terminated;
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    fn get(&self, i: usize) -> Transition<'_> {
        let d = self.dim;
        Transition {
            state: &self.states[i * d..(i + 1) * d],
            action: self.actions[i],
            reward: self.rewards[i],
            next_state: &self.next_states[i * d..(i + 1) * d],
            terminated: self.terminated[i],
        }
    }
}

/// One transition (s_t, a_t, r_{t+1}, s_{t+1}) and whether s_{t+1} is terminal.
#[derive(Clone, Copy, Debug)]
pub struct Transition<'a> {
    /// s_t, the observation the action was chosen on.
    pub state: &'a [f64],
    /// a_t, an index into the learner's outputs.
    pub action: usize,
    /// r_{t+1}, the reward of eq. 6–8.
    pub reward: f64,
    /// s_{t+1}, the observation after the step.
    pub next_state: &'a [f64],
    /// Goal or collision: the target does not bootstrap. A truncated episode is not terminal.
    pub terminated: bool,
}

/// NN-Q: the MLP and scratch buffers, so that acting and learning allocate nothing; with the
/// variants on, a replay buffer and a target network.
///
/// The fields are private: the scratch buffers are sized to the network, the cache is valid
/// only while the weights are unchanged, and the optional parts are built together from one
/// [`NnQConfig`]. Read the network through [`NnQ::net`].
#[derive(Clone, Debug)]
pub struct NnQ {
    /// The online network: Q(s, ·).
    net: Mlp,
    /// α of eq. 4.
    learning_rate: f64,
    /// γ of eq. 5.
    gamma: f64,
    h: Vec<f64>,
    q: Vec<f64>,
    /// The state `h` and `q` were last computed for by `q_values`, while the weights have not
    /// changed since: learning on that state (the transition just acted on) reuses them.
    cached: Vec<f64>,
    cache_valid: bool,
    /// Scratch for forward passes of next states, which must not disturb `h` and `q`.
    h2: Vec<f64>,
    q2: Vec<f64>,
    /// Where eq. 5's bootstrap comes from: the online network, or a target network.
    bootstrap: Bootstrap,
    /// Experience replay: its buffer and minibatch, all present or all absent.
    replay: Option<Experience>,
    updates: u64,
}

/// Where the bootstrap max_{a'} Q(s_{t+1}, a') of eq. 5 comes from. A target network exists
/// exactly when the learner has one, and double Q only with it.
#[derive(Clone, Debug)]
enum Bootstrap {
    /// The online network itself, as in the paper.
    Online,
    /// A target network values (and picks) a'.
    Target(Target),
    /// Double Q: the online network picks a', the target network values it.
    Double(Target),
}

/// Where eq. 5's bootstrap comes from ([`NnQ::bootstrap_kind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BootstrapKind {
    /// The online network picks and values a', as in the paper.
    Online,
    /// A target network picks and values a'.
    Target,
    /// Double Q: the online network picks a', the target network values it.
    Double,
}

/// A target network: a copy of the online network, refreshed every `sync` updates.
#[derive(Clone, Debug)]
struct Target {
    net: Mlp,
    sync: NonZeroU32,
}

impl Bootstrap {
    fn new(cfg: Option<TargetNet>, net: &Mlp) -> Self {
        match cfg {
            None => Bootstrap::Online,
            Some(t) => {
                let target = Target { net: net.clone(), sync: t.sync };
                if t.double {
                    Bootstrap::Double(target)
                } else {
                    Bootstrap::Target(target)
                }
            }
        }
    }

    /// The target network, if any.
    fn target(&self) -> Option<&Target> {
        match self {
            Bootstrap::Online => None,
            Bootstrap::Target(t) | Bootstrap::Double(t) => Some(t),
        }
    }

    fn target_mut(&mut self) -> Option<&mut Target> {
        match self {
            Bootstrap::Online => None,
            Bootstrap::Target(t) | Bootstrap::Double(t) => Some(t),
        }
    }
}

/// Experience replay: the buffer, and the minibatch's batched networks and buffers.
#[derive(Clone, Debug)]
struct Experience {
    buffer: ReplayBuffer,
    minibatch: Minibatch,
}

impl Experience {
    /// Stores `t`, then draws the minibatch's indices from `rng`, uniformly over the buffer
    /// (`t` included): what one replayed update draws.
    fn remember(&mut self, t: &Transition, rng: &mut impl Rng) {
        self.buffer.push(t);
        for i in &mut self.minibatch.index {
            *i = rng.random_range(0..self.buffer.len);
        }
    }
}

/// The minibatch path: the online and target networks as batched networks, reloaded with the
/// current weights at each update (`target` only with a target network), and the minibatch's
/// buffers.
#[derive(Clone, Debug)]
struct Minibatch {
    net: BatchMlp<f64>,
    target: BatchMlp<f64>,
    index: Vec<usize>,
    next_states: Vec<f64>,
    best: Vec<usize>,
    max_q: Vec<f64>,
    q: Vec<f64>,
    targets: Vec<f64>,
}

impl NnQ {
    /// A network with `inputs` inputs and `actions` outputs, weights drawn from `rng` (Step 1 of
    /// the paper's algorithm).
    pub fn new(inputs: usize, actions: usize, cfg: &NnQConfig, rng: &mut impl Rng) -> Self {
        NnQ::with_net(Mlp::new(inputs, cfg.hidden, actions, cfg.activation, cfg.init_range, rng), cfg)
    }

    /// A learner with the network `net` (of `cfg`'s hidden width and activation), its buffers
    /// sized to it: a trained network run again.
    pub fn with_net(net: Mlp, cfg: &NnQConfig) -> Self {
        let (inputs, actions) = (net.inputs, net.outputs);
        assert_eq!((net.hidden, net.activation), (cfg.hidden, cfg.activation), "a network of another shape");
        NnQ {
            learning_rate: cfg.learning_rate,
            gamma: cfg.gamma,
            h: vec![0.0; cfg.hidden],
            q: vec![0.0; actions],
            cached: vec![0.0; inputs],
            cache_valid: false,
            h2: vec![0.0; cfg.hidden],
            q2: vec![0.0; actions],
            bootstrap: Bootstrap::new(cfg.target, &net),
            replay: cfg.replay.map(|r| {
                let batch = r.batch.get();
                Experience {
                    buffer: ReplayBuffer::new(inputs, r.capacity.get()),
                    minibatch: Minibatch {
                        net: BatchMlp::from_mlp(&net),
                        target: BatchMlp::from_mlp(&net),
                        index: vec![0; batch],
                        next_states: vec![0.0; batch * inputs],
                        best: vec![0; batch],
                        max_q: vec![0.0; batch],
                        q: vec![0.0; batch * actions],
                        targets: vec![0.0; batch],
                    },
                }
            }),
            updates: 0,
            net,
        }
    }

    /// The online network, Q(s, ·).
    pub fn net(&self) -> &Mlp {
        &self.net
    }

    /// α of eq. 4 and γ of eq. 5.
    pub fn rates(&self) -> (f64, f64) {
        (self.learning_rate, self.gamma)
    }

    /// Puts in the weights `net` (of this network's shape) trained elsewhere: the lockstep
    /// driver hands each seed's lane back.
    pub fn set_net(&mut self, net: Mlp) {
        let shape = |m: &Mlp| (m.inputs, m.hidden, m.outputs, m.activation);
        assert_eq!(shape(&net), shape(&self.net), "set_net changes the network's shape");
        self.net = net;
        self.cache_valid = false;
    }

    /// How eq. 5 bootstraps: from the online network, a target network, or double Q.
    pub fn bootstrap_kind(&self) -> BootstrapKind {
        match self.bootstrap {
            Bootstrap::Online => BootstrapKind::Online,
            Bootstrap::Target(_) => BootstrapKind::Target,
            Bootstrap::Double(_) => BootstrapKind::Double,
        }
    }

    /// The target network, if the learner has one.
    pub fn target_net(&self) -> Option<&Mlp> {
        self.bootstrap.target().map(|t| &t.net)
    }

    /// Puts in the target network's weights `net` trained elsewhere (the lockstep driver hands
    /// each seed's lane back). Panics if the learner has no target network, or the shape differs.
    pub fn set_target_net(&mut self, net: Mlp) {
        let target =
            self.bootstrap.target_mut().expect("set_target_net on a learner without a target network");
        let shape = |m: &Mlp| (m.inputs, m.hidden, m.outputs, m.activation);
        assert_eq!(shape(&net), shape(&target.net), "set_target_net changes the network's shape");
        target.net = net;
    }

    /// With experience replay: stores `t` and draws the minibatch's indices into the buffer from
    /// `rng`, the draws of one replayed update, and returns them; `None` (drawing nothing)
    /// without replay. The lockstep driver takes the minibatch's steps itself.
    pub(crate) fn remember(&mut self, t: &Transition, rng: &mut impl Rng) -> Option<&[usize]> {
        self.replay.as_mut().map(|replay| {
            replay.remember(t, rng);
            &replay.minibatch.index[..]
        })
    }

    /// The stored transition `i` of the replay buffer. Panics without replay.
    pub(crate) fn replayed(&self, i: usize) -> Transition<'_> {
        self.replay.as_ref().expect("replayed on a learner without replay").buffer.get(i)
    }

    /// Counts one update, and says whether the target network (if any) is due to be copied
    /// from the online network now: every `sync` updates.
    pub(crate) fn count_update(&mut self) -> bool {
        self.updates += 1;
        self.bootstrap.target().is_some_and(|t| self.updates.is_multiple_of(u64::from(t.sync.get())))
    }

    /// Whether the target network, if any, is finite.
    pub fn target_is_finite(&self) -> bool {
        self.bootstrap.target().is_none_or(|t| t.net.is_finite())
    }

    /// Q(s, ·) for every action.
    pub fn q_values(&mut self, state: &[f64]) -> &[f64] {
        forward_one(Kernel::current(), &self.net, state, &mut self.h, &mut self.q);
        self.cached.copy_from_slice(state);
        self.cache_valid = true;
        &self.q
    }

    /// max_a of `net`'s outputs at `state`, and their argmax, through the scratch buffers.
    fn best_of(net: &Mlp, state: &[f64], h: &mut [f64], q: &mut [f64]) -> (usize, f64) {
        forward_one(Kernel::current(), net, state, h, q);
        let a = crate::agent::explore::greedy(q);
        (a, q[a])
    }

    /// The bootstrap max_{a'} Q(s_{t+1}, a') of eq. 5 at `next_state`. The paper bootstraps
    /// from the network itself; with a target network the bootstrap comes from it, and with
    /// double Q the online network picks the action that the target network values.
    fn max_next_q(&mut self, next_state: &[f64]) -> f64 {
        let (h, q) = (&mut self.h2, &mut self.q2);
        match &self.bootstrap {
            Bootstrap::Online => Self::best_of(&self.net, next_state, h, q).1,
            Bootstrap::Target(target) => Self::best_of(&target.net, next_state, h, q).1,
            Bootstrap::Double(target) => {
                let (best, _) = Self::best_of(&self.net, next_state, h, q);
                forward_one(Kernel::current(), &target.net, next_state, h, q);
                q[best]
            }
        }
    }

    /// eq. 5's target for one transition ([`td_target`]), bootstrapped by `max_next_q`.
    fn td_target(&mut self, t: &Transition) -> f64 {
        td_target(t.reward, self.gamma, t.terminated, || self.max_next_q(t.next_state))
    }

    /// One online step, the paper's: eq. 5's target, then eq. 4's step toward it; returns the
    /// TD error before the step.
    fn learn(&mut self, t: &Transition) -> f64 {
        let target = self.td_target(t);
        self.step_toward(t, target)
    }

    /// One gradient step of Q(s_t, a_t) toward `target`; returns the error before it.
    fn step_toward(&mut self, t: &Transition, target: f64) -> f64 {
        // Q(s_t, ·) and the hidden layer: from the forward pass the action was chosen on when
        // that is still valid (same state, weights unchanged), else computed now.
        if !(self.cache_valid && self.cached[..] == t.state[..]) {
            forward_one(Kernel::current(), &self.net, t.state, &mut self.h, &mut self.q);
        }
        self.cache_valid = false;
        // eq. 4 as a gradient step: Q(s_t, a_t) ← Q(s_t, a_t) + α·(target − Q(s_t, a_t)),
        // back-propagated through the network.
        let error = target - self.q[t.action];
        backprop_one(Kernel::current(), &mut self.net, t.state, &self.h, t.action, error, self.learning_rate);
        error
    }

    /// eq. 5's target for every transition of the minibatch, from one batched forward pass of
    /// the next states through the bootstrap network(s), before any of the minibatch's steps.
    fn minibatch_targets(&self, replay: &mut Experience) {
        let Experience { buffer, minibatch: mb } = replay;
        let (n, d) = (mb.index.len(), buffer.dim);
        for (k, &i) in mb.index.iter().enumerate() {
            mb.next_states[k * d..(k + 1) * d].copy_from_slice(buffer.get(i).next_state);
        }
        let next = &mb.next_states[..];
        // max_{a'} Q(s_{t+1}, a') of each sample into `max_q`, as `max_next_q` computes it.
        match &self.bootstrap {
            Bootstrap::Online => {
                mb.net.load(&self.net);
                mb.net.greedy_and_max(next, n, &mut mb.best, &mut mb.max_q);
            }
            Bootstrap::Target(target) => {
                mb.target.load(&target.net);
                mb.target.greedy_and_max(next, n, &mut mb.best, &mut mb.max_q);
            }
            Bootstrap::Double(target) => {
                // Double Q: the online network picks, the target network values.
                mb.net.load(&self.net);
                mb.net.greedy_and_max(next, n, &mut mb.best, &mut mb.max_q);
                mb.target.load(&target.net);
                mb.target.q_values(next, n, &mut mb.q);
                let na = self.q.len();
                for (k, m) in mb.max_q.iter_mut().enumerate() {
                    *m = mb.q[k * na + mb.best[k]];
                }
            }
        }
        for (k, &i) in mb.index.iter().enumerate() {
            let t = buffer.get(i);
            mb.targets[k] = td_target(t.reward, self.gamma, t.terminated, || mb.max_q[k]);
        }
    }

    /// The replayed update: store `t`, draw a minibatch from `rng`, compute all its eq. 5
    /// targets with one batched forward pass, then take one eq. 4 step on each. Returns the TD
    /// error of `t` itself before the update.
    fn replay_update(&mut self, replay: &mut Experience, t: &Transition, rng: &mut impl Rng) -> f64 {
        let error = self.td_target(t) - self.q_values(t.state)[t.action];
        replay.remember(t, rng);
        self.minibatch_targets(replay);
        for k in 0..replay.minibatch.index.len() {
            self.step_toward(&replay.buffer.get(replay.minibatch.index[k]), replay.minibatch.targets[k]);
        }
        error
    }

    /// Step 4 of the paper's algorithm for one transition; returns the TD error of that
    /// transition before the update. Online (the paper): eq. 5's target, then one eq. 4 step on
    /// it. With replay: `replay_update`. The target network, if any, is synchronised every
    /// `sync` updates. Draws from `rng` only with replay on.
    pub fn update(&mut self, t: &Transition, rng: &mut impl Rng) -> f64 {
        let error = match self.replay.take() {
            None => self.learn(t),
            Some(mut replay) => {
                let error = self.replay_update(&mut replay, t, rng);
                self.replay = Some(replay);
                error
            }
        };
        if self.count_update() {
            self.bootstrap
                .target_mut()
                .expect("a sync is due only with a target network")
                .net
                .clone_from(&self.net);
        }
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
            replay: None,
            target: None,
        }
    }

    fn nz(n: usize) -> NonZeroUsize {
        NonZeroUsize::new(n).unwrap()
    }

    /// The batched minibatch targets are eq. 5 computed per sample with the same weights, for
    /// the plain bootstrap, a target network, and double Q.
    #[test]
    fn minibatch_targets_are_eq5_per_sample() {
        for (target_sync, double) in [(None, false), (Some(1000), false), (Some(1000), true)] {
            let target = target_sync.map(|s| TargetNet { sync: NonZeroU32::new(s).unwrap(), double });
            let cfg = NnQConfig { replay: Some(Replay { capacity: nz(16), batch: nz(4) }), target, ..cfg() };
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let mut agent = NnQ::new(7, 7, &cfg, &mut rng);
            let states: Vec<Vec<f64>> =
                (0..11).map(|k| (0..7).map(|i| ((k * 7 + i) as f64 * 0.37).sin()).collect()).collect();
            for k in 0..10 {
                let t = Transition {
                    state: &states[k],
                    action: k % 7,
                    reward: 0.3 - 0.1 * k as f64,
                    next_state: &states[k + 1],
                    terminated: k == 4,
                };
                agent.update(&t, &mut rng);
            }
            // Make the target network differ from the online one.
            if let Some(t) = agent.bootstrap.target_mut() {
                t.net = NnQ::new(7, 7, &cfg, &mut rng).net;
            }
            let mut replay = agent.replay.take().unwrap();
            replay.minibatch.index.copy_from_slice(&[0, 3, 4, 9]);
            agent.minibatch_targets(&mut replay);
            let (buffer, mb) = (&replay.buffer, &replay.minibatch);
            for (k, &i) in mb.index.iter().enumerate() {
                let want = agent.td_target(&buffer.get(i));
                assert!(
                    (mb.targets[k] - want).abs() < 1e-12,
                    "{target_sync:?} {double}: {} vs {want}",
                    mb.targets[k]
                );
            }
            assert_eq!(mb.targets[2], buffer.get(4).reward, "terminal: no bootstrap");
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
            let err = agent.update(&t, &mut rng);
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
            agent.update(&t, &mut rng);
        }
        assert!((agent.q_values(&s)[0] - 0.8).abs() < 1e-3);
    }
}

#[cfg(test)]
mod allocation_tests {
    use super::*;

    /// ARCHITECTURE's "no allocation per step", for the learner: once its buffers are sized (a
    /// replay buffer full), neither eq. 4–5's update nor the Q-values of a state allocate
    /// (counted on this thread), online, with a target network and double Q, and with replay.
    #[test]
    fn updates_allocate_nothing() {
        use crate::allocations::so_far;
        use rand::SeedableRng;
        let nz = |n| NonZeroUsize::new(n).expect("positive");
        let replay = Some(Replay { capacity: nz(32), batch: nz(4) });
        let target = Some(TargetNet { sync: NonZeroU32::new(7).expect("positive"), double: true });
        let states: Vec<Vec<f64>> =
            (0..50).map(|k| (0..7).map(|i| ((k * 7 + i) as f64 * 0.37).sin()).collect()).collect();
        for (replay, target) in [(None, None), (None, target), (replay, None), (replay, target)] {
            let cfg = NnQConfig {
                hidden: 18,
                activation: Activation::Sigmoid,
                learning_rate: 0.1,
                gamma: 0.9,
                init_range: 0.5,
                replay,
                target,
            };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
            let mut agent = NnQ::new(7, 7, &cfg, &mut rng);
            let mut counted = 0;
            for k in 0..300 {
                let t = Transition {
                    state: &states[k % 49],
                    action: k % 7,
                    reward: 0.3 - 0.01 * (k % 50) as f64,
                    next_state: &states[k % 49 + 1],
                    terminated: k % 13 == 0,
                };
                let before = so_far();
                agent.update(&t, &mut rng);
                std::hint::black_box(agent.q_values(&states[k % 50]));
                // The first updates fill the replay buffer.
                if k >= 40 {
                    counted += so_far() - before;
                }
            }
            assert_eq!(counted, 0, "allocations in 260 updates, replay {replay:?}, target {target:?}");
        }
    }
}

#[cfg(test)]
mod variant_tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn nz(n: usize) -> NonZeroUsize {
        NonZeroUsize::new(n).unwrap()
    }

    fn cfg(replay: Option<Replay>, target_sync: Option<u32>, double: bool) -> NnQConfig {
        NnQConfig {
            hidden: 10,
            activation: Activation::Sigmoid,
            learning_rate: 0.1,
            gamma: 0.9,
            init_range: 0.5,
            replay,
            target: target_sync.map(|s| TargetNet { sync: NonZeroU32::new(s).unwrap(), double }),
        }
    }

    #[test]
    fn the_target_network_holds_the_bootstrap_until_it_syncs() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut agent = NnQ::new(3, 3, &cfg(None, Some(3), false), &mut rng);
        let frozen = agent.net.clone();
        let s = [0.1, 0.2, 0.3];
        let s2 = [0.3, 0.2, 0.1];
        let t = Transition { state: &s, action: 1, reward: 0.3, next_state: &s2, terminated: false };
        // The bootstrap is the frozen copy's max over s2, whatever the online net has learned.
        let (mut h, mut q) = (vec![0.0; 10], vec![0.0; 3]);
        frozen.forward(&s2, &mut h, &mut q);
        let expected = 0.3 + 0.9 * q.iter().copied().fold(f64::MIN, f64::max);
        agent.update(&t, &mut rng);
        agent.update(&t, &mut rng);
        assert_eq!(agent.td_target(&t), expected);
        assert_eq!(agent.bootstrap.target().map(|t| &t.net), Some(&frozen));
        // The third update syncs the copy.
        agent.update(&t, &mut rng);
        assert_eq!(agent.bootstrap.target().map(|t| &t.net), Some(&agent.net));
    }

    #[test]
    fn double_q_values_the_online_argmax_with_the_target_network() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut agent = NnQ::new(3, 3, &cfg(None, Some(1000), true), &mut rng);
        // Make the two networks differ.
        let s = [0.1, 0.2, 0.3];
        let s2 = [0.3, 0.2, 0.1];
        for _ in 0..50 {
            agent.learn(&Transition { state: &s2, action: 2, reward: 5.0, next_state: &s, terminated: true });
        }
        let online = agent.q_values(&s2).to_vec();
        let best = crate::agent::explore::greedy(&online);
        let (mut h, mut q) = (vec![0.0; 10], vec![0.0; 3]);
        agent.bootstrap.target().unwrap().net.forward(&s2, &mut h, &mut q);
        let t = Transition { state: &s2, action: 0, reward: 0.0, next_state: &s2, terminated: false };
        assert_eq!(agent.td_target(&t), 0.9 * q[best]);
        assert_ne!(q[best], online[best]);
    }

    #[test]
    fn replay_learns_from_stored_transitions_and_draws_only_when_on() {
        let s = [0.5, -0.5, 0.1];
        let t = Transition { state: &s, action: 0, reward: 0.8, next_state: &s, terminated: true };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut agent =
            NnQ::new(3, 3, &cfg(Some(Replay { capacity: nz(4), batch: nz(8) }), None, false), &mut rng);
        for _ in 0..100 {
            agent.update(&t, &mut rng);
        }
        // 8 steps per update on the one stored transition: it converges much faster than online.
        assert!((agent.q_values(&s)[0] - 0.8).abs() < 1e-3);
        // Online draws nothing from the generator.
        let mut a = ChaCha8Rng::seed_from_u64(9);
        let b = a.clone();
        let mut online = NnQ::new(3, 3, &cfg(None, None, false), &mut ChaCha8Rng::seed_from_u64(1));
        online.update(&t, &mut a);
        assert_eq!(a, b);
    }
}
