//! Differential-drive kinematics: wheel speeds held over a time step, integrated exactly along
//! the resulting arc.
//!
//! The robot of the paper (§II.E, "Actuators") is a Pioneer-3-like base with two drive wheels
//! 0.2 m apart and a caster; it steers by giving the wheels different speeds. With v_l, v_r the
//! left and right wheel speeds (m/s) and L the wheel base (m), the centre moves forward at
//! v = (v_r + v_l)/2 and turns at ω = (v_r − v_l)/L (rad/s, positive = counter-clockwise, i.e.
//! to the left). Held constant, they trace a circular arc of radius v/ω (a straight line when
//! v_l = v_r).
//!
//! ```
//! use qavoid::sim::robot::{integrate, wheel_speeds, Pose};
//! use qavoid::sim::geometry::V2;
//!
//! // Equal wheel speeds, 0.3 m/s for 0.5 s: straight ahead by v·dt = 0.15 m.
//! let (l, r) = wheel_speeds(0.3, 0.0, 0.5, 0.2);
//! assert_eq!((l, r), (0.3, 0.3));
//! let p = integrate(Pose::default(), l, r, 0.2, 0.5);
//! assert!((p.pos.x - 0.15).abs() < 1e-15 && p.pos.y == 0.0 && p.heading == 0.0);
//! ```

use super::geometry::{wrap_angle_in, V2};
use crate::lane::{F64x8, Lane, WIDTH};

/// Position (m) and heading (rad, counter-clockwise from +x, wrapped to (−π, π]).
/// `Default` is the origin facing +x.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// The robot's centre, midway between the drive wheels (m, world frame).
    pub pos: V2,
    /// Direction the robot faces (rad, world frame, counter-clockwise from +x). Kept in
    /// (−π, π] by [`ArcStep::advance`]; a `Pose` built by hand may hold any angle.
    pub heading: f64,
}

/// Wheel speeds (m/s) that move the robot forward at `speed` while turning by `turn` radians over
/// `dt` seconds: ω = turn / dt, v_l = v − ω·L/2, v_r = v + ω·L/2, with L = `wheel_base` (m).
/// Returns `(v_left, v_right)`. A positive `turn` is to the left (counter-clockwise), so the
/// right wheel runs faster. `dt = 0` gives infinite or NaN speeds (not checked).
///
/// This is how the paper's basic actions ("Turn Left 30°", …, §II.B) become actuator commands:
/// each action's turn is spread over one control step at the robot's constant speed.
///
/// ```
/// use qavoid::sim::robot::wheel_speeds;
///
/// // Turn left by 0.1 rad in 0.5 s (ω = 0.2 rad/s) on a 0.2 m wheel base at 0.3 m/s:
/// // the wheels differ from v by ω·L/2 = 0.02 m/s.
/// let (l, r) = wheel_speeds(0.3, 0.1, 0.5, 0.2);
/// assert!((l - 0.28).abs() < 1e-15 && (r - 0.32).abs() < 1e-15);
/// ```
pub fn wheel_speeds(speed: f64, turn: f64, dt: f64, wheel_base: f64) -> (f64, f64) {
    let omega = turn / dt;
    (speed - omega * wheel_base / 2.0, speed + omega * wheel_base / 2.0)
}

/// Constant wheel speeds held for `dt` seconds, with the rotation over that time precomputed, so
/// that stepping along the arc needs no trigonometry: v = (v_r + v_l)/2, ω = (v_r − v_l)/L.
/// One `ArcStep` can be applied repeatedly (the environment's substeps); successive
/// applications compose to the arc of the total time.
///
/// ```
/// use qavoid::sim::geometry::V2;
/// use qavoid::sim::robot::{ArcStep, Pose};
///
/// // Wheels at ∓0.1 m/s on a 0.2 m base: v = 0, ω = 1 rad/s, a spin on the spot.
/// let step = ArcStep::new(-0.1, 0.1, 0.2, 0.25);
/// let start = Pose { pos: V2::new(1.0, 2.0), heading: 0.0 };
/// let (p, facing) = step.advance(start, V2::from_angle(start.heading));
/// assert_eq!(p.pos, start.pos);
/// assert!((p.heading - 0.25).abs() < 1e-15);
/// // The returned facing is (cos, sin) of the new heading, ready for the next substep.
/// assert!((facing.x - 0.25f64.cos()).abs() < 1e-15 && (facing.y - 0.25f64.sin()).abs() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArcStep<L = f64> {
    v: L,
    omega: L,
    dt: L,
    /// The heading change ω·dt, and its cosine and sine (of half of it for a straight step).
    dth: L,
    cos: L,
    sin: L,
}

