//! The static world: a walled arena and the static obstacles in it.

use super::geometry::{Arena, Cone, Hit, Shape, V2};
use crate::lane::Lane;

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

    /// [`World::clearance`] per lane, the same bits. A loop, not an iterator's `fold`: the
    /// compiler left that fold out of line, compiled for the baseline rather than for the
    /// walk's kernel (4.6 % of `fig7_lanes`).
    #[inline(always)]
    pub(crate) fn clearance_in<L: Lane>(&self, p: V2<L>) -> L {
        let mut nearest = self.arena.clearance_in(p);
        for s in &self.obstacles {
            nearest = nearest.min(s.distance_in(p));
        }
        nearest
    }

    /// Each obstacle's distance (m) from `p` ([`Shape::distance`]), in order, into `out`
    /// (resized to the number of obstacles).
    pub fn distances(&self, p: V2, out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.obstacles.iter().map(|s| s.distance(p)));
    }

    /// [`World::clearance`] at `p`, the same bits, for a point at most `moved` (m) from a point
    /// whose obstacle distances are `from` ([`World::distances`]). An obstacle whose distance
    /// from there, less `moved`, is still beyond the nearest surface found so far cannot be the
    /// nearest (a distance changes by at most the distance moved), so it is skipped. The
    /// comparison keeps a 1 µm margin, far beyond the rounding of any of these distances, so
    /// the minimum is taken over the same values as in `clearance`, whatever is skipped.
    ///
    /// ```
    /// use qavoid::sim::geometry::{Arena, Shape, V2};
    /// use qavoid::sim::world::World;
    ///
    /// let world = World {
    ///     arena: Arena { width: 10.0, height: 10.0 },
    ///     obstacles: vec![
    ///         Shape::Circle { center: V2::new(5.0, 5.0), radius: 1.0 },
    ///         Shape::Rect { min: V2::new(8.0, 0.5), max: V2::new(9.0, 1.0) },
    ///     ],
    /// };
    /// let (start, now) = (V2::new(2.0, 5.0), V2::new(2.1, 5.05));
    /// let mut from = Vec::new();
    /// world.distances(start, &mut from);
    /// let moved = (now - start).norm();
    /// assert_eq!(world.clearance_from(now, moved, &from).to_bits(), world.clearance(now).to_bits());
    /// ```
    pub fn clearance_from(&self, p: V2, moved: f64, from: &[f64]) -> f64 {
        const MARGIN: f64 = 1e-6;
        debug_assert_eq!(from.len(), self.obstacles.len());
        let mut best = self.arena.clearance(p);
        for (s, &d) in self.obstacles.iter().zip(from) {
            if d - moved - MARGIN > best {
                continue;
            }
            best = best.min(s.distance(p));
        }
        best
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
        let best = self.cone_below_in(c, bound, 0);
        best.hit.then_some(best.t)
    }

    /// The obstacles beside a wedge (a [`Cone`] of half-angle below 90°): bit i (for the first 64
    /// obstacles) is set when obstacle i lies wholly more than 1 µm to the left of the line
    /// through the apex along the left edge, or wholly more than 1 µm to the right of the line
    /// along the right edge ([`Shape::left_of`]). The wedge is the intersection of the two other
    /// sides, so such an obstacle has no point in it: every cone inside the wedge misses it. The
    /// margin is far beyond the rounding of a cone query, so the queries it spares would not
    /// have hit either.
    pub(crate) fn beside(&self, wedge: &Cone) -> u64 {
        const MARGIN: f64 = 1e-6;
        let (p, left, right) = (wedge.apex, wedge.left, wedge.right);
        let mut unseen = 0;
        for (i, s) in self.obstacles.iter().take(64).enumerate() {
            if s.left_of(p, left, MARGIN) || s.left_of(p, -right, MARGIN) {
                unseen |= 1 << i;
            }
        }
        unseen
    }

    /// [`World::cone_below`] per lane: each lane's bound tightens to its nearest hit so far. The
    /// obstacles whose bit is set in `unseen` (bit i for obstacle i, [`World::beside`]) are known
    /// to lie outside every lane's cone, so they are skipped: a query of theirs would not hit.
    #[inline(always)]
    pub(crate) fn cone_below_in<L: Lane>(&self, c: &Cone<L>, bound: L, unseen: u64) -> Hit<L> {
        let arena = self.arena.cone_in(c);
        let mut best = Hit { hit: arena.hit & arena.t.lt(bound), t: arena.t };
        for (i, s) in self.obstacles.iter().enumerate() {
            if i < 64 && unseen >> i & 1 == 1 {
                continue;
            }
            let nearer = s.cone_below_in(c, L::select(best.hit, best.t, bound));
            best = Hit { hit: best.hit | nearer.hit, t: L::select(nearer.hit, nearer.t, best.t) };
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `clearance_from` is `clearance` bit for bit for random worlds, step starts and points up
    /// to 0.5 m away (a control step is 0.15 m), including points inside obstacles and walls.
    #[test]
    fn clearance_from_a_step_start_is_the_clearance_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut from = Vec::new();
        let mut skipped_some = false;
        for case in 0..2000 {
            let (w, h) = (rng.random_range(2.0..20.0), rng.random_range(2.0..20.0));
            let obstacles = (0..rng.random_range(0..8))
                .map(|_| {
                    let c = V2::new(rng.random_range(0.0..w), rng.random_range(0.0..h));
                    if rng.random_bool(0.5) {
                        Shape::Circle { center: c, radius: rng.random_range(0.05..2.0) }
                    } else {
                        let e = V2::new(rng.random_range(0.0..2.0), rng.random_range(0.0..2.0));
                        Shape::Rect { min: c, max: c + e }
                    }
                })
                .collect();
            let world = World { arena: Arena { width: w, height: h }, obstacles };
            let start = V2::new(rng.random_range(0.0..w), rng.random_range(0.0..h));
            world.distances(start, &mut from);
            for _ in 0..5 {
                let p = start + V2::from_angle(rng.random_range(-3.2..3.2)) * rng.random_range(0.0..0.5);
                let moved = (p - start).norm();
                let fast = world.clearance_from(p, moved, &from);
                assert_eq!(fast.to_bits(), world.clearance(p).to_bits(), "case {case}: {p:?}");
                skipped_some |= world.obstacles.iter().zip(&from).any(|(_, &d)| d - moved - 1e-6 > fast);
            }
        }
        assert!(skipped_some, "the test never exercised a skip");
    }
}
