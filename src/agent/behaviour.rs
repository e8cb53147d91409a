//! The paper's three basic behaviours (Sec. II-B), each a small hand-made controller that turns
//! the current percepts into one of the basic actions: Obstacle Avoidance, Move To Target and
//! Wander. With behaviours configured, the learner's Q-function has one output per behaviour and
//! selects a behaviour each control step, which then picks the action ("the behaviors are divided
//! into some actions").

use rand::Rng;

use crate::sim::env::Percepts;
use crate::sim::geometry::{wrap_angle, V2};

/// One basic behaviour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Behaviour {
    /// Straight on while the course ahead is clear; otherwise the turn whose course leaves the
    /// most room, by the sonar and by the camera's prediction of the moving obstacle.
    ObstacleAvoidance,
    /// Turn toward the target (the action whose turn is nearest θ_rt).
    MoveToTarget,
    /// Straight on, but with a fixed probability a uniformly drawn basic action.
    Wander,
}

impl Behaviour {
    /// The name used in experiment files and outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Behaviour::ObstacleAvoidance => "obstacle_avoidance",
            Behaviour::MoveToTarget => "move_to_target",
            Behaviour::Wander => "wander",
        }
    }

    /// Every behaviour, in the paper's order.
    pub const ALL: [Behaviour; 3] =
        [Behaviour::ObstacleAvoidance, Behaviour::MoveToTarget, Behaviour::Wander];

    /// Parses a name written by `as_str`.
    pub fn from_name(name: &str) -> Option<Behaviour> {
        Behaviour::ALL.into_iter().find(|b| b.as_str() == name)
    }
}

/// The behaviours a learner chooses among, and their parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct BehaviourSet {
    /// The learner's choice `k` runs `choices[k]`.
    pub choices: Vec<Behaviour>,
    /// Obstacle Avoidance acts when some beam reads less than this (m).
    pub avoid_range: f64,
    /// Wander's chance per step of a random basic action instead of going straight.
    pub wander_turn_probability: f64,
}

impl BehaviourSet {
    /// The basic action (an index into `turns`, the turn of each action in rad) that behaviour
    /// `choice` takes on `percepts`. Only Wander draws from `rng`, exactly one uniform per step.
    pub fn action(&self, choice: usize, percepts: &Percepts, turns: &[f64], rng: &mut impl Rng) -> usize {
        match self.choices[choice] {
            Behaviour::MoveToTarget => nearest_turn(turns, percepts.theta_rt),
            Behaviour::ObstacleAvoidance => avoid(percepts, turns, self.avoid_range),
            Behaviour::Wander => {
                // One draw decides both whether to turn and which action: u < p picks the action
                // ⌊u/p · n⌋, uniform over all of them.
                let u: f64 = rng.random();
                let p = self.wander_turn_probability;
                if u < p {
                    ((u / p * turns.len() as f64) as usize).min(turns.len() - 1)
                } else {
                    nearest_turn(turns, 0.0)
                }
            }
        }
    }
}

/// The action whose turn is nearest `angle` (rad). Ties go to the smaller turn, then to the first.
pub fn nearest_turn(turns: &[f64], angle: f64) -> usize {
    let key = |t: f64| ((t - angle).abs(), t.abs());
    let mut best = 0;
    for (i, &t) in turns.iter().enumerate().skip(1) {
        if key(t) < key(turns[best]) {
            best = i;
        }
    }
    best
}

/// The free distance (m) the sonar reports in direction `turn` (robot frame): the smallest
/// reading of the beams whose cone contains it, or of the nearest beam when none does.
pub fn sonar_clearance(p: &Percepts, turn: f64) -> f64 {
    let off = |h: f64| wrap_angle(turn - h).abs();
    let inside = p.sonar.iter().zip(p.sonar_headings).filter(|(_, &h)| off(h) <= p.sonar_half_width);
    let covered = inside.map(|(&r, _)| r).fold(f64::INFINITY, f64::min);
    if covered.is_finite() {
        return covered;
    }
    let nearest =
        (1..p.sonar.len())
            .fold(0, |b, i| if off(p.sonar_headings[i]) < off(p.sonar_headings[b]) { i } else { b });
    p.sonar[nearest]
}