impl ArcStep {
    /// The length (m) of the arc the centre travels in one application, |v|·dt: no point of it
    /// is farther than that from where it started.
    pub(crate) fn length(&self) -> f64 {
        self.v.abs() * self.dt
    }

    /// The step for wheel speeds `v_left`, `v_right` (m/s) on a `wheel_base` (m, the distance
    /// between the drive wheels) held for `dt` (s). A heading change |ω·dt| below 1e-9 rad is
    /// treated as straight (moved along the mid heading). `wheel_base = 0` gives a NaN or
    /// infinite ω (not checked).
    pub fn new(v_left: f64, v_right: f64, wheel_base: f64, dt: f64) -> Self {
        let v = 0.5 * (v_right + v_left);
        let omega = (v_right - v_left) / wheel_base;
        let dth = omega * dt;
        // A straight step moves along the mid heading (second-order term keeps the tiny-turn
        // limit smooth); an arc step rotates the heading by the whole turn.
        let (sin, cos) =
            if dth.abs() < STRAIGHT { crate::num::sin_cos(0.5 * dth) } else { crate::num::sin_cos(dth) };
        ArcStep { v, omega, dt, dth, cos, sin }
    }

    /// The pose after the step, from `pose` and `facing` = (cos θ, sin θ) of its heading; also
    /// returns the new facing. The exact arc: Δ = (v/ω)·(sin(θ+Δθ) − sin θ, cos θ − cos(θ+Δθ)),
    /// in the world frame. The new heading is `wrap_angle(θ + Δθ)`; the new facing is `facing`
    /// rotated by Δθ (not recomputed from the heading, and not renormalised), so `facing` must be
    /// the unit vector of `pose.heading` for the result to be the arc.
    pub fn advance(&self, pose: Pose, facing: V2) -> (Pose, V2) {
        let (pos, heading, facing) = self.advance_in(pose.pos, pose.heading, facing);
        (Pose { pos, heading }, facing)
    }
}

/// A heading change below this (rad) is a straight step.
const STRAIGHT: f64 = 1e-9;

impl ArcStep<F64x8> {
    /// Eight steps side by side, one per lane.
    #[inline(always)]
    pub(crate) fn from_lanes(steps: &[ArcStep; WIDTH]) -> Self {
        let field = |f: fn(&ArcStep) -> f64| F64x8::from_array(std::array::from_fn(|l| f(&steps[l])));
        ArcStep {
            v: field(|s| s.v),
            omega: field(|s| s.omega),
            dt: field(|s| s.dt),
            dth: field(|s| s.dth),
            cos: field(|s| s.cos),
            sin: field(|s| s.sin),
        }
    }
}

impl<L: Lane> ArcStep<L> {
    /// [`ArcStep::advance`] per lane, on a position, heading and facing: both kinds of step are
    /// computed and each lane keeps its own (a straight step's arc radius may be infinite).
    #[inline(always)]
    pub(crate) fn advance_in(&self, pos: V2<L>, heading: L, facing: V2<L>) -> (V2<L>, L, V2<L>) {
        let rotate = |f: V2<L>| V2::new(f.x * self.cos - f.y * self.sin, f.x * self.sin + f.y * self.cos);
        let heading = wrap_angle_in(heading + self.dth);
        // Both start by rotating the facing: by the half turn to the mid direction (straight),
        // or by the whole turn (an arc).
        let first = rotate(facing);
        // Straight: along the mid direction; the new facing is it rotated once more.
        let straight_delta = first * (self.v * self.dt);
        let straight_facing = rotate(first);
        let r = self.v / self.omega;
        let arc_delta = V2::new(r * (first.y - facing.y), -r * (first.x - facing.x));
        let straight = self.dth.abs().lt(L::splat(STRAIGHT));
        (
            pos + V2::select(straight, straight_delta, arc_delta),
            heading,
            V2::select(straight, straight_facing, first),
        )
    }
}

