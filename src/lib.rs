//! qavoid: a deterministic reproduction suite for *Application of Reinforcement Learning Based on
//! Neural Network to Dynamic Obstacle Avoidance*.
//!
//! The simulator (`sim`) and the agents (`agent`) are pure; `experiment` turns a TOML file into a
//! validated plan and runs it through the one training/evaluation loop; `stats` computes every
//! interval; `output` writes files. See ARCHITECTURE.md.

pub mod agent;
pub mod atomic;
pub mod experiment;
pub mod num;
pub mod output;
pub mod seed;
pub mod sim;
pub mod stats;
pub mod work;
