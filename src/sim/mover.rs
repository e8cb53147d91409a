//! Moving obstacles: discs whose position is a closed-form function of time, so motion is exact,
//! free of integration drift, and deterministic given the episode's start phase.
//!
//! The paper's dynamic obstacle (§II.A, Fig. 3; §IV, Fig. 8) is another robot "moving forward at a
//! small speed", seen by the camera as its distance d_rd, its direction of motion relative to the
//! robot's θ_rd and its speed v_do. [`MoverState`] is what the camera reads; [`relative_heading`]
//! gives θ_rd. Movers do not collide with static obstacles or with each other: only the walls
//! stop (`Straight`) or reflect (`Bounce`) them.

use super::geometry::{wrap_angle, Arena, V2};
use crate::lane::Lane;

/// How a moving obstacle moves.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// The paper's case, another robot "moving forward at a small speed": a straight line from
    /// `start` along `heading` until its disc touches a wall, where it stops. At negative times
    /// (an episode whose phase starts before the motion) it is on the same line behind `start`,
    /// waiting at the wall behind it if it would be further back than that.
    Straight {
        /// Centre of the disc at motion time 0 (m, world frame).
        start: V2,
        /// Direction of travel (rad, world frame, counter-clockwise from +x).
        heading: f64,
    },
    /// Constant velocity from `start` along `heading`, reflecting off the walls (the disc's
    /// surface, not its centre, bounces at the wall; each axis folds independently, like a
    /// billiard ball).
    Bounce {
        /// Centre of the disc at motion time 0 (m, world frame); expected at least the radius from
        /// every wall.
        start: V2,
        /// Direction of travel at motion time 0 (rad, world frame).
        heading: f64,
    },
    /// A closed loop through `points` (back to the first) at constant speed, from `points[0]`.
    /// Walls are ignored: the points are expected to keep the disc inside the arena.
    Waypoints {
        /// The loop's corners (m, world frame), visited in order; the last connects back to the
        /// first. Must not be empty ([`Mover::state`] panics on an empty list).
        points: Vec<V2>,
    },
}

/// A moving disc.
///
/// ```
/// use qavoid::sim::geometry::{Arena, V2};
/// use qavoid::sim::mover::{Motion, Mover};
///
/// let arena = Arena { width: 10.0, height: 8.0 };
/// // From (5, 2) northwards at 0.2 m/s, disc radius 0.15.
/// let m = Mover {
///     radius: 0.15,
///     speed: 0.2,
///     motion: Motion::Straight { start: V2::new(5.0, 2.0), heading: std::f64::consts::FRAC_PI_2 },
///     phase_jitter: 0.0,
///     phase_offset: 0.0,
/// };
/// // After 10 s it has covered 2 m.
/// let s = m.state(&arena, 10.0);
/// assert!((s.pos.y - 4.0).abs() < 1e-12 && s.speed == 0.2);
/// // Its disc meets the top wall when the centre is at y = 8 − 0.15: it stops there, speed 0.
/// let s = m.state(&arena, 100.0);
/// assert!((s.pos.y - 7.85).abs() < 1e-12 && s.speed == 0.0);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Mover {
    /// Radius of the disc (m): collisions with the robot and the stops at the walls use it.
    pub radius: f64,
    /// m/s along the motion.
    pub speed: f64,
    /// The path the disc's centre follows, as a function of motion time.
    pub motion: Motion,
    /// Each episode starts the motion at a phase drawn uniformly from [−jitter, +jitter] seconds
    /// (by `Env::reset`, one draw per mover).
    pub phase_jitter: f64,
    /// Added to every episode's phase (s): the motion's clock reads `phase_offset` (plus the drawn
    /// jitter) when the episode starts. 0 for the movers of an experiment file; a crossing
    /// encounter (`sim::crossing`) uses it to time its arrival.
    pub phase_offset: f64,
}

