//! Crossing encounters: a family of episodes in which one moving obstacle crosses the robot's
//! way on a collision course, at a drawn place, angle, speed and time. A robot that does not
//! react to the obstacle meets it; only one that sees it coming and turns can pass.
//!
//! Two ways to aim the obstacle ([`Aim`]):
//! - `Straight`: at the straight start→target line, timed against a robot that drives it from the
//!   start. The obstacle is there from the start. A fixed detour dodges every such crossing (the
//!   detour meets the obstacle's track seconds away from the time the crossing was timed for), so
//!   this family does not demand reaction from a robot that does not drive straight.
//! - `Course`: at the robot's own course. At a drawn moment the obstacle comes into view, aimed at
//!   where the robot will be a drawn lead time later if it holds its course, and timed to reach
//!   that point within the collision window: whatever way the robot goes, holding its course
//!   after the obstacle appears collides with it.
//!
//! A crossing is a pure function of its draws: [`draw`] takes a fixed number of uniform numbers
//! from the stream it is given (the episode's environment stream in training, a held-out draw's
//! own stream in evaluation), so the same stream gives the same encounter.

use std::f64::consts::PI;

use rand::Rng;

use super::geometry::{wrap_angle, Arena, Shape, V2};
use super::mover::{Motion, Mover};
use super::robot::Pose;
use super::world::World;

/// How the obstacle is aimed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Aim {
    /// At the straight start→target line: its track crosses the line at a fraction of the way
    /// (uniform in this range) when a robot driving the line from the start would get there.
    Straight {
        /// Range `(lo, hi)` of the crossing point's position along start→target, as a fraction
        /// of the way (0 = start, 1 = target).
        fraction: (f64, f64),
    },
    /// At the robot's own course: it comes into view `appear` s into the episode (uniform in this
    /// range), aimed at the point the robot reaches `lead` s later (uniform) if it holds its
    /// course.
    Course {
        /// Range `(lo, hi)` of the episode time (s) at which the mover comes into view (or the
        /// earliest time it may, if the robot's course is not clear then).
        appear: (f64, f64),
        /// Range `(lo, hi)` of the lead time (s): how far ahead on the robot's course, in
        /// seconds of driving, the aimed point lies.
        lead: (f64, f64),
    },
}

/// The family: ranges the draws come from and the bodies involved. Validated by the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossingConfig {
    /// What the mover is aimed at, with the range of where or when.
    pub aim: Aim,
    /// The angle between the mover's heading and the robot's direction (the start→target line,
    /// or its course) in rad: uniform in this range, on a side (left or right) drawn with equal
    /// odds. π/2 is a perpendicular crossing, below it the mover goes the robot's way, above it
    /// comes toward it.
    pub angle: (f64, f64),
    /// The mover's speed (m/s): uniform in this range.
    pub speed: (f64, f64),
    /// The mover reaches the aimed point δ seconds after the robot would, δ uniform in
    /// ±`timing` × the half-width of the window of δ in which the two collide
    /// ([`collision_window`]): `timing` < 1 puts every draw on a collision course.
    pub timing: f64,
    /// The mover's disc radius (m).
    pub radius: f64,
}

/// The robot the crossings are aimed at: one that drives the straight line from `start` to
/// `target` at constant `speed` (what `Aim::Straight` times its movers against).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StraightDrive {
    /// The robot's start position (m, world frame).
    pub start: V2,
    /// The target's position (m, world frame).
    pub target: V2,
    /// Forward speed (m/s).
    pub speed: f64,
    /// The robot's disc radius (m).
    pub radius: f64,
}