/// The smallest gap (m) between the robot's disc and the seen mover's over the next `horizon`
/// seconds if the robot drove straight along `turn` and the mover kept its velocity: closed form
/// for two constant velocities. Infinite without a mover.
pub fn predicted_mover_gap(p: &Percepts, turn: f64, horizon: f64) -> f64 {
    let Some(m) = &p.mover else { return f64::INFINITY };
    let rel = V2::from_angle(m.bearing) * m.distance;
    let vel = V2::from_angle(m.heading) * m.speed - V2::from_angle(turn) * p.speed;
    let v2 = vel.norm2();
    let t = if v2 > 0.0 { (-rel.dot(vel) / v2).clamp(0.0, horizon) } else { 0.0 };
    ((rel + vel * t).norm() - m.radius - p.radius).max(0.0)
}

/// How much room (m) the course `turn` leaves: the sonar's free distance that way, or the
/// predicted gap to the mover if smaller.
pub fn course_room(p: &Percepts, turn: f64, horizon: f64) -> f64 {
    sonar_clearance(p, turn).min(predicted_mover_gap(p, turn, horizon))
}

/// How far ahead (s) the mover is predicted: the time the robot takes to cover twice `range`.
fn horizon(p: &Percepts, range: f64) -> f64 {
    2.0 * range / p.speed
}

/// Obstacle Avoidance: straight on (the action nearest 0) while the current course leaves at
/// least `range` of room; otherwise the action whose course leaves the most room, ties going to
/// the smaller turn.
pub fn avoid(p: &Percepts, turns: &[f64], range: f64) -> usize {
    let horizon = horizon(p, range);
    let ahead = nearest_turn(turns, 0.0);
    if course_room(p, turns[ahead], horizon) >= range {
        return ahead;
    }
    let key = |i: usize| (course_room(p, turns[i], horizon), -turns[i].abs());
    (1..turns.len()).fold(0, |b, i| if key(i) > key(b) { i } else { b })
}

