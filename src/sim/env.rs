//! The environment: reset and step with a Gymnasium-shaped result, the robot's percepts (sonar
//! and camera), and the shaped reward of the paper's eq. 6 (target), eq. 7 (moving obstacle) and
//! eq. 8 (static obstacles).

use std::cell::{OnceCell, RefCell};

use rand::Rng;

use super::crossing::Crossing;
use super::geometry::{wrap_angle, V2};
use super::layout::Layout;
use super::mover::{relative_heading, Mover, MoverState};
use super::movers::{Approach, MoverGap, Movers};
use super::robot::{wheel_speeds, ArcStep, Pose};
use super::sonar::Sonar;
use super::walk::{walk, Course, Ended, Kin, Surroundings};
use super::world::World;

/// The robot body and its motion per control step. Every action drives at the same `speed`; only
/// the turn differs (see `robot::wheel_speeds`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotConfig {
    /// Radius of the robot's disc (m): collisions are disc against shape.
    pub radius: f64,
    /// Distance between the drive wheels (m); 0.2 in the paper.
    pub wheel_base: f64,
    /// Forward speed of the robot's centre during every action (m/s).
    pub speed: f64,
    /// Duration of one control step (s).
    pub control_step: f64,
    /// Collision and goal checks per control step: the step's arc is walked in this many equal
    /// substeps of `control_step / substeps` s, and the episode ends at the first substep that
    /// touches something or reaches the goal. Expected ≥ 1 (with 0 the robot never moves).
    pub substeps: u32,
}

/// The reward of eq. 6–8, and where the paper leaves "closer" open, how it is measured.
///
/// Each equation compares a distance before and after one control step: a fall by more than its
/// dead band is "closer", a rise by more is "farther", anything within ± the dead band is
/// "otherwise" (0). The values in the field docs are the paper's (§III, Step 3). An experiment
/// file's `[reward]` table is this struct, key for key.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    /// eq. 6: closer to the target (+0.3).
    pub target_closer: f64,
    /// eq. 6: farther from the target (−0.3).
    pub target_farther: f64,
    /// A change of the target distance within ± this (m) is "otherwise" (0).
    pub target_dead_band: f64,
    /// eq. 7: closer to the moving obstacle (−0.5).
    pub dynamic_closer: f64,
    /// eq. 7: farther from the moving obstacle (+0.5).
    pub dynamic_farther: f64,
    /// eq. 7: collision with the moving obstacle (−1.0).
    pub dynamic_collision: f64,
    /// d_rd (centre-to-centre, m) is clamped to this range before it is compared: beyond it the
    /// moving obstacle does not count as near.
    pub dynamic_sense_range: f64,
    /// A change of d_rd within ± this (m) is "otherwise" (0).
    pub dynamic_dead_band: f64,
    /// eq. 8: closer to a static obstacle (−0.6).
    pub static_closer: f64,
    /// eq. 8: farther from a static obstacle (+0.6).
    pub static_farther: f64,
    /// eq. 8: collision with a static obstacle or a wall (−1.2).
    pub static_collision: f64,
    /// The obstacle distance is the minimum sonar reading, clamped to this range (m): beyond it no
    /// obstacle counts as near, so moving about in open space earns 0.
    pub static_sense_range: f64,
    /// A change of the obstacle distance within ± this (m) is "otherwise" (0).
    pub static_dead_band: f64,
    /// Added on reaching the target. The paper gives none (0); a knob for ablations.
    pub goal: f64,
}

/// One feature of the learner's input vector, each normalised to about [−1, 1]. The paper's fig. 7
/// network reads the six sonar ranges and θ_rt (7 inputs); its fig. 8 network reads d_rd, θ_rd
/// and θ_rt (§IV). Angles are in the robot's frame (relative to its heading, positive = left).
/// Experiment files name it as [`Input::as_str`] gives.
///
/// ```
/// use qavoid::sim::env::Input;
///
/// // With six sonar beams, [Sonar, ThetaRt] is the paper's 7-input observation.
/// assert_eq!(Input::Sonar.width(6) + Input::ThetaRt.width(6), 7);
/// assert_eq!(Input::VelocityRd.width(6), 2);
/// assert!(Input::ThetaRd.sees_movers() && !Input::Sonar.sees_movers());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Input {
    /// Every sonar range divided by the sonar's maximum range: [0, 1] each.
    Sonar,
    /// θ_rt / π: (−1, 1].
    ThetaRt,
    /// d_rt divided by the arena's diagonal: [0, 1].
    #[serde(rename = "d_rt")]
    DistanceRt,
    /// d_rd divided by the sonar's maximum range, capped at 1: the same scale as the sonar.
    #[serde(rename = "d_rd")]
    DistanceRd,
    /// θ_rd / π: (−1, 1].
    ThetaRd,
    /// v_do divided by the robot's own speed: ≥ 0 (0 for a stopped mover or none). Its declared
    /// range (`Env::obs_ranges`) is [0, 2].
    #[serde(rename = "v_do")]
    SpeedDo,
    /// Not in the paper: the bearing of the moving obstacle's centre from the robot's heading,
    /// signed like θ_rt (positive = to the left), divided by π: (−1, 1]. 0 without a mover.
    BearingRd,
    /// Not in the paper: the moving obstacle's velocity in the robot's frame (forward, left),
    /// divided by the robot's own speed: two values, v_do·(cos θ_rd, sin θ_rd) / v. The same
    /// information as θ_rd and v_do without the jump of θ_rd at ±π.
    VelocityRd,
}

impl Input {
    /// The name experiment files use: "sonar", "theta_rt", "d_rt", "d_rd", "theta_rd", "v_do",
    /// "bearing_rd", "velocity_rd".
    pub fn as_str(self) -> &'static str {
        match self {
            Input::Sonar => "sonar",
            Input::ThetaRt => "theta_rt",
            Input::DistanceRt => "d_rt",
            Input::DistanceRd => "d_rd",
            Input::ThetaRd => "theta_rd",
            Input::SpeedDo => "v_do",
            Input::BearingRd => "bearing_rd",
            Input::VelocityRd => "velocity_rd",
        }
    }

    /// How many numbers the input adds to the observation (`sonar` beams for the sonar).
    pub fn width(self, sonar_beams: usize) -> usize {
        match self {
            Input::Sonar => sonar_beams,
            Input::VelocityRd => 2,
            _ => 1,
        }
    }

    /// Whether the input shows the moving obstacle (what a blind control replaces): every input
    /// but `Sonar`, `ThetaRt` and `DistanceRt`.
    pub fn sees_movers(self) -> bool {
        matches!(
            self,
            Input::DistanceRd | Input::ThetaRd | Input::SpeedDo | Input::BearingRd | Input::VelocityRd
        )
    }
}

/// What the learner's observation shows of the obstacles. The physical world (collisions, eq. 7
/// and 8, the controllers' percepts) is always the real one; only the observation changes.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Perception {
    /// The nearest real mover, as the camera sees it (the paper).
    #[default]
    Seen,
    /// Constants: what the observation shows when there is nothing to see (every sonar beam and
    /// d_rd at the sonar's range, the mover's angles, speed and velocity 0), so that only the
    /// target is seen. The matched blind control: the same inputs and network, blind to every
    /// obstacle.
    Constant,
    /// Held at what the camera saw at the first observation that showed a mover (the episode's
    /// start, or the end of the step in which a course-aimed encounter came into view; until then
    /// the mover inputs read as for `Constant`): a counterfactual evaluation. The sonar stays
    /// real.
    Frozen,
    /// The camera sees these movers (another encounter's: its movers at their phase offsets and
    /// its course-aimed crossing), which are not there, instead of the real ones: a
    /// counterfactual evaluation. The sonar stays real.
    Ghost {
        /// The ghost movers, each at its own `phase_offset` (no jitter is drawn for them).
        movers: Vec<Mover>,
        /// A ghost course-aimed crossing, aimed at the real robot's course when its time comes.
        encounter: Option<Crossing>,
    },
}

