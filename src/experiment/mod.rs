//! Studies: a file of `experiments/` → a validated plan → the one run loop → the data of the run
//! (`log`) → summary statistics. A [`study::Study`] is any of the three kinds of file
//! (experiment, ablation, baselines) behind one type.

pub mod ablation;
pub mod baselines;
pub mod catalog;
pub mod generalisation;
pub mod lockstep;
pub mod log;
pub mod qmap;
pub mod run;
pub mod spec;
pub mod study;
pub mod summary;
