//! Procedural scenarios: a seeded generator of layouts (static obstacles, start pose, target and
//! crossing movers) that keeps a draw only when a grid search shows the target can be reached.
//!
//! A layout is a pure function of (`GeneratorConfig`, layout seed): every draw comes from the one
//! stream `seed::stream(layout_seed, 0, Purpose::Layout)`, and rejected draws are consumed from
//! that same stream in sequence.
//!
//! One draw ("attempt") goes:
//! 1. start and target uniform in the arena shrunk by `robot_radius + margin`; the target is
//!    redrawn up to [`TARGET_REDRAWS`] times until it is `min_start_target` from the start;
//! 2. the start heading points at the target plus a uniform offset in [−π/2, π/2] (so the robot
//!    always starts facing the target's half-plane, but rarely straight at it);
//! 3. a uniform number of static circles and boxes, each placed uniformly where it lies wholly
//!    inside the arena, and redrawn while it covers the start or the goal disc;
//! 4. movers timed to cross the straight start→target line when a robot driving it would;
//! 5. rejection rules (see [`generate`]) and the solvability check ([`solvable`]).

use std::collections::VecDeque;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_3};

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::geometry::{point_segment_distance, wrap_angle, Arena, Shape, V2};
use super::mover::{Motion, Mover};
use super::robot::Pose;
use super::world::World;
use crate::seed::{stream, Purpose};

/// How many times one attempt redraws the target before the attempt fails.
pub const TARGET_REDRAWS: u32 = 32;
/// How many times one attempt redraws a static obstacle that covers the start or the goal disc
/// before the attempt fails. Redrawing the one obstacle (rather than the whole layout) keeps the
/// obstacle count uniform: rejecting whole layouts would favour the smaller counts.
pub const SHAPE_REDRAWS: u32 = 16;
/// Where a mover crosses the start→target line, as a fraction of the way from the start.
pub const CROSSING_FRACTION: (f64, f64) = (0.35, 0.65);
/// Angle between a mover's heading and the start→target direction (rad, either side): 60°–120°.
pub const CROSSING_ANGLE: (f64, f64) = (FRAC_PI_3, 2.0 * FRAC_PI_3);
/// Largest offset of the start heading from the direction of the target (rad): π/2.
pub const HEADING_SPREAD: f64 = FRAC_PI_2;
/// Share of `margin` the solvability path must keep from every obstacle, beyond the robot radius.
pub const PATH_MARGIN_FRACTION: f64 = 0.5;

/// What the generator draws from; every value is a named config knob (validated by the caller).
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratorConfig {
    /// The walled arena the layout lives in.
    pub arena: Arena,
    /// Radius of the robot's disc (m).
    pub robot_radius: f64,
    /// Inclusive range of the number of static obstacles.
    pub static_count: (u32, u32),
    /// Probability that a static obstacle is a box rather than a circle.
    pub rect_fraction: f64,
    /// Range of circle radii (m).
    pub circle_radius: (f64, f64),
    /// Range of box side lengths (m), each side drawn independently.
    pub rect_side: (f64, f64),
    /// Smallest straight-line distance between start and target (m).
    pub min_start_target: f64,
    /// Free space kept around the start and the target beyond the robot's radius (m), and around
    /// a mover's whole track from the robot's start. The solvability path keeps
    /// `PATH_MARGIN_FRACTION · margin` of it (see [`generate`]).
    pub margin: f64,
    /// Goal radius (m): the target disc.
    pub goal_radius: f64,
    /// Number of moving obstacles (0 or more).
    pub movers: u32,
    /// Radius of every mover's disc (m).
    pub mover_radius: f64,
    /// Speed of every mover (m/s).
    pub mover_speed: f64,
    /// Phase jitter of every mover (s), see [`Mover::phase_jitter`].
    pub mover_phase_jitter: f64,
    /// Robot forward speed (m/s), used to time the mover so it crosses the robot's straight way.
    pub robot_speed: f64,
    /// Cell size of the solvability grid (m).
    pub grid_cell: f64,
    /// Draws tried before giving up on a seed.
    pub max_attempts: u32,
}

