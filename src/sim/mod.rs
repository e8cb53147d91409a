//! The simulator: pure and deterministic. It knows nothing of agents, files, plots or the clock.

pub mod crossing;
pub mod env;
pub mod geometry;
pub mod layout;
pub mod mover;
pub mod robot;
pub mod sonar;
pub mod world;
