//! Experiments: spec → validated plan → the one run loop → summary statistics.

pub mod ablation;
pub mod baselines;
pub mod generalisation;
pub mod qmap;
pub mod run;
pub mod spec;
pub mod summary;
pub mod units;
