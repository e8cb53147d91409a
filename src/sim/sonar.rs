//! The sonar ring: cones mounted on the robot's rim that report the nearest echo.
//!
//! The paper's robot carries six sonar transducers on its front (§II.A, Fig. 2) whose readings
//! d_rs = {d_rs1, …, d_rs6} tell it how far the static obstacles are; they feed eq. 8 and the
//! network's input. Here each transducer is a [`Cone`] whose reading is the distance from its
//! apex to the nearest wall or obstacle surface inside the cone. Moving obstacles are not echoed
//! (the camera sees those).

use super::geometry::{Cone, V2};
use super::robot::Pose;
use super::world::World;

/// Sonar geometry, validated by the experiment plan (not by [`Sonar::new`]). Angles in radians,
/// relative to the robot's heading (robot frame); distances in metres.
///
/// ```
/// use qavoid::sim::geometry::{Arena, V2};
/// use qavoid::sim::robot::Pose;
/// use qavoid::sim::sonar::Sonar;
/// use qavoid::sim::world::World;
///
/// // Two beams, straight ahead and 90° to the left, 15° half-width, 0.1–6 m, on a 0.15 m rim.
/// let sonar = Sonar::new(vec![0.0, std::f64::consts::FRAC_PI_2], 15f64.to_radians(), 0.1, 6.0, 0.15);
/// let world = World { arena: Arena { width: 10.0, height: 10.0 }, obstacles: vec![] };
/// // At (5, 8) facing +x: the front transducer sits at (5.15, 8) and faces the right wall
/// // squarely, 10 − 5.15 = 4.85 m away; the left one sits at (5, 8.15), 1.85 m below the top wall.
/// let mut out = [0.0; 2];
/// sonar.read(&world, Pose { pos: V2::new(5.0, 8.0), heading: 0.0 }, &mut out);
/// assert!((out[0] - 4.85).abs() < 1e-12 && (out[1] - 1.85).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Sonar {
    /// Heading of each transducer's beam axis relative to the robot's heading (rad, positive =
    /// left). Readings come out in this order.
    pub headings: Vec<f64>,
    /// Half of the beam's full opening angle (rad); the same for every transducer. Expected in
    /// (0, π/2) (see [`Cone`]).
    pub half_width: f64,
    /// Readings below this (m) are reported as this (the transducer's blind zone).
    pub min_range: f64,
    /// No echo within this range (m) reads as this; nearer echoes are clamped to at most it.
    pub max_range: f64,
    /// Distance (m) of the transducers from the robot's centre (they sit on the rim): the beam
    /// of heading h starts at `pos + mount_radius·(cos(θ+h), sin(θ+h))`, θ the robot's heading.
    pub mount_radius: f64,
    /// (cos, sin) of each heading and of the half width: a reading then needs one sine and
    /// cosine (of the robot's heading), not one per beam.
    trig: Vec<(f64, f64)>,
    half_trig: (f64, f64),
}

impl Sonar {
    /// A sonar ring with the given transducer `headings` (rad, robot frame), beam `half_width`
    /// (rad), `min_range` and `max_range` (m) and `mount_radius` (m); precomputes the cosine and
    /// sine of every heading and of the half-width. Checks nothing: [`Sonar::read`] panics later
    /// if `min_range > max_range`.
    pub fn new(
        headings: Vec<f64>,
        half_width: f64,
        min_range: f64,
        max_range: f64,
        mount_radius: f64,
    ) -> Self {
        let cs = |a: f64| {
            let (s, c) = crate::num::sin_cos(a);
            (c, s)
        };
        Sonar {
            trig: headings.iter().map(|&h| cs(h)).collect(),
            half_trig: cs(half_width),
            headings,
            half_width,
            min_range,
            max_range,
            mount_radius,
        }
    }

    /// Writes one range per transducer into `out` (length = number of transducers, in the order
    /// of `headings`): the distance (m) from the transducer (on the rim, see `mount_radius`) to the
    /// nearest wall or static obstacle surface inside its cone, clamped to
    /// `[min_range, max_range]`; `max_range` when nothing is nearer. `pose` is in the world frame.
    /// Allocates nothing.
    ///
    /// # Panics
    ///
    /// If `min_range > max_range` or either is NaN (`f64::clamp`). A wrong `out` length is caught
    /// only by a `debug_assert!`: in release builds the extra slots (or transducers) are skipped.
    pub fn read(&self, world: &World, pose: Pose, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.headings.len());
        let facing = V2::from_angle(pose.heading);
        let (cos_half, sin_half) = self.half_trig;
        for (r, &(c, s)) in out.iter_mut().zip(&self.trig) {
            // The beam's axis: the robot's heading rotated by the transducer's heading.
            let axis = V2::new(facing.x * c - facing.y * s, facing.x * s + facing.y * c);
            let apex = pose.pos + axis * self.mount_radius;
            let cone = Cone::with_trig(apex, axis, cos_half, sin_half);
            let hit = world.cone_below(&cone, self.max_range).unwrap_or(self.max_range);
            *r = hit.clamp(self.min_range, self.max_range);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::{Arena, Shape};

    fn sonar() -> Sonar {
        Sonar::new(
            [50.0f64, 30.0, 10.0, -10.0, -30.0, -50.0].iter().map(|d| d.to_radians()).collect(),
            15f64.to_radians(),
            0.1,
            5.0,
            0.15,
        )
    }

    #[test]
    fn ring_reads_a_circle_ahead_and_the_walls() {
        // Robot at (2, 5) facing +x in a 20 × 10 arena; circle r = 0.5 at (4, 5).
        let world = World {
            arena: Arena { width: 20.0, height: 10.0 },
            obstacles: vec![Shape::Circle { center: V2::new(4.0, 5.0), radius: 0.5 }],
        };
        let pose = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let mut out = [0.0; 6];
        sonar().read(&world, pose, &mut out);
        // ±10° transducers: apex at 0.15 (cos 10°, ±sin 10°) from the centre; the circle centre
        // lies inside their cones ([−5°, 25°] contains the direction to (4, 5)), so the reading is
        // |centre − apex| − r.
        let apex = V2::new(2.0, 5.0) + V2::from_angle(10f64.to_radians()) * 0.15;
        let expected = (V2::new(4.0, 5.0) - apex).norm() - 0.5;
        assert!((out[2] - expected).abs() < 1e-12 && (out[3] - expected).abs() < 1e-12);
        assert!((expected - 1.3525).abs() < 1e-3, "{expected}");
        // ±50° transducers see nothing within 5 m but the walls: the left one's cone spans
        // [35°, 65°]; the top wall is 5 − 0.15 sin 50° = 4.8851 away, its perpendicular is
        // outside the cone, so along the 65° edge: 4.8851 / sin 65° = 5.390 > 5 → max range.
        assert_eq!(out[0], 5.0);
        assert_eq!(out[5], 5.0);
    }

    #[test]
    fn blind_zone_and_max_range_clamp() {
        let world = World { arena: Arena { width: 100.0, height: 100.0 }, obstacles: vec![] };
        let mut out = [0.0; 6];
        sonar().read(&world, Pose { pos: V2::new(50.0, 50.0), heading: 0.3 }, &mut out);
        assert!(out.iter().all(|&r| r == 5.0));
        // Touching the wall: the rim transducer is at the wall, reading clamps to 0.1.
        sonar().read(&world, Pose { pos: V2::new(99.85, 50.0), heading: 0.0 }, &mut out);
        assert_eq!(out[2], 0.1);
    }
}
