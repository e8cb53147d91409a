//! qavoid: a deterministic reproduction suite for *Application of Reinforcement Learning Based on
//! Neural Network to Dynamic Obstacle Avoidance*.
//!
//! The layers, lowest first (ARCHITECTURE.md has the map, and `tests/architecture.rs` holds them):
//!
//! - [`num`], [`seed`]: portable numerics, and every random stream derived from a run's seed;
//! - [`sim`]: the pure simulator (the differential-drive robot, its sonar and camera, static and
//!   moving obstacles, the rewards of eq. 6–8);
//! - [`agent`]: the learners (NN-Q as in the paper, tabular Q) and hand-made controllers;
//! - [`stats`]: every interval (bootstrap CIs, IQM, probability of improvement);
//! - [`work`], [`atomic`], [`lock`]: work units, the resume cache, shards and Slurm; atomic
//!   files; one writer per folder;
//! - [`experiment`]: a study file validated into a plan, the one training/evaluation loop, and
//!   the summaries of the paper's claims;
//! - [`output`]: the files a study writes (CSV, JSON, plots, the report, Rerun recordings).
//!
//! The items a user of the crate needs most are re-exported here. Training one seed of fig7 on
//! its reduced budget and reading its claims:
//!
//! ```no_run
//! use qavoid::{Finished, Overrides, Study};
//!
//! let study = Study::load("experiments/fig7.toml".as_ref(), &Overrides { quick: true, seeds: Some(1) })?;
//! let finished = study.finish(qavoid::work::compute_all(&study, &|| ()));
//! if let Finished::Experiment { summary, .. } = &finished {
//!     for claim in &summary.claims {
//!         println!("{}: {:?} (met: {:?})", claim.id, claim.value, claim.met);
//!     }
//! }
//! # Ok::<(), qavoid::SpecError>(())
//! ```
//!
//! Stepping the fig7 environment by hand (the robot starts 8.49 m from the target, which lies
//! straight ahead):
//!
//! ```
//! use qavoid::{Env, Overrides, Plan};
//!
//! let plan: Plan = qavoid::experiment::spec::load(
//!     concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/fig7.toml").as_ref(),
//!     &Overrides::default(),
//! )
//! .unwrap();
//! let mut env = Env::new(plan.env.clone());
//! env.reset_with_phases(&[]);
//! let p = env.percepts();
//! assert!((p.d_rt - 8.485).abs() < 1e-3 && p.theta_rt.abs() < 1e-9);
//! let before = p.d_rt;
//! env.step_turn(0.0); // straight on: one control step closer
//! assert!(env.d_rt() < before);
//! ```

#![warn(missing_docs)]

pub mod agent;
pub mod atomic;
pub mod experiment;
pub mod lane;
pub mod lock;
pub mod num;
pub mod output;
pub mod seed;
pub mod sim;
pub mod stats;
pub mod work;

pub use agent::Learner;
pub use experiment::log::{EpisodeStats, RunLog, SeedLog};
pub use experiment::run::{episode, lockstep_greedy, run, run_seed, train_seed};
pub use experiment::spec::{Overrides, Plan, SpecError};
pub use experiment::study::{Finished, Study, StudySummary};
pub use experiment::summary::{Claim, Summary};
pub use sim::env::{Env, EnvConfig, Outcome, Percepts, StepResult};
pub use work::{compute_all, Work};

/// The allocations each thread makes, counted for the library's tests that hold
/// ARCHITECTURE's "no allocation per step" (this test binary only; the library itself and
/// every other binary use the system allocator as it is).
#[cfg(test)]
pub(crate) mod allocations {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    thread_local! {
        static COUNT: Cell<u64> = const { Cell::new(0) };
    }

    /// The system allocator, counting each allocation (and reallocation) on its thread.
    struct Counting;

    fn count() {
        // A thread being torn down has no counter left; its allocations are nobody's test.
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }

    // SAFETY: every call is passed on to the system allocator unchanged.
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            count();
            unsafe { System.alloc(layout) }
        }
        unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
            count();
            unsafe { System.alloc_zeroed(layout) }
        }
        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            count();
            unsafe { System.realloc(ptr, layout, new_size) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            unsafe { System.dealloc(ptr, layout) }
        }
    }

    #[global_allocator]
    static COUNTING: Counting = Counting;

    /// How many allocations this thread has made so far.
    pub(crate) fn so_far() -> u64 {
        COUNT.with(Cell::get)
    }
}
