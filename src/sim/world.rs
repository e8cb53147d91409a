//! The static world: a walled arena and the static obstacles in it.

use super::geometry::{Arena, Cone, Shape, V2};

/// A walled rectangular arena with static obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    pub arena: Arena,
    pub obstacles: Vec<Shape>,
}

impl World {
    /// Distance from `p` to the nearest wall or obstacle surface (0 when inside one).
    pub fn clearance(&self, p: V2) -> f64 {
        self.obstacles.iter().map(|s| s.distance(p)).fold(self.arena.clearance(p), f64::min)
    }

    /// Whether a disc of `radius` at `p` touches a wall or an obstacle.
    pub fn collides(&self, p: V2, radius: f64) -> bool {
        self.clearance(p) <= radius
    }

    /// Nearest wall or obstacle point inside the cone (see [`Shape::cone`]).
    pub fn cone(&self, c: &Cone) -> Option<f64> {
        self.cone_below(c, f64::INFINITY)
    }

    /// [`World::cone`] when it is below `bound` (a sonar's maximum range), `None` otherwise;
    /// shapes farther than the nearest hit so far are skipped cheaply.
    pub fn cone_below(&self, c: &Cone, bound: f64) -> Option<f64> {
        let mut best = self.arena.cone(c).filter(|&d| d < bound);
        for s in &self.obstacles {
            if let Some(d) = s.cone_below(c, best.unwrap_or(bound)) {
                best = Some(d);
            }
        }
        best
    }
}
