//! Agents: the Q-function approximators, action selection and learners.

pub mod batch;
pub mod behaviour;
pub mod controller;
pub mod explore;
pub mod mlp;
pub mod nnq;
pub mod planners;
pub mod tabular;

use rand::Rng;

use nnq::{NnQ, Transition};
use tabular::TabularQ;

/// The learner a run trains: the paper's NN-Q or the tabular baseline, behind one interface.
#[derive(Clone, Debug)]
pub enum Learner {
    /// Boxed: the network and its buffers are much larger than a table's header.
    Nn(Box<NnQ>),
    Tabular(TabularQ),
}

impl Learner {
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
            Learner::Nn(q) => q.net.is_finite() && q.target_is_finite(),
            Learner::Tabular(q) => q.is_finite(),
        }
    }

    /// One learning step on a transition; returns its TD error before the step.
    pub fn update(&mut self, t: &Transition, rng: &mut impl Rng) -> f64 {
        match self {
            Learner::Nn(q) => q.update(t, rng),
            Learner::Tabular(q) => q.update(t),
        }
    }
}