/// Where a mover is and how it moves at one instant: what the camera sees (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoverState {
    /// Centre of the disc (m, world frame).
    pub pos: V2,
    /// Direction of motion (rad, world frame): a `Straight` mover reports its configured
    /// `heading` as given (not wrapped); `Bounce` and `Waypoints` the `V2::angle` of the
    /// velocity, in (−π, π]. Kept after a straight mover stops.
    pub heading: f64,
    /// Current speed v_do (m/s): the configured speed while moving, 0 once a straight mover has
    /// stopped at a wall (or waits at the wall behind it).
    pub speed: f64,
}

/// Distance the disc can travel from `start` along `dir` before it touches a wall.
fn travel_to_wall(arena: &Arena, start: V2, dir: V2, radius: f64) -> f64 {
    let walls = [
        (V2::new(1.0, 0.0), arena.width - start.x),
        (V2::new(-1.0, 0.0), start.x),
        (V2::new(0.0, 1.0), arena.height - start.y),
        (V2::new(0.0, -1.0), start.y),
    ];
    walls
        .iter()
        .filter(|(n, _)| dir.dot(*n) > 0.0)
        .map(|&(n, d)| ((d - radius) / dir.dot(n)).max(0.0))
        .fold(f64::INFINITY, f64::min)
}

/// Reflects the free coordinate `u` (start offset plus travel) into [lo, hi]; returns the
/// position and the sign of the velocity there.
fn fold(lo: f64, hi: f64, start: f64, travel: f64) -> (f64, f64) {
    let len = hi - lo;
    if len <= 0.0 {
        return (lo, 1.0);
    }
    let m = (start - lo + travel).rem_euclid(2.0 * len);
    if m <= len {
        (lo + m, 1.0)
    } else {
        (lo + 2.0 * len - m, -1.0)
    }
}

impl Mover {
    /// The mover's state at motion time `t` (s; may be negative, which runs the motion backward
    /// from its start for a straight or bouncing mover, and around the loop for waypoints).
    /// The environment passes episode time plus the episode's phase. It is
    /// `self.track(arena).state(t)`; a caller asking for many times keeps the [`Track`].
    ///
    /// A `Waypoints` loop whose points all coincide stays at `points[0]` with speed 0.
    ///
    /// # Panics
    ///
    /// For `Motion::Waypoints` with no points (indexing `points[0]`).
    pub fn state(&self, arena: &Arena, t: f64) -> MoverState {
        self.track(arena).state(t)
    }

    /// The mover's motion in `arena` with what does not change in time worked out once: the
    /// direction's cosine and sine, how far it can go before a wall stops it, the segments'
    /// lengths. See [`Mover::state`] (this panics as it does).
    pub fn track(&self, arena: &Arena) -> Track {
        let path = match &self.motion {
            &Motion::Straight { start, heading } => {
                let dir = V2::from_angle(heading);
                let max = travel_to_wall(arena, start, dir, self.radius);
                // Before its start (negative time) it came along the same line, from no further
                // back than the wall behind it, where it waited.
                let min = -travel_to_wall(arena, start, -dir, self.radius);
                Path::Straight { start, heading, dir, min, max }
            }
            &Motion::Bounce { start, heading } => {
                let r = self.radius;
                let (lo, hi) = (V2::new(r, r), V2::new(arena.width - r, arena.height - r));
                Path::Bounce { start, dir: V2::from_angle(heading), lo, hi }
            }
            Motion::Waypoints { points } => {
                let n = points.len();
                let lengths: Vec<f64> = (0..n).map(|i| (points[(i + 1) % n] - points[i]).norm()).collect();
                // The last segment of positive length takes whatever the walk leaves: `rest −=
                // len` rounds differently from the perimeter's sum, so a time a few ulps short of
                // a lap can be left over after every other segment.
                match (0..n).rev().find(|&i| lengths[i] > 0.0) {
                    None => Path::Still { at: points[0] },
                    Some(last) => {
                        let perimeter = lengths.iter().copied().sum();
                        Path::Waypoints { points: points.clone(), lengths, perimeter, last }
                    }
                }
            }
        };
        Track { speed: self.speed, path }
    }
}

/// A mover's motion with its time-invariant parts computed ([`Mover::track`]): an environment
/// keeps one per mover and asks it for the mover's state every substep.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    speed: f64,
    path: Path,
}

