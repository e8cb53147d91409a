//! A hand-written controller driving the fig7 environment: no learning, only the percepts the
//! sonar and the camera report (`Env::percepts`) and a continuous turn (`Env::step_turn`).
//!
//! The rule: turn towards the target, but when a front sonar reads less than a safety distance,
//! turn away from the nearer side. One episode from the fig7 start (fig7 has no mover, so the
//! environment draws nothing and the episode is the same every time), printed every ten steps.
//!
//! ```text
//! cargo run --example hand_controller
//! ```

use qavoid::experiment::spec::{self, Overrides};
use qavoid::seed::{stream, Purpose};
use qavoid::sim::env::{Env, Outcome, Percepts};
use qavoid::sim::geometry::wrap_angle;

/// Closer than this (m) on a beam within ±45° of the heading, the robot turns away.
const SAFETY: f64 = 0.6;

/// The turn (rad) for one control step, within `max_turn` either way.
fn decide(p: &Percepts<'_>, max_turn: f64) -> f64 {
    // The nearest reading on each side of the heading, among the beams that look ahead.
    let (mut left, mut right) = (f64::INFINITY, f64::INFINITY);
    for (&r, &h) in p.sonar.iter().zip(p.sonar_headings) {
        if h.abs() <= std::f64::consts::FRAC_PI_4 + 1e-9 {
            if h >= 0.0 {
                left = left.min(r);
            } else {
                right = right.min(r);
            }
        }
    }
    let turn = if left.min(right) < SAFETY {
        // Away from the nearer side (positive = left).
        if left < right {
            -max_turn
        } else {
            max_turn
        }
    } else {
        wrap_angle(p.theta_rt)
    };
    turn.clamp(-max_turn, max_turn)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/fig7.toml");
    let plan = spec::load(&path, &Overrides::default())?;
    let mut env = Env::new(plan.env.clone());
    let max_turn = plan.env.actions.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    env.reset(&mut stream(plan.master_seed, 0, Purpose::Eval));
    let outcome = loop {
        let p = env.percepts();
        let turn = decide(&p, max_turn);
        if env.steps() % 10 == 0 {
            let pose = env.pose();
            let nearest = p.sonar.iter().fold(f64::INFINITY, |m, &r| m.min(r));
            println!(
                "step {:>3}: at ({:.2}, {:.2}), target {:.2} m at {:+.0}°, nearest sonar {:.2} m, turn {:+.0}°",
                env.steps(),
                pose.pos.x,
                pose.pos.y,
                p.d_rt,
                p.theta_rt.to_degrees(),
                nearest,
                turn.to_degrees()
            );
        }
        if let Some(outcome) = env.step_turn(turn).outcome {
            break outcome;
        }
    };
    println!(
        "{} after {} steps, {:.2} m driven, closest wall or obstacle {:.2} m",
        outcome.as_str(),
        env.steps(),
        env.path_length(),
        env.min_clearance()
    );
    if outcome != Outcome::Goal {
        return Err("the hand-written controller did not reach the target".into());
    }
    Ok(())
}