/// The half-width (s) of the window of arrival offsets δ in which a mover crossing the line of a
/// robot at `angle` collides with it, both at constant velocity: the robot at `robot_speed` along
/// the line, the mover at `mover_speed`. With s the time from the robot's passage of the crossing
/// point, their separation is s·a + δ·v·m̂ with a = robot velocity − mover velocity, so its
/// minimum over s is |δ|·v·|m̂ × ê|·u / |a| (u the robot's speed, ê its direction); the discs
/// touch when that is at most `contact` (the sum of the radii).
///
/// `angle` is in rad, between the two headings (π/2 perpendicular); speeds in m/s, `contact`
/// in m, the result in s. At `angle` 0 or π (parallel tracks) the window is infinite or NaN.
///
/// ```
/// use qavoid::sim::crossing::collision_window;
///
/// // Perpendicular, robot 0.3 m/s, mover 0.15 m/s, radii 0.15 + 0.15: |a| = √(0.09 + 0.0225)
/// // = 0.335410 m/s, so the half-width is 0.3 · 0.335410 / (0.3 · 0.15) = √5 = 2.236068 s.
/// let w = collision_window(0.3, 0.15, std::f64::consts::FRAC_PI_2, 0.3);
/// assert!((w - 5f64.sqrt()).abs() < 1e-12);
/// ```
pub fn collision_window(robot_speed: f64, mover_speed: f64, angle: f64, contact: f64) -> f64 {
    let (u, v) = (robot_speed, mover_speed);
    let (sin, cos) = crate::num::sin_cos(angle);
    let a = (u * u + v * v - 2.0 * u * v * cos).sqrt();
    contact * a / (u * v * sin)
}

fn uniform(rng: &mut impl Rng, (lo, hi): (f64, f64)) -> f64 {
    let u: f64 = rng.random();
    lo + (hi - lo) * u
}

/// One drawn crossing: where and when (by its aim), from which side, at what angle and speed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Crossing {
    /// `Straight`: the fraction of the way at which the track crosses the line. `Course`: the
    /// time the mover comes into view (s).
    pub at: f64,
    /// `Course`: the lead time (s) to the aimed point; `Straight`: 0.
    pub lead: f64,
    /// +1 when the mover heads to the robot's left (it comes from the right), −1 otherwise: its
    /// heading is the robot's direction plus `side · angle`.
    pub side: f64,
    /// Angle between the mover's heading and the robot's direction (rad), in (0, π).
    pub angle: f64,
    /// Speed (m/s).
    pub speed: f64,
    /// The arrival offset δ as a fraction of the collision window's half-width (positive: the
    /// mover arrives after the robot), in [−timing, timing] of the config.
    pub timing: f64,
    /// The mover's radius (m).
    pub radius: f64,
}

/// Draws one crossing: exactly six uniform numbers from `rng` (`Straight` draws no lead but
/// takes the number all the same, so both aims advance a stream alike), in the order: place or
/// time, lead, side, angle, speed, timing.
///
/// ```
/// use qavoid::sim::crossing::{draw, Aim, CrossingConfig};
/// use rand::SeedableRng;
///
/// let cfg = CrossingConfig {
///     aim: Aim::Straight { fraction: (0.3, 0.7) },
///     angle: (1.0, 2.0),
///     speed: (0.1, 0.2),
///     timing: 0.8,
///     radius: 0.15,
/// };
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
/// let c = draw(&cfg, &mut rng);
/// assert!((0.3..=0.7).contains(&c.at) && c.lead == 0.0);
/// assert!((1.0..=2.0).contains(&c.angle) && (0.1..=0.2).contains(&c.speed));
/// assert!(c.timing.abs() <= 0.8 && (c.side == 1.0 || c.side == -1.0));
/// // The same stream state gives the same crossing.
/// assert_eq!(c, draw(&cfg, &mut rand_chacha::ChaCha8Rng::seed_from_u64(3)));
/// ```
pub fn draw(cfg: &CrossingConfig, rng: &mut impl Rng) -> Crossing {
    let (at, lead) = match cfg.aim {
        Aim::Straight { fraction } => {
            let at = uniform(rng, fraction);
            let _: f64 = rng.random();
            (at, 0.0)
        }
        Aim::Course { appear, lead } => (uniform(rng, appear), uniform(rng, lead)),
    };
    let side = if rng.random::<f64>() < 0.5 { 1.0 } else { -1.0 };
    let angle = uniform(rng, cfg.angle);
    let speed = uniform(rng, cfg.speed);
    let timing = cfg.timing * (2.0 * rng.random::<f64>() - 1.0);
    Crossing { at, lead, side, angle, speed, timing, radius: cfg.radius }
}