/// The motions of [`Motion`], prepared.
#[derive(Clone, Debug, PartialEq)]
enum Path {
    /// Along the unit `dir` of `heading`, its travel clamped to `[min, max]` (the walls).
    Straight { start: V2, heading: f64, dir: V2, min: f64, max: f64 },
    /// Along the unit `dir`, each coordinate folded into `[lo, hi]` (the walls, less the radius).
    Bounce { start: V2, dir: V2, lo: V2, hi: V2 },
    /// Around the loop of `points`; `lengths[i]` is segment i's (to the next point, the last
    /// back to the first), `last` the last segment of positive length.
    Waypoints { points: Vec<V2>, lengths: Vec<f64>, perimeter: f64, last: usize },
    /// A loop whose points all coincide: still at `at`.
    Still { at: V2 },
}

/// Where a mover heads: an angle known already, or the direction whose angle it is (computed
/// only for a caller that asks: the gaps need the position alone).
enum Heading {
    Angle(f64),
    Along(V2),
}

impl Track {
    /// The mover's state at motion time `t` ([`Mover::state`]).
    pub fn state(&self, t: f64) -> MoverState {
        let (pos, heading, speed) = self.at(t);
        let heading = match heading {
            Heading::Angle(a) => a,
            Heading::Along(v) => v.angle(),
        };
        MoverState { pos, heading, speed }
    }

    /// The mover's position at motion time `t`: `self.state(t).pos`, without its heading.
    pub fn position(&self, t: f64) -> V2 {
        self.at(t).0
    }

    /// The motion, when the track is straight ([`straight_at`] gives its position).
    pub(crate) fn straight(&self) -> Option<Straight> {
        match self.path {
            Path::Straight { start, dir, min, max, .. } => {
                Some(Straight { start, dir, min, max, speed: self.speed })
            }
            _ => None,
        }
    }

    /// Position, heading and speed at motion time `t`.
    fn at(&self, t: f64) -> (V2, Heading, f64) {
        let s = self.speed * t;
        match &self.path {
            &Path::Straight { start, heading, dir, min, max } => {
                let stopped = s >= max || s <= min;
                let at = straight_at(&Straight { start, dir, min, max, speed: self.speed }, t);
                (at, Heading::Angle(heading), if stopped { 0.0 } else { self.speed })
            }
            &Path::Bounce { start, dir, lo, hi } => {
                let (x, sx) = fold(lo.x, hi.x, start.x, s * dir.x);
                let (y, sy) = fold(lo.y, hi.y, start.y, s * dir.y);
                (V2::new(x, y), Heading::Along(V2::new(sx * dir.x, sy * dir.y)), self.speed)
            }
            Path::Waypoints { points, lengths, perimeter, last } => {
                let n = points.len();
                let mut rest = s.rem_euclid(*perimeter);
                for (i, &len) in lengths.iter().enumerate() {
                    let (a, b) = (points[i], points[(i + 1) % n]);
                    if len > 0.0 && (rest <= len || i == *last) {
                        return (a + (b - a) * (rest / len).min(1.0), Heading::Along(b - a), self.speed);
                    }
                    rest -= len;
                }
                unreachable!("the last segment of positive length returns")
            }
            &Path::Still { at } => (at, Heading::Angle(0.0), 0.0),
        }
    }
}

/// A straight track's motion, in lanes or not: along the unit `dir` from `start` at `speed`, its
/// travel clamped to `[min, max]` (the walls behind and ahead).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Straight<L = f64> {
    pub start: V2<L>,
    pub dir: V2<L>,
    pub min: L,
    pub max: L,
    pub speed: L,
}

/// Where a straight track is at motion time `t`: `start + dir·clamp(speed·t, min, max)`, the same
/// rounding in every lane as alone (the movers of walks in lanes, `sim::movers`).
#[inline(always)]
pub(crate) fn straight_at<L: Lane>(track: &Straight<L>, t: L) -> V2<L> {
    let s = track.speed * t;
    // f64::clamp's order: below `min` first, then above `max`.
    let travel = L::select(s.lt(track.min), track.min, L::select(s.gt(track.max), track.max, s));
    track.start + track.dir * travel
}

