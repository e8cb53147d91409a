//! One control step's substeps, written once over [`Lane`]: the arc walked substep by substep,
//! the clearance and the goal checked after each, and the step ended at the first substep that
//! touches a wall or static obstacle, then a mover, then reaches the goal.
//!
//! With `f64` it is [`Env::step_turn`]'s walk; with [`F64x8`] [`step_lanes`] walks up to eight
//! environments of one world side by side, one per lane (the seed lanes of
//! `experiment::lockstep`), each lane with its own movers (`sim::movers`). A lane rounds as its
//! environment alone does, and a lane whose walk has ended is held where it ended, as the
//! scalar loop's `break` leaves it.

use super::env::{Before, Env, StepResult};
use super::geometry::V2;
use super::movers::LanedGaps;
pub(crate) use super::movers::Slots;
use super::robot::ArcStep;
use super::world::World;
use crate::lane::{F64x8, Kernel, Lane, Mask, M8, WIDTH};

/// Where a robot is during a step's walk, and what the episode has recorded of its path.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Kin<L = f64> {
    /// The centre (m, world frame).
    pub pos: V2<L>,
    /// The heading (rad, wrapped to (−π, π]).
    pub heading: L,
    /// (cos, sin) of the heading, rotated along with it ([`ArcStep::advance`]).
    pub facing: V2<L>,
    /// Simulated time since the episode started (s).
    pub time: L,
    /// Distance the centre travelled in this episode (m).
    pub path_length: L,
    /// The smallest gap between the robot's disc and a wall or static obstacle in this
    /// episode (m, ≥ 0).
    pub min_clearance: L,
}

/// How each lane's walk ended: at most one of the three holds; none when the walk went through
/// every substep.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ended<M> {
    /// The disc touched a wall or a static obstacle.
    pub touched_static: M,
    /// The disc touched a mover.
    pub touched_mover: M,
    /// The centre came within the goal radius of the target.
    pub reached: M,
}

/// What a walk needs of the environment: the same for every lane.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Course {
    /// Substeps per control step.
    pub substeps: u32,
    /// Each substep's duration (s).
    pub h: f64,
    /// The robot disc's radius (m).
    pub radius: f64,
    /// The target (m, world frame).
    pub target: V2,
    /// The goal is reached when the robot's centre is within the goal radius of the target:
    /// when its squared distance is at most this (m², `num::largest_square_within` of the goal
    /// radius: the distance's own test, bit for bit, without its square root).
    pub goal_within2: f64,
}

/// What a walk asks of the world around the robot after each substep.
pub(crate) trait Surroundings<L: Lane> {
    /// The distance (m) from `p` to the nearest wall or static obstacle surface; the step
    /// started at `start` (which a skip of the obstacles that cannot be nearest needs).
    fn clearance(&self, p: V2<L>, start: V2<L>) -> L;
    /// The gap (m) between the robot's disc at `kin` and the nearest mover's (infinite without
    /// one), in the lanes `live` (the others' values are not used, and nothing of theirs
    /// changes); it may bring a due mover into view and record the episode's closest approach.
    fn mover_gap(&mut self, kin: &Kin<L>, live: L::Mask) -> L;
}

/// Walks `kin` along `arc` in `course.substeps` substeps, in the lanes `live`. After each
/// substep: the position, heading, facing, time and path length advance; the smallest gap to
/// the walls and static obstacles is recorded; the movers' gap is asked for; then the checks,
/// in their order. A lane stops at its first check that holds; the walk stops when every lane
/// has (a lane not `live` never moves).
#[inline(always)]
pub(crate) fn walk<L: Lane>(
    kin: &mut Kin<L>,
    arc: &ArcStep<L>,
    course: &Course,
    live: L::Mask,
    around: &mut impl Surroundings<L>,
) -> Ended<L::Mask> {
    let no = L::Mask::splat(false);
    let mut ended = Ended { touched_static: no, touched_mover: no, reached: no };
    let mut live = live;
    let (zero, radius, h) = (L::splat(0.0), L::splat(course.radius), L::splat(course.h));
    let (target, goal_within2) = (V2::splat(course.target), L::splat(course.goal_within2));
    let start = kin.pos;
    for _ in 0..course.substeps {
        if (!live).all() {
            break;
        }
        let (pos, heading, facing) = arc.advance_in(kin.pos, kin.heading, kin.facing);
        kin.path_length = L::select(live, kin.path_length + (pos - kin.pos).norm(), kin.path_length);
        kin.pos = V2::select(live, pos, kin.pos);
        kin.heading = L::select(live, heading, kin.heading);
        kin.facing = V2::select(live, facing, kin.facing);
        kin.time = L::select(live, kin.time + h, kin.time);
        let gap = around.clearance(kin.pos, start) - radius;
        kin.min_clearance = L::select(live, kin.min_clearance.min(gap.max(zero)), kin.min_clearance);
        let moving_gap = around.mover_gap(kin, live);
        let touched_static = live & gap.le(zero);
        live = live & !touched_static;
        let touched_mover = live & moving_gap.le(zero);
        live = live & !touched_mover;
        let reached = live & (target - kin.pos).norm2().le(goal_within2);
        live = live & !reached;
        ended = Ended {
            touched_static: ended.touched_static | touched_static,
            touched_mover: ended.touched_mover | touched_mover,
            reached: ended.reached | reached,
        };
    }
    ended
}