impl Crossing {
    /// The half-width of this crossing's collision window (s) for a robot of `robot_speed` (m/s)
    /// and `robot_radius` (m): [`collision_window`] with this crossing's speed, angle and the sum
    /// of the two radii.
    pub fn window(&self, robot_speed: f64, robot_radius: f64) -> f64 {
        collision_window(robot_speed, self.speed, self.angle, robot_radius + self.radius)
    }

    /// The mover that reaches `point` `arrival` seconds into the episode heading at `heading`:
    /// a straight mover whose motion clock reads 0 there. Before that it came along its track
    /// from the wall behind it (where it waited, if it would have been further back), after it
    /// drives on until the wall ahead.
    fn mover_through(&self, point: V2, heading: f64, arrival: f64) -> Mover {
        Mover {
            radius: self.radius,
            speed: self.speed,
            motion: Motion::Straight { start: point, heading },
            phase_jitter: 0.0,
            phase_offset: -arrival,
        }
    }

    /// `Straight`: the mover, there from the episode's start, whose track crosses the straight
    /// line at fraction `at` when `drive` gets there, plus the drawn offset
    /// (`timing × window`, s). Its `phase_offset` is minus that arrival time, so with zero
    /// `phase_jitter` the episode's phase is exactly that offset (set by `Env::reset`; note that
    /// `Env::new` starts every mover at phase 0 until the first reset). Nothing here checks the
    /// track for obstacles: see [`check`].
    pub fn straight_mover(&self, drive: &StraightDrive) -> Mover {
        let way = drive.target - drive.start;
        let point = drive.start + way * self.at;
        let heading = wrap_angle(way.angle() + self.side * self.angle);
        let offset = self.timing * self.window(drive.speed, drive.radius);
        self.mover_through(point, heading, way.norm() * self.at / drive.speed + offset)
    }

    /// `Course`: the mover that comes into view now (`time`, s) against a robot at `pose`
    /// driving at `speed`: aimed at the point `lead` s ahead on the robot's course, reaching it
    /// `lead` s from now plus the drawn offset. `None` when that point or the mover's track there
    /// is not clear (within the walls, off every obstacle by the two radii): the robot is then
    /// heading for something, and the mover comes once its course is clear.
    pub fn course_mover(
        &self,
        pose: Pose,
        speed: f64,
        radius: f64,
        time: f64,
        world: &World,
    ) -> Option<Mover> {
        let ahead = V2::from_angle(pose.heading);
        let point = pose.pos + ahead * (speed * self.lead);
        let heading = wrap_angle(pose.heading + self.side * self.angle);
        let offset = self.timing * self.window(speed, radius);
        if world.clearance(point) <= radius + self.radius {
            return None;
        }
        let mover = self.mover_through(point, heading, time + self.lead + offset);
        // Its track from where it appears to where it stops, clear of the static obstacles.
        let from = mover.state(&world.arena, time + mover.phase_offset).pos;
        let to = mover.state(&world.arena, 1e9).pos;
        world.obstacles.iter().all(|o| o.segment_distance(from, to) > self.radius).then_some(mover)
    }
}

/// The distance from `p` to the line through `a` along `dir` (a unit vector).
fn line_distance(p: V2, a: V2, dir: V2) -> f64 {
    (p - a).cross(dir).abs()
}

/// Grid steps per range when [`check`] scans the family's tracks (`CHECK_STEPS + 1` points per
/// range, both ends included).
pub const CHECK_STEPS: usize = 256;