/// Everything that defines one environment. Built by the experiment plan.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvConfig {
    /// The walls and static obstacles: what the sonar echoes and eq. 8 concerns.
    pub world: World,
    /// Moving obstacles; the camera percepts and eq. 7 concern the nearest one.
    pub movers: Vec<Mover>,
    /// A crossing aimed at the robot's course (`sim::crossing`, `Aim::Course`): a mover that
    /// comes into view during the episode, besides `movers`.
    pub encounter: Option<Crossing>,
    /// Where every episode starts (the paper restarts at the initial point after a collision).
    pub start: Pose,
    /// The target point (m, world frame): the centre of the goal disc.
    pub target: V2,
    /// The target is reached when the robot's centre is within this distance (m).
    pub goal_radius: f64,
    /// The robot's body and motion per step.
    pub robot: RobotConfig,
    /// The sonar ring.
    pub sonar: Sonar,
    /// The reward's values and dead bands (eq. 6–8).
    pub reward: RewardConfig,
    /// The turn (rad, positive = left) that each action makes over one control step; the action
    /// index of [`Env::step`] indexes this. The paper's seven basic actions are 0, ±10°, ±30°,
    /// ±50° (§II.B).
    pub actions: Vec<f64>,
    /// Episodes are truncated after this many control steps.
    pub max_steps: u32,
    /// The learner's observation, in order.
    pub inputs: Vec<Input>,
    /// What the observation shows of the movers.
    pub perception: Perception,
}

impl EnvConfig {
    /// The configured layout: static obstacles, start, target, movers and encounter (clones;
    /// `attempts` is 1).
    pub fn layout(&self) -> Layout {
        Layout {
            obstacles: self.world.obstacles.clone(),
            start: self.start,
            target: self.target,
            movers: self.movers.clone(),
            encounter: self.encounter,
            attempts: 1,
        }
    }
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Outcome {
    /// The robot's centre came within `goal_radius` of the target (terminated).
    Goal,
    /// The robot's disc touched a wall, a static obstacle or a moving obstacle (terminated).
    Collision,
    /// The step limit `max_steps` was reached first (truncated).
    Timeout,
}

impl Outcome {
    /// The lowercase name written to result files: `"goal"`, `"collision"` or `"timeout"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Goal => "goal",
            Outcome::Collision => "collision",
            Outcome::Timeout => "timeout",
        }
    }
}

/// What a collision was with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Body {
    /// A wall or a static obstacle.
    Static,
    /// A moving obstacle.
    Moving,
}

impl Body {
    /// The lowercase name written to result files: `"static"` or `"moving"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Body::Static => "static",
            Body::Moving => "moving",
        }
    }
}

/// The reward's parts; `total()` is what the learner receives (the paper's total reinforcement
/// signal is the sum of the three parts, §II.C).
///
/// ```
/// use qavoid::sim::env::RewardTerms;
///
/// // Closer to the target (+0.3) but into a static obstacle (−1.2).
/// let t = RewardTerms { rt: 0.3, rd: 0.0, rs: -1.2, goal: 0.0 };
/// assert!((t.total() + 0.9).abs() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RewardTerms {
    /// eq. 6.
    pub rt: f64,
    /// eq. 7 (0 without a moving obstacle).
    pub rd: f64,
    /// eq. 8.
    pub rs: f64,
    /// The goal bonus (0 in the paper).
    pub goal: f64,
}

impl RewardTerms {
    /// `rt + rd + rs + goal`, summed in that order.
    pub fn total(&self) -> f64 {
        self.rt + self.rd + self.rs + self.goal
    }
}

/// The result of one step, Gymnasium-shaped: `terminated` (goal or collision, no bootstrap) and
/// `truncated` (step limit, bootstrap) are never both true.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    /// The reward the learner receives: `terms.total()`.
    pub reward: f64,
    /// The reward's parts (eq. 6, 7, 8 and the goal bonus).
    pub terms: RewardTerms,
    /// The episode ended by goal or collision: the TD target does not bootstrap.
    pub terminated: bool,
    /// The episode ended by the step limit alone: the TD target still bootstraps.
    pub truncated: bool,
    /// Set on the last step of an episode; `None` while it goes on.
    pub outcome: Option<Outcome>,
    /// Set when the step ended in a collision (`None` otherwise). A substep that touches both a
    /// static and a moving obstacle reports `Static`.
    pub collided_with: Option<Body>,
}

/// What the robot's sensors report at one instant, in the robot's frame: the sonar and the camera.
/// Hand-made behaviours and planners decide on this, as the learner decides on its inputs.
#[derive(Clone, Debug, PartialEq)]
pub struct Percepts<'a> {
    /// Sonar ranges (m), one per beam, in the order of `sonar_headings`.
    pub sonar: &'a [f64],
    /// Each beam's axis relative to the robot's heading (rad).
    pub sonar_headings: &'a [f64],
    /// Half the beam width (rad).
    pub sonar_half_width: f64,
    /// The sonar's maximum range (m).
    pub sonar_max: f64,
    /// Distance from the robot's centre to each beam's apex (m): a reading `r` on beam `h` is a
    /// surface point `sonar_mount·(cos h, sin h) + r·(cos(h+δ), sin(h+δ))` for some |δ| ≤ half width.
    pub sonar_mount: f64,
    /// Camera: distance to the target (m).
    pub d_rt: f64,
    /// Camera: signed angle from the heading to the target (rad, (−π, π], positive = left).
    pub theta_rt: f64,
    /// Camera: the real moving obstacle nearest by centre distance; `None` when no mover is in
    /// view (none configured, or the encounter has not come into view yet).
    pub mover: Option<SeenMover>,
    /// The robot's own forward speed (m/s).
    pub speed: f64,
    /// The robot's own radius (m).
    pub radius: f64,
}

/// The nearest moving obstacle as the camera sees it: robot-relative quantities (§II.A, Fig. 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeenMover {
    /// d_rd: centre-to-centre distance (m).
    pub distance: f64,
    /// Signed angle from the robot's heading to the mover's centre (rad, (−π, π], positive =
    /// left): where it is, not where it goes.
    pub bearing: f64,
    /// θ_rd: its direction of motion relative to the robot's heading (rad, (−π, π], see
    /// `mover::relative_heading`).
    pub heading: f64,
    /// v_do (m/s): its current speed, 0 once stopped at a wall.
    pub speed: f64,
    /// Its disc's radius (m).
    pub radius: f64,
}

impl SeenMover {
    /// Where the camera sees `mover` (in state `st`) from `pose`; its bearing NaN unless
    /// `bearing` asks for it (an `atan2`, which only the `bearing_rd` input and the planners
    /// read).
    pub(crate) fn of(pose: Pose, mover: &Mover, st: &MoverState, bearing: bool) -> SeenMover {
        let d = st.pos - pose.pos;
        SeenMover {
            distance: d.norm(),
            bearing: if bearing { wrap_angle(d.angle() - pose.heading) } else { f64::NAN },
            heading: relative_heading(pose.heading, st),
            speed: st.speed,
            radius: mover.radius,
        }
    }
}

/// A name for the action that turns by `turn` radians: `forward`, `left_30`, `right_10`, …. The
/// turn is rounded to whole degrees, so turns within ±0.5° of 0 are all `forward`.
///
/// ```
/// use qavoid::sim::env::action_name;
///
/// assert_eq!(action_name(0.0), "forward");
/// assert_eq!(action_name(30f64.to_radians()), "left_30");
/// assert_eq!(action_name(-50f64.to_radians()), "right_50");
/// ```
pub fn action_name(turn: f64) -> String {
    let deg = turn.to_degrees().round() as i64;
    match deg {
        0 => "forward".into(),
        d if d > 0 => format!("left_{d}"),
        d => format!("right_{}", -d),
    }
}

/// The three-way comparison shared by eq. 6, 7 and 8: `closer` when the distance fell by more than
/// the dead band, `farther` when it rose by more, 0 otherwise.
fn closer_farther(prev: f64, now: f64, dead_band: f64, closer: f64, farther: f64) -> f64 {
    if now < prev - dead_band {
        closer
    } else if now > prev + dead_band {
        farther
    } else {
        0.0
    }
}

