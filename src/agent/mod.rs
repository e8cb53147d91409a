//! Agents: the Q-function approximators, action selection and learners.

pub mod explore;
pub mod mlp;
pub mod nnq;