/// The pose after holding wheel speeds (`v_left`, `v_right`, m/s) on `wheel_base` (m) for `dt`
/// seconds (one [`ArcStep`], the facing taken from `pose.heading`).
///
/// ```
/// use qavoid::sim::robot::{integrate, wheel_speeds, Pose};
/// use qavoid::sim::geometry::V2;
/// use std::f64::consts::{FRAC_PI_2, FRAC_PI_6};
///
/// // Straight: facing +y from (1, 2), 0.3 m/s for 0.5 s moves 0.15 m along +y.
/// let north = Pose { pos: V2::new(1.0, 2.0), heading: FRAC_PI_2 };
/// let p = integrate(north, 0.3, 0.3, 0.2, 0.5);
/// assert!((p.pos.x - 1.0).abs() < 1e-15 && (p.pos.y - 2.15).abs() < 1e-15);
///
/// // A 30° left turn in 0.5 s at 0.3 m/s: ω = (π/6)/0.5 = 1.047198 rad/s, so an arc of radius
/// // R = v/ω = 0.286479 m; from the origin facing +x it ends at
/// // (R sin 30°, R (1 − cos 30°)) = (0.143239, 0.038381), facing 30°.
/// let (l, r) = wheel_speeds(0.3, FRAC_PI_6, 0.5, 0.2);
/// let p = integrate(Pose::default(), l, r, 0.2, 0.5);
/// assert!((p.pos.x - 0.143239).abs() < 1e-6 && (p.pos.y - 0.038381).abs() < 1e-6);
/// assert!((p.heading - FRAC_PI_6).abs() < 1e-15);
/// ```
pub fn integrate(pose: Pose, v_left: f64, v_right: f64, wheel_base: f64, dt: f64) -> Pose {
    ArcStep::new(v_left, v_right, wheel_base, dt).advance(pose, V2::from_angle(pose.heading)).0
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_6;

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} != {b}");
    }

    #[test]
    fn straight_move() {
        let (l, r) = wheel_speeds(0.3, 0.0, 0.5, 0.2);
        close(l, 0.3);
        close(r, 0.3);
        let p = integrate(Pose::default(), l, r, 0.2, 0.5);
        close(p.pos.x, 0.15);
        close(p.pos.y, 0.0);
        close(p.heading, 0.0);
    }

    #[test]
    fn thirty_degree_left_turn() {
        // ω = (π/6)/0.5 = 1.0472 rad/s; wheels 0.3 ∓ 0.10472 m/s.
        let (l, r) = wheel_speeds(0.3, FRAC_PI_6, 0.5, 0.2);
        close(l, 0.3 - FRAC_PI_6 / 0.5 * 0.1);
        close(r, 0.3 + FRAC_PI_6 / 0.5 * 0.1);
        let p = integrate(Pose::default(), l, r, 0.2, 0.5);
        // Arc radius R = v/ω = 0.3 / 1.047198 = 0.286479; x = R sin 30° = 0.143239,
        // y = R (1 − cos 30°) = 0.038381.
        let radius = 0.3 / (FRAC_PI_6 / 0.5);
        close(p.pos.x, radius * 0.5);
        close(p.pos.y, radius * (1.0 - 3f64.sqrt() / 2.0));
        assert!((p.pos.x - 0.143239).abs() < 1e-6 && (p.pos.y - 0.038381).abs() < 1e-6);
        close(p.heading, FRAC_PI_6);
    }

    #[test]
    fn right_turn_mirrors_left_turn() {
        let (l, r) = wheel_speeds(0.3, -FRAC_PI_6, 0.5, 0.2);
        let p = integrate(Pose::default(), l, r, 0.2, 0.5);
        let radius = 0.3 / (FRAC_PI_6 / 0.5);
        close(p.pos.x, radius * 0.5);
        close(p.pos.y, -radius * (1.0 - 3f64.sqrt() / 2.0));
        close(p.heading, -FRAC_PI_6);
    }

    #[test]
    fn substeps_compose_to_the_full_arc() {
        let (l, r) = wheel_speeds(0.3, 50f64.to_radians(), 0.5, 0.2);
        let start = Pose { pos: V2::new(1.0, 2.0), heading: 2.0 };
        let full = integrate(start, l, r, 0.2, 0.5);
        let mut p = start;
        for _ in 0..5 {
            p = integrate(p, l, r, 0.2, 0.1);
        }
        close(p.pos.x, full.pos.x);
        close(p.pos.y, full.pos.y);
        close(p.heading, full.heading);
    }
}