/// A fixed, hand-made arbitration in the subsumption style (Brooks 1986), the reference a
/// learned selection is measured against: Obstacle Avoidance when any beam reads less than
/// `range` or the mover is predicted to come within `range` on the course straight ahead; Move
/// To Target otherwise.
pub fn fixed_arbitration(p: &Percepts, range: f64) -> Behaviour {
    let near = p.sonar.iter().any(|&r| r < range) || predicted_mover_gap(p, 0.0, horizon(p, range)) < range;
    if near {
        Behaviour::ObstacleAvoidance
    } else {
        Behaviour::MoveToTarget
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::env::SeenMover;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::PI;

    const HEADINGS: [f64; 6] = [50.0, 30.0, 10.0, -10.0, -30.0, -50.0];

    fn turns() -> Vec<f64> {
        [0.0f64, 10.0, 30.0, 50.0, -10.0, -30.0, -50.0].iter().map(|d| d.to_radians()).collect()
    }

    fn percepts<'a>(sonar: &'a [f64], headings: &'a [f64], theta_rt: f64) -> Percepts<'a> {
        Percepts {
            sonar,
            sonar_headings: headings,
            sonar_half_width: 15f64.to_radians(),
            sonar_max: 5.0,
            sonar_mount: 0.15,
            d_rt: 4.0,
            theta_rt,
            mover: None,
            speed: 0.3,
            radius: 0.15,
        }
    }

    fn set(p: f64) -> BehaviourSet {
        BehaviourSet { choices: Behaviour::ALL.to_vec(), avoid_range: 1.0, wander_turn_probability: p }
    }

    #[test]
    fn move_to_target_turns_toward_the_target() {
        let h: Vec<f64> = HEADINGS.iter().map(|d| d.to_radians()).collect();
        let sonar = [5.0; 6];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let b = set(0.3);
        // Target 25° to the left: Turn Left 30° (index 2) is nearest.
        assert_eq!(b.action(1, &percepts(&sonar, &h, 25f64.to_radians()), &turns(), &mut rng), 2);
        // 120° to the right: beyond every turn, the largest right turn (index 6).
        assert_eq!(b.action(1, &percepts(&sonar, &h, -120f64.to_radians()), &turns(), &mut rng), 6);
        // Straight ahead: Move Forward.
        assert_eq!(b.action(1, &percepts(&sonar, &h, 0.0), &turns(), &mut rng), 0);
        // Exactly between 0° and 10° (5°): the tie goes to the smaller turn.
        assert_eq!(nearest_turn(&turns(), 5f64.to_radians()), 0);
    }

    #[test]
    fn obstacle_avoidance_takes_the_roomiest_course() {
        let h: Vec<f64> = HEADINGS.iter().map(|d| d.to_radians()).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let b = set(0.3);
        // An obstacle ahead and to the left. The room per turn is the smallest reading of the
        // beams whose ±15° cone holds it: 0° → min(0.4, 0.7) = 0.4, 10° → 0.4, 30° → 0.5,
        // 50° → 0.6, −10° → 0.7, −30° → 1.5, −50° → 3.0: turn right 50° (index 6).
        let sonar = [0.6, 0.5, 0.4, 0.7, 1.5, 3.0];
        let p = percepts(&sonar, &h, 0.0);
        assert_eq!(sonar_clearance(&p, 0.0), 0.4);
        assert_eq!(sonar_clearance(&p, -30f64.to_radians()), 1.5);
        // 80° lies in no cone: the nearest beam (50°) answers.
        assert_eq!(sonar_clearance(&p, 80f64.to_radians()), 0.6);
        assert_eq!(b.action(0, &p, &turns(), &mut rng), 6);
        // The course ahead has room (5 m ≥ 1 m): straight on, even with the target to the side
        // and walls close on both flanks.
        let clear = [1.2, 2.0, 5.0, 5.0, 2.0, 0.3];
        assert_eq!(b.action(0, &percepts(&clear, &h, 1.0), &turns(), &mut rng), 0);
        // Equal room at ±50°: the tie goes to the first (Turn Left 50°, index 3).
        let sym = [2.0, 0.5, 0.4, 0.4, 0.5, 2.0];
        assert_eq!(b.action(0, &percepts(&sym, &h, 0.0), &turns(), &mut rng), 3);
    }

    #[test]
    fn the_camera_predicts_the_gap_to_an_oncoming_mover() {
        let h: Vec<f64> = HEADINGS.iter().map(|d| d.to_radians()).collect();
        let sonar = [5.0; 6];
        let mut p = percepts(&sonar, &h, 0.0);
        // Head-on: 2 m ahead, coming at 0.15 m/s while the robot goes 0.3 m/s. Straight on they
        // meet (gap 0) at t = 2 / 0.45 = 4.4 s, inside the horizon 2·1 m / 0.3 m/s = 6.7 s.
        p.mover = Some(SeenMover { distance: 2.0, bearing: 0.0, heading: PI, speed: 0.15, radius: 0.15 });
        let horizon = 2.0 / 0.3;
        assert_eq!(predicted_mover_gap(&p, 0.0, horizon), 0.0);
        // Turning 50° left: relative velocity (−0.15 − 0.3 cos 50°, −0.3 sin 50°); the closest
        // approach 2·0.3 sin 50° / |v| = 1.1136 m at t = 4.03 s, minus both radii: 0.8136 m.
        let g = predicted_mover_gap(&p, 50f64.to_radians(), horizon);
        assert!((g - 0.81360).abs() < 1e-4, "{g}");
        // A short horizon (1 s) stops the prediction early: 2 − 0.45·1 − 0.3 = 1.25 m straight on.
        assert!((predicted_mover_gap(&p, 0.0, 1.0) - 1.25).abs() < 1e-12);
        // The sonar is clear but the course is not: avoidance turns the hardest way (±50°, which
        // are equal up to rounding here: index 3 or 6).
        let a = avoid(&p, &turns(), 1.0);
        assert!(a == 3 || a == 6, "{a}");
        // Moving away faster than the robot: the gap only grows (1.7 m now), so straight on.
        p.mover = Some(SeenMover { distance: 2.0, bearing: 0.0, heading: 0.0, speed: 0.5, radius: 0.15 });
        assert_eq!(avoid(&p, &turns(), 1.0), 0);
    }

    #[test]
    fn wander_turns_at_its_rate_and_uniformly() {
        let h: Vec<f64> = HEADINGS.iter().map(|d| d.to_radians()).collect();
        let sonar = [5.0; 6];
        let p = percepts(&sonar, &h, 0.0);
        let b = set(0.35);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut counts = [0u32; 7];
        let n = 70_000;
        for _ in 0..n {
            counts[b.action(2, &p, &turns(), &mut rng)] += 1;
        }
        // Forward: 0.65 + 0.35/7 = 0.70; every other action 0.05 each (4 σ ≈ 0.0033).
        let f = |c: u32| f64::from(c) / f64::from(n);
        assert!((f(counts[0]) - 0.70).abs() < 0.007, "{counts:?}");
        for &c in &counts[1..] {
            assert!((f(c) - 0.05).abs() < 0.004, "{counts:?}");
        }
        // Probability 0: never turns.
        let b0 = set(0.0);
        assert!((0..1000).all(|_| b0.action(2, &p, &turns(), &mut rng) == 0));
    }

    #[test]
    fn names_round_trip() {
        for b in Behaviour::ALL {
            assert_eq!(Behaviour::from_name(b.as_str()), Some(b));
        }
        assert_eq!(Behaviour::from_name("dance"), None);
    }
}
