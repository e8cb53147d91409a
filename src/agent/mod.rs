//! Agents: the Q-function approximators, action selection and learners.
//!
//! A run trains a [`Learner`], built by [`Learner::new`] from the plan's [`LearnerConfig`]: the
//! paper's NN-Q ([`nnq`], an MLP from [`mlp`]) or the tabular baseline ([`tabular`]). Actions
//! are chosen by [`explore`] (Boltzmann, eq. 1; greedy, eq. 2), and every learner's TD target
//! is eq. 5 as [`nnq::td_target`] writes it. [`behaviour`], [`planners`] and [`controller`] are
//! the hand-made controllers that learn nothing; [`batch`] is batched Q inference.
#![warn(missing_docs)]

pub mod batch;
pub mod behaviour;
pub mod controller;
pub mod explore;
pub mod mlp;
pub mod nnq;
pub mod planners;
pub mod tabular;

use rand::Rng;

use nnq::{NnQ, NnQConfig, Transition};
use tabular::{TabularConfig, TabularQ};

/// Which learner a plan trains, with its knobs: the one learner configuration of a plan.
#[derive(Clone, Debug, PartialEq)]
pub enum LearnerConfig {
    /// The paper's NN-Q (`learner.kind = "nn"`).
    Nn(NnQConfig),
    /// The tabular baseline (`learner.kind = "tabular"`).
    Tabular(TabularConfig),
}

impl LearnerConfig {
    /// The network's knobs, for an NN-Q learner.
    pub fn nn(&self) -> Option<&NnQConfig> {
        match self {
            LearnerConfig::Nn(c) => Some(c),
            LearnerConfig::Tabular(_) => None,
        }
    }
}

/// The learner a run trains: the paper's NN-Q or the tabular baseline, behind one interface.
#[derive(Clone, Debug)]
pub enum Learner {
    /// The paper's NN-Q. Boxed: the network and its buffers are much larger than a table's
    /// header.
    Nn(Box<NnQ>),
    /// The tabular baseline.
    Tabular(TabularQ),
}

impl Learner {
    /// Step 1 of the paper's algorithm: a fresh learner for observations whose entries lie in
    /// `obs_ranges` (one (lo, hi) per input, as `Env::obs_ranges` gives them) with `outputs`
    /// outputs (one per action or behaviour). A network's initial weights are drawn from `rng`;
    /// a table starts at zero and draws nothing.
    pub fn new(cfg: &LearnerConfig, obs_ranges: Vec<(f64, f64)>, outputs: usize, rng: &mut impl Rng) -> Self {
        match cfg {
            LearnerConfig::Nn(c) => Learner::Nn(Box::new(NnQ::new(obs_ranges.len(), outputs, c, rng))),
            LearnerConfig::Tabular(c) => Learner::Tabular(TabularQ::new(obs_ranges, outputs, c)),
        }
    }

    /// Q(s, ·) for every action.
    pub fn q_values(&mut self, state: &[f64]) -> &[f64] {
        match self {
            Learner::Nn(q) => q.q_values(state),
            Learner::Tabular(q) => q.q_values(state),
        }
    }

    /// Whether the learner's parameters are all finite. A learner that is not has diverged: its
    /// Q-values mean nothing, and the run loop stops training it.
    pub fn is_finite(&self) -> bool {
        match self {
            Learner::Nn(q) => q.net().is_finite() && q.target_is_finite(),
            Learner::Tabular(q) => q.is_finite(),
        }
    }

    /// One learning step on a transition (Step 4 of the paper's algorithm: eq. 5, then eq. 4);
    /// returns its TD error before the step. Only NN-Q with experience replay draws from `rng`.
    pub fn update(&mut self, t: &Transition, rng: &mut impl Rng) -> f64 {
        match self {
            Learner::Nn(q) => q.update(t, rng),
            Learner::Tabular(q) => q.update(t),
        }
    }
}