/// One scenario: what [`generate`] draws, and what `Env::set_layout` installs (the comments on
/// the fields say what holds for generated layouts; `EnvConfig::layout` also builds one from a
/// configured environment, with whatever movers it has).
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Static obstacles (world frame); in generated layouts each lies wholly inside the arena.
    pub obstacles: Vec<Shape>,
    /// The robot's start pose.
    pub start: Pose,
    /// Centre of the goal disc.
    pub target: V2,
    /// Moving obstacles; in generated layouts each is a [`Motion::Straight`] crossing the
    /// start→target line, with `phase_offset` 0.
    pub movers: Vec<Mover>,
    /// A crossing aimed at the robot's course, which comes into view during the episode
    /// (`sim::crossing`); the generator makes none.
    pub encounter: Option<super::crossing::Crossing>,
    /// How many draws it took (1 = first draw was accepted; 1 for a layout not generated).
    pub attempts: u32,
}

/// No draw of a seed passed the rejection rules within `max_attempts`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("layout seed {seed}: no solvable layout in {attempts} draws")]
pub struct GenerateError {
    /// The layout seed that failed.
    pub seed: u64,
    /// Draws tried (the config's `max_attempts`; 0 when `max_attempts` is 0).
    pub attempts: u32,
}

/// The layout of `layout_seed`: the first draw, of up to `cfg.max_attempts`, that passes every
/// rule below. With `keep = robot_radius + margin`, a draw is rejected when:
/// - no target within [`TARGET_REDRAWS`] redraws lies `min_start_target` from the start, or a
///   range of the config is empty (so a bad config fails with [`GenerateError`], never panics);
/// - a static obstacle stays closer than `keep` to the start or than `goal_radius + keep` to the
///   target after [`SHAPE_REDRAWS`] redraws of that obstacle (obstacles never stick out of the
///   arena: each is placed uniformly where it fits);
/// - blocking rule: when `static_count.0 >= 1`, no static obstacle comes within `robot_radius`
///   of the straight start→target segment, i.e. driving straight would not collide and the layout
///   would not test avoidance (with `static_count.0 == 0` there is no such requirement);
/// - a mover's start or its crossing point is within `mover_radius` of a wall, its track (from
///   its position at time −`phase_jitter` to where it stops at a wall) passes within
///   `mover_radius` of a static obstacle, or within `robot_radius + mover_radius + margin` of the
///   robot's start (a stronger form of "its disc at start is clear of the robot": it holds for
///   every phase);
/// - the target is not reachable: [`solvable`] fails on the static obstacles plus each mover's
///   resting disc (the robot may wait for a passing mover, but not for a parked one), with the
///   robot inflated to `robot_radius + PATH_MARGIN_FRACTION · margin` so the path found keeps a
///   real gap rather than grazing obstacles.
///
/// Movers are not checked against each other.
pub fn generate(cfg: &GeneratorConfig, layout_seed: u64) -> Result<Layout, GenerateError> {
    let mut rng = stream(layout_seed, 0, Purpose::Layout);
    for attempt in 1..=cfg.max_attempts {
        if let Some(layout) = draw(cfg, &mut rng) {
            return Ok(Layout { attempts: attempt, ..layout });
        }
    }
    Err(GenerateError { seed: layout_seed, attempts: cfg.max_attempts })
}