/// eq. 6 on the target distance d_rt (m) before and after a step: `target_closer` when it fell by
/// more than `target_dead_band`, `target_farther` when it rose by more, 0 otherwise.
///
/// ```
/// use qavoid::sim::env::{dynamic_reward, static_reward, target_reward, RewardConfig};
///
/// // The paper's values, with 1 cm dead bands.
/// let cfg = RewardConfig {
///     target_closer: 0.3,
///     target_farther: -0.3,
///     target_dead_band: 0.01,
///     dynamic_closer: -0.5,
///     dynamic_farther: 0.5,
///     dynamic_collision: -1.0,
///     dynamic_sense_range: 1.5,
///     dynamic_dead_band: 0.01,
///     static_closer: -0.6,
///     static_farther: 0.6,
///     static_collision: -1.2,
///     static_sense_range: 1.0,
///     static_dead_band: 0.01,
///     goal: 0.0,
/// };
/// assert_eq!(target_reward(5.0, 4.85, &cfg), 0.3); // 15 cm closer
/// assert_eq!(target_reward(5.0, 5.005, &cfg), 0.0); // within the dead band
/// assert_eq!(dynamic_reward(1.2, 1.0, false, &cfg), -0.5); // the mover got nearer
/// assert_eq!(static_reward(0.6, 0.8, false, &cfg), 0.6); // away from the obstacle
/// assert_eq!(static_reward(0.6, 0.8, true, &cfg), -1.2); // a collision overrides
/// ```
pub fn target_reward(prev: f64, now: f64, cfg: &RewardConfig) -> f64 {
    closer_farther(prev, now, cfg.target_dead_band, cfg.target_closer, cfg.target_farther)
}

/// eq. 7 on d_rd (m) before and after a step (each already clamped to `dynamic_sense_range`):
/// `dynamic_collision` when `collided` (with a moving obstacle); then `dynamic_closer` /
/// `dynamic_farther` beyond `dynamic_dead_band`; 0 otherwise. Note the signs: closer to the
/// moving obstacle is penalised.
pub fn dynamic_reward(prev: f64, now: f64, collided: bool, cfg: &RewardConfig) -> f64 {
    if collided {
        cfg.dynamic_collision
    } else {
        closer_farther(prev, now, cfg.dynamic_dead_band, cfg.dynamic_closer, cfg.dynamic_farther)
    }
}

/// eq. 8 on the static obstacle distance (m; the environment uses the minimum sonar range) before
/// and after a step (each already clamped to `static_sense_range`): `static_collision` when
/// `collided` (with a wall or static obstacle); then `static_closer` / `static_farther` beyond
/// `static_dead_band`; 0 otherwise.
pub fn static_reward(prev: f64, now: f64, collided: bool, cfg: &RewardConfig) -> f64 {
    if collided {
        cfg.static_collision
    } else {
        closer_farther(prev, now, cfg.static_dead_band, cfg.static_closer, cfg.static_farther)
    }
}

/// A running episode. Owns its configuration. Allocates in `new`, in the `set_*` methods (which
/// may grow buffers), in the methods that return a `Vec`, and when a course-aimed encounter first
/// comes into view in an episode (a push that grows the movers' buffers at most once); a reset
/// under `Perception::Ghost` also collects the ghost movers' phases into a new `Vec`. Stepping and
/// other resets reuse their buffers.
///
/// The step contract is Gymnasium's: [`Env::step`] returns `terminated` for a goal or a
/// collision and `truncated` for the step limit, never both; after either, call [`Env::reset`]
/// (or `reset_with_phases`) before stepping again.
///
/// ```
/// use qavoid::sim::env::{Env, EnvConfig, Input, Perception, RewardConfig, RobotConfig};
/// use qavoid::sim::geometry::{Arena, V2};
/// use qavoid::sim::robot::Pose;
/// use qavoid::sim::sonar::Sonar;
/// use qavoid::sim::world::World;
///
/// let deg = |d: &[f64]| d.iter().map(|d| d.to_radians()).collect::<Vec<_>>();
/// let cfg = EnvConfig {
///     world: World { arena: Arena { width: 10.0, height: 10.0 }, obstacles: vec![] },
///     movers: vec![],
///     encounter: None,
///     start: Pose { pos: V2::new(2.0, 5.0), heading: 0.0 },
///     target: V2::new(8.0, 5.0),
///     goal_radius: 0.3,
///     robot: RobotConfig { radius: 0.15, wheel_base: 0.2, speed: 0.3, control_step: 0.5, substeps: 5 },
///     sonar: Sonar::new(deg(&[50.0, 30.0, 10.0, -10.0, -30.0, -50.0]), 15f64.to_radians(), 0.1, 5.0, 0.15),
///     reward: RewardConfig {
///         target_closer: 0.3,
///         target_farther: -0.3,
///         target_dead_band: 0.01,
///         dynamic_closer: -0.5,
///         dynamic_farther: 0.5,
///         dynamic_collision: -1.0,
///         dynamic_sense_range: 1.5,
///         dynamic_dead_band: 0.01,
///         static_closer: -0.6,
///         static_farther: 0.6,
///         static_collision: -1.2,
///         static_sense_range: 1.0,
///         static_dead_band: 0.01,
///         goal: 0.0,
///     },
///     actions: deg(&[0.0, 10.0, 30.0, 50.0, -10.0, -30.0, -50.0]),
///     max_steps: 100,
///     inputs: vec![Input::Sonar, Input::ThetaRt],
///     perception: Perception::Seen,
/// };
/// let mut env = Env::new(cfg);
/// assert_eq!(env.obs_dim(), 7);
/// // Forward for one 0.5 s step at 0.3 m/s: 0.15 m towards the target, in open space.
/// let r = env.step(0);
/// assert!((env.pose().pos.x - 2.15).abs() < 1e-12);
/// assert!((env.d_rt() - 5.85).abs() < 1e-12);
/// assert_eq!((r.terms.rt, r.terms.rd, r.terms.rs), (0.3, 0.0, 0.0));
/// assert!(!r.terminated && !r.truncated && r.outcome.is_none());
/// ```
#[derive(Clone, Debug)]
pub struct Env {
    cfg: EnvConfig,
    pose: Pose,
    steps: u32,
    /// Simulated time since the episode started (s).
    time: f64,
    /// Each configured mover's start phase for this episode (s).
    phases: Vec<f64>,
    /// The movers there now: the configured ones, and the encounter's once it came into view.
    movers: Movers,
    /// With `Perception::Ghost`: the movers the observation shows instead.
    ghost: Movers,
    /// The sonar's readings at the pose: read with the pose when the observation shows them
    /// (`Input::Sonar`), else only when first asked for ([`Env::sonar`]). Eq. 8 alone asks
    /// nothing far from every surface ([`Env::static_distance`]).
    sonar: OnceCell<Vec<f64>>,
    /// The buffer the next reading fills: the last readings', once the pose moved on. In a
    /// `RefCell` so that a reading first asked for through `&self` ([`Env::sonar`]) fills it
    /// rather than a new one (no allocation per step).
    spare: RefCell<Vec<f64>>,
    /// Scratch: each static obstacle's distance from where the current step started.
    step_start_distances: Vec<f64>,
    path_length: f64,
    min_clearance: f64,
    /// The episode's closest approach to a mover.
    approach: Approach,
    /// (cos, sin) of the pose's heading (`V2::from_angle`), kept with the pose ([`Env::sense`]):
    /// the sonar's, and the next walk's start.
    facing: V2,
    /// The step of each basic action, in the actions' order, with the turn's bits: the wheel
    /// speeds and the rotation per substep, worked out once.
    arcs: Vec<(u64, ArcStep)>,
    /// `num::largest_square_within` of the goal radius, worked out once: the walk's goal test
    /// on the squared distance ([`Course::goal_within2`]).
    goal_within2: f64,
    /// The nearest real mover now, its bearing NaN ([`Env::sense`]): brought up to date wherever
    /// the pose, the time or the movers change (`restart`, `place`, `end_step`).
    sighted: Option<SeenMover>,
    /// With `Perception::Frozen`: what the camera saw at the episode's start.
    frozen: Option<SeenMover>,
    /// The distances eq. 6–8 compare at the pose, as the last step's end computed them for its
    /// reward, for the next step's start; cleared wherever the pose, the time or the movers
    /// change ([`Env::sense`]).
    at_pose: Option<Before>,
    done: bool,
}