/// θ_rd (§II.A, Fig. 3): the angle from the robot's heading (rad, world frame) to the mover's
/// direction of motion, wrapped to (−π, π]; positive when the mover's direction of motion is
/// counter-clockwise of (to the left of) the robot's heading. 0: both head the same way; π:
/// opposite ways. θ_rd says nothing about where the mover is (that is its bearing,
/// `SeenMover::bearing` in `sim::env`).
///
/// ```
/// use qavoid::sim::geometry::V2;
/// use qavoid::sim::mover::{relative_heading, MoverState};
/// use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
///
/// let north = MoverState { pos: V2::new(0.0, 0.0), heading: FRAC_PI_2, speed: 0.1 };
/// // Robot heading 135°, mover heading 90°: the mover's course is 45° to the robot's right.
/// assert!((relative_heading(3.0 * FRAC_PI_4, &north) + FRAC_PI_4).abs() < 1e-12);
/// // Robot heading −135°: 90° − (−135°) = 225°, wrapped to −135°.
/// assert!((relative_heading(-3.0 * FRAC_PI_4, &north) + 3.0 * FRAC_PI_4).abs() < 1e-12);
/// ```
pub fn relative_heading(robot_heading: f64, mover: &MoverState) -> f64 {
    wrap_angle(mover.heading - robot_heading)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    const ARENA: Arena = Arena { width: 10.0, height: 8.0 };

    fn close(a: V2, x: f64, y: f64) {
        assert!((a.x - x).abs() < 1e-9 && (a.y - y).abs() < 1e-9, "{a:?} != ({x}, {y})");
    }

    #[test]
    fn straight_moves_then_stops_at_the_wall() {
        let m = Mover {
            radius: 0.15,
            speed: 0.2,
            motion: Motion::Straight { start: V2::new(5.0, 2.0), heading: FRAC_PI_2 },
            phase_jitter: 0.0,
            phase_offset: 0.0,
        };
        let s = m.state(&ARENA, 10.0);
        close(s.pos, 5.0, 4.0);
        assert_eq!(s.speed, 0.2);
        assert!((s.heading - FRAC_PI_2).abs() < 1e-12);
        // The disc touches the top wall when its centre is at 8 − 0.15: after 5.85 m, 29.25 s.
        let s = m.state(&ARENA, 100.0);
        close(s.pos, 5.0, 7.85);
        assert_eq!(s.speed, 0.0);
        // Negative time runs backward along the line, down to the wall behind (y = 0.15 after
        // 1.85 m, 9.25 s), where it waits.
        close(m.state(&ARENA, -5.0).pos, 5.0, 1.0);
        let s = m.state(&ARENA, -20.0);
        close(s.pos, 5.0, 0.15);
        assert_eq!(s.speed, 0.0);
    }

    #[test]
    fn bounce_reflects_off_walls() {
        // From (9, 4) heading +x at 1 m/s: the right wall (x = 9.85 for r = 0.15) after 0.85 s,
        // then back: at t = 2 the centre is at 9.85 − 1.15 = 8.7, moving −x.
        let m = Mover {
            radius: 0.15,
            speed: 1.0,
            motion: Motion::Bounce { start: V2::new(9.0, 4.0), heading: 0.0 },
            phase_jitter: 0.0,
            phase_offset: 0.0,
        };
        let s = m.state(&ARENA, 2.0);
        close(s.pos, 8.7, 4.0);
        assert!((s.heading.abs() - PI).abs() < 1e-12);
        // Diagonal at 45° from (1, 1): after √2·7 m it has moved (7, 7) unfolded; y folds off the
        // top wall (7.85): 1 + 7 = 8 → 7.85 − 0.15 = 7.7, moving down; x = 8.
        let d = Mover { motion: Motion::Bounce { start: V2::new(1.0, 1.0), heading: FRAC_PI_4 }, ..m };
        let s = d.state(&ARENA, 7.0 * 2f64.sqrt());
        close(s.pos, 8.0, 7.7);
        assert!((s.heading + FRAC_PI_4).abs() < 1e-12);
    }

    #[test]
    fn waypoints_loop() {
        // A 2 × 1 rectangle: perimeter 6.
        let m = Mover {
            radius: 0.1,
            speed: 1.0,
            motion: Motion::Waypoints {
                points: vec![V2::new(1.0, 1.0), V2::new(3.0, 1.0), V2::new(3.0, 2.0), V2::new(1.0, 2.0)],
            },
            phase_jitter: 0.0,
            phase_offset: 0.0,
        };
        close(m.state(&ARENA, 0.5).pos, 1.5, 1.0);
        let s = m.state(&ARENA, 2.5);
        close(s.pos, 3.0, 1.5);
        assert!((s.heading - FRAC_PI_2).abs() < 1e-12);
        close(m.state(&ARENA, 5.5).pos, 1.0, 1.5);
        close(m.state(&ARENA, 6.5).pos, 1.5, 1.0);
        close(m.state(&ARENA, -0.5).pos, 1.0, 1.5);
    }

    /// A time a few ulps short of a lap fell through the segment walk (heading 0, speed 0 at
    /// the first point): it is on the last segment, just short of its end.
    #[test]
    fn waypoints_at_the_end_of_a_lap() {
        let m = Mover {
            radius: 0.1,
            speed: 1.0,
            motion: Motion::Waypoints {
                points: vec![V2::new(1.0, 1.0), V2::new(2.0, 4.0), V2::new(3.0, 3.0)],
            },
            phase_jitter: 0.0,
            phase_offset: 0.0,
        };
        let t = 7.404918347287665; // one ulp below the perimeter √10 + √2 + √8
        let s = m.state(&ARENA, t);
        assert_eq!(s.speed, 1.0);
        // The last segment runs from (3, 3) back to (1, 1): heading −135°.
        assert!((s.heading + 3.0 * FRAC_PI_4).abs() < 1e-12, "{s:?}");
        close(s.pos, 1.0, 1.0);
        for k in -4..=4 {
            let t = t + f64::from(k) * 1e-15;
            let s = m.state(&ARENA, t);
            assert_eq!(s.speed, 1.0, "t = {t}");
            close(s.pos, 1.0, 1.0);
        }
    }

    /// A kept track's position is its state's, bit for bit, for every motion (a still loop
    /// included), at times before the start, inside a lap and far beyond a wall.
    #[test]
    fn a_tracks_position_is_its_states() {
        let motions = [
            Motion::Straight { start: V2::new(5.0, 2.0), heading: 0.7 },
            Motion::Bounce { start: V2::new(9.0, 4.0), heading: 2.9 },
            Motion::Waypoints { points: vec![V2::new(1.0, 1.0), V2::new(4.0, 1.5), V2::new(2.0, 6.0)] },
            Motion::Waypoints { points: vec![V2::new(3.0, 3.0), V2::new(3.0, 3.0)] },
        ];
        for motion in motions {
            let m = Mover { radius: 0.2, speed: 0.3, motion, phase_jitter: 0.0, phase_offset: 0.0 };
            let track = m.track(&ARENA);
            for k in -40..400 {
                let t = f64::from(k) * 0.37;
                let (p, a) = (track.position(t), track.state(t));
                assert_eq!((p.x.to_bits(), p.y.to_bits()), (a.pos.x.to_bits(), a.pos.y.to_bits()), "{t}");
            }
        }
    }

    #[test]
    fn relative_heading_hand_computed() {
        let s = MoverState { pos: V2::default(), heading: FRAC_PI_2, speed: 0.1 };
        assert!((relative_heading(0.0, &s) - FRAC_PI_2).abs() < 1e-12);
        // Robot heading 135°, obstacle moving at 90°: −45°.
        assert!((relative_heading(3.0 * FRAC_PI_4, &s) + FRAC_PI_4).abs() < 1e-12);
        // Robot heading −135°, obstacle at 90°: 225° → −135°.
        assert!((relative_heading(-3.0 * FRAC_PI_4, &s) + 3.0 * FRAC_PI_4).abs() < 1e-12);
    }
}