/// Steps up to eight environments by one control step each, `envs[i].0` taking its basic
/// action `envs[i].1`, walking them side by side in the lanes of one [`F64x8`]: the same result
/// and state as `Env::step` on each alone, bit for bit. The results come in the order of `envs`.
///
/// # Panics
///
/// If there are more than eight, if an action is out of range, or if an episode has ended. The
/// environments must share their world, robot, target and goal radius ([`Env::walks_in`]: the
/// caller checks); each has its own movers. `slots` is the caller's buffer for the movers' slots
/// and the lanes' records, kept from one step to the next and used again while the caller says
/// they hold (`movers::Slots`).
pub(crate) fn step_lanes<'a>(
    envs: impl IntoIterator<Item = (&'a mut Env, usize)>,
    slots: &mut Slots,
) -> [Option<StepResult>; WIDTH] {
    step_lanes_with(Kernel::current(), envs, slots)
}

/// [`step_lanes`] with the walk compiled for `kernel`.
fn step_lanes_with<'a>(
    kernel: Kernel,
    envs: impl IntoIterator<Item = (&'a mut Env, usize)>,
    slots: &mut Slots,
) -> [Option<StepResult>; WIDTH] {
    let mut lanes: [Option<(&mut Env, Before, ArcStep, Kin)>; WIDTH] = std::array::from_fn(|_| None);
    let mut n = 0;
    let mut moving = false;
    for (env, action) in envs {
        assert!(n < WIDTH, "more than {WIDTH} environments");
        moving |= env.mover_slots() > 0;
        let arc = env.action_arc(action);
        let (before, kin) = env.begin_step();
        lanes[n] = Some((env, before, arc, kin));
        n += 1;
    }
    let mut results = [None; WIDTH];
    let Some((first, _, lead_arc, lead_kin)) = &lanes[0] else { return results };
    let course = first.course();
    let arcs: [ArcStep; WIDTH] = std::array::from_fn(|l| lanes[l].as_ref().map_or(*lead_arc, |l| l.2));
    let kins: [Kin; WIDTH] = std::array::from_fn(|l| lanes[l].as_ref().map_or(*lead_kin, |l| l.3));
    let (arc, mut kin) = (ArcStep::from_lanes(&arcs), Kin::from_lanes(&kins));
    let live = M8::from_array(std::array::from_fn(|l| l < n));
    let ended = if moving {
        let gaps = lanes.each_mut().map(|l| l.as_mut().map(|(env, ..)| env.mover_gap()));
        let mut gaps = LanedGaps::new(gaps, slots);
        let ended = walk_in(kernel, &mut kin, &arc, &course, live, &mut gaps);
        gaps.finish();
        ended
    } else {
        walk_in(kernel, &mut kin, &arc, &course, live, &mut Static(&first.config().world))
    };
    let (touched_static, touched_mover, reached) =
        (ended.touched_static.to_array(), ended.touched_mover.to_array(), ended.reached.to_array());
    // Each lane's facing at its new heading, eight at once (libm's bits, as `V2::from_angle`).
    let (sin, cos) = crate::num::sin_cos_lanes(kin.heading);
    for (l, lane) in lanes.iter_mut().enumerate() {
        let Some((env, before, _, _)) = lane.take() else { break };
        let ended =
            Ended { touched_static: touched_static[l], touched_mover: touched_mover[l], reached: reached[l] };
        results[l] = Some(env.end_step(before, kin.lane(l), ended, V2::new(cos.get(l), sin.get(l))));
    }
    results
}