impl Env {
    /// A new environment, reset with every mover at phase 0 (not at its `phase_offset`: call
    /// [`Env::reset`] or [`Env::reset_with_phases`] to set the phases).
    pub fn new(cfg: EnvConfig) -> Self {
        let n = cfg.sonar.headings.len();
        let goal_within2 = crate::num::largest_square_within(cfg.goal_radius);
        let mut env = Env {
            pose: cfg.start,
            phases: vec![0.0; cfg.movers.len()],
            movers: Movers::default(),
            ghost: Movers::default(),
            cfg,
            steps: 0,
            time: 0.0,
            sonar: OnceCell::new(),
            spare: RefCell::new(vec![0.0; n]),
            step_start_distances: Vec::new(),
            path_length: 0.0,
            min_clearance: f64::INFINITY,
            approach: Approach::none(),
            sighted: None,
            facing: V2::new(1.0, 0.0),
            arcs: Vec::new(),
            goal_within2,
            frozen: None,
            at_pose: None,
            done: false,
        };
        env.arcs = env.cfg.actions.iter().map(|&turn| (turn.to_bits(), env.arc(turn))).collect();
        env.restart();
        env
    }

    /// The configuration, as last changed by the `set_*` methods.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// Starts a new episode from the initial point (the paper restarts there after a collision).
    /// Draws each mover's start phase from `rng`: one uniform draw per mover, always, so that the
    /// stream advances the same way whatever the jitter. Mover `i`'s phase (s) is
    /// `phase_offset + phase_jitter · (2u − 1)`, u uniform in [0, 1).
    pub fn reset(&mut self, rng: &mut impl Rng) {
        for (phase, m) in self.phases.iter_mut().zip(&self.cfg.movers) {
            let u: f64 = rng.random();
            *phase = m.phase_offset + m.phase_jitter * (2.0 * u - 1.0);
        }
        self.restart();
    }

    /// Replaces the moving obstacles and the course-aimed encounter (keeping the static layout)
    /// for the episodes that follow; call `reset` next.
    pub fn set_movers(&mut self, movers: &[Mover], encounter: Option<Crossing>) {
        self.cfg.movers.clear();
        self.cfg.movers.extend_from_slice(movers);
        self.cfg.encounter = encounter;
        self.phases.resize(movers.len(), 0.0);
        self.restart();
    }

    /// Changes what the observation shows of the movers, from the next episode on (call `reset`
    /// next).
    pub fn set_perception(&mut self, perception: Perception) {
        self.cfg.perception = perception;
        self.restart();
    }

    /// Replaces the layout (static obstacles, start, target, movers, encounter) for the episodes
    /// that follow; call `reset` next. Reuses the buffers' capacity, so cycling through layouts of
    /// similar size allocates rarely.
    pub fn set_layout(&mut self, layout: &Layout) {
        self.cfg.world.obstacles.clear();
        self.cfg.world.obstacles.extend_from_slice(&layout.obstacles);
        self.cfg.start = layout.start;
        self.cfg.target = layout.target;
        self.set_movers(&layout.movers, layout.encounter);
    }

    /// Puts the robot at `pose` at simulated time `time` (the movers where they are then, with
    /// this episode's phases), its sonar read there when the observation shows it (else when
    /// asked for): for querying a policy over the arena (Q maps), not for running an episode
    /// (call `reset` before stepping again).
    pub fn place(&mut self, pose: Pose, time: f64) {
        self.pose = pose;
        self.time = time;
        self.sense(V2::from_angle(self.pose.heading));
    }

    /// Starts a new episode with the given mover phases (s), one per configured mover (the
    /// encounter's is set when it comes into view). Draws nothing.
    ///
    /// # Panics
    ///
    /// If `phases.len()` differs from the number of configured movers.
    pub fn reset_with_phases(&mut self, phases: &[f64]) {
        self.phases.copy_from_slice(phases);
        self.restart();
    }

    fn restart(&mut self) {
        self.pose = self.cfg.start;
        self.steps = 0;
        self.time = 0.0;
        self.path_length = 0.0;
        self.done = false;
        let arena = self.cfg.world.arena;
        self.movers.restart(&self.cfg.movers, &self.phases, self.cfg.encounter, &arena);
        match &self.cfg.perception {
            Perception::Ghost { movers, encounter } => {
                let phases: Vec<f64> = movers.iter().map(|m| m.phase_offset).collect();
                self.ghost.restart(movers, &phases, *encounter, &arena);
            }
            _ => self.ghost.restart(&[], &[], None, &arena),
        }
        self.min_clearance = self.surface_clearance().max(0.0);
        self.approach = Approach::none();
        self.track_moving_gap();
        self.sense(V2::from_angle(self.pose.heading));
        self.frozen = None;
        self.freeze_if_seen();
    }

    /// With `Perception::Frozen`: holds what the camera sees at the first observation that shows
    /// a mover (the episode's start, or the end of the step in which the encounter came into
    /// view).
    fn freeze_if_seen(&mut self) {
        if matches!(self.cfg.perception, Perception::Frozen) && self.frozen.is_none() {
            self.frozen = self.nearest_mover(true);
        }
    }