/// What makes a family unusable: a track that could run into something. The error describes the
/// first grid point of [`check`]'s scan that fails: fractions ascending, then side +1 before −1,
/// then angles ascending; at each fraction the wall first, and at each track the obstacles in
/// order, then the start, then the target.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CrossingError {
    /// A track line passes too near a static obstacle: within the mover's radius plus the scan's
    /// slack.
    #[error("a crossing track (fraction {fraction:.3}, angle {angle_deg:.1}°) passes within {gap:.3} m of static obstacle {obstacle}, less than the mover's radius")]
    Obstacle {
        /// The crossing point's fraction of the start→target way.
        fraction: f64,
        /// The crossing angle, in degrees (for the message).
        angle_deg: f64,
        /// Index of the obstacle in the `obstacles` slice given to [`check`].
        obstacle: usize,
        /// Distance (m) between the obstacle and the track line.
        gap: f64,
    },
    /// A track line passes too near the robot's start: within the mover's plus the robot's radius
    /// plus the scan's slack.
    #[error("a crossing track (fraction {fraction:.3}, angle {angle_deg:.1}°) passes within {gap:.3} m of the robot's start, so the mover could start on the robot")]
    Start {
        /// The crossing point's fraction of the start→target way.
        fraction: f64,
        /// The crossing angle, in degrees.
        angle_deg: f64,
        /// Distance (m) from the robot's start to the track line.
        gap: f64,
    },
    /// A track line passes too near the target: within the two radii plus the goal radius plus
    /// the scan's slack.
    #[error("a crossing track (fraction {fraction:.3}, angle {angle_deg:.1}°) passes within {gap:.3} m of the target, so the mover could park on it")]
    Target {
        /// The crossing point's fraction of the start→target way.
        fraction: f64,
        /// The crossing angle, in degrees.
        angle_deg: f64,
        /// Distance (m) from the target to the track line.
        gap: f64,
    },
    /// A crossing point lies too near a wall for the mover's disc to pass there.
    #[error("the crossing point at fraction {fraction:.3} lies within {gap:.3} m of a wall: the mover cannot pass there")]
    Wall {
        /// The crossing point's fraction of the start→target way.
        fraction: f64,
        /// The crossing point's distance (m) to the nearest wall (its clearance, not net of the
        /// mover's radius).
        gap: f64,
    },
}

/// Checks that no draw of a `Straight` family can give a mover that runs into a static obstacle,
/// starts on the robot or parks on the target (a `Course` mover is checked as it comes into view,
/// [`Crossing::course_mover`]): every track line (any fraction, angle and side) must keep
/// the mover's disc off every obstacle, off the robot's start disc and off the goal disc (plus
/// the robot's radius), and the crossing point must leave the mover room from the walls. The
/// ranges are scanned on a grid of [`CHECK_STEPS`] points each, and each scanned distance must
/// clear its bound by the most the distance can change between grid points (a point-to-line
/// distance moves by at most the fraction step times the way's length, and by at most the angle
/// step times the point's distance from the crossing), so that a pass holds for every draw.
pub fn check(
    cfg: &CrossingConfig,
    drive: &StraightDrive,
    arena: &Arena,
    obstacles: &[Shape],
    goal_radius: f64,
) -> Result<(), CrossingError> {
    let Aim::Straight { fraction: range } = cfg.aim else {
        return Ok(());
    };
    let way = (drive.target - drive.start).norm();
    let diagonal = crate::num::hypot(arena.width, arena.height);
    let n = CHECK_STEPS;
    let step = |(lo, hi): (f64, f64)| (hi - lo) / n as f64;
    let (df, da) = (step(range), step(cfg.angle));
    // Half a grid step each way: the slack by which a distance between grid points can differ.
    let slack = 0.5 * (df * way + da * diagonal);
    for i in 0..=n {
        let fraction = range.0 + df * i as f64;
        let x = drive.start + (drive.target - drive.start) * fraction;
        let wall_gap = arena.clearance(x) - cfg.radius;
        if wall_gap < 0.5 * df * way {
            return Err(CrossingError::Wall { fraction, gap: arena.clearance(x) });
        }
        for side in [1.0, -1.0] {
            for j in 0..=n {
                let angle = cfg.angle.0 + da * j as f64;
                let dir = V2::from_angle((drive.target - drive.start).angle() + side * angle);
                let angle_deg = angle * 180.0 / PI;
                for (k, o) in obstacles.iter().enumerate() {
                    let gap = shape_line_distance(o, x, dir, diagonal);
                    if gap - cfg.radius <= slack {
                        return Err(CrossingError::Obstacle { fraction, angle_deg, obstacle: k, gap });
                    }
                }
                let gap = line_distance(drive.start, x, dir);
                if gap - cfg.radius - drive.radius <= slack {
                    return Err(CrossingError::Start { fraction, angle_deg, gap });
                }
                let gap = line_distance(drive.target, x, dir);
                if gap - cfg.radius - drive.radius - goal_radius <= slack {
                    return Err(CrossingError::Target { fraction, angle_deg, gap });
                }
            }
        }
    }
    Ok(())
}

