//! Hand-made controllers under one interface: the classic local planners (`planners`) and the
//! paper's basic behaviours under a fixed arbitration. A controller maps the percepts to a
//! command each control step and learns nothing; the run loop drives it through the same
//! episode as a learner.

use super::behaviour::{avoid, fixed_arbitration, nearest_turn, Behaviour};
use super::planners::{Command, Planner};
use crate::sim::env::Percepts;

/// A controller that needs no training.
#[derive(Clone, Debug, PartialEq)]
pub enum Controller {
    /// A classic local planner.
    Planner(Planner),
    /// Keeps the target at a fixed bearing: each step the basic action whose turn is nearest
    /// θ_rt − `offset` (rad). With `offset` 0 it drives straight at the target (the paper's Move
    /// To Target alone); with an offset it follows a fixed detour that curves in toward the
    /// target. Blind to every obstacle: a route that does not look.
    Pursuit {
        /// The bearing kept to the target (rad, positive = target to the left).
        offset: f64,
    },
    /// Obstacle Avoidance when something is near, Move To Target otherwise
    /// ([`fixed_arbitration`]), with Obstacle Avoidance's range (m).
    FixedBehaviours {
        /// Obstacle Avoidance acts when a beam reads less than this (m).
        avoid_range: f64,
    },
}

impl Controller {
    /// The command for one control step; `turns` are the basic actions' turns (rad) and
    /// `control_step` the step's duration (s).
    pub fn command(&self, p: &Percepts, turns: &[f64], control_step: f64) -> Command {
        match self {
            Controller::Planner(planner) => planner.command(p, turns, control_step),
            Controller::Pursuit { offset } => Command::Action(nearest_turn(turns, p.theta_rt - offset)),
            Controller::FixedBehaviours { avoid_range } => {
                Command::Action(match fixed_arbitration(p, *avoid_range) {
                    Behaviour::ObstacleAvoidance => avoid(p, turns, *avoid_range),
                    _ => nearest_turn(turns, p.theta_rt),
                })
            }
        }
    }
}