// The walk in lanes compiled for AVX-512, AVX2 and the baseline: the same bits from each.
crate::lane::dispatch_kernels! {
    fn walk_in<S: Surroundings<F64x8>>(kin: &mut Kin<F64x8>, arc: &ArcStep<F64x8>, course: &Course, live: M8, around: &mut S) -> Ended<M8> => walk_lanes;
}

/// [`walk`] over [`F64x8`] in `around`: a static world's ([`Static`]) or one with each lane's
/// movers ([`LanedGaps`]).
#[inline(always)]
fn walk_lanes<S: Surroundings<F64x8>>(
    kin: &mut Kin<F64x8>,
    arc: &ArcStep<F64x8>,
    course: &Course,
    live: M8,
    around: &mut S,
) -> Ended<M8> {
    walk(kin, arc, course, live, around)
}

/// The surroundings of environments walking in lanes with movers: their shared world (lane 0's),
/// and each lane's own movers.
impl Surroundings<F64x8> for LanedGaps<'_> {
    #[inline(always)]
    fn clearance(&self, p: V2<F64x8>, _start: V2<F64x8>) -> F64x8 {
        self.world().clearance_in(p)
    }
    #[inline(always)]
    fn mover_gap(&mut self, kin: &Kin<F64x8>, live: M8) -> F64x8 {
        self.at(kin, live)
    }
}

/// A static world's surroundings: walls and static obstacles, every obstacle's distance at each
/// substep (the one-environment walk skips the ones that cannot be nearest, to the same bits),
/// and no mover.
struct Static<'a>(&'a World);

impl<L: Lane> Surroundings<L> for Static<'_> {
    #[inline(always)]
    fn clearance(&self, p: V2<L>, _start: V2<L>) -> L {
        self.0.clearance_in(p)
    }
    #[inline(always)]
    fn mover_gap(&mut self, _kin: &Kin<L>, _live: L::Mask) -> L {
        L::splat(f64::INFINITY)
    }
}

impl Kin<F64x8> {
    /// Eight states side by side, one per lane.
    #[inline(always)]
    fn from_lanes(kins: &[Kin; WIDTH]) -> Self {
        let field = |f: fn(&Kin) -> f64| F64x8::from_array(std::array::from_fn(|l| f(&kins[l])));
        Kin {
            pos: V2::new(field(|k| k.pos.x), field(|k| k.pos.y)),
            heading: field(|k| k.heading),
            facing: V2::new(field(|k| k.facing.x), field(|k| k.facing.y)),
            time: field(|k| k.time),
            path_length: field(|k| k.path_length),
            min_clearance: field(|k| k.min_clearance),
        }
    }