/// The distance between a shape and the line through `a` along `dir` (0 when they meet): the
/// segment of that line across the arena (`reach` each way) against the shape.
fn shape_line_distance(shape: &Shape, a: V2, dir: V2, reach: f64) -> f64 {
    shape.segment_distance(a - dir * reach, a + dir * reach)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::FRAC_PI_2;

    const ARENA: Arena = Arena { width: 10.0, height: 8.0 };

    fn drive() -> StraightDrive {
        StraightDrive { start: V2::new(1.0, 4.0), target: V2::new(9.0, 4.0), speed: 0.3, radius: 0.15 }
    }

    fn cfg(aim: Aim) -> CrossingConfig {
        CrossingConfig {
            aim,
            angle: (FRAC_PI_2 * 0.5, FRAC_PI_2 * 1.5),
            speed: (0.1, 0.2),
            timing: 0.8,
            radius: 0.15,
        }
    }

    fn straight() -> Aim {
        Aim::Straight { fraction: (0.3, 0.7) }
    }

    fn crossing(at: f64, lead: f64, timing: f64) -> Crossing {
        Crossing { at, lead, side: 1.0, angle: FRAC_PI_2, speed: 0.15, timing, radius: 0.15 }
    }

    #[test]
    fn collision_window_hand_computed() {
        // Perpendicular, robot 0.3 m/s, mover 0.15 m/s, contact 0.3 m: |a| = √(0.09 + 0.0225) =
        // 0.335410, so the window is 0.3 · 0.335410 / (0.3 · 0.15) = 2.236068 s (= √5).
        let w = collision_window(0.3, 0.15, FRAC_PI_2, 0.3);
        assert!((w - 5f64.sqrt()).abs() < 1e-12, "{w}");
        // At the window's edge the closest approach is exactly the contact distance: check by
        // brute force over the relative motion.
        let (u, v) = (0.3, 0.15);
        let sep = |s: f64, delta: f64| (V2::new(u * s, 0.0) - V2::new(0.0, v * (s - delta))).norm();
        let min =
            |delta: f64| (0..200_000).map(|k| sep(-50.0 + k as f64 * 5e-4, delta)).fold(f64::MAX, f64::min);
        assert!((min(w) - 0.3).abs() < 1e-6, "{}", min(w));
        assert!(min(0.9 * w) < 0.3 && min(1.1 * w) > 0.3);
    }

    #[test]
    fn a_draw_takes_six_numbers_and_lands_in_its_ranges() {
        for aim in [straight(), Aim::Course { appear: (2.0, 12.0), lead: (4.0, 8.0) }] {
            let c = cfg(aim);
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let mut probe = rng.clone();
            let x = draw(&c, &mut rng);
            for _ in 0..6 {
                let _: f64 = probe.random();
            }
            assert_eq!(rng, probe, "exactly six draws");
            match aim {
                Aim::Straight { .. } => assert!((0.3..=0.7).contains(&x.at) && x.lead == 0.0),
                Aim::Course { .. } => assert!((2.0..=12.0).contains(&x.at) && (4.0..=8.0).contains(&x.lead)),
            }
            assert!((c.angle.0..=c.angle.1).contains(&x.angle));
            assert!((0.1..=0.2).contains(&x.speed));
            assert!(x.timing.abs() <= 0.8);
            assert!(x.side == 1.0 || x.side == -1.0);
        }
    }

    #[test]
    fn a_straight_mover_reaches_the_crossing_point_on_time() {
        let c = Crossing { at: 0.5, ..crossing(0.0, 0.0, 1.0 / 5f64.sqrt()) };
        let m = c.straight_mover(&drive());
        // The robot passes (5, 4) after 4 m, 13.333 s; the mover one second later (timing · the
        // √5 s window), heading north (it comes from the right of a robot driving east).
        let t = 4.0 / 0.3 + 1.0;
        let p = m.state(&ARENA, t + m.phase_offset).pos;
        assert!((p - V2::new(5.0, 4.0)).norm() < 1e-12, "{p:?}");
        assert!((m.state(&ARENA, m.phase_offset).heading - FRAC_PI_2).abs() < 1e-12);
        // At the episode's start it is 14.333 s · 0.15 = 2.15 m back along its track: (5, 1.85).
        let p0 = m.state(&ARENA, m.phase_offset).pos;
        assert!((p0 - V2::new(5.0, 1.85)).norm() < 1e-12, "{p0:?}");
    }

    #[test]
    fn a_course_mover_is_aimed_at_the_robots_course() {
        let world = World { arena: ARENA, obstacles: vec![] };
        // The robot at (3, 2) heading 45° at 0.3 m/s; 5 s ahead it is at (3, 2) + 1.5·(cos, sin)
        // 45° = (4.06066, 3.06066). The mover heads 45° + 90° = 135° and gets there at
        // t = 10 + 5 + 0 (timing 0).
        let pose = Pose { pos: V2::new(3.0, 2.0), heading: FRAC_PI_2 / 2.0 };
        let c = crossing(10.0, 5.0, 0.0);
        let m = c.course_mover(pose, 0.3, 0.15, 10.0, &world).expect("clear");
        let aim = V2::new(3.0 + 1.5 / 2f64.sqrt(), 2.0 + 1.5 / 2f64.sqrt());
        assert!((m.state(&ARENA, 15.0 + m.phase_offset).pos - aim).norm() < 1e-12);
        assert!((m.state(&ARENA, 12.0 + m.phase_offset).heading - 3.0 * FRAC_PI_2 / 2.0).abs() < 1e-12);
        // It appears 5 s · 0.15 = 0.75 m back along its track.
        let p = m.state(&ARENA, 10.0 + m.phase_offset).pos;
        assert!(((aim - p).norm() - 0.75).abs() < 1e-12);
        // Aimed into a wall (the robot heading for it), it waits.
        let wall = Pose { pos: V2::new(9.5, 4.0), heading: 0.0 };
        assert!(c.course_mover(wall, 0.3, 0.15, 10.0, &world).is_none());
        // A track through an obstacle: not yet.
        let blocked = World {
            arena: ARENA,
            obstacles: vec![Shape::Circle { center: aim + V2::new(-1.0, 1.0), radius: 0.2 }],
        };
        assert!(c.course_mover(pose, 0.3, 0.15, 10.0, &blocked).is_none());
    }

    #[test]
    fn the_check_refuses_tracks_into_obstacles_the_start_or_the_target() {
        let d = drive();
        assert_eq!(check(&cfg(straight()), &d, &ARENA, &[], 0.3), Ok(()));
        // A circle beside the way, which some steep track passes through.
        let o = [Shape::Circle { center: V2::new(5.0, 6.0), radius: 0.3 }];
        assert!(matches!(
            check(&cfg(straight()), &d, &ARENA, &o, 0.3),
            Err(CrossingError::Obstacle { obstacle: 0, .. })
        ));
        // Shallow angles from a crossing near the start run back through the robot's start.
        let shallow = CrossingConfig {
            aim: Aim::Straight { fraction: (0.1, 0.2) },
            angle: (0.05, 0.2),
            ..cfg(straight())
        };
        assert!(matches!(check(&shallow, &d, &ARENA, &[], 0.3), Err(CrossingError::Start { .. })));
        let near_target = CrossingConfig { aim: Aim::Straight { fraction: (0.8, 0.9) }, ..shallow };
        assert!(matches!(check(&near_target, &d, &ARENA, &[], 0.3), Err(CrossingError::Target { .. })));
    }
}
