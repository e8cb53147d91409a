//! The static world: a walled arena and the static obstacles in it.

use super::geometry::{Arena, Cone, Shape, V2};

/// A walled rectangular arena with static obstacles: what collisions (eq. 8's −1.2) and the sonar
/// concern. Moving obstacles are not part of it (see `sim::mover`).
///
/// ```
/// use qavoid::sim::geometry::{Arena, Shape, V2};
/// use qavoid::sim::world::World;
///
/// let world = World {
///     arena: Arena { width: 10.0, height: 10.0 },
///     obstacles: vec![Shape::Circle { center: V2::new(5.0, 5.0), radius: 1.0 }],
/// };
/// // 2 m right of the circle's centre: 1 m from its surface, 3 m from the right wall.
/// assert_eq!(world.clearance(V2::new(7.0, 5.0)), 1.0);
/// assert!(!world.collides(V2::new(7.0, 5.0), 0.15));
/// // A robot disc of radius 1 touches it.
/// assert!(world.collides(V2::new(7.0, 5.0), 1.0));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    /// The walls.
    pub arena: Arena,
    /// The static obstacles, each wholly inside the arena in generated layouts (not required).
    pub obstacles: Vec<Shape>,
}

impl World {
    /// Distance (m) from `p` to the nearest wall or obstacle surface (0 when inside an obstacle
    /// or on or outside the walls).
    pub fn clearance(&self, p: V2) -> f64 {
        self.obstacles.iter().map(|s| s.distance(p)).fold(self.arena.clearance(p), f64::min)
    }

    /// Whether a disc of `radius` (m) centred at `p` touches (clearance ≤ `radius`, so grazing
    /// counts) or overlaps a wall or an obstacle.
    pub fn collides(&self, p: V2, radius: f64) -> bool {
        self.clearance(p) <= radius
    }

    /// Distance (m) from the cone's apex to the nearest wall or obstacle point inside the cone
    /// (see [`Shape::cone`], [`Arena::cone`]); never `None` from an interior apex, because some
    /// wall is always in the cone.
    pub fn cone(&self, c: &Cone) -> Option<f64> {
        self.cone_below(c, f64::INFINITY)
    }

    /// [`World::cone`] when it is strictly below `bound` (m, a sonar's maximum range), `None`
    /// otherwise; shapes farther than the nearest hit so far are skipped cheaply.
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