    /// Lane `l`.
    #[inline(always)]
    pub(crate) fn lane(&self, l: usize) -> Kin {
        let at = |v: &F64x8| v.get(l);
        Kin {
            pos: V2::new(at(&self.pos.x), at(&self.pos.y)),
            heading: at(&self.heading),
            facing: V2::new(at(&self.facing.x), at(&self.facing.y)),
            time: at(&self.time),
            path_length: at(&self.path_length),
            min_clearance: at(&self.min_clearance),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::env::{EnvConfig, Input, Perception, RewardConfig, RobotConfig};
    use crate::sim::geometry::{Arena, Shape};
    use crate::sim::robot::Pose;
    use crate::sim::sonar::Sonar;
    use rand::{Rng, SeedableRng};

    fn config(world: World, start: Pose, target: V2) -> EnvConfig {
        let deg = |d: &[f64]| d.iter().map(|d| d.to_radians()).collect::<Vec<_>>();
        EnvConfig {
            world,
            movers: vec![],
            encounter: None,
            start,
            target,
            goal_radius: 0.3,
            robot: RobotConfig { radius: 0.15, wheel_base: 0.2, speed: 0.3, control_step: 0.5, substeps: 5 },
            sonar: Sonar::new(
                deg(&[50.0, 30.0, 10.0, -10.0, -30.0, -50.0]),
                15f64.to_radians(),
                0.1,
                5.0,
                0.15,
            ),
            reward: RewardConfig { goal: 0.25, ..crate::sim::env::tests::reward() },
            // Straight ahead (the straight arc), the paper's turns, a spin on the spot.
            actions: deg(&[0.0, 10.0, 30.0, 50.0, -10.0, -30.0, -50.0, 1e-8, 720.0]),
            max_steps: 40,
            inputs: vec![Input::Sonar, Input::ThetaRt, Input::DistanceRd, Input::ThetaRd, Input::BearingRd],
            perception: Perception::Seen,
        }
    }

    /// Every state a step leaves, as bits.
    fn bits(env: &Env, r: &StepResult) -> String {
        let p = env.pose();
        let v = [p.pos.x, p.pos.y, p.heading, env.time(), env.path_length(), env.min_clearance(), r.reward];
        let sonar: Vec<u64> = env.sonar().iter().map(|x| x.to_bits()).collect();
        format!("{:?} {sonar:?} {:?} {:?} {:?}", v.map(f64::to_bits), r.outcome, r.collided_with, r.terms)
    }

    /// Eight environments of one random world walked side by side equal each walked alone, step
    /// after step, bit for bit, at every kernel level: random arenas, discs and boxes, starts and
    /// targets (some within a step of the goal, some against a wall or an obstacle), and actions
    /// that go straight, turn, or spin on the spot; episodes end by collision, goal or time out
    /// in different lanes at different substeps.
    #[test]
    fn lanes_walk_as_each_environment_alone_at_every_kernel() {
        let mut outcomes = walk_cases(5, false);
        assert!(outcomes.remove("a step alone needed no clearance"), "{outcomes:?}");
        assert_eq!(outcomes.len(), 4, "every outcome, and none, in some lane: {outcomes:?}");
    }

    /// The same with movers: each environment with up to three of its own (straight, bouncing,
    /// on a loop; fast enough to meet the robot) at phases of its own, and perhaps a
    /// course-aimed encounter and a ghost's, that come into view at times of their own, so that
    /// the lanes' movers differ in number and kind; some lanes touch a mover, and every lane's
    /// closest approach and movers agree with its environment's alone.
    #[test]
    fn lanes_walk_with_their_own_movers_as_each_environment_alone() {
        let outcomes = walk_cases(9, true);
        assert!(outcomes.contains("Some(Collision) Some(Moving)"), "a lane touched a mover: {outcomes:?}");
        assert!(outcomes.contains("Some(Collision) Some(Static)"), "a lane touched a wall: {outcomes:?}");
        assert!(outcomes.contains("an encounter came into view"), "{outcomes:?}");
    }

    /// ARCHITECTURE's "no allocation per step": once their buffers are sized, neither eight
    /// environments with a mover each, walked in lanes, nor one stepped alone allocates in a
    /// step (counted on this thread; the episodes' restarts between steps are not counted):
    /// with the sonar read at every pose (an observation that shows it) and read only when the
    /// reward first asks for it near a surface (one that does not).
    #[test]
    fn steps_allocate_nothing() {
        use crate::allocations::so_far;
        use crate::sim::mover::{Motion, Mover};
        let world = World {
            arena: Arena { width: 10.0, height: 8.0 },
            obstacles: vec![Shape::Circle { center: V2::new(6.0, 4.5), radius: 0.5 }],
        };
        let phase = |l: usize| 0.4 * l as f64;
        for shows_sonar in [true, false] {
            let envs: Vec<Env> = (0..WIDTH)
                .map(|l| {
                    let start = Pose { pos: V2::new(1.0, 1.0 + 0.7 * l as f64), heading: 0.1 * l as f64 };
                    let mut cfg = config(world.clone(), start, V2::new(9.0, 4.0));
                    if !shows_sonar {
                        cfg.inputs.retain(|&i| i != Input::Sonar);
                    }
                    let motion =
                        Motion::Straight { start: V2::new(5.0, 2.0), heading: std::f64::consts::FRAC_PI_2 };
                    cfg.movers = vec![Mover {
                        radius: 0.15,
                        speed: 0.15,
                        motion,
                        phase_jitter: 0.0,
                        phase_offset: 0.0,
                    }];
                    let mut env = Env::new(cfg);
                    env.reset_with_phases(&[phase(l)]);
                    env
                })
                .collect();
            let (mut together, mut alone) = (envs.clone(), envs[0].clone());
            let walkers: Vec<usize> = (0..WIDTH).collect();
            let mut slots = Slots::default();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let (mut counted, mut restarts, mut near) = (0, 0, 0);
            let (mut ended, mut alone_ended) = ([false; WIDTH], false);
            for step in 0..400 {
                for (l, env) in together.iter_mut().enumerate() {
                    if ended[l] {
                        env.reset_with_phases(&[phase(l)]);
                        slots.invalidate();
                        restarts += 1;
                    }
                }
                if alone_ended {
                    alone.reset_with_phases(&[phase(0)]);
                }
                slots.walking(&walkers);
                let actions: [usize; WIDTH] = std::array::from_fn(|_| rng.random_range(0..7));
                let before = so_far();
                let results =
                    step_lanes_with(Kernel::current(), together.iter_mut().zip(actions), &mut slots);
                alone_ended = alone.step(actions[0]).outcome.is_some();
                // The first steps size the buffers (the sonar's, the slots').
                if step >= 5 {
                    counted += so_far() - before;
                }
                let results = results.map(|r| r.expect("every lane walks"));
                // Eq. 8's term is not 0 only where the sonar was read within its sensing range,
                // at the step's start or its end.
                near += results.iter().filter(|r| r.terms.rs != 0.0).count();
                ended = results.map(|r| r.outcome.is_some());
            }
            assert!(restarts > 20, "{restarts} restarts");
            assert!(near > 50, "the sonar was read near a surface in {near} lane-steps");
            assert_eq!(counted, 0, "allocations in 395 steps (the sonar shown: {shows_sonar})");
        }
        // The count would see one.
        let before = so_far();
        std::hint::black_box(vec![0u8; 16]);
        assert_eq!(so_far(), before + 1);
    }

    /// Random cases of [`step_lanes_with`] against `Env::step` on each environment alone (with
    /// movers when `movers`); returns the outcomes (and what was touched) met.
    fn walk_cases(seed: u64, movers: bool) -> std::collections::BTreeSet<String> {
        use crate::sim::crossing::Crossing;
        use crate::sim::mover::{Motion, Mover};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut outcomes = std::collections::BTreeSet::new();
        // One buffer for every case, told when its slots may be kept, as the lockstep driver
        // tells it (debug builds check each reuse against slots built afresh).
        let mut slots = Slots::default();
        for case in 0..60 {
            let (w, h) = (rng.random_range(2.0..12.0), rng.random_range(2.0..12.0));
            let obstacles = (0..rng.random_range(0..7))
                .map(|_| {
                    let c = V2::new(rng.random_range(0.0..w), rng.random_range(0.0..h));
                    if rng.random_bool(0.5) {
                        Shape::Circle { center: c, radius: rng.random_range(0.05..1.5) }
                    } else {
                        let e = V2::new(rng.random_range(0.0..1.5), rng.random_range(0.0..1.5));
                        Shape::Rect { min: c, max: c + e }
                    }
                })
                .collect();
            let world = World { arena: Arena { width: w, height: h }, obstacles };
            let target = V2::new(rng.random_range(0.0..w), rng.random_range(0.0..h));
            let n = rng.random_range(1..=WIDTH);
            let envs: Vec<Env> = (0..n)
                .map(|_| {
                    let near = rng.random_bool(0.3);
                    let pos = if near {
                        target + V2::from_angle(rng.random_range(-3.2..3.2)) * rng.random_range(0.3..0.6)
                    } else {
                        V2::new(rng.random_range(0.0..w), rng.random_range(0.0..h))
                    };
                    let start = Pose { pos, heading: rng.random_range(-3.2..3.2) };
                    let mut cfg = config(world.clone(), start, target);
                    let k = if movers { rng.random_range(0..=3) } else { 0 };
                    let mover = |rng: &mut rand_chacha::ChaCha8Rng| {
                        let at = V2::new(rng.random_range(0.5..w - 0.5), rng.random_range(0.5..h - 0.5));
                        let heading = rng.random_range(-3.2..3.2);
                        let motion = match rng.random_range(0..4) {
                            0 | 1 => Motion::Straight { start: at, heading },
                            2 => Motion::Bounce { start: at, heading },
                            _ => Motion::Waypoints { points: vec![at, pos, target] },
                        };
                        Mover {
                            radius: rng.random_range(0.1..0.4),
                            speed: rng.random_range(0.1..0.6),
                            motion,
                            phase_jitter: 0.0,
                            phase_offset: 0.0,
                        }
                    };
                    cfg.movers = (0..k).map(|_| mover(&mut rng)).collect();
                    let encounter = |rng: &mut rand_chacha::ChaCha8Rng| {
                        (movers && rng.random_bool(0.5)).then(|| Crossing {
                            at: rng.random_range(0.0..8.0),
                            lead: rng.random_range(1.0..4.0),
                            side: if rng.random_bool(0.5) { 1.0 } else { -1.0 },
                            angle: rng.random_range(0.5..2.6),
                            speed: rng.random_range(0.1..0.5),
                            timing: rng.random_range(-0.5..0.5),
                            radius: rng.random_range(0.1..0.3),
                        })
                    };
                    cfg.encounter = encounter(&mut rng);
                    if movers && rng.random_bool(0.3) {
                        let ghosts = (0..rng.random_range(0..=2)).map(|_| mover(&mut rng)).collect();
                        cfg.perception = Perception::Ghost { movers: ghosts, encounter: encounter(&mut rng) };
                    }
                    let mut env = Env::new(cfg);
                    let phases: Vec<f64> = (0..k).map(|_| rng.random_range(-5.0..5.0)).collect();
                    env.reset_with_phases(&phases);
                    env
                })
                .collect();
            for kernel in Kernel::available() {
                let (mut alone, mut together) = (envs.clone(), envs.clone());
                let mut actions_rng = rand_chacha::ChaCha8Rng::seed_from_u64(case);
                let mut running: Vec<usize> = (0..n).collect();
                slots.invalidate();
                while !running.is_empty() {
                    slots.walking(&running);
                    let actions: Vec<usize> =
                        running.iter().map(|_| actions_rng.random_range(0..9)).collect();
                    let expected: Vec<String> = running
                        .iter()
                        .zip(&actions)
                        .map(|(&i, &a)| {
                            // Alone, a step that cannot come nearer than the episode's smallest
                            // clearance skips its substeps' clearances (`Env::step_turn`); in
                            // lanes none does, so the two agree only if the skip is right.
                            let reach = alone[i].config().robot.speed * alone[i].config().robot.control_step;
                            if alone[i].surface_clearance() - reach - 1e-5 > alone[i].min_clearance() {
                                outcomes.insert("a step alone needed no clearance".into());
                            }
                            let r = alone[i].step(a);
                            bits(&alone[i], &r)
                        })
                        .collect();
                    let lanes = together.iter_mut().enumerate().filter(|(i, _)| running.contains(i));
                    let results = step_lanes_with(
                        kernel,
                        lanes.map(|(_, e)| e).zip(actions.iter().copied()),
                        &mut slots,
                    );
                    let results: Vec<StepResult> = results.into_iter().map_while(|r| r).collect();
                    let got: Vec<String> =
                        running.iter().zip(&results).map(|(&i, r)| bits(&together[i], r)).collect();
                    assert_eq!(got, expected, "case {case}, {kernel:?}");
                    for &i in &running {
                        let movers = |e: &Env| {
                            let mut obs = vec![0.0; e.obs_dim()];
                            e.observe(&mut obs);
                            let seen = e.movers_in_view();
                            format!(
                                "{:?} {:?} {:?} {:?} {obs:?}",
                                e.closest_approach(),
                                e.min_moving_gap(),
                                seen.0,
                                seen.1
                            )
                        };
                        assert_eq!(movers(&together[i]), movers(&alone[i]), "case {case}, {kernel:?}");
                        if together[i].movers_in_view().0.len() > together[i].config().movers.len() {
                            outcomes.insert("an encounter came into view".into());
                        }
                    }
                    running = running
                        .iter()
                        .zip(&results)
                        .filter(|(_, r)| {
                            outcomes.insert(format!("{:?} {:?}", r.outcome, r.collided_with));
                            r.outcome.is_none()
                        })
                        .map(|(&i, _)| i)
                        .collect();
                }
            }
        }
        outcomes
    }
}