    /// The robot's pose now (world frame).
    pub fn pose(&self) -> Pose {
        self.pose
    }
    /// Control steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.steps
    }
    /// Simulated time since the episode started (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// This episode's mover phases (s).
    pub fn phases(&self) -> &[f64] {
        &self.phases
    }
    /// Current sonar ranges (m), read now if they were not yet at this pose.
    pub fn sonar(&self) -> &[f64] {
        self.sonar.get_or_init(|| self.read_sonar())
    }

    /// The sonar read at the pose into the spare buffer, which the caller keeps or gives back.
    fn read_sonar(&self) -> Vec<f64> {
        let mut out = self.spare.take();
        out.resize(self.cfg.sonar.headings.len(), 0.0);
        self.cfg.sonar.read_facing(&self.cfg.world, self.pose, self.facing, &mut out);
        out
    }
    /// Distance travelled by the robot's centre in this episode (m).
    pub fn path_length(&self) -> f64 {
        self.path_length
    }
    /// Smallest gap between the robot's disc and any wall or static obstacle in this episode (m).
    pub fn min_clearance(&self) -> f64 {
        self.min_clearance
    }
    /// Smallest gap between the robot's disc and a moving obstacle's disc in this episode (m;
    /// infinite without movers).
    pub fn min_moving_gap(&self) -> f64 {
        self.approach.gap
    }
    /// Camera percept d_rt: distance from the robot to the target (m).
    pub fn d_rt(&self) -> f64 {
        (self.cfg.target - self.pose.pos).norm()
    }
    /// Camera percept θ_rt: signed angle from the robot's heading to the target, (−π, π].
    pub fn theta_rt(&self) -> f64 {
        wrap_angle((self.cfg.target - self.pose.pos).angle() - self.pose.heading)
    }
    /// Gap between the robot's disc and the nearest wall or obstacle now (m, ≤ 0 on contact).
    pub fn surface_clearance(&self) -> f64 {
        self.cfg.world.clearance(self.pose.pos) - self.cfg.robot.radius
    }
    /// How many movers an episode shows: the configured ones, and one for a course-aimed
    /// encounter (in view or not yet).
    pub fn mover_slots(&self) -> usize {
        self.cfg.movers.len() + usize::from(self.cfg.encounter.is_some())
    }
    /// Mover `i`'s state now (`i` < the movers in view: the configured ones, then the encounter's
    /// once it came into view). Panics when `i` is not below the number of movers in view.
    pub fn mover_state(&self, i: usize) -> MoverState {
        self.movers.state(i, self.time)
    }
    /// Each mover slot's position now, NaN for an encounter not yet in view.
    pub fn mover_positions(&self) -> Vec<V2> {
        (0..self.mover_slots())
            .map(|i| {
                if i < self.movers.list().0.len() {
                    self.mover_state(i).pos
                } else {
                    V2::new(f64::NAN, f64::NAN)
                }
            })
            .collect()
    }
    /// The movers there now (the encounter's once in view), with their phases.
    pub fn movers_in_view(&self) -> (&[Mover], &[f64]) {
        self.movers.list()
    }
    /// The nearest real mover by centre distance, as the camera sees it (its bearing NaN unless
    /// `bearing`, [`SeenMover::of`]).
    fn nearest_mover(&self, bearing: bool) -> Option<SeenMover> {
        if bearing {
            return self.movers.nearest(self.pose, self.time, true);
        }
        debug_assert!(
            {
                let fresh = self.movers.nearest(self.pose, self.time, false);
                let bits = |m: Option<SeenMover>| {
                    m.map(|m| [m.distance, m.heading, m.speed, m.radius].map(f64::to_bits))
                };
                bits(fresh) == bits(self.sighted)
            },
            "the kept nearest mover is out of date"
        );
        self.sighted
    }

    /// The mover the learner's observation shows (see [`Perception`]), with its bearing when an
    /// input reads it.
    fn perceived_mover(&self) -> Option<SeenMover> {
        let bearing = self.cfg.inputs.contains(&Input::BearingRd);
        match &self.cfg.perception {
            Perception::Seen => self.nearest_mover(bearing),
            Perception::Constant => None,
            Perception::Frozen => self.frozen,
            Perception::Ghost { .. } => self.ghost.nearest(self.pose, self.time, bearing),
        }
    }
    /// Where the robot and a mover came closest in this episode, at substep resolution:
    /// (time, robot position, mover position). `None` without movers.
    pub fn closest_approach(&self) -> Option<(f64, V2, V2)> {
        self.approach.closest()
    }
    /// Brings a due encounter into view and records the current gap to the movers.
    fn track_moving_gap(&mut self) {
        let kin = self.kin();
        self.mover_gap().at(&kin);
    }
    /// Camera percepts of the nearest real moving obstacle: d_rd (centre distance, m), θ_rd (rad)
    /// and v_do (m/s). `None` while no mover is in view.
    pub fn moving_percepts(&self) -> Option<(f64, f64, f64)> {
        self.nearest_mover(false).map(|m| (m.distance, m.heading, m.speed))
    }

    /// Everything the sonar and the camera report now (the real movers, whatever the
    /// observation's `Perception`).
    pub fn percepts(&self) -> Percepts<'_> {
        let mover = self.nearest_mover(true);
        Percepts {
            sonar: self.sonar(),
            sonar_headings: &self.cfg.sonar.headings,
            sonar_half_width: self.cfg.sonar.half_width,
            sonar_max: self.cfg.sonar.max_range,
            sonar_mount: self.cfg.sonar.mount_radius,
            d_rt: self.d_rt(),
            theta_rt: self.theta_rt(),
            mover,
            speed: self.cfg.robot.speed,
            radius: self.cfg.robot.radius,
        }
    }
    /// Length of the observation vector: the sum of the inputs' widths.
    pub fn obs_dim(&self) -> usize {
        self.cfg.inputs.iter().map(|i| i.width(self.cfg.sonar.headings.len())).sum()
    }

    /// The range of each normalised observation input, in order (what a discretiser cuts). These
    /// are declared bounds, not clamps: `SpeedDo` and `VelocityRd` exceed their ±2 when a mover is
    /// more than twice as fast as the robot.
    pub fn obs_ranges(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(self.obs_dim());
        for input in &self.cfg.inputs {
            match input {
                Input::Sonar => out.extend(self.cfg.sonar.headings.iter().map(|_| (0.0, 1.0))),
                Input::ThetaRt | Input::ThetaRd | Input::BearingRd => out.push((-1.0, 1.0)),
                Input::DistanceRt | Input::DistanceRd => out.push((0.0, 1.0)),
                Input::SpeedDo => out.push((0.0, 2.0)),
                Input::VelocityRd => out.extend([(-2.0, 2.0), (-2.0, 2.0)]),
            }
        }
        out
    }

    /// Writes the normalised observation into `out` (length `obs_dim()`), input by input as
    /// documented on [`Input`], showing the movers as the configured [`Perception`] says.
    ///
    /// # Panics
    ///
    /// If `out` is shorter than `obs_dim()` (a longer `out` is caught only by a `debug_assert!`).
    pub fn observe(&self, out: &mut [f64]) {
        use std::f64::consts::PI;
        let mut k = 0;
        let seen = self.perceived_mover();
        let distance = seen.map_or(self.cfg.sonar.max_range, |m| m.distance);
        let (bearing, heading, speed) = seen.map_or((0.0, 0.0, 0.0), |m| (m.bearing, m.heading, m.speed));
        for input in &self.cfg.inputs {
            let v = match input {
                Input::Sonar => {
                    let blind = matches!(self.cfg.perception, Perception::Constant);
                    for &r in self.sonar() {
                        out[k] = if blind { 1.0 } else { r / self.cfg.sonar.max_range };
                        k += 1;
                    }
                    continue;
                }
                Input::ThetaRt => self.theta_rt() / PI,
                Input::DistanceRt => {
                    let a = self.cfg.world.arena;
                    self.d_rt() / crate::num::hypot(a.width, a.height)
                }
                Input::DistanceRd => (distance / self.cfg.sonar.max_range).min(1.0),
                Input::ThetaRd => heading / PI,
                Input::SpeedDo => speed / self.cfg.robot.speed,
                Input::BearingRd => bearing / PI,
                Input::VelocityRd => {
                    let v = speed / self.cfg.robot.speed;
                    let (sin, cos) = crate::num::sin_cos(heading);
                    out[k] = v * cos;
                    out[k + 1] = v * sin;
                    k += 2;
                    continue;
                }
            };
            out[k] = v;
            k += 1;
        }
        debug_assert_eq!(k, out.len());
    }

    /// The obstacle distance that eq. 8 compares: the minimum sonar range, clamped to the sensing
    /// range. Without reading the sonar where every reading is beyond that range: the same value.
    fn static_distance(&self) -> f64 {
        let range = self.cfg.reward.static_sense_range;
        if self.sonar.get().is_none() && self.echoes_beyond(range) {
            debug_assert!(
                {
                    let out = self.read_sonar();
                    let beyond = out.iter().all(|&r| r >= range);
                    self.spare.replace(out);
                    beyond
                },
                "a reading within {range} m"
            );
            return range;
        }
        self.sonar().iter().copied().fold(range, f64::min)
    }

    /// Whether every sonar reading at the pose is at least `range` without reading it: the
    /// nearest surface lies beyond `range` (and a margin of 1 nm, for rounding) of every
    /// transducer, which sits `mount_radius` from the centre, and `range` is not beyond what the
    /// sonar reports (a reading is clamped to `[min_range, max_range]`).
    fn echoes_beyond(&self, range: f64) -> bool {
        let sonar = &self.cfg.sonar;
        range <= sonar.max_range
            && self.cfg.world.clearance(self.pose.pos) - sonar.mount_radius > range + 1e-9
    }

    /// The distance that eq. 7 compares: d_rd clamped to the sensing range (the range itself
    /// without movers, so eq. 7 is then always 0).
    fn dynamic_distance(&self) -> f64 {
        let range = self.cfg.reward.dynamic_sense_range;
        self.moving_percepts().map_or(range, |(d, _, _)| d.min(range))
    }

    /// Executes action `action` (an index into `EnvConfig::actions`) for one control step: see
    /// [`Env::step_turn`]. Panics if the episode has already ended (call `reset`), or if `action`
    /// is out of range.
    pub fn step(&mut self, action: usize) -> StepResult {
        self.step_arc(self.action_arc(action))
    }

    /// Executes a turn of `turn` rad over one control step at the robot's speed: a continuous
    /// command, for controllers that are not limited to the basic actions. Panics if the episode
    /// has already ended.
    ///
    /// The step's arc is walked in `substeps` substeps; after each the movers advance, a due
    /// encounter comes into view, and the episode ends at the first substep whose robot disc
    /// touches a wall or static obstacle, then a mover, then reaches the goal (checked in that
    /// order). The sonar is read at the end, and the reward compares each distance before and
    /// after the whole step (eq. 6–8); eq. 7 is 0 when the episode has no mover slots.
    pub fn step_turn(&mut self, turn: f64) -> StepResult {
        self.step_arc(self.arc_of(turn))
    }

    /// [`Env::step_turn`] along the turn's `arc`.
    fn step_arc(&mut self, arc: ArcStep) -> StepResult {
        let (before, mut kin) = self.begin_step();
        // The obstacles' distances from the step's start: each substep skips those that cannot
        // be nearest (`World::clearance_from`).
        self.cfg.world.distances(kin.pos, &mut self.step_start_distances);
        let course = self.course();
        // A step that stays farther from every surface than the episode has already come leaves
        // the smallest clearance as it is and touches nothing: its substeps need no clearance.
        // Clearance changes by at most the distance moved, and the walk moves at most
        // `substeps` arc lengths from the start (margin 1 µm, as `World::clearance_from`).
        let start =
            self.step_start_distances.iter().copied().fold(self.cfg.world.arena.clearance(kin.pos), f64::min);
        let reach = arc.length() * f64::from(course.substeps);
        let clear = start - reach - course.radius - 1e-6 > kin.min_clearance;
        let Env { cfg, movers, ghost, approach, step_start_distances, .. } = self;
        let gap = MoverGap { cfg, movers, ghost, approach };
        let mut around = Around { gap, from: step_start_distances, clear };
        let ended = walk(&mut kin, &arc, &course, true, &mut around);
        self.end_step(before, kin, ended, V2::from_angle(kin.heading))
    }

    /// This environment's movers for a walk (alone or in lanes, `sim::movers`).
    pub(crate) fn mover_gap(&mut self) -> MoverGap<'_> {
        let Env { cfg, movers, ghost, approach, .. } = self;
        MoverGap { cfg, movers, ghost, approach }
    }

    /// What a walk needs of the configuration ([`super::walk::walk`]).
    pub(crate) fn course(&self) -> Course {
        let robot = &self.cfg.robot;
        Course {
            substeps: robot.substeps,
            h: robot.control_step / f64::from(robot.substeps),
            radius: robot.radius,
            target: self.cfg.target,
            goal_within2: self.goal_within2,
        }
    }

    /// Whether this environment's steps can walk in lanes ([`super::walk::step_lanes`]) beside
    /// the others in `cfg`'s world: its world, robot, target and goal radius are `cfg`'s (its
    /// movers are its own: each lane walks with its own, `sim::movers`).
    pub(crate) fn walks_in(&self, cfg: &EnvConfig) -> bool {
        let own = &self.cfg;
        own.robot == cfg.robot
            && own.target == cfg.target
            && own.goal_radius == cfg.goal_radius
            && own.world == cfg.world
    }

    /// The robot's state for a walk.
    fn kin(&self) -> Kin {
        Kin {
            pos: self.pose.pos,
            heading: self.pose.heading,
            facing: self.facing,
            time: self.time,
            path_length: self.path_length,
            min_clearance: self.min_clearance,
        }
    }

    /// A step's start: the distances eq. 6–8 compare, and where the walk starts. Panics if the
    /// episode has already ended.
    pub(crate) fn begin_step(&mut self) -> (Before, Kin) {
        assert!(!self.done, "step after the episode ended; call reset()");
        let before = self.at_pose.take().unwrap_or_else(|| self.distances());
        debug_assert!(before.same_bits(&self.distances()), "the kept distances are out of date");
        debug_assert!(self.facing == V2::from_angle(self.pose.heading), "the kept facing is out of date");
        (before, self.kin())
    }

    /// The step of basic action `action` (an index into `EnvConfig::actions`), worked out once.
    /// Panics if `action` is out of range.
    pub(crate) fn action_arc(&self, action: usize) -> ArcStep {
        self.arcs[action].1
    }

    /// The step of a turn of `turn` (rad): a basic action's, worked out once, when it is one
    /// (the same bits as working it out).
    fn arc_of(&self, turn: f64) -> ArcStep {
        self.arcs.iter().find(|a| a.0 == turn.to_bits()).map_or_else(|| self.arc(turn), |a| a.1)
    }

    /// The distances eq. 6–8 compare, at the pose.
    fn distances(&self) -> Before {
        Before { d_rt: self.d_rt(), statics: self.static_distance(), moving: self.dynamic_distance() }
    }

    /// The step of a turn of `turn` (rad) over one control step.
    fn arc(&self, turn: f64) -> ArcStep {
        let robot = self.cfg.robot;
        let (vl, vr) = wheel_speeds(robot.speed, turn, robot.control_step, robot.wheel_base);
        ArcStep::new(vl, vr, robot.wheel_base, self.course().h)
    }

    /// What is kept with the pose, brought up to date after the pose, the time or the movers
    /// change: the facing (`V2::from_angle` of the pose's heading, from the caller), the sonar
    /// read there (when the observation shows it; else it is read when first asked for,
    /// [`Env::sonar`]), and the camera's nearest mover (without its bearing,
    /// [`Env::nearest_mover`]).
    fn sense(&mut self, facing: V2) {
        self.at_pose = None;
        self.facing = facing;
        if let Some(last) = self.sonar.take() {
            *self.spare.get_mut() = last;
        }
        if self.cfg.inputs.contains(&Input::Sonar) {
            // Read now, with the pose, into the spare buffer: the observation shows it.
            self.sonar();
        }
        self.sighted = self.movers.nearest(self.pose, self.time, false);
    }

    /// A step's end, after the walk that left the robot at `kin` and ended as `ended`: the
    /// sonar, the reward (eq. 6–8) and the outcome. `facing` is `V2::from_angle(kin.heading)`
    /// (the lanes compute eight at once, `num::sin_cos_lanes`).
    pub(crate) fn end_step(
        &mut self,
        before: Before,
        kin: Kin,
        ended: Ended<bool>,
        facing: V2,
    ) -> StepResult {
        self.pose = Pose { pos: kin.pos, heading: kin.heading };
        self.time = kin.time;
        self.path_length = kin.path_length;
        self.min_clearance = kin.min_clearance;
        let collided_with = if ended.touched_static {
            Some(Body::Static)
        } else if ended.touched_mover {
            Some(Body::Moving)
        } else {
            None
        };
        let reached = ended.reached;
        self.steps += 1;
        self.sense(facing);
        self.freeze_if_seen();

        let now = self.distances();
        let rcfg = &self.cfg.reward;
        let terms = RewardTerms {
            rt: target_reward(before.d_rt, now.d_rt, rcfg),
            rd: if self.mover_slots() == 0 {
                0.0
            } else {
                dynamic_reward(before.moving, now.moving, collided_with == Some(Body::Moving), rcfg)
            },
            rs: static_reward(before.statics, now.statics, collided_with == Some(Body::Static), rcfg),
            goal: if reached { rcfg.goal } else { 0.0 },
        };
        self.at_pose = Some(now);
        let terminated = collided_with.is_some() || reached;
        let truncated = !terminated && self.steps >= self.cfg.max_steps;
        let outcome = if collided_with.is_some() {
            Some(Outcome::Collision)
        } else if reached {
            Some(Outcome::Goal)
        } else if truncated {
            Some(Outcome::Timeout)
        } else {
            None
        };
        self.done = outcome.is_some();
        StepResult { reward: terms.total(), terms, terminated, truncated, outcome, collided_with }
    }
}

