//! Differential-drive kinematics: wheel speeds held over a time step, integrated exactly along
//! the resulting arc.

use super::geometry::{wrap_angle, V2};

/// Position (m) and heading (rad, counter-clockwise from +x, wrapped to (−π, π]).
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    pub pos: V2,
    pub heading: f64,
}

/// Wheel speeds (m/s) that move the robot forward at `speed` while turning by `turn` radians over
/// `dt` seconds: ω = turn / dt, v_l = v − ω·L/2, v_r = v + ω·L/2.
pub fn wheel_speeds(speed: f64, turn: f64, dt: f64, wheel_base: f64) -> (f64, f64) {
    let omega = turn / dt;
    (speed - omega * wheel_base / 2.0, speed + omega * wheel_base / 2.0)
}

/// Constant wheel speeds held for `dt` seconds, with the rotation over that time precomputed, so
/// that stepping along the arc needs no trigonometry: v = (v_r + v_l)/2, ω = (v_r − v_l)/L.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArcStep {
    v: f64,
    omega: f64,
    dt: f64,
    /// The heading change ω·dt, and its cosine and sine (of half of it for a straight step).
    dth: f64,
    cos: f64,
    sin: f64,
}

impl ArcStep {
    pub fn new(v_left: f64, v_right: f64, wheel_base: f64, dt: f64) -> Self {
        let v = 0.5 * (v_right + v_left);
        let omega = (v_right - v_left) / wheel_base;
        let dth = omega * dt;
        // A straight step moves along the mid heading (second-order term keeps the tiny-turn
        // limit smooth); an arc step rotates the heading by the whole turn.
        let (sin, cos) =
            if dth.abs() < 1e-9 { crate::num::sin_cos(0.5 * dth) } else { crate::num::sin_cos(dth) };
        ArcStep { v, omega, dt, dth, cos, sin }
    }

    /// The pose after the step, from `pose` and `facing` = (cos θ, sin θ) of its heading; also
    /// returns the new facing. The exact arc: Δ = (v/ω)·(sin(θ+Δθ) − sin θ, cos θ − cos(θ+Δθ)).
    pub fn advance(&self, pose: Pose, facing: V2) -> (Pose, V2) {
        let rotate = |f: V2| V2::new(f.x * self.cos - f.y * self.sin, f.x * self.sin + f.y * self.cos);
        let heading = wrap_angle(pose.heading + self.dth);
        if self.dth.abs() < 1e-9 {
            let mid = rotate(facing);
            let delta = mid * (self.v * self.dt);
            // The new facing is the mid direction rotated once more by the half turn.
            (Pose { pos: pose.pos + delta, heading }, rotate(mid))
        } else {
            let next = rotate(facing);
            let r = self.v / self.omega;
            let delta = V2::new(r * (next.y - facing.y), -r * (next.x - facing.x));
            (Pose { pos: pose.pos + delta, heading }, next)
        }
    }
}

/// The pose after holding wheel speeds (`v_left`, `v_right`) for `dt` seconds (one [`ArcStep`]).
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
