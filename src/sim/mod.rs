//! The simulator: pure and deterministic. It knows nothing of agents, files, plots or the clock.
//!
//! Conventions shared by every file here: lengths in metres, times in seconds, angles in radians
//! measured counter-clockwise from the world's +x axis (headings and bearings wrapped to (−π, π],
//! positive = to the robot's left). The world frame has its origin at the arena's lower-left
//! corner, +x along the arena's width and +y along its height. Where a quantity is in the robot's
//! frame (relative to its heading) the item says so.

#![warn(missing_docs)]

pub mod crossing;
pub mod env;
pub mod geometry;
pub mod layout;
pub mod mover;
mod movers;
pub mod robot;
pub mod sonar;
pub(crate) mod walk;
pub mod world;