/// One environment's surroundings during its own walk: the world, with the movers brought into
/// view when due and their gap recorded ([`Env::step_turn`]).
struct Around<'a> {
    gap: MoverGap<'a>,
    /// The obstacles' distances from the step's start (`World::clearance_from`).
    from: &'a [f64],
    /// The step cannot come nearer to a surface than the episode's smallest clearance so far:
    /// every substep's clearance reads as infinite, which leaves the walk's record and checks as
    /// the true one would ([`Env::step_turn`]).
    clear: bool,
}

impl Surroundings<f64> for Around<'_> {
    fn clearance(&self, p: V2, start: V2) -> f64 {
        if self.clear {
            return f64::INFINITY;
        }
        self.gap.cfg.world.clearance_from(p, (p - start).norm(), self.from)
    }
    fn mover_gap(&mut self, kin: &Kin, _live: bool) -> f64 {
        self.gap.at(kin)
    }
}

/// The distances eq. 6–8 compare, at a step's start.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Before {
    d_rt: f64,
    statics: f64,
    moving: f64,
}

impl Before {
    /// Whether both hold the same three numbers, bit for bit.
    fn same_bits(&self, other: &Before) -> bool {
        let bits = |b: &Before| [b.d_rt.to_bits(), b.statics.to_bits(), b.moving.to_bits()];
        bits(self) == bits(other)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sim::geometry::{Arena, Shape};

    /// The paper's reward values, with 1 cm dead bands and no goal bonus.
    pub(crate) fn reward() -> RewardConfig {
        RewardConfig {
            target_closer: 0.3,
            target_farther: -0.3,
            target_dead_band: 0.01,
            dynamic_closer: -0.5,
            dynamic_farther: 0.5,
            dynamic_collision: -1.0,
            dynamic_sense_range: 1.5,
            dynamic_dead_band: 0.01,
            static_closer: -0.6,
            static_farther: 0.6,
            static_collision: -1.2,
            static_sense_range: 1.0,
            static_dead_band: 0.01,
            goal: 0.0,
        }
    }

    fn config(obstacles: Vec<Shape>, start: Pose, target: V2, max_steps: u32) -> EnvConfig {
        EnvConfig {
            world: World { arena: Arena { width: 10.0, height: 10.0 }, obstacles },
            movers: vec![],
            start,
            target,
            goal_radius: 0.3,
            robot: RobotConfig { radius: 0.15, wheel_base: 0.2, speed: 0.3, control_step: 0.5, substeps: 5 },
            sonar: Sonar::new(
                [50.0f64, 30.0, 10.0, -10.0, -30.0, -50.0].iter().map(|d| d.to_radians()).collect(),
                15f64.to_radians(),
                0.1,
                5.0,
                0.15,
            ),
            reward: reward(),
            actions: [0.0f64, 10.0, 30.0, 50.0, -10.0, -30.0, -50.0].iter().map(|d| d.to_radians()).collect(),
            max_steps,
            inputs: vec![Input::Sonar, Input::ThetaRt],
            perception: Perception::Seen,
            encounter: None,
        }
    }

    /// A basic action's step, worked out once when the environment is made, is the one its turn
    /// works out to, bit for bit, so that stepping by the action's index (`Env::step`, and the
    /// walks in lanes) and by its turn (`Env::step_turn`, as the controllers command) walk alike,
    /// episode after episode: the same poses, rewards and outcomes.
    #[test]
    fn a_basic_action_steps_as_its_turn() {
        let start = Pose { pos: V2::new(1.0, 5.0), heading: 0.3 };
        let obstacles = vec![Shape::Circle { center: V2::new(4.0, 5.0), radius: 0.6 }];
        let cfg = config(obstacles, start, V2::new(9.0, 5.0), 60);
        let (mut by_index, mut by_turn) = (Env::new(cfg.clone()), Env::new(cfg.clone()));
        for (a, &turn) in cfg.actions.iter().enumerate() {
            // `Debug` tells every f64 bit pattern apart that matters here, −0 from 0 included.
            assert_eq!(
                format!("{:?}", by_index.action_arc(a)),
                format!("{:?}", by_index.arc(turn)),
                "action {a}"
            );
        }
        let mut ends = 0;
        for k in 0..600usize {
            let a = (k * 5 + k / 7) % cfg.actions.len();
            let (x, y) = (by_index.step(a), by_turn.step_turn(cfg.actions[a]));
            let state = |e: &Env, r: &StepResult| {
                let p = e.pose();
                format!(
                    "{:?} {:?} {:?}",
                    [p.pos.x, p.pos.y, p.heading, r.reward].map(f64::to_bits),
                    r.outcome,
                    r.terms
                )
            };
            assert_eq!(state(&by_index, &x), state(&by_turn, &y), "step {k}");
            if x.outcome.is_some() {
                ends += 1;
                by_index.reset_with_phases(&[]);
                by_turn.reset_with_phases(&[]);
            }
        }
        assert!(ends > 5, "only {ends} episodes ended");
    }

    /// An environment whose observation does not show the sonar reads it only where eq. 8 could
    /// see an echo within its range, and its rewards and readings are those of one that reads it
    /// at every pose, bit for bit; eq. 8's sensing range below, at and beyond the sonar's range.
    #[test]
    fn the_sonar_unread_far_from_every_surface_gives_the_same_bits() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let obstacles = vec![
            Shape::Circle { center: V2::new(4.0, 5.0), radius: 0.6 },
            Shape::Rect { min: V2::new(6.5, 2.0), max: V2::new(7.5, 6.0) },
        ];
        let (mut skipped, mut read) = (0, 0);
        for (sense_range, max_range) in [(0.5, 5.0), (1.0, 5.0), (5.0, 5.0), (1.0, 0.8)] {
            let start = Pose { pos: V2::new(1.0, 5.0), heading: 0.0 };
            let mut seeing = config(obstacles.clone(), start, V2::new(9.0, 5.0), 40);
            seeing.reward.static_sense_range = sense_range;
            seeing.sonar.max_range = max_range;
            let mut blind = seeing.clone();
            blind.inputs = vec![Input::ThetaRt];
            let (mut a, mut b) = (Env::new(seeing), Env::new(blind));
            for _ in 0..2000 {
                if a.done {
                    a.reset(&mut rng.clone());
                    b.reset(&mut rng);
                }
                let action = rng.random_range(0..a.cfg.actions.len());
                let (ra, rb) = (a.step(action), b.step(action));
                assert_eq!(ra.reward.to_bits(), rb.reward.to_bits());
                assert_eq!(ra.terms.rs.to_bits(), rb.terms.rs.to_bits());
                let unread = b.sonar.get().is_none();
                assert_eq!(a.static_distance().to_bits(), b.static_distance().to_bits());
                if unread && b.sonar.get().is_none() {
                    skipped += 1;
                } else {
                    read += 1;
                }
                let bits = |e: &Env| e.sonar().iter().map(|r| r.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b));
            }
        }
        assert!(skipped > 500 && read > 500, "skipped {skipped}, read {read}");
    }

    #[test]
    fn eq6_each_case() {
        let r = reward();
        assert_eq!(target_reward(5.0, 4.85, &r), 0.3);
        assert_eq!(target_reward(5.0, 5.15, &r), -0.3);
        assert_eq!(target_reward(5.0, 5.005, &r), 0.0);
        assert_eq!(target_reward(5.0, 4.995, &r), 0.0);
    }

    #[test]
    fn eq7_each_case_collision_included() {
        let r = reward();
        assert_eq!(dynamic_reward(1.2, 1.0, false, &r), -0.5);
        assert_eq!(dynamic_reward(1.0, 1.2, false, &r), 0.5);
        assert_eq!(dynamic_reward(1.0, 1.005, false, &r), 0.0);
        assert_eq!(dynamic_reward(1.5, 1.5, false, &r), 0.0);
        assert_eq!(dynamic_reward(1.0, 1.2, true, &r), -1.0);
    }

    fn crossing(start_y: f64, jitter: f64) -> Mover {
        Mover {
            radius: 0.15,
            speed: 0.15,
            motion: crate::sim::mover::Motion::Straight {
                start: V2::new(5.0, start_y),
                heading: std::f64::consts::FRAC_PI_2,
            },
            phase_jitter: jitter,
            phase_offset: 0.0,
        }
    }

    #[test]
    fn moving_percepts_hand_computed() {
        // Robot at (2, 5) facing +x; the mover at (5, 2) moving +y at 0.15 m/s.
        let start = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let mut cfg = config(vec![], start, V2::new(8.0, 5.0), 100);
        cfg.movers = vec![crossing(2.0, 0.0)];
        cfg.inputs =
            vec![Input::DistanceRd, Input::ThetaRd, Input::ThetaRt, Input::SpeedDo, Input::BearingRd];
        let env = Env::new(cfg);
        let (d, th, v) = env.moving_percepts().unwrap();
        assert!((d - 18f64.sqrt()).abs() < 1e-12);
        assert!((th - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(v, 0.15);
        // The mover is at (3, −3) from the robot: bearing −45°.
        let seen = env.percepts().mover.unwrap();
        assert!((seen.bearing + std::f64::consts::FRAC_PI_4).abs() < 1e-12, "{seen:?}");
        let mut obs = [0.0; 5];
        env.observe(&mut obs);
        // d_rd / 5 m = 0.848528; θ_rd / π = 0.5; θ_rt = 0; v_do / v = 0.5; bearing / π = −0.25.
        assert!((obs[0] - 18f64.sqrt() / 5.0).abs() < 1e-12 && (obs[1] - 0.5).abs() < 1e-12);
        assert!(obs[2].abs() < 1e-12 && (obs[3] - 0.5).abs() < 1e-12);
        assert!((obs[4] + 0.25).abs() < 1e-12, "{obs:?}");
    }

    #[test]
    fn driving_into_a_moving_obstacle_terminates_with_eq7_collision() {
        // The mover starts at (3, 4.6) moving +y at 0.15 m/s; the robot at (2, 5) drives +x at
        // 0.3 m/s, so after about 2.35 s the centres come within 0.3 m and the discs touch.
        let start = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let mut cfg = config(vec![], start, V2::new(8.0, 5.0), 100);
        cfg.movers = vec![Mover {
            motion: crate::sim::mover::Motion::Straight {
                start: V2::new(3.0, 4.6),
                heading: std::f64::consts::FRAC_PI_2,
            },
            ..crossing(0.0, 0.0)
        }];
        let mut env = Env::new(cfg);
        let mut last = None;
        for _ in 0..20 {
            let r = env.step(0);
            if r.outcome.is_some() {
                last = Some(r);
                break;
            }
        }
        let r = last.expect("collides");
        assert_eq!(r.outcome, Some(Outcome::Collision));
        assert_eq!(r.collided_with, Some(Body::Moving));
        assert!(r.terminated && !r.truncated);
        assert_eq!(r.terms.rd, -1.0);
        assert_eq!(r.terms.rs, 0.0);
        assert_eq!(env.min_moving_gap(), 0.0);
        // Contact: centre distance ≤ 0.3 at the collision substep, > 0.3 one substep (0.03 m,
        // 0.1 s) earlier.
        let (d, _, _) = env.moving_percepts().unwrap();
        assert!(d <= 0.3 + 1e-12, "{d}");
    }

    #[test]
    fn collisions_use_the_nearest_surface_not_the_nearest_centre() {
        // A small mover whose centre is nearer (1.2 m) and a large one (r 1.0) whose centre is
        // farther (1.25 m) but whose surface is nearer: gaps 1.2 − 0.3 = 0.9 and 1.25 − 1.15 = 0.1.
        let start = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let mut cfg = config(vec![], start, V2::new(8.0, 5.0), 100);
        let still = |p: V2, r: f64| Mover {
            radius: r,
            speed: 1e-9,
            motion: crate::sim::mover::Motion::Straight { start: p, heading: 0.0 },
            phase_jitter: 0.0,
            phase_offset: 0.0,
        };
        cfg.movers = vec![still(V2::new(2.0, 6.2), 0.15), still(V2::new(3.25, 5.0), 1.0)];
        let mut env = Env::new(cfg);
        // The camera reports the nearest centre...
        let (d, _, _) = env.moving_percepts().unwrap();
        assert!((d - 1.2).abs() < 1e-6);
        // ...the clearance the nearest surface.
        assert!((env.min_moving_gap() - 0.1).abs() < 1e-6);
        // Driving +x closes the 0.1 m gap within the first step (0.15 m): collision.
        let r = env.step(0);
        assert_eq!(r.collided_with, Some(Body::Moving));
        let (_, robot, mover) = env.closest_approach().unwrap();
        assert!((mover.x - 3.25).abs() < 1e-6 && robot.x > 2.09, "{robot:?} {mover:?}");
    }

    #[test]
    fn reset_draws_mover_phases_from_the_stream() {
        use rand::SeedableRng;
        let start = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let mut cfg = config(vec![], start, V2::new(8.0, 5.0), 100);
        cfg.movers = vec![crossing(2.0, 1.5)];
        let mut env = Env::new(cfg);
        assert_eq!(env.phases(), &[0.0]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        env.reset(&mut rng);
        let p = env.phases()[0];
        assert!(p.abs() <= 1.5 && p != 0.0);
        // The mover's position is its motion at the phase: y = 2 + 0.15 · phase.
        assert!((env.mover_state(0).pos.y - (2.0 + 0.15 * p)).abs() < 1e-12);
        let mut again = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        env.reset(&mut again);
        assert_eq!(env.phases()[0], p);
    }

    #[test]
    fn eq8_each_case_collision_included() {
        let r = reward();
        assert_eq!(static_reward(0.8, 0.6, false, &r), -0.6);
        assert_eq!(static_reward(0.6, 0.8, false, &r), 0.6);
        assert_eq!(static_reward(0.8, 0.795, false, &r), 0.0);
        // Both beyond the sensing range: clamped to it, so no change.
        assert_eq!(static_reward(1.0, 1.0, false, &r), 0.0);
        // Collision overrides the distance change.
        assert_eq!(static_reward(0.8, 0.9, true, &r), -1.2);
    }

    #[test]
    fn moving_toward_the_target_in_the_open_earns_eq6_only() {
        let start = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let mut env = Env::new(config(vec![], start, V2::new(8.0, 5.0), 100));
        assert!((env.theta_rt()).abs() < 1e-12);
        let r = env.step(0);
        assert_eq!(r.terms, RewardTerms { rt: 0.3, rd: 0.0, rs: 0.0, goal: 0.0 });
        assert!(!r.terminated && !r.truncated && r.outcome.is_none());
        assert!((env.pose().pos.x - 2.15).abs() < 1e-12);
        assert!((env.path_length() - 0.15).abs() < 1e-12);
        // A 50° left arc: R = 0.3 / 1.74533 = 0.171887 m, so the centre moves to
        // (2.15 + R sin 50°, 5 + R (1 − cos 50°)) = (2.281673, 5.061400); the target then lies at
        // atan2(−0.061400, 5.718327) = −0.6152° and θ_rt = −50.6152°. The arc still closes the
        // distance (5.85 → 5.718657), so eq. 6 pays +0.3.
        let r = env.step(3);
        assert!((env.pose().pos.x - 2.281673).abs() < 1e-6 && (env.pose().pos.y - 5.061400).abs() < 1e-6);
        assert!((env.theta_rt().to_degrees() + 50.6152).abs() < 1e-3, "{}", env.theta_rt().to_degrees());
        assert_eq!(r.terms.rt, 0.3);
    }

    #[test]
    fn driving_into_an_obstacle_terminates_with_eq8_collision() {
        // Circle r = 0.5 at (3, 5); the robot's disc (0.15) touches it when its centre is at 2.35.
        let start = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let obstacle = Shape::Circle { center: V2::new(3.0, 5.0), radius: 0.5 };
        let mut env = Env::new(config(vec![obstacle], start, V2::new(8.0, 5.0), 100));
        let first = env.step(0); // to 2.15: gap 0.2, sonar nearer: eq. 8 "closer"
        assert_eq!(first.terms.rs, -0.6);
        let second = env.step(0); // to 2.30: gap 0.05
        assert!(second.outcome.is_none());
        let third = env.step(0); // the substep at 2.36 touches
        assert_eq!(third.outcome, Some(Outcome::Collision));
        assert!(third.terminated && !third.truncated);
        assert_eq!(third.terms.rs, -1.2);
        assert!((third.reward - (0.3 - 1.2)).abs() < 1e-12);
        assert!((env.pose().pos.x - 2.36).abs() < 1e-9, "{}", env.pose().pos.x);
        assert_eq!(env.min_clearance(), 0.0);
    }

    #[test]
    fn step_limit_truncates_without_terminating() {
        let start = Pose { pos: V2::new(5.0, 5.0), heading: 0.0 };
        let mut env = Env::new(config(vec![], start, V2::new(5.0, 8.0), 2));
        assert!(env.step(3).outcome.is_none());
        let r = env.step(3);
        assert!(r.truncated && !r.terminated);
        assert_eq!(r.outcome, Some(Outcome::Timeout));
    }

    #[test]
    fn reaching_the_goal_terminates() {
        let start = Pose { pos: V2::new(5.0, 5.0), heading: 0.0 };
        let mut env = Env::new(config(vec![], start, V2::new(5.5, 5.0), 100));
        assert!(env.step(0).outcome.is_none()); // 0.35 from the target
                                                // The second step's substeps reach x = 5.18 (0.32 away), then 5.21 (0.29): goal.
        let r = env.step(0);
        assert_eq!(r.outcome, Some(Outcome::Goal));
        assert!(r.terminated && !r.truncated);
        assert!((env.d_rt() - 0.29).abs() < 1e-9);
    }

    #[test]
    fn observation_is_normalised() {
        // Facing +y from (5, 3): the nearest walls inside any cone are over 5 m away (the ±10°
        // cones reach the top wall at about 6.85 m; the ±50° cones' outer edges, at 25° to the
        // side walls, reach them at 4.9 / cos 25° = 5.4 m).
        let start = Pose { pos: V2::new(5.0, 3.0), heading: std::f64::consts::FRAC_PI_2 };
        let env = Env::new(config(vec![], start, V2::new(4.0, 3.0), 100));
        let mut obs = vec![0.0; env.obs_dim()];
        assert_eq!(obs.len(), 7);
        env.observe(&mut obs);
        // All transducers see at most 5 m of open arena: normalised to 1.
        assert!(obs[..6].iter().all(|&v| v == 1.0));
        // The target is to the left: θ_rt = +90° → 0.5.
        assert!((obs[6] - 0.5).abs() < 1e-12);
    }
}
