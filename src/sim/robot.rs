//! Differential-drive kinematics: wheel speeds held over a time step, integrated exactly along
//! the resulting arc.

use super::geometry::{wrap_angle, V2};

/// Position (m) and heading (rad, counter-clockwise from +x, wrapped to (−π, π]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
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

/// The pose after holding wheel speeds (`v_left`, `v_right`) for `dt` seconds: v = (v_r + v_l)/2,
/// ω = (v_r − v_l)/L, and the exact arc for constant (v, ω).
pub fn integrate(pose: Pose, v_left: f64, v_right: f64, wheel_base: f64, dt: f64) -> Pose {
    let v = 0.5 * (v_right + v_left);
    let omega = (v_right - v_left) / wheel_base;
    let th = pose.heading;
    let dth = omega * dt;
    let delta = if dth.abs() < 1e-9 {
        // Straight line (second-order term keeps the tiny-turn limit smooth).
        let mid = th + 0.5 * dth;
        V2::new(v * dt * mid.cos(), v * dt * mid.sin())
    } else {
        let r = v / omega;
        V2::new(r * ((th + dth).sin() - th.sin()), -r * ((th + dth).cos() - th.cos()))
    };
    Pose { pos: pose.pos + delta, heading: wrap_angle(th + dth) }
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