/// Whether the robot's disc (`robot_radius`) can get from `start` to `target` through grid cell
/// centres. The grid covers the arena with square cells of side `cell`; a cell is free when the
/// world's clearance at its centre exceeds `robot_radius`; the search is a breadth-first search
/// over 4-connected free cells from the start's cell to the target's cell (false when either is
/// blocked, outside the arena, or `cell` is not positive).
///
/// Conservative: clearance is 1-Lipschitz, so along the polyline joining adjacent free centres
/// (`cell` apart) it stays above `robot_radius − cell/2`; a `true` certifies a path for a disc of
/// that radius. A `false` may miss passages narrower than the grid resolves. Memory and time grow
/// as (width/cell)·(height/cell).
///
/// ```
/// use qavoid::sim::geometry::{Arena, Shape, V2};
/// use qavoid::sim::layout::solvable;
/// use qavoid::sim::world::World;
///
/// let (a, b) = (V2::new(1.0, 2.0), V2::new(3.0, 2.0));
/// let split = |top: f64| World {
///     arena: Arena { width: 4.0, height: 4.0 },
///     obstacles: vec![Shape::Rect { min: V2::new(1.9, 0.0), max: V2::new(2.1, top) }],
/// };
/// // A wall from floor to ceiling between a and b: no way across.
/// assert!(!solvable(&split(4.0), a, b, 0.15, 0.1));
/// // A 0.5 m gap above it: the cell row at y = 3.75 has clearance 0.25 > 0.15, so a
/// // 0.15 m disc passes...
/// assert!(solvable(&split(3.5), a, b, 0.15, 0.1));
/// // ...but not a 0.3 m one.
/// assert!(!solvable(&split(3.5), a, b, 0.3, 0.1));
/// ```
pub fn solvable(world: &World, start: V2, target: V2, robot_radius: f64, cell: f64) -> bool {
    if !cell.is_finite() || cell <= 0.0 {
        return false;
    }
    let arena = world.arena;
    let nx = (arena.width / cell).ceil() as usize;
    let ny = (arena.height / cell).ceil() as usize;
    if nx == 0 || ny == 0 {
        return false;
    }
    let centre = |i: usize, j: usize| V2::new((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
    // Cell index (row-major, `j * nx + i`) of a point, `None` outside the arena.
    let cell_of = |p: V2| -> Option<usize> {
        let inside = (0.0..=arena.width).contains(&p.x) && (0.0..=arena.height).contains(&p.y);
        inside.then(|| {
            let i = ((p.x / cell) as usize).min(nx - 1);
            let j = ((p.y / cell) as usize).min(ny - 1);
            j * nx + i
        })
    };
    let free: Vec<bool> =
        (0..nx * ny).map(|k| world.clearance(centre(k % nx, k / nx)) > robot_radius).collect();
    let (Some(from), Some(to)) = (cell_of(start), cell_of(target)) else {
        return false;
    };
    if !free[from] || !free[to] {
        return false;
    }

    let mut seen = vec![false; nx * ny];
    let mut queue = VecDeque::from([from]);
    seen[from] = true;
    while let Some(k) = queue.pop_front() {
        if k == to {
            return true;
        }
        let (i, j) = (k % nx, k / nx);
        let neighbours = [
            (i > 0).then(|| k - 1),
            (i + 1 < nx).then(|| k + 1),
            (j > 0).then(|| k - nx),
            (j + 1 < ny).then(|| k + nx),
        ];
        for n in neighbours.into_iter().flatten() {
            if free[n] && !seen[n] {
                seen[n] = true;
                queue.push_back(n);
            }
        }
    }
    false
}

/// One candidate layout (`attempts` left at 0), or `None` when a rule of [`generate`] rejects it.
fn draw(cfg: &GeneratorConfig, rng: &mut ChaCha8Rng) -> Option<Layout> {
    let arena = cfg.arena;
    let keep = cfg.robot_radius + cfg.margin;

    // 1. Start and target, both `keep` from the walls and `min_start_target` apart.
    let start = point_inside(rng, &arena, keep)?;
    let mut target = None;
    for _ in 0..TARGET_REDRAWS {
        let t = point_inside(rng, &arena, keep)?;
        if (t - start).norm() >= cfg.min_start_target {
            target = Some(t);
            break;
        }
    }
    let target = target?;

    // 2. Start heading: towards the target, give or take up to π/2.
    let offset = uniform(rng, -HEADING_SPREAD, HEADING_SPREAD)?;
    let heading = wrap_angle((target - start).angle() + offset);

    // 3. Static obstacles, clear of the start and of the goal disc.
    let (lo, hi) = cfg.static_count;
    if lo > hi {
        return None;
    }
    let count = rng.random_range(lo..=hi);
    let mut obstacles = Vec::with_capacity(count as usize);
    for _ in 0..count {
        let mut placed = None;
        for _ in 0..SHAPE_REDRAWS {
            let shape = draw_shape(cfg, rng)?;
            if shape.distance(start) >= keep && shape.distance(target) >= cfg.goal_radius + keep {
                placed = Some(shape);
                break;
            }
        }
        obstacles.push(placed?);
    }
    // Blocking rule: driving straight must hit something.
    let blocked = obstacles.iter().any(|s| s.segment_distance(start, target) <= cfg.robot_radius);
    if lo >= 1 && !blocked {
        return None;
    }

    // 4. Movers crossing the straight way, with tracks clear of the static obstacles and start.
    let mut movers = Vec::with_capacity(cfg.movers as usize);
    for _ in 0..cfg.movers {
        let mover = draw_mover(cfg, rng, start, target)?;
        let (a, b) = track(&mover, &arena);
        let misses_obstacles = obstacles.iter().all(|s| s.segment_distance(a, b) > mover.radius);
        let misses_start = point_segment_distance(start, a, b) >= keep + mover.radius;
        if !(misses_obstacles && misses_start) {
            return None;
        }
        movers.push(mover);
    }

    // 5. Solvability around the static obstacles and the parked movers, with a real gap.
    let mut parked = World { arena, obstacles: obstacles.clone() };
    parked.obstacles.extend(movers.iter().map(|m| resting_disc(m, &arena)));
    let inflated = cfg.robot_radius + PATH_MARGIN_FRACTION * cfg.margin;
    if !solvable(&parked, start, target, inflated, cfg.grid_cell) {
        return None;
    }

    Some(Layout {
        obstacles,
        start: Pose { pos: start, heading },
        target,
        movers,
        encounter: None,
        attempts: 0,
    })
}

/// A static circle or box, placed uniformly among the positions where it lies inside the arena.
fn draw_shape(cfg: &GeneratorConfig, rng: &mut ChaCha8Rng) -> Option<Shape> {
    let arena = cfg.arena;
    if rng.random::<f64>() < cfg.rect_fraction {
        let (lo, hi) = cfg.rect_side;
        let size = V2::new(uniform(rng, lo, hi)?, uniform(rng, lo, hi)?);
        let min =
            V2::new(uniform(rng, 0.0, arena.width - size.x)?, uniform(rng, 0.0, arena.height - size.y)?);
        Some(Shape::Rect { min, max: min + size })
    } else {
        let radius = uniform(rng, cfg.circle_radius.0, cfg.circle_radius.1)?;
        Some(Shape::Circle { center: point_inside(rng, &arena, radius)?, radius })
    }
}

/// A straight mover that reaches a point of the start→target line when a robot driving that line
/// at `robot_speed` would, coming in at 60°–120° from either side.
fn draw_mover(cfg: &GeneratorConfig, rng: &mut ChaCha8Rng, start: V2, target: V2) -> Option<Mover> {
    let arena = cfg.arena;
    let way = target - start;
    let crossing = start + way * uniform(rng, CROSSING_FRACTION.0, CROSSING_FRACTION.1)?;
    let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
    let heading = wrap_angle(way.angle() + side * uniform(rng, CROSSING_ANGLE.0, CROSSING_ANGLE.1)?);
    // The robot needs |crossing − start| / robot_speed seconds; the mover covers this lead in that time.
    let lead = cfg.mover_speed * (crossing - start).norm() / cfg.robot_speed;
    if !lead.is_finite() {
        return None;
    }
    let mover_start = crossing - V2::from_angle(heading) * lead;
    // Both ends of the run-up inside the arena, so no wall stops the mover before it crosses.
    if arena.clearance(mover_start) <= cfg.mover_radius || arena.clearance(crossing) <= cfg.mover_radius {
        return None;
    }
    Some(Mover {
        radius: cfg.mover_radius,
        speed: cfg.mover_speed,
        motion: Motion::Straight { start: mover_start, heading },
        phase_jitter: cfg.mover_phase_jitter,
        phase_offset: 0.0,
    })
}

/// The segment a mover's centre can occupy: from its position at the earliest phase
/// (−`phase_jitter`) to where it stops at a wall.
fn track(mover: &Mover, arena: &Arena) -> (V2, V2) {
    (mover.state(arena, -mover.phase_jitter).pos, resting_point(mover, arena))
}

/// Where a straight mover ends up: any straight path inside the arena is shorter than
/// `width + height`, so by that distance it has stopped at the wall.
fn resting_point(mover: &Mover, arena: &Arena) -> V2 {
    let t = if mover.speed > 0.0 { (arena.width + arena.height) / mover.speed } else { 0.0 };
    mover.state(arena, t + mover.phase_jitter.abs()).pos
}

/// The mover's disc where it stops, as a static obstacle.
fn resting_disc(mover: &Mover, arena: &Arena) -> Shape {
    Shape::Circle { center: resting_point(mover, arena), radius: mover.radius }
}

/// A point uniform in the arena shrunk by `keep` on every side (`None` when nothing is left).
fn point_inside(rng: &mut ChaCha8Rng, arena: &Arena, keep: f64) -> Option<V2> {
    Some(V2::new(uniform(rng, keep, arena.width - keep)?, uniform(rng, keep, arena.height - keep)?))
}

/// A value uniform in [`lo`, `hi`] (`None` when the range is empty or not a number).
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> Option<f64> {
    (lo <= hi).then(|| lo + (hi - lo) * rng.random::<f64>())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fig7-like configuration of the brief.
    fn fig7_like() -> GeneratorConfig {
        GeneratorConfig {
            arena: Arena { width: 8.0, height: 8.0 },
            robot_radius: 0.15,
            static_count: (2, 5),
            rect_fraction: 0.5,
            circle_radius: (0.3, 0.8),
            rect_side: (0.4, 1.2),
            min_start_target: 4.0,
            margin: 0.3,
            goal_radius: 0.3,
            movers: 1,
            mover_radius: 0.15,
            mover_speed: 0.15,
            mover_phase_jitter: 1.5,
            robot_speed: 0.3,
            grid_cell: 0.1,
            max_attempts: 200,
        }
    }

    fn split_world(wall: Shape) -> World {
        World { arena: Arena { width: 4.0, height: 4.0 }, obstacles: vec![wall] }
    }

    #[test]
    fn solvable_hand_built_walls_and_gaps() {
        let (a, b) = (V2::new(1.0, 2.0), V2::new(3.0, 2.0));
        // A wall-to-wall box splits the arena: no way across.
        let full = split_world(Shape::Rect { min: V2::new(1.9, 0.0), max: V2::new(2.1, 4.0) });
        assert!(!solvable(&full, a, b, 0.15, 0.1));
        // A 1 m gap above the box (y in [3, 4]): a 0.15 m disc passes.
        let gap = split_world(Shape::Rect { min: V2::new(1.9, 0.0), max: V2::new(2.1, 3.0) });
        assert!(solvable(&gap, a, b, 0.15, 0.1));
        // ... but a 0.6 m disc needs 1.2 m: blocked.
        assert!(!solvable(&gap, a, b, 0.6, 0.1));
        // A 0.2 m gap (y in [3.8, 4]) is narrower than the 0.3 m diameter.
        let narrow = split_world(Shape::Rect { min: V2::new(1.9, 0.0), max: V2::new(2.1, 3.8) });
        assert!(!solvable(&narrow, a, b, 0.15, 0.1));
        // A 0.5 m gap (y in [3.5, 4]) fits: centre row y = 3.75 has clearance 0.25 > 0.15.
        let fits = split_world(Shape::Rect { min: V2::new(1.9, 0.0), max: V2::new(2.1, 3.5) });
        assert!(solvable(&fits, a, b, 0.15, 0.1));
        // A start inside an obstacle, or outside the arena, or a degenerate cell: false.
        assert!(!solvable(&gap, V2::new(2.0, 1.0), b, 0.15, 0.1));
        assert!(!solvable(&gap, V2::new(-1.0, 2.0), b, 0.15, 0.1));
        assert!(!solvable(&gap, a, b, 0.15, 0.0));
    }

    #[test]
    fn generate_is_a_pure_function_of_config_and_seed() {
        let cfg = fig7_like();
        let first = generate(&cfg, 17).expect("seed 17 solvable");
        assert_eq!(first, generate(&cfg, 17).expect("seed 17 solvable"));
        let other = generate(&cfg, 18).expect("seed 18 solvable");
        assert_ne!(first.start, other.start);
        assert_ne!(first.target, other.target);
        assert_ne!(first.obstacles, other.obstacles);
    }

    #[test]
    fn fig7_like_layouts_satisfy_every_rule() {
        let cfg = fig7_like();
        let keep = cfg.robot_radius + cfg.margin;
        let seeds = 0..200u64;
        let (mut total_attempts, mut most_attempts) = (0u64, 0u32);
        for seed in seeds.clone() {
            let l = generate(&cfg, seed).unwrap_or_else(|e| panic!("{e}"));
            total_attempts += u64::from(l.attempts);
            most_attempts = most_attempts.max(l.attempts);
            let (s, t) = (l.start.pos, l.target);
            let n = l.obstacles.len() as u32;
            assert!((cfg.static_count.0..=cfg.static_count.1).contains(&n), "seed {seed}: {n} obstacles");
            assert!(cfg.arena.clearance(s) >= keep && cfg.arena.clearance(t) >= keep, "seed {seed}");
            assert!((t - s).norm() >= cfg.min_start_target, "seed {seed}");
            let to_target = wrap_angle(l.start.heading - (t - s).angle());
            assert!(to_target.abs() <= HEADING_SPREAD + 1e-12, "seed {seed}: heading off by {to_target}");
            for o in &l.obstacles {
                assert!(o.distance(s) >= keep, "seed {seed}: {o:?} near start");
                assert!(o.distance(t) >= cfg.goal_radius + keep, "seed {seed}: {o:?} near target");
                let inside = match *o {
                    Shape::Circle { center, radius } => cfg.arena.clearance(center) >= radius,
                    Shape::Rect { min, max } => {
                        min.x >= 0.0 && min.y >= 0.0 && max.x <= cfg.arena.width && max.y <= cfg.arena.height
                    }
                };
                assert!(inside, "seed {seed}: {o:?} sticks out");
            }
            // Blocking rule: the straight way collides.
            assert!(
                l.obstacles.iter().any(|o| o.segment_distance(s, t) <= cfg.robot_radius),
                "seed {seed}: straight path is free"
            );
            // Solvable with the static obstacles alone at the plain radius, and with the parked
            // movers at the inflated radius the generator uses.
            let world = World { arena: cfg.arena, obstacles: l.obstacles.clone() };
            assert!(solvable(&world, s, t, cfg.robot_radius, cfg.grid_cell), "seed {seed}");
            let mut parked = world.clone();
            parked.obstacles.extend(l.movers.iter().map(|m| resting_disc(m, &cfg.arena)));
            let inflated = cfg.robot_radius + PATH_MARGIN_FRACTION * cfg.margin;
            assert!(solvable(&parked, s, t, inflated, cfg.grid_cell), "seed {seed}");

            assert_eq!(l.movers.len(), 1);
            for m in &l.movers {
                // Track clear of the obstacles and of the robot's start, at every phase.
                let a = m.state(&cfg.arena, -cfg.mover_phase_jitter).pos;
                let b = m.state(&cfg.arena, 1e6).pos;
                for o in &l.obstacles {
                    assert!(o.segment_distance(a, b) > m.radius, "seed {seed}: track hits {o:?}");
                }
                assert!(point_segment_distance(s, a, b) >= keep + m.radius, "seed {seed}");
                // Timing: the mover's line meets the robot's straight line at distance σ from
                // the start, τ along its own heading, and both arrive there together.
                let Motion::Straight { start: p0, heading } = m.motion else { panic!("not straight") };
                let (d, e) = (V2::from_angle(heading), (t - s) * (1.0 / (t - s).norm()));
                let tau = (s - p0).cross(e) / d.cross(e);
                let crossing = p0 + d * tau;
                let sigma = (crossing - s).norm();
                let frac = sigma / (t - s).norm();
                assert!((0.35 - 1e-9..=0.65 + 1e-9).contains(&frac), "seed {seed}: crossing at {frac}");
                assert!((tau / m.speed - sigma / cfg.robot_speed).abs() < 1e-9, "seed {seed}: timing");
                let angle = crate::num::acos(d.dot(e).clamp(-1.0, 1.0));
                assert!((CROSSING_ANGLE.0 - 1e-9..=CROSSING_ANGLE.1 + 1e-9).contains(&angle), "seed {seed}");
                // No wall stops it before the crossing.
                let at_crossing = m.state(&cfg.arena, tau / m.speed);
                assert!((at_crossing.pos - crossing).norm() < 1e-9 && at_crossing.speed > 0.0);
            }
        }
        let mean = total_attempts as f64 / 200.0;
        eprintln!("fig7-like attempts over 200 seeds: mean {mean:.2}, max {most_attempts}");
        // The generator is not pathological: most seeds need only a handful of draws.
        assert!(mean < 50.0, "mean attempts {mean}");
    }

    #[test]
    fn empty_arena_without_movers_needs_no_blocking() {
        let cfg = GeneratorConfig { static_count: (0, 0), movers: 0, ..fig7_like() };
        for seed in 0..50 {
            let l = generate(&cfg, seed).unwrap_or_else(|e| panic!("{e}"));
            assert!(l.obstacles.is_empty() && l.movers.is_empty());
            assert!((l.target - l.start.pos).norm() >= cfg.min_start_target);
            // Only the target redraw can fail here, and 32 redraws practically always succeed.
            assert_eq!(l.attempts, 1, "seed {seed}");
        }
    }

    #[test]
    fn unsatisfiable_config_is_an_error_after_max_attempts() {
        // 20 m apart cannot fit in an 8 × 8 arena (diagonal 11.3 m).
        let cfg = GeneratorConfig { min_start_target: 20.0, max_attempts: 30, ..fig7_like() };
        let err = generate(&cfg, 9).unwrap_err();
        assert_eq!(err, GenerateError { seed: 9, attempts: 30 });
        assert_eq!(err.to_string(), "layout seed 9: no solvable layout in 30 draws");
        // An empty range is an error too, not a panic.
        let cfg =
            GeneratorConfig { circle_radius: (0.8, 0.3), rect_fraction: 0.0, max_attempts: 5, ..fig7_like() };
        assert_eq!(generate(&cfg, 1), Err(GenerateError { seed: 1, attempts: 5 }));
    }
}
