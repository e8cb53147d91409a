//! Experiment files: the TOML as written (`ExperimentSpec`, unknown keys denied), and its
//! validation into a `Plan` whose values can no longer be wrong. Every error names the file and
//! the key.
//!
//! Two stages, as ripgrep's arguments: serde parses the file into the `*Spec` structs, whose
//! choices (learner kind, activation, inputs, exploration and schedule, mover motion) are enums,
//! so that a misspelt choice is refused with the valid ones listed; then `validate` checks
//! every value, one function per section, and builds the [`Plan`] the run loop executes.
//!
//! ```
//! use std::path::Path;
//! use qavoid::experiment::spec::{parse_table, deserialize, LearnerSpec, LearnerKind};
//! let table = parse_table(
//!     "kind = \"nn\"\ninputs = [\"sonar\", \"theta_rt\"]\nhidden = 18\nactivation = \"sigmoid\"\n\
//!      learning_rate = 0.1\ngamma = 0.7\ninit_range = 0.5\n",
//!     Path::new("learner.toml"),
//! )
//! .unwrap();
//! let learner: LearnerSpec = deserialize(table, Path::new("learner.toml")).unwrap();
//! assert_eq!(learner.kind, LearnerKind::Nn);
//! assert_eq!((learner.hidden, learner.gamma), (18, 0.7));
//! assert_eq!(learner.replay_capacity, None, "no replay: the paper's online update");
//! ```
#![warn(missing_docs)]

use std::num::{NonZeroU32, NonZeroUsize};
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::agent::behaviour::{Behaviour, BehaviourSet};
use crate::agent::explore::{Exploration, Schedule};
use crate::agent::mlp::Activation;
use crate::agent::nnq::{NnQConfig, Replay, TargetNet};
use crate::agent::tabular::TabularConfig;
use crate::agent::LearnerConfig;
use crate::seed::{stream, Purpose};
use crate::sim::crossing::{self, Aim, Crossing, CrossingConfig, StraightDrive};
use crate::sim::env::{action_name, EnvConfig, Input, Perception, RewardConfig, RobotConfig};
use crate::sim::geometry::{Arena, Shape, V2};
use crate::sim::layout::{generate, GeneratorConfig, Layout};
use crate::sim::mover::{Motion, Mover};
use crate::sim::robot::Pose;
use crate::sim::sonar::Sonar;
use crate::sim::world::World;
use crate::stats::BootstrapConfig;

/// A spec or plan error: which file, which key, what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The file could not be read. The reason is the error's source, so that the command
    /// line's one-line chain reads "`<file>: cannot read: <reason>`".
    #[error("{file}: cannot read")]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The file is not TOML.
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// The file.
        file: PathBuf,
        /// 1-based line of the error (0 when the parser gives no position).
        line: usize,
        /// 1-based column of the error (0 when the parser gives no position).
        column: usize,
        /// The parser's message, on one line.
        message: String,
    },
    /// A key is unknown, missing, mistyped or has a value that would break the run.
    #[error("{file}: key `{key}`: {message}")]
    Key {
        /// The file.
        file: PathBuf,
        /// The key's path, e.g. `learner.inputs[1]` or `controls[0] (blind): learner.kind`.
        key: String,
        /// What is wrong, on one line.
        message: String,
    },
}

/// The whole experiment file as written.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// Short id; `reproduce <id>` finds `experiments/<id>.toml`.
    pub id: String,
    /// A human title for reports and plots.
    pub title: String,
    /// Seeds, epochs and the evaluation cadence.
    pub run: RunSpec,
    /// Overrides applied by `--quick`.
    pub quick: QuickSpec,
    /// The arena's size.
    pub arena: ArenaSpec,
    /// Static obstacles (`[[obstacles]]`).
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Moving obstacles (none in fig7).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub movers: Vec<MoverSpec>,
    /// The robot's start pose.
    pub start: StartSpec,
    /// The target and its goal radius.
    pub target: TargetSpec,
    /// The robot's body and control step.
    pub robot: RobotSpec,
    /// The sonar ring.
    pub sonar: SonarSpec,
    /// The basic actions.
    pub actions: ActionsSpec,
    /// `[reward]`: the terms of eq. 6–8, as the simulator takes them (validated, not changed).
    pub reward: RewardConfig,
    /// The learner.
    pub learner: LearnerSpec,
    /// Exploration during training (eq. 1 or ε-greedy).
    pub exploration: ExplorationSpec,
    /// The statistics over seeds.
    pub stats: StatsSpec,
    /// The paper's claim the experiment measures.
    pub claim: ClaimSpec,
    /// How the trajectory plot is drawn.
    #[serde(default)]
    pub plot: PlotSpec,
    /// With this section the learner selects a basic behaviour each step, not an action.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub behaviours: Option<BehavioursSpec>,
    /// With this section the run also evaluates on procedurally generated, held-out layouts, and
    /// may train on generated layouts instead of the experiment's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generalisation: Option<GeneralisationSpec>,
    /// With this section every episode meets one moving obstacle drawn to cross the robot's
    /// way on a collision course (`sim::crossing`), and the final policy is evaluated on
    /// held-out draws. Replaces `[[movers]]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crossing: Option<CrossingSpec>,
    /// Controls: the same experiment with a few keys changed so that a claim should fail (a
    /// learner blind to the obstacle, say). The run trains each and measures its claims beside
    /// the experiment's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub controls: Vec<ControlSpec>,
}

/// One control of an experiment: a name, why it should fail, and the keys it changes.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    /// The control's name (unique, not "confirmation").
    pub name: String,
    /// What the control lacks, and which claim it should therefore fail.
    pub why: String,
    /// The keys it changes: a partial experiment file merged onto the experiment's.
    #[serde(default)]
    pub set: toml::Table,
}

/// The crossing family (src/sim/crossing.rs). Training episodes draw their crossing from the
/// seed's environment stream, greedy evaluations on the cadence from its evaluation stream, and
/// held-out draw `k` from its own stream `heldout_first + k`, which training never uses.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CrossingSpec {
    /// How the mover is aimed: "straight" (at the straight start→target line, timed against a
    /// robot that drives it; needs `fraction`) or "course" (at the robot's own course when the
    /// mover comes into view; needs `appear_s` and `lead_s`). The other aim's keys are ignored,
    /// so that a file can switch aims by setting `aim` alone.
    pub aim: AimKind,
    /// `straight`: where the track crosses the start→target segment, as a fraction of it:
    /// [low, high].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fraction: Option<[f64; 2]>,
    /// `course`: when the mover comes into view (s): [low, high].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub appear_s: Option<[f64; 2]>,
    /// `course`: how far ahead on the robot's course it is aimed (s): [low, high].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lead_s: Option<[f64; 2]>,
    /// Angle between the mover's heading and the robot's direction (degrees, either side):
    /// [low, high] within (0, 180).
    pub angle_deg: [f64; 2],
    /// The mover's speed (m/s): [low, high].
    pub speed: [f64; 2],
    /// Arrival offset as a fraction of the collision window, in [0, 1).
    pub timing: f64,
    /// The mover's disc radius (m).
    pub radius: f64,
    /// The first held-out draw's stream seed.
    pub heldout_first: u64,
    /// Held-out draws the final policy is evaluated on.
    pub heldout_draws: u32,
}

/// How a crossing is aimed (`sim::crossing::Aim`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum AimKind {
    /// `"straight"`: at the straight start→target line.
    Straight,
    /// `"course"`: at the robot's own course when the mover comes into view.
    Course,
}

/// Procedural layouts (src/sim/layout.rs) in the experiment's arena, with its robot and target
/// radius. Layout seeds are plain integers: training draws from `0 .. train_layouts`, held-out
/// evaluation uses `heldout_first ..` and the two ranges may not overlap.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GeneralisationSpec {
    /// What training runs on: the experiment's own layout, or generated ones.
    pub train: TrainLayouts,
    /// Training layout seeds `0 .. train_layouts` (used with `train = "generated"`).
    pub train_layouts: u32,
    /// The first held-out layout seed; ≥ `train_layouts`.
    pub heldout_first: u64,
    /// Held-out layouts the final policy is evaluated on.
    pub heldout_layouts: u32,
    /// Inclusive range of the number of static obstacles.
    pub static_count: [u32; 2],
    /// The chance that a static obstacle is a box rather than a disc, in [0, 1].
    pub rect_fraction: f64,
    /// A disc obstacle's radius (m): [low, high].
    pub circle_radius: [f64; 2],
    /// A box obstacle's side (m): [low, high].
    pub rect_side: [f64; 2],
    /// The least start–target distance (m).
    pub min_start_target: f64,
    /// Clearance kept around the start and the target (m).
    pub margin: f64,
    /// Moving obstacles per layout (at most 8).
    pub movers: u32,
    /// A moving obstacle's radius (m).
    pub mover_radius: f64,
    /// A moving obstacle's speed (m/s).
    pub mover_speed: f64,
    /// A moving obstacle's start-phase jitter (s), as `movers[].phase_jitter`.
    pub mover_phase_jitter: f64,
    /// The reachability check's grid cell (m), at most 1.
    pub grid_cell: f64,
    /// Draws per layout seed before the generator gives up.
    pub max_attempts: u32,
}

/// What a run with `[generalisation]` trains on (`generalisation.train`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TrainLayouts {
    /// `"fixed"`: the experiment's own layout (the paper).
    Fixed,
    /// `"generated"`: each training episode on a layout drawn uniformly from the training seeds.
    Generated,
}

impl TrainLayouts {
    /// The name in experiment files.
    pub fn as_str(self) -> &'static str {
        match self {
            TrainLayouts::Fixed => "fixed",
            TrainLayouts::Generated => "generated",
        }
    }
}

/// The held-out evaluation of a plan: generated layouts (`[generalisation]`) or crossing
/// encounters on the plan's own layout (`[crossing]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Generalisation {
    /// Training layouts by seed (`0 ..`); empty when training on the experiment's own layout.
    pub train: Vec<Layout>,
    /// Held-out layouts with their seeds.
    pub heldout: Vec<(u64, Layout)>,
    /// With a crossing family, each held-out layout's drawn crossing (empty otherwise).
    pub draws: Vec<Crossing>,
}

/// A plan's crossing family: every episode's moving obstacle is drawn (`sim::crossing`).
#[derive(Clone, Debug, PartialEq)]
pub struct CrossingFamily {
    /// The family's ranges (radians, m/s, s).
    pub config: CrossingConfig,
    /// The straight drive the crossings are timed against: the plan's start, target, robot.
    pub drive: StraightDrive,
}

impl CrossingFamily {
    /// The crossing drawn from `rng`.
    pub fn draw(&self, rng: &mut impl rand::Rng) -> Crossing {
        crossing::draw(&self.config, rng)
    }

    /// What an episode with crossing `c` holds: a mover there from the start (`Straight`), or an
    /// encounter that comes into view (`Course`).
    pub fn episode(&self, c: Crossing) -> (Vec<Mover>, Option<Crossing>) {
        match self.config.aim {
            Aim::Straight { .. } => (vec![c.straight_mover(&self.drive)], None),
            Aim::Course { .. } => (Vec::new(), Some(c)),
        }
    }

    /// The family's middle: every range at its midpoint, from the right, on time. It stands for
    /// the family where one fixed encounter is needed (the plan's own layout, the Q maps).
    pub fn nominal(&self) -> Crossing {
        let mid = |(lo, hi): (f64, f64)| 0.5 * (lo + hi);
        let (at, lead) = match self.config.aim {
            Aim::Straight { fraction } => (mid(fraction), 0.0),
            Aim::Course { appear, lead } => (mid(appear), mid(lead)),
        };
        let (angle, speed) = (mid(self.config.angle), mid(self.config.speed));
        Crossing { at, lead, side: 1.0, angle, speed, timing: 0.0, radius: self.config.radius }
    }

    /// The nominal crossing as a mover there from the start: for `Course`, as it comes into view
    /// against a robot that drives straight at the target.
    pub fn nominal_mover(&self, world: &World) -> Option<Mover> {
        let c = self.nominal();
        match self.config.aim {
            Aim::Straight { .. } => Some(c.straight_mover(&self.drive)),
            Aim::Course { .. } => {
                let d = &self.drive;
                let pose = Pose {
                    pos: d.start + V2::from_angle((d.target - d.start).angle()) * (d.speed * c.at),
                    heading: (d.target - d.start).angle(),
                };
                c.course_mover(pose, d.speed, d.radius, c.at, world)
            }
        }
    }
}

/// Behaviour-level selection (the paper's Sec. II-B): the learner's outputs are these behaviours,
/// each of which picks one of `actions.turns_deg`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BehavioursSpec {
    /// In output order: "obstacle_avoidance", "move_to_target", "wander".
    pub choices: Vec<String>,
    /// Obstacle Avoidance acts when a beam reads less than this (m).
    pub avoid_range: f64,
    /// Wander's chance per step of a random basic action.
    pub wander_turn_probability: f64,
}

/// Presentation of the trajectory plot; changes no number.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// With a moving obstacle, where the snapshots of both bodies are taken: "encounter" (around
    /// the closest approach, Fig. 8) or "arrival" (from the closest approach to the target,
    /// Fig. 9).
    #[serde(default)]
    pub snapshots: Snapshots,
}

/// Where the trajectory plot's snapshots are taken (`plot.snapshots`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Snapshots {
    /// Around the closest approach (Fig. 8).
    #[default]
    Encounter,
    /// From the closest approach to the target (Fig. 9).
    Arrival,
}

/// The paper's claim this experiment measures.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ClaimSpec {
    /// The paper's words.
    pub quote: String,
    /// The greedy success rate over seeds after the last epoch that counts as reproducing it.
    pub success_target: f64,
    /// The number of training epochs the paper gives for learning, if it gives one ("after about
    /// 300 epochs"): the mean greedy success must reach `success_target` within it. Without it,
    /// within the training budget ("after a long period of learning").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper_epochs: Option<u32>,
}

/// `[run]`: seeds, epochs and the evaluation cadence.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Seed index i of the run uses the streams of (master_seed, i).
    pub master_seed: u64,
    /// Independent training runs (seeds), 1 ..= 100 000.
    pub seeds: u32,
    /// Training episodes per seed (one epoch = one episode).
    pub epochs: u32,
    /// A greedy evaluation episode after every `eval_every` training epochs, and after the last.
    pub eval_every: u32,
    /// A master seed never used while choosing parameters: the run measures every claim again on
    /// it (the confirmation run), beside the development run on `master_seed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confirmation_seed: Option<u64>,
}

/// `[quick]`: the smaller run `--quick` makes.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct QuickSpec {
    /// Seeds with `--quick`.
    pub seeds: u32,
    /// Training epochs with `--quick`.
    pub epochs: u32,
}

/// `[arena]`: a walled rectangle from (0, 0) to (width, height).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    /// Extent along x (m).
    pub width: f64,
    /// Extent along y (m).
    pub height: f64,
}

/// A static obstacle (`[[obstacles]]`, tagged by `shape`).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "lowercase")]
pub enum ObstacleSpec {
    /// `shape = "circle"`: a disc.
    Circle {
        /// Centre (m), inside the arena.
        center: [f64; 2],
        /// Radius (m).
        radius: f64,
    },
    /// `shape = "rect"`: an axis-aligned box.
    Rect {
        /// Lower-left corner (m).
        min: [f64; 2],
        /// Upper-right corner (m), above `min` in both coordinates.
        max: [f64; 2],
    },
}

/// A moving obstacle: a disc with one of three motions.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MoverSpec {
    /// The disc's radius (m).
    pub radius: f64,
    /// Speed along its path (m/s).
    pub speed: f64,
    /// How it moves.
    pub motion: MotionKind,
    /// Start position for "straight" and "bounce".
    #[serde(default)]
    pub start: Option<[f64; 2]>,
    /// Direction of motion for "straight" and "bounce".
    #[serde(default)]
    pub heading_deg: Option<f64>,
    /// The loop for "waypoints" (at least two points).
    #[serde(default)]
    pub waypoints: Option<Vec<[f64; 2]>>,
    /// Each episode's start phase is uniform in [−phase_jitter, +phase_jitter] seconds, drawn from
    /// the seed's environment stream (training) or evaluation stream (greedy evaluations).
    pub phase_jitter: f64,
}

/// How a moving obstacle moves (`movers[].motion`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MotionKind {
    /// `"straight"`: forward from `start` along `heading_deg` until a wall, then stop.
    Straight,
    /// `"bounce"`: from `start` along `heading_deg`, reflecting off the walls.
    Bounce,
    /// `"waypoints"`: a closed loop through `waypoints`.
    Waypoints,
}

impl MotionKind {
    /// The name in experiment files.
    pub fn as_str(self) -> &'static str {
        match self {
            MotionKind::Straight => "straight",
            MotionKind::Bounce => "bounce",
            MotionKind::Waypoints => "waypoints",
        }
    }
}

/// `[start]`: the robot's pose at the start of every episode.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// Position of the robot's centre (m), inside the arena and clear of every obstacle.
    pub position: [f64; 2],
    /// Heading (degrees, counter-clockwise from +x).
    pub heading_deg: f64,
}

/// `[target]`: where the robot is to go.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// The target's position (m).
    pub position: [f64; 2],
    /// Reached when the robot's centre is this close (m).
    pub radius: f64,
}

/// `[robot]`: the differential-drive body (`sim::env::RobotConfig`) and the episode length.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Radius of the robot's disc (m).
    pub radius: f64,
    /// Distance between the drive wheels (m); 0.2 in the paper.
    pub wheel_base: f64,
    /// Forward speed of the centre (m/s).
    pub speed: f64,
    /// Duration of one control step (s).
    pub control_step: f64,
    /// Collision and goal checks per control step; enough that the robot moves at most its
    /// radius between two.
    pub substeps: u32,
    /// Control steps before an episode is truncated.
    pub max_steps: u32,
}

/// `[sonar]`: the ring of sonar cones on the robot's rim.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SonarSpec {
    /// Each transducer's heading relative to the robot (degrees, positive = left).
    pub headings_deg: Vec<f64>,
    /// A cone's full opening angle (degrees), below 180.
    pub beam_width_deg: f64,
    /// Readings below this read as this (m).
    pub min_range: f64,
    /// No echo within this reads as this (m).
    pub max_range: f64,
}

/// `[actions]`: the basic actions.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActionsSpec {
    /// One action per entry: the turn in degrees over one control step, positive = left.
    pub turns_deg: Vec<f64>,
}

/// `[learner]`: the Q-learner and its inputs.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LearnerSpec {
    /// The paper's network or the tabular baseline.
    pub kind: LearnerKind,
    /// Observation features in order: "sonar", "theta_rt", "d_rt", "d_rd", "theta_rd", "v_do",
    /// and two not in the paper: "bearing_rd" (where the obstacle is) and "velocity_rd" (its
    /// velocity in the robot's frame).
    pub inputs: Vec<Input>,
    /// Hidden units, 1 ..= 4096 (18 in the paper).
    pub hidden: usize,
    /// The hidden layer's activation: "sigmoid" (the paper), "tanh" or "relu".
    pub activation: Activation,
    /// α of eq. 4, in (0, 10].
    pub learning_rate: f64,
    /// γ of eq. 5, in (0, 1).
    pub gamma: f64,
    /// Initial weights are uniform in [−init_range, init_range], (0, 100].
    pub init_range: f64,
    /// Cells per input for `kind = "tabular"`, 2 ..= 64 (required there; ignored by "nn").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bins: Option<usize>,
    /// Experience replay buffer size; absent (the default) = the paper's online update.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay_capacity: Option<usize>,
    /// Transitions learned from per step with replay on; given with `replay_capacity`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay_batch: Option<usize>,
    /// Target network copied every this many updates; absent (the default) = none, as in the
    /// paper.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_sync: Option<u32>,
    /// Double Q (needs `target_sync`); false by default, as in the paper.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub double: bool,
    /// What the learner's inputs show of the moving obstacle, in training and in evaluation.
    #[serde(default, skip_serializing_if = "ObstaclePercepts::is_seen")]
    pub obstacle_percepts: ObstaclePercepts,
}

/// Which learner (`learner.kind`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LearnerKind {
    /// `"nn"`: the paper's NN-Q.
    Nn,
    /// `"tabular"`: Q-learning on a table of `bins` cells per input.
    Tabular,
}

/// What the learner's inputs show of the moving obstacle (`learner.obstacle_percepts`).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ObstaclePercepts {
    /// `"seen"` (the default, the paper): as it is.
    #[default]
    Seen,
    /// `"constant"`: the values the inputs take without any mover, a blind control with the same
    /// inputs and network.
    Constant,
}

impl ObstaclePercepts {
    fn is_seen(&self) -> bool {
        *self == ObstaclePercepts::Seen
    }
}

/// `[exploration]`: how training episodes pick actions, and the schedule of T or ε.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExplorationSpec {
    /// Boltzmann (T) or ε-greedy (ε).
    pub kind: ExplorationKind,
    /// How T or ε changes over the epochs.
    pub schedule: ScheduleKind,
    /// T or ε at epoch 0 (> 0; ε ≤ 1).
    pub start: f64,
    /// The value from `decay_epochs` on; required by "linear" and "exponential", ignored for
    /// "constant".
    #[serde(default)]
    pub end: Option<f64>,
    /// Epochs over which the schedule goes from `start` to `end` (≥ 1).
    #[serde(default)]
    pub decay_epochs: Option<u32>,
}

/// The exploration rule (`exploration.kind`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ExplorationKind {
    /// `"boltzmann"`: eq. 1 at temperature T.
    Boltzmann,
    /// `"epsilon_greedy"`: a uniform action with probability ε, else greedy.
    EpsilonGreedy,
}

/// The schedule's shape (`exploration.schedule`; `agent::explore::Schedule`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ScheduleKind {
    /// `"constant"`: `start` throughout.
    Constant,
    /// `"linear"`: straight from `start` to `end`.
    Linear,
    /// `"exponential"`: geometric from `start` to `end`.
    Exponential,
}

impl ScheduleKind {
    /// The name in experiment files.
    pub fn as_str(self) -> &'static str {
        match self {
            ScheduleKind::Constant => "constant",
            ScheduleKind::Linear => "linear",
            ScheduleKind::Exponential => "exponential",
        }
    }
}

/// `[stats]`: the bootstrap over seeds.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StatsSpec {
    /// Bootstrap replicates behind a reported interval, 100 ..= 1 000 000.
    pub bootstrap_reps: usize,
    /// The intervals' confidence level, in (0, 1).
    pub ci_level: f64,
    /// Replicates behind the statistics that decide something (criteria on CI ends, the
    /// ablations' and baselines' comparisons).
    pub decision_reps: usize,
    /// Another resampling draw of every bootstrap (0, the default, is the results'): for
    /// checking that no decision depends on the draw.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub resampling: u64,
}

fn is_zero<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// Overrides from the command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--quick`: the seeds and epochs of `[quick]`.
    pub quick: bool,
    /// `--seeds N`: this many seeds (after `--quick`).
    pub seeds: Option<u32>,
}

/// A validated experiment: everything the run loop and the writers need.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The experiment's id.
    pub id: String,
    /// The experiment's title.
    pub title: String,
    /// The spec after overrides, as written to `config.toml`.
    pub spec: ExperimentSpec,
    /// Seed index i uses the streams of (master_seed, i).
    pub master_seed: u64,
    /// Seeds to train (after overrides), ≥ 1.
    pub seeds: u32,
    /// Training epochs (episodes) per seed (after overrides), ≥ 1.
    pub epochs: u32,
    /// A greedy evaluation every this many epochs (and after the last), ≥ 1.
    pub eval_every: u32,
    /// The environment: world, movers, robot, sonar, reward, actions, observation.
    pub env: EnvConfig,
    /// The learner: the paper's NN-Q or the tabular baseline, with its knobs.
    pub learner: LearnerConfig,
    /// `Some` when the learner selects behaviours instead of actions.
    pub behaviours: Option<BehaviourSet>,
    /// `Some` when the run is also evaluated on held-out layouts (generated, or crossings).
    pub generalisation: Option<Generalisation>,
    /// `Some` when every episode's moving obstacle is a drawn crossing.
    pub crossing: Option<CrossingFamily>,
    /// Exploration during training (eq. 1 or ε-greedy) with its schedule over epochs.
    pub exploration: Exploration,
    /// The bootstrap over seeds.
    pub bootstrap: BootstrapConfig,
    /// The confirmation run and the controls, each a plan of its own (without variants).
    pub variants: Vec<Variant>,
}

/// What a variant of an experiment is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VariantKind {
    /// The experiment on a master seed never used while choosing parameters.
    Confirmation,
    /// The experiment changed so that its claims should fail.
    Control,
}

/// The confirmation run or a control of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Confirmation run or control.
    pub kind: VariantKind,
    /// "confirmation", or the control's name.
    pub name: String,
    /// Why it is run: what it should show.
    pub why: String,
    /// The variant's own plan (without variants).
    pub plan: Plan,
}

impl Plan {
    /// The learner's number of outputs: one per behaviour, or one per action.
    pub fn n_choices(&self) -> usize {
        self.behaviours.as_ref().map_or(self.env.actions.len(), |b| b.choices.len())
    }

    /// Whether the run evaluates counterfactuals (`run::Counterfactual`): with a crossing family,
    /// for a learner whose inputs show the mover as it is.
    pub fn counterfactuals(&self) -> bool {
        self.crossing.is_some()
            && self.env.perception == Perception::Seen
            && self.env.inputs.iter().any(|i| i.sees_movers())
    }

    /// A name for each of the learner's outputs, in order.
    pub fn choice_names(&self) -> Vec<String> {
        match &self.behaviours {
            Some(b) => b.choices.iter().map(|c| c.as_str().to_owned()).collect(),
            None => self.env.actions.iter().map(|&t| action_name(t)).collect(),
        }
    }

    /// The training epochs after which a greedy evaluation runs: 0 (untrained), every
    /// `eval_every`, and the last.
    pub fn eval_epochs(&self) -> Vec<u32> {
        let mut v: Vec<u32> = (0..=self.epochs).step_by(self.eval_every as usize).collect();
        if v.last() != Some(&self.epochs) {
            v.push(self.epochs);
        }
        v
    }
}

/// Reads, parses and validates an experiment file.
pub fn load(path: &Path, overrides: &Overrides) -> Result<Plan, SpecError> {
    plan_from_table(read_table(path)?, path, overrides)
}

/// Parses and validates experiment text; `file` is only used in messages (and to find a base).
pub fn parse(text: &str, file: &Path, overrides: &Overrides) -> Result<Plan, SpecError> {
    let value = parse_table(text, file)?;
    plan_from_table(value, file, overrides)
}

/// Reads a TOML file into a table, its `base` (if any) merged in.
pub fn read_table(path: &Path) -> Result<toml::Table, SpecError> {
    let text =
        std::fs::read_to_string(path).map_err(|source| SpecError::Io { file: path.to_owned(), source })?;
    parse_table(&text, path)
}

/// Parses TOML text into a table, its `base` (if any) merged in.
pub fn parse_table(text: &str, file: &Path) -> Result<toml::Table, SpecError> {
    let value: toml::Table = toml::from_str(text).map_err(|e| syntax_error(text, file, &e))?;
    resolve_base(value, file, 0)
}

/// A file's table as written, into its struct (an experiment, an ablation, a baselines file);
/// an unknown, missing or mistyped key becomes one error line naming `file` and the key.
pub fn deserialize<T: serde::de::DeserializeOwned>(value: toml::Table, file: &Path) -> Result<T, SpecError> {
    serde_path_to_error::deserialize(toml::Value::Table(value)).map_err(|e| SpecError::Key {
        file: file.to_owned(),
        key: e.path().to_string(),
        message: strip_key_suffix(&one_line(&e.inner().to_string())),
    })
}

/// Validates a resolved table into a plan, with its confirmation run and controls; `file` names
/// the errors.
pub fn plan_from_table(value: toml::Table, file: &Path, overrides: &Overrides) -> Result<Plan, SpecError> {
    let mut plan = validate(deserialize(value.clone(), file)?, file, overrides)?;
    plan.variants = variants(without_variants(value), &plan, file, overrides)?;
    Ok(plan)
}

/// An experiment table without its confirmation seed and controls: what a variant, or an
/// ablation's condition, starts from.
pub fn without_variants(mut table: toml::Table) -> toml::Table {
    table.remove("controls");
    if let Some(run) = table.get_mut("run").and_then(toml::Value::as_table_mut) {
        run.remove("confirmation_seed");
    }
    table
}

/// The confirmation run (the experiment on `run.confirmation_seed`) and the controls of `plan`,
/// each validated from `base` (the experiment's table without its variants).
fn variants(base: toml::Table, plan: &Plan, file: &Path, o: &Overrides) -> Result<Vec<Variant>, SpecError> {
    let fail = |key: String, message: String| SpecError::Key { file: file.to_owned(), key, message };
    let mut out = Vec::new();
    if let Some(seed) = plan.spec.run.confirmation_seed {
        if seed == plan.master_seed {
            return Err(fail("run.confirmation_seed".into(), "must differ from run.master_seed".into()));
        }
        let value = i64::try_from(seed)
            .map_err(|_| fail("run.confirmation_seed".into(), format!("must be < 2^63 (got {seed})")))?;
        let mut t = base.clone();
        let run = t.get_mut("run").and_then(toml::Value::as_table_mut).expect("a validated spec has [run]");
        run.insert("master_seed".into(), toml::Value::Integer(value));
        out.push(Variant {
            kind: VariantKind::Confirmation,
            name: "confirmation".into(),
            why: "a master seed never used while parameters were chosen".into(),
            plan: validate(deserialize(t, file)?, file, o)?,
        });
    }
    for (i, c) in plan.spec.controls.iter().enumerate() {
        let key = |k: &str| format!("controls[{i}] ({}): {k}", c.name);
        if c.name.is_empty()
            || c.name == "confirmation"
            || plan.spec.controls[..i].iter().any(|d| d.name == c.name)
        {
            return Err(fail(
                key("name"),
                format!("{:?} must be non-empty, unique and not \"confirmation\"", c.name),
            ));
        }
        let mut t = base.clone();
        merge(&mut t, c.set.clone());
        let t = without_variants(t);
        let relabel = |e: SpecError| match e {
            SpecError::Key { file, key: k, message } => SpecError::Key { file, key: key(&k), message },
            other => other,
        };
        let control = validate(deserialize(t, file).map_err(relabel)?, file, o).map_err(relabel)?;
        out.push(Variant {
            kind: VariantKind::Control,
            name: c.name.clone(),
            why: c.why.clone(),
            plan: control,
        });
    }
    Ok(out)
}

/// An experiment may start from another: `base = "fig8.toml"` (relative to the file's folder)
/// takes every key of that file but its variants (`run.confirmation_seed`, `controls`), and the
/// keys written here replace the base's. Tables merge key by
/// key; any other value, an array included, is replaced whole. Bases may chain.
fn resolve_base(mut table: toml::Table, file: &Path, depth: usize) -> Result<toml::Table, SpecError> {
    let Some(base) = table.remove("base") else { return Ok(table) };
    let key_error = |message: String| SpecError::Key { file: file.to_owned(), key: "base".into(), message };
    let name = base.as_str().ok_or_else(|| key_error(format!("must be a file name (got {base})")))?;
    if depth >= 8 {
        return Err(key_error("bases chain more than 8 deep (a cycle?)".into()));
    }
    let path = file.parent().unwrap_or(Path::new(".")).join(name);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| key_error(format!("cannot read {}: {e}", path.display())))?;
    let parsed: toml::Table = toml::from_str(&text).map_err(|e| syntax_error(&text, &path, &e))?;
    // A base's confirmation run and controls are its own: a file that starts from it declares
    // its own, if any.
    let mut merged = without_variants(resolve_base(parsed, &path, depth + 1)?);
    merge(&mut merged, table);
    Ok(merged)
}

/// Writes `over` onto `base`: tables recursively, everything else replaced.
pub fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// toml's messages end in "in `key`"; the key is already in the error, so drop the repeat.
fn strip_key_suffix(s: &str) -> String {
    match s.rfind(" in `") {
        Some(i) if s.ends_with('`') => s[..i].to_owned(),
        _ => s.to_owned(),
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn syntax_error(text: &str, file: &Path, e: &toml::de::Error) -> SpecError {
    let (line, column) = match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            (line, column)
        }
        None => (0, 0),
    };
    SpecError::Syntax { file: file.to_owned(), line, column, message: one_line(e.message()) }
}

/// Collects the first validation failure with its key.
struct Check<'a> {
    file: &'a Path,
}

impl Check<'_> {
    fn fail(&self, key: &str, message: String) -> SpecError {
        SpecError::Key { file: self.file.to_owned(), key: key.to_owned(), message }
    }
    fn positive(&self, key: &str, v: f64) -> Result<f64, SpecError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must be a finite number > 0 (got {v})")))
        }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<f64, SpecError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must be a finite number ≥ 0 (got {v})")))
        }
    }
    fn finite(&self, key: &str, v: f64) -> Result<f64, SpecError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must be a finite number (got {v})")))
        }
    }
    fn within(&self, key: &str, v: f64, hi: f64) -> Result<f64, SpecError> {
        if v <= hi {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must be ≤ {hi} (got {v})")))
        }
    }
    fn range_u(&self, key: &str, v: u64, lo: u64, hi: u64) -> Result<u64, SpecError> {
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must lie in {lo}..={hi} (got {v})")))
        }
    }
    /// `v` in 1 ..= `hi`, as the non-zero type a plan holds.
    fn count(&self, key: &str, v: usize, hi: u64) -> Result<NonZeroUsize, SpecError> {
        let v = self.range_u(key, v as u64, 1, hi)? as usize;
        NonZeroUsize::new(v).ok_or_else(|| self.fail(key, "must be ≥ 1".into()))
    }
    fn at_least(&self, key: &str, v: u32, min: u32) -> Result<u32, SpecError> {
        if v >= min {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must be ≥ {min} (got {v})")))
        }
    }
    fn open_unit(&self, key: &str, v: f64) -> Result<f64, SpecError> {
        if v > 0.0 && v < 1.0 {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must lie strictly between 0 and 1 (got {v})")))
        }
    }
    fn point(&self, key: &str, p: [f64; 2], arena: Arena) -> Result<V2, SpecError> {
        let v = V2::new(self.finite(key, p[0])?, self.finite(key, p[1])?);
        if v.x > 0.0 && v.x < arena.width && v.y > 0.0 && v.y < arena.height {
            Ok(v)
        } else {
            Err(self.fail(
                key,
                format!("[{}, {}] lies outside the arena {} × {}", p[0], p[1], arena.width, arena.height),
            ))
        }
    }
}

/// Validates the moving obstacles: their geometry, that their paths over an episode (any phase)
/// stay clear of the static obstacles, and that none starts on the robot.
fn validate_movers(
    c: &Check,
    specs: &[MoverSpec],
    world: &World,
    start: Pose,
    robot: &RobotConfig,
    max_steps: u32,
) -> Result<Vec<Mover>, SpecError> {
    let arena = world.arena;
    let mut movers = Vec::new();
    for (i, m) in specs.iter().enumerate() {
        let key = |k: &str| format!("movers[{i}].{k}");
        let radius = c.positive(&key("radius"), m.radius)?;
        let speed = c.positive(&key("speed"), m.speed)?;
        let phase_jitter =
            c.within(&key("phase_jitter"), c.non_negative(&key("phase_jitter"), m.phase_jitter)?, 1e6)?;
        no_tunnelling(c, &key("speed"), robot, speed, radius)?;
        let motion = validate_motion(c, i, m, arena, radius)?;
        let mover = Mover { radius, speed, motion, phase_jitter, phase_offset: 0.0 };
        check_mover_path(c, i, &mover, world, start, robot, max_steps)?;
        movers.push(mover);
    }
    Ok(movers)
}

/// Mover `i`'s motion: the keys its kind needs (and no others), each point inside the arena with
/// the disc clear of the walls.
fn validate_motion(
    c: &Check,
    i: usize,
    m: &MoverSpec,
    arena: Arena,
    radius: f64,
) -> Result<Motion, SpecError> {
    let key = |k: &str| format!("movers[{i}].{k}");
    let inside = |k: &str, p: [f64; 2]| -> Result<V2, SpecError> {
        let v = c.point(k, p, arena)?;
        if arena.clearance(v) < radius {
            return Err(c.fail(k, format!("the disc at [{}, {}] overlaps a wall", p[0], p[1])));
        }
        Ok(v)
    };
    let kind = m.motion.as_str();
    let line = || -> Result<(V2, f64), SpecError> {
        if m.waypoints.is_some() {
            return Err(c.fail(&key("waypoints"), format!("only for motion \"waypoints\", not {kind:?}")));
        }
        let p = m.start.ok_or_else(|| c.fail(&key("start"), format!("required by motion {kind:?}")))?;
        let h = m
            .heading_deg
            .ok_or_else(|| c.fail(&key("heading_deg"), format!("required by motion {kind:?}")))?;
        Ok((inside(&key("start"), p)?, c.finite(&key("heading_deg"), h)?.to_radians()))
    };
    Ok(match m.motion {
        MotionKind::Straight => {
            let (start, heading) = line()?;
            Motion::Straight { start, heading }
        }
        MotionKind::Bounce => {
            let (start, heading) = line()?;
            Motion::Bounce { start, heading }
        }
        MotionKind::Waypoints => {
            if m.start.is_some() || m.heading_deg.is_some() {
                return Err(c.fail(
                    &key("start"),
                    "motion \"waypoints\" starts at its first waypoint; remove `start` and `heading_deg`"
                        .into(),
                ));
            }
            let pts = m
                .waypoints
                .as_ref()
                .ok_or_else(|| c.fail(&key("waypoints"), "required by motion \"waypoints\"".into()))?;
            if pts.len() < 2 {
                return Err(
                    c.fail(&key("waypoints"), format!("needs at least two points (got {})", pts.len()))
                );
            }
            let mut points = Vec::new();
            for (j, &p) in pts.iter().enumerate() {
                points.push(inside(&format!("movers[{i}].waypoints[{j}]"), p)?);
            }
            Motion::Waypoints { points }
        }
    })
}

/// Mover `i`'s path, sampled every 0.05 s over every time an episode can reach, runs into no
/// static obstacle, and at no start phase does the disc lie on the robot.
fn check_mover_path(
    c: &Check,
    i: usize,
    mover: &Mover,
    world: &World,
    start: Pose,
    robot: &RobotConfig,
    max_steps: u32,
) -> Result<(), SpecError> {
    let (arena, radius, phase_jitter) = (world.arena, mover.radius, mover.phase_jitter);
    let key = format!("movers[{i}].motion");
    let horizon = f64::from(max_steps) * robot.control_step + phase_jitter;
    let samples = ((horizon + phase_jitter) / 0.05).ceil() as u64 + 1;
    let track = mover.track(&arena);
    for k in 0..samples {
        let t = -phase_jitter + k as f64 * 0.05;
        let p = track.position(t);
        if let Some(j) = world.obstacles.iter().position(|o| o.distance(p) < radius) {
            return Err(c.fail(
                &key,
                format!("its path runs into obstacles[{j}] at t = {t:.2} s (movers pass through nothing)"),
            ));
        }
    }
    let steps = (2.0 * phase_jitter / 0.05).ceil() as u64 + 1;
    for k in 0..steps {
        let phase = -phase_jitter + k as f64 * 0.05;
        if (track.position(phase) - start.pos).norm() <= radius + robot.radius {
            return Err(c.fail(&key, format!("the disc starts on the robot (phase {phase:.2} s)")));
        }
    }
    Ok(())
}

/// A mover and the robot must not pass through each other between two collision checks.
fn no_tunnelling(
    c: &Check,
    key: &str,
    robot: &RobotConfig,
    speed: f64,
    radius: f64,
) -> Result<(), SpecError> {
    let h = robot.control_step / f64::from(robot.substeps);
    if (robot.speed + speed) * h > radius + robot.radius {
        return Err(c.fail(key, format!("robot and obstacle close {:.3} m between collision checks, more than their radii sum {}: raise robot.substeps", (robot.speed + speed) * h, radius + robot.radius)));
    }
    Ok(())
}

/// `[generalisation]`: the seed ranges, the generator's parameters, and the layouts themselves
/// (generated in parallel; each a pure function of its seed).
fn validate_generalisation(
    c: &Check,
    g: &GeneralisationSpec,
    arena: Arena,
    robot: &RobotConfig,
    goal_radius: f64,
) -> Result<Generalisation, SpecError> {
    let generated = g.train == TrainLayouts::Generated;
    if generated {
        c.range_u("generalisation.train_layouts", u64::from(g.train_layouts), 1, 100_000)?;
    }
    c.range_u("generalisation.heldout_layouts", u64::from(g.heldout_layouts), 1, 100_000)?;
    if g.heldout_first < u64::from(g.train_layouts) {
        return Err(c.fail(
            "generalisation.heldout_first",
            format!(
                "held-out seeds must not overlap the training seeds 0 .. {} (got {})",
                g.train_layouts, g.heldout_first
            ),
        ));
    }
    if g.heldout_first.checked_add(u64::from(g.heldout_layouts)).is_none() {
        return Err(c.fail("generalisation.heldout_first", "too large".into()));
    }
    let generator = generator_config(c, g, arena, robot, goal_radius)?;
    let make = |seeds: Vec<u64>| -> Result<Vec<(u64, Layout)>, SpecError> {
        seeds
            .into_par_iter()
            .map(|k| generate(&generator, k).map(|l| (k, l)))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| c.fail("generalisation", e.to_string()))
    };
    let train = if generated {
        make((0..u64::from(g.train_layouts)).collect())?.into_iter().map(|(_, l)| l).collect()
    } else {
        Vec::new()
    };
    let first = g.heldout_first;
    let heldout = make((first..first + u64::from(g.heldout_layouts)).collect())?;
    Ok(Generalisation { train, heldout, draws: Vec::new() })
}

/// The layout generator's parameters of `[generalisation]`.
fn generator_config(
    c: &Check,
    g: &GeneralisationSpec,
    arena: Arena,
    robot: &RobotConfig,
    goal_radius: f64,
) -> Result<GeneratorConfig, SpecError> {
    let pair = |key: &str, v: [f64; 2]| -> Result<(f64, f64), SpecError> {
        let lo = c.positive(&format!("{key}[0]"), v[0])?;
        let hi = c.positive(&format!("{key}[1]"), v[1])?;
        if lo > hi {
            return Err(c.fail(key, format!("needs [low, high] with low ≤ high (got [{lo}, {hi}])")));
        }
        Ok((lo, hi))
    };
    let [n_lo, n_hi] = g.static_count;
    if n_lo > n_hi || n_hi > 64 {
        return Err(c.fail(
            "generalisation.static_count",
            format!("needs [low, high] with low ≤ high ≤ 64 (got [{n_lo}, {n_hi}])"),
        ));
    }
    let mover_speed = c.positive("generalisation.mover_speed", g.mover_speed)?;
    let mover_radius = c.positive("generalisation.mover_radius", g.mover_radius)?;
    no_tunnelling(c, "generalisation.mover_speed", robot, mover_speed, mover_radius)?;
    Ok(GeneratorConfig {
        arena,
        robot_radius: robot.radius,
        static_count: (n_lo, n_hi),
        rect_fraction: c.within(
            "generalisation.rect_fraction",
            c.non_negative("generalisation.rect_fraction", g.rect_fraction)?,
            1.0,
        )?,
        circle_radius: pair("generalisation.circle_radius", g.circle_radius)?,
        rect_side: pair("generalisation.rect_side", g.rect_side)?,
        min_start_target: c.positive("generalisation.min_start_target", g.min_start_target)?,
        margin: c.non_negative("generalisation.margin", g.margin)?,
        goal_radius,
        movers: c.range_u("generalisation.movers", u64::from(g.movers), 0, 8)? as u32,
        mover_radius,
        mover_speed,
        mover_phase_jitter: c.non_negative("generalisation.mover_phase_jitter", g.mover_phase_jitter)?,
        robot_speed: robot.speed,
        grid_cell: c.within(
            "generalisation.grid_cell",
            c.positive("generalisation.grid_cell", g.grid_cell)?,
            1.0,
        )?,
        max_attempts: c.range_u("generalisation.max_attempts", u64::from(g.max_attempts), 1, 100_000)? as u32,
    })
}

/// Validates a parsed experiment into a plan (without its variants), section by section, after
/// the command line's overrides.
fn validate(mut spec: ExperimentSpec, file: &Path, o: &Overrides) -> Result<Plan, SpecError> {
    let c = Check { file };
    let (seeds, epochs, eval_every) = validate_run(&c, &mut spec, o)?;
    let world = validate_world(&c, &spec)?;
    let (robot, max_steps) = validate_robot(&c, &spec.robot)?;
    let (start, target, goal_radius) = validate_start_target(&c, &spec, &world, &robot)?;
    let scene = Scene { world: &world, start, target, robot: &robot, goal_radius, max_steps };
    let sonar = validate_sonar(&c, &spec.sonar, robot.radius)?;
    let actions = validate_actions(&c, &spec.actions)?;
    let reward = validate_reward(&c, &spec.reward)?;
    let inputs = validate_inputs(&c, &spec.learner)?;
    let learner = validate_learner(&c, &spec.learner, &inputs, sonar.headings.len())?;
    let exploration = validate_exploration(&c, &spec.exploration)?;
    let bootstrap = validate_stats(&c, &spec)?;
    let behaviours = match &spec.behaviours {
        None => None,
        Some(b) => Some(validate_behaviours(&c, b, sonar.max_range)?),
    };
    let perception = match spec.learner.obstacle_percepts {
        ObstaclePercepts::Seen => Perception::Seen,
        ObstaclePercepts::Constant => Perception::Constant,
    };
    let (movers, crossing) = validate_dynamic(&c, &spec, &scene)?;
    inputs_need_movers(&c, &inputs, &movers)?;
    let generalisation = validate_heldout(&c, &spec, crossing.as_ref(), &scene)?;
    let env = EnvConfig {
        world,
        movers,
        start,
        target,
        goal_radius,
        robot,
        sonar,
        reward,
        actions,
        max_steps,
        inputs,
        perception,
        encounter: None,
    };
    Ok(Plan {
        id: spec.id.clone(),
        title: spec.title.clone(),
        master_seed: spec.run.master_seed,
        seeds,
        epochs,
        eval_every,
        env,
        learner,
        behaviours,
        generalisation,
        crossing,
        exploration,
        bootstrap,
        spec,
        variants: Vec::new(),
    })
}

/// What the moving obstacles and the held-out evaluation are validated against: the validated
/// world, start, target and robot.
struct Scene<'a> {
    world: &'a World,
    start: Pose,
    target: V2,
    robot: &'a RobotConfig,
    goal_radius: f64,
    max_steps: u32,
}

/// `[[movers]]` or `[crossing]` (one or the other, and a crossing not with `[generalisation]`):
/// the plan's movers (a crossing family contributes its nominal mover) and the family, if any.
fn validate_dynamic(
    c: &Check,
    spec: &ExperimentSpec,
    s: &Scene,
) -> Result<(Vec<Mover>, Option<CrossingFamily>), SpecError> {
    let mut movers = validate_movers(c, &spec.movers, s.world, s.start, s.robot, s.max_steps)?;
    let Some(x) = &spec.crossing else { return Ok((movers, None)) };
    if !movers.is_empty() {
        return Err(c.fail("crossing", "replaces [[movers]]: give one or the other".into()));
    }
    if spec.generalisation.is_some() {
        return Err(c.fail(
            "crossing",
            "defines its own held-out draws: it cannot be combined with [generalisation]".into(),
        ));
    }
    let family = validate_crossing(c, x, s.world, s.start, s.target, s.robot, s.goal_radius)?;
    movers.push(family.nominal_mover(s.world).ok_or_else(|| {
        c.fail("crossing", "the nominal crossing cannot be aimed at the straight way: its point lies in a wall or an obstacle".into())
    })?);
    Ok((movers, Some(family)))
}

/// The inputs that describe the moving obstacle (d_rd, θ_rd, v_do) need one.
fn inputs_need_movers(c: &Check, inputs: &[Input], movers: &[Mover]) -> Result<(), SpecError> {
    if !movers.is_empty() {
        return Ok(());
    }
    match inputs.iter().position(|i| matches!(i, Input::DistanceRd | Input::ThetaRd | Input::SpeedDo)) {
        None => Ok(()),
        Some(i) => Err(c.fail(
            &format!("learner.inputs[{i}]"),
            format!("{:?} needs a moving obstacle ([[movers]])", inputs[i].as_str()),
        )),
    }
}

/// The held-out evaluation: generated layouts (`[generalisation]`), a crossing family's
/// held-out draws, or none.
fn validate_heldout(
    c: &Check,
    spec: &ExperimentSpec,
    crossing: Option<&CrossingFamily>,
    s: &Scene,
) -> Result<Option<Generalisation>, SpecError> {
    Ok(match (&spec.generalisation, spec.crossing.as_ref().zip(crossing)) {
        (Some(g), _) => Some(validate_generalisation(c, g, s.world.arena, s.robot, s.goal_radius)?),
        (None, Some((x, family))) => Some(crossing_heldout(x, family, s.world, s.start, s.target)),
        (None, None) => None,
    })
}

/// `id`, `[quick]` and `[run]`, after applying the overrides to `spec` (so that the resolved
/// config records them): (seeds, epochs, eval_every).
fn validate_run(c: &Check, spec: &mut ExperimentSpec, o: &Overrides) -> Result<(u32, u32, u32), SpecError> {
    if spec.id.is_empty() || !spec.id.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-') {
        return Err(c.fail(
            "id",
            format!("must be a non-empty name of letters, digits, '_' or '-' (got {:?})", spec.id),
        ));
    }
    c.at_least("quick.seeds", spec.quick.seeds, 1)?;
    c.at_least("quick.epochs", spec.quick.epochs, 1)?;
    if o.quick {
        spec.run.seeds = spec.quick.seeds;
        spec.run.epochs = spec.quick.epochs;
    }
    if let Some(n) = o.seeds {
        // The command line checks its own value; a 0 here is caught as `run.seeds` below.
        spec.run.seeds = n;
    }
    let seeds = c.range_u("run.seeds", spec.run.seeds.into(), 1, 100_000)? as u32;
    let epochs = c.range_u("run.epochs", spec.run.epochs.into(), 1, 10_000_000)? as u32;
    let eval_every = c.at_least("run.eval_every", spec.run.eval_every, 1)?;
    Ok((seeds, epochs, eval_every))
}

/// `[arena]` and `[[obstacles]]`: each obstacle inside the arena.
fn validate_world(c: &Check, spec: &ExperimentSpec) -> Result<World, SpecError> {
    let side = |key: &str, v: f64| -> Result<f64, SpecError> {
        let v = c.positive(key, v)?;
        if v > MAX_ARENA_SIDE {
            return Err(c.fail(key, format!("must be at most {MAX_ARENA_SIDE} m (got {v})")));
        }
        Ok(v)
    };
    let arena = Arena {
        width: side("arena.width", spec.arena.width)?,
        height: side("arena.height", spec.arena.height)?,
    };
    let aspect = arena.width.max(arena.height) / arena.width.min(arena.height);
    if aspect > MAX_ARENA_ASPECT {
        return Err(c.fail(
            "arena.height",
            format!(
                "the arena {} × {} is {aspect:.0} times longer than wide; at most {MAX_ARENA_ASPECT} (the plots and Q maps need cells across both sides)",
                arena.width, arena.height
            ),
        ));
    }
    let mut obstacles = Vec::with_capacity(spec.obstacles.len());
    for (i, o) in spec.obstacles.iter().enumerate() {
        let key = |k: &str| format!("obstacles[{i}].{k}");
        obstacles.push(match *o {
            ObstacleSpec::Circle { center, radius } => Shape::Circle {
                center: c.point(&key("center"), center, arena)?,
                radius: c.positive(&key("radius"), radius)?,
            },
            ObstacleSpec::Rect { min, max } => {
                let (lo, hi) = (
                    V2::new(c.finite(&key("min"), min[0])?, c.finite(&key("min"), min[1])?),
                    V2::new(c.finite(&key("max"), max[0])?, c.finite(&key("max"), max[1])?),
                );
                if !(lo.x < hi.x && lo.y < hi.y) {
                    return Err(c.fail(
                        &key("max"),
                        format!("must exceed `min` in both coordinates (min {min:?}, max {max:?})"),
                    ));
                }
                if lo.x < 0.0 || lo.y < 0.0 || hi.x > arena.width || hi.y > arena.height {
                    return Err(c.fail(
                        &key("max"),
                        format!(
                            "the box {min:?}–{max:?} reaches outside the arena {} × {}",
                            arena.width, arena.height
                        ),
                    ));
                }
                Shape::Rect { min: lo, max: hi }
            }
        });
    }
    Ok(World { arena, obstacles })
}

/// The longest arena side (m): far beyond any room a differential-drive robot with sonar works
/// in, and small enough that every distance, plot scale and grid stays well inside f64.
pub const MAX_ARENA_SIDE: f64 = 10_000.0;
/// The most one arena side may exceed the other: every plot and Q map draws square cells, and
/// the shorter side must still get cells.
pub const MAX_ARENA_ASPECT: f64 = 64.0;
/// Collision checks per control step: far more than any tunnelling bound needs.
pub const MAX_SUBSTEPS: u32 = 1_000;
/// Collision checks in one episode (`max_steps × substeps`), so that an episode's cost is
/// bounded by what the file says and no plan that validates runs without end.
pub const MAX_EPISODE_SUBSTEPS: u64 = 10_000_000;

/// `[robot]`: the body, and enough substeps that it cannot tunnel: (robot, max_steps).
fn validate_robot(c: &Check, r: &RobotSpec) -> Result<(RobotConfig, u32), SpecError> {
    let robot = RobotConfig {
        radius: c.positive("robot.radius", r.radius)?,
        wheel_base: c.positive("robot.wheel_base", r.wheel_base)?,
        speed: c.positive("robot.speed", r.speed)?,
        control_step: c.positive("robot.control_step", r.control_step)?,
        substeps: c.range_u("robot.substeps", r.substeps.into(), 1, u64::from(MAX_SUBSTEPS))? as u32,
    };
    let max_steps = c.range_u("robot.max_steps", r.max_steps.into(), 1, 1_000_000)? as u32;
    let checks = u64::from(max_steps) * u64::from(robot.substeps);
    if checks > MAX_EPISODE_SUBSTEPS {
        return Err(c.fail(
            "robot.max_steps",
            format!(
                "an episode of {max_steps} steps × {} substeps makes {checks} collision checks; at most {MAX_EPISODE_SUBSTEPS}",
                robot.substeps
            ),
        ));
    }
    // No tunnelling: between two collision checks the robot moves at most its own radius.
    let per_substep = robot.speed * robot.control_step / f64::from(robot.substeps);
    if per_substep > robot.radius {
        return Err(c.fail(
            "robot.substeps",
            format!(
                "the robot moves {per_substep:.3} m between collision checks, more than its radius {}: raise substeps to at least {}",
                robot.radius,
                (robot.speed * robot.control_step / robot.radius).ceil()
            ),
        ));
    }
    Ok((robot, max_steps))
}

/// `[start]` and `[target]`: a start clear of everything, a reachable target outside the start's
/// goal radius: (start, target, goal radius).
fn validate_start_target(
    c: &Check,
    spec: &ExperimentSpec,
    world: &World,
    robot: &RobotConfig,
) -> Result<(Pose, V2, f64), SpecError> {
    let arena = world.arena;
    let start = Pose {
        pos: c.point("start.position", spec.start.position, arena)?,
        heading: crate::sim::geometry::wrap_angle(
            c.finite("start.heading_deg", spec.start.heading_deg)?.to_radians(),
        ),
    };
    if world.collides(start.pos, robot.radius) {
        return Err(c.fail("start.position", "the robot's disc overlaps a wall or an obstacle there".into()));
    }
    let target = c.point("target.position", spec.target.position, arena)?;
    let goal_radius = c.positive("target.radius", spec.target.radius)?;
    if (target - start.pos).norm() <= goal_radius {
        return Err(c.fail("target.position", "lies within the goal radius of the start".into()));
    }
    // The target itself must be in free space (`clearance` is 0 anywhere inside an obstacle, so
    // the next check alone would accept a target deep inside one), and some point within the goal
    // radius must leave the robot's disc clear of everything.
    if world.obstacles.iter().any(|s| s.distance(target) == 0.0) {
        return Err(c.fail("target.position", "lies inside an obstacle: unreachable".into()));
    }
    if world.clearance(target) + goal_radius <= robot.radius {
        return Err(c.fail("target.position", "lies inside or against an obstacle: unreachable".into()));
    }
    Ok((start, target, goal_radius))
}

/// `[sonar]`: at least one transducer, a cone below 180°, min_range < max_range.
fn validate_sonar(c: &Check, s: &SonarSpec, robot_radius: f64) -> Result<Sonar, SpecError> {
    if s.headings_deg.is_empty() {
        return Err(c.fail("sonar.headings_deg", "needs at least one transducer".into()));
    }
    let beam = c.positive("sonar.beam_width_deg", s.beam_width_deg)?;
    if beam >= 180.0 {
        return Err(c.fail("sonar.beam_width_deg", format!("must be < 180 (got {beam})")));
    }
    let min_range = c.non_negative("sonar.min_range", s.min_range)?;
    let max_range = c.positive("sonar.max_range", s.max_range)?;
    if min_range >= max_range {
        return Err(
            c.fail("sonar.min_range", format!("must be below sonar.max_range ({min_range} ≥ {max_range})"))
        );
    }
    let mut headings = Vec::new();
    for (i, &h) in s.headings_deg.iter().enumerate() {
        headings.push(c.finite(&format!("sonar.headings_deg[{i}]"), h)?.to_radians());
    }
    Ok(Sonar::new(headings, (beam / 2.0).to_radians(), min_range, max_range, robot_radius))
}

/// `[actions]`: at least two turns, each in (−180°, 180°); returned in radians.
fn validate_actions(c: &Check, a: &ActionsSpec) -> Result<Vec<f64>, SpecError> {
    if a.turns_deg.len() < 2 {
        return Err(c.fail("actions.turns_deg", "needs at least two actions".into()));
    }
    let mut actions = Vec::new();
    for (i, &t) in a.turns_deg.iter().enumerate() {
        let t = c.finite(&format!("actions.turns_deg[{i}]"), t)?;
        if t.abs() >= 180.0 {
            return Err(
                c.fail(&format!("actions.turns_deg[{i}]"), format!("must lie in (−180, 180) (got {t})"))
            );
        }
        actions.push(t.to_radians());
    }
    Ok(actions)
}

/// `[reward]`: finite terms, non-negative dead bands, positive sensing ranges.
fn validate_reward(c: &Check, w: &RewardConfig) -> Result<RewardConfig, SpecError> {
    Ok(RewardConfig {
        target_closer: c.finite("reward.target_closer", w.target_closer)?,
        target_farther: c.finite("reward.target_farther", w.target_farther)?,
        target_dead_band: c.non_negative("reward.target_dead_band", w.target_dead_band)?,
        dynamic_closer: c.finite("reward.dynamic_closer", w.dynamic_closer)?,
        dynamic_farther: c.finite("reward.dynamic_farther", w.dynamic_farther)?,
        dynamic_collision: c.finite("reward.dynamic_collision", w.dynamic_collision)?,
        dynamic_sense_range: c.positive("reward.dynamic_sense_range", w.dynamic_sense_range)?,
        dynamic_dead_band: c.non_negative("reward.dynamic_dead_band", w.dynamic_dead_band)?,
        static_closer: c.finite("reward.static_closer", w.static_closer)?,
        static_farther: c.finite("reward.static_farther", w.static_farther)?,
        static_collision: c.finite("reward.static_collision", w.static_collision)?,
        static_sense_range: c.positive("reward.static_sense_range", w.static_sense_range)?,
        static_dead_band: c.non_negative("reward.static_dead_band", w.static_dead_band)?,
        goal: c.finite("reward.goal", w.goal)?,
    })
}

/// `learner.inputs`: at least one, none twice.
fn validate_inputs(c: &Check, l: &LearnerSpec) -> Result<Vec<Input>, SpecError> {
    if l.inputs.is_empty() {
        return Err(c.fail("learner.inputs", "needs at least one input".into()));
    }
    for (i, input) in l.inputs.iter().enumerate() {
        if l.inputs[..i].contains(input) {
            return Err(
                c.fail(&format!("learner.inputs[{i}]"), format!("{:?} is listed twice", input.as_str()))
            );
        }
    }
    Ok(l.inputs.clone())
}

/// `[learner]`: the network's (or table's) knobs, replay (capacity and batch together), the
/// target network (double Q only with one), and for a table a state space that fits in memory.
/// `sonar_beams` sizes the sonar input.
fn validate_learner(
    c: &Check,
    l: &LearnerSpec,
    inputs: &[Input],
    sonar_beams: usize,
) -> Result<LearnerConfig, SpecError> {
    c.range_u("learner.hidden", l.hidden as u64, 1, 4096)?;
    let learning_rate =
        c.within("learner.learning_rate", c.positive("learner.learning_rate", l.learning_rate)?, 10.0)?;
    let gamma = c.open_unit("learner.gamma", l.gamma)?;
    let init_range =
        c.within("learner.init_range", c.positive("learner.init_range", l.init_range)?, 100.0)?;
    let replay = match (l.replay_capacity, l.replay_batch) {
        (None, None) => None,
        (None, Some(_)) => {
            return Err(c.fail("learner.replay_capacity", "required when learner.replay_batch is set".into()))
        }
        (Some(_), None) => {
            return Err(c.fail("learner.replay_batch", "required when learner.replay_capacity is set".into()))
        }
        (Some(capacity), Some(batch)) => Some(Replay {
            capacity: c.count("learner.replay_capacity", capacity, 10_000_000)?,
            batch: c.count("learner.replay_batch", batch, 4096)?,
        }),
    };
    let sync = match l.target_sync {
        None => None,
        Some(k) => Some(NonZeroU32::new(k).ok_or_else(|| {
            c.fail("learner.target_sync", "must be ≥ 1 (leave it out for no target network)".into())
        })?),
    };
    let tabular = match l.kind {
        LearnerKind::Nn => None,
        LearnerKind::Tabular => {
            let bins =
                l.bins.ok_or_else(|| c.fail("learner.bins", "required by kind = \"tabular\"".into()))?;
            let bins = c.range_u("learner.bins", bins as u64, 2, 64)? as usize;
            let states = (bins as f64).powi(inputs.iter().map(|i| i.width(sonar_beams) as i32).sum::<i32>());
            if states > 5e7 {
                return Err(c.fail(
                    "learner.bins",
                    format!("{bins} cells per input make {states:.0} states: too many for a table"),
                ));
            }
            Some(TabularConfig { bins, learning_rate, gamma })
        }
    };
    if l.double && sync.is_none() {
        return Err(c.fail("learner.double", "needs a target network (learner.target_sync ≥ 1)".into()));
    }
    Ok(match tabular {
        Some(t) => LearnerConfig::Tabular(t),
        None => LearnerConfig::Nn(NnQConfig {
            hidden: l.hidden,
            activation: l.activation,
            learning_rate,
            gamma,
            init_range,
            replay,
            target: sync.map(|sync| TargetNet { sync, double: l.double }),
        }),
    })
}

/// `[exploration]`: a positive start, `end` and `decay_epochs` for a decaying schedule, and
/// ε ≤ 1 throughout.
fn validate_exploration(c: &Check, x: &ExplorationSpec) -> Result<Exploration, SpecError> {
    let start = c.positive("exploration.start", x.start)?;
    let decay = |kind: ScheduleKind| -> Result<(f64, u32), SpecError> {
        let required = |key: &str| c.fail(key, format!("required by schedule {:?}", kind.as_str()));
        let end = c.positive("exploration.end", x.end.ok_or_else(|| required("exploration.end"))?)?;
        let epochs = x.decay_epochs.ok_or_else(|| required("exploration.decay_epochs"))?;
        Ok((end, c.at_least("exploration.decay_epochs", epochs, 1)?))
    };
    let schedule = match x.schedule {
        ScheduleKind::Constant => Schedule::Constant(start),
        ScheduleKind::Linear => {
            let (end, epochs) = decay(x.schedule)?;
            Schedule::Linear { start, end, epochs }
        }
        ScheduleKind::Exponential => {
            let (end, epochs) = decay(x.schedule)?;
            Schedule::Exponential { start, end, epochs }
        }
    };
    Ok(match x.kind {
        ExplorationKind::Boltzmann => Exploration::Boltzmann(schedule),
        ExplorationKind::EpsilonGreedy => {
            let hi = schedule.at(0).max(schedule.at(u32::MAX));
            if hi > 1.0 {
                return Err(c.fail("exploration.start", format!("ε must be ≤ 1 (got {hi})")));
            }
            Exploration::EpsilonGreedy(schedule)
        }
    })
}

/// `[claim]` (a success target in [0, 1]) and `[stats]` (replicates and level).
fn validate_stats(c: &Check, spec: &ExperimentSpec) -> Result<BootstrapConfig, SpecError> {
    let t = spec.claim.success_target;
    if !(0.0..=1.0).contains(&t) {
        return Err(c.fail("claim.success_target", format!("must lie in [0, 1] (got {t})")));
    }
    let st = &spec.stats;
    Ok(BootstrapConfig {
        resampling: st.resampling,
        decision_reps: c.range_u("stats.decision_reps", st.decision_reps as u64, 100, 1_000_000)? as usize,
        reps: c.range_u("stats.bootstrap_reps", st.bootstrap_reps as u64, 100, 1_000_000)? as usize,
        level: c.open_unit("stats.ci_level", st.ci_level)?,
    })
}

/// `[behaviours]`: known behaviours, none twice, Obstacle Avoidance's range within the sonar's
/// (`max_range`, m), Wander's probability in [0, 1].
fn validate_behaviours(c: &Check, b: &BehavioursSpec, max_range: f64) -> Result<BehaviourSet, SpecError> {
    if b.choices.is_empty() {
        return Err(c.fail("behaviours.choices", "needs at least one behaviour".into()));
    }
    let mut choices = Vec::new();
    for (i, name) in b.choices.iter().enumerate() {
        let key = format!("behaviours.choices[{i}]");
        let known = || Behaviour::ALL.map(|b| format!("{:?}", b.as_str())).join(", ");
        let beh = Behaviour::from_name(name)
            .ok_or_else(|| c.fail(&key, format!("unknown behaviour {name:?} (known: {})", known())))?;
        if choices.contains(&beh) {
            return Err(c.fail(&key, format!("{name:?} is listed twice")));
        }
        choices.push(beh);
    }
    let avoid_range =
        c.within("behaviours.avoid_range", c.positive("behaviours.avoid_range", b.avoid_range)?, max_range)?;
    let p = c.within(
        "behaviours.wander_turn_probability",
        c.non_negative("behaviours.wander_turn_probability", b.wander_turn_probability)?,
        1.0,
    )?;
    Ok(BehaviourSet { choices, avoid_range, wander_turn_probability: p })
}

/// A crossing family's held-out evaluation: draw `k` of `heldout_first ..` from its own stream,
/// each as a layout of the plan's own obstacles, start and target.
fn crossing_heldout(
    x: &CrossingSpec,
    family: &CrossingFamily,
    world: &World,
    start: Pose,
    target: V2,
) -> Generalisation {
    let seeds = x.heldout_first..x.heldout_first + u64::from(x.heldout_draws);
    let draws: Vec<Crossing> =
        seeds.clone().map(|k| family.draw(&mut stream(k, 0, Purpose::Crossing))).collect();
    let heldout = seeds
        .zip(&draws)
        .map(|(k, &c)| {
            let (movers, encounter) = family.episode(c);
            let layout =
                Layout { obstacles: world.obstacles.clone(), start, target, movers, encounter, attempts: 1 };
            (k, layout)
        })
        .collect();
    Generalisation { train: Vec::new(), heldout, draws }
}

/// Validates the crossing family: its ranges, a start that faces the target (the straight drive
/// the crossings are timed against is the go-to-target robot's), no tunnelling at its top
/// speed, and tracks that no draw can run into an obstacle, the start or the target
/// (`crossing::check`).
fn validate_crossing(
    c: &Check,
    x: &CrossingSpec,
    world: &World,
    start: Pose,
    target: V2,
    robot: &RobotConfig,
    goal_radius: f64,
) -> Result<CrossingFamily, SpecError> {
    let range = |key: &str, v: [f64; 2], lo: f64, hi: f64| -> Result<(f64, f64), SpecError> {
        let ok = v.iter().all(|x| x.is_finite() && *x > lo && *x < hi) && v[0] <= v[1];
        if ok {
            Ok((v[0], v[1]))
        } else {
            Err(c.fail(
                key,
                format!("needs [low, high] with {lo} < low ≤ high < {hi} (got [{}, {}])", v[0], v[1]),
            ))
        }
    };
    let needed = |key: &str, v: Option<[f64; 2]>, aim: &str| {
        v.ok_or_else(|| c.fail(&format!("crossing.{key}"), format!("required by aim = \"{aim}\"")))
    };
    let aim = match x.aim {
        AimKind::Straight => {
            let fraction = needed("fraction", x.fraction, "straight")?;
            Aim::Straight { fraction: range("crossing.fraction", fraction, 0.0, 1.0)? }
        }
        AimKind::Course => {
            let appear = range("crossing.appear_s", needed("appear_s", x.appear_s, "course")?, 0.0, 1e6)?;
            let lead = range("crossing.lead_s", needed("lead_s", x.lead_s, "course")?, 0.0, 1e6)?;
            // The straight-driving robot must meet the crossing before it arrives.
            let reach = robot.speed * (appear.1 + lead.1);
            let way = (target - start.pos).norm() - goal_radius;
            if reach >= way {
                return Err(c.fail(
                    "crossing.lead_s",
                    format!("a robot driving straight at the target would arrive before the latest crossing ({reach:.2} m of a {way:.2} m way): lower appear_s or lead_s"),
                ));
            }
            Aim::Course { appear, lead }
        }
    };
    let (a_lo, a_hi) = range("crossing.angle_deg", x.angle_deg, 0.0, 180.0)?;
    let speed = range("crossing.speed", x.speed, 0.0, 1e3)?;
    let radius = c.positive("crossing.radius", x.radius)?;
    if !(x.timing.is_finite() && (0.0..1.0).contains(&x.timing)) {
        return Err(c.fail("crossing.timing", format!("must lie in [0, 1) (got {})", x.timing)));
    }
    no_tunnelling(c, "crossing.speed", robot, speed.1, radius)?;
    c.range_u("crossing.heldout_draws", u64::from(x.heldout_draws), 1, 100_000)?;
    if x.heldout_first.checked_add(u64::from(x.heldout_draws)).is_none() {
        return Err(c.fail("crossing.heldout_first", "too large".into()));
    }
    let way = (target - start.pos).angle();
    if matches!(aim, Aim::Straight { .. })
        && crate::sim::geometry::wrap_angle(start.heading - way).abs() > 1e-6
    {
        return Err(c.fail(
            "start.heading_deg",
            format!(
                "a straight crossing is timed against a robot driving straight at the target: the start must face it ({:.3}°)",
                way.to_degrees()
            ),
        ));
    }
    let config = CrossingConfig {
        aim,
        angle: (a_lo.to_radians(), a_hi.to_radians()),
        speed,
        timing: x.timing,
        radius,
    };
    let drive = StraightDrive { start: start.pos, target, speed: robot.speed, radius: robot.radius };
    crossing::check(&config, &drive, &world.arena, &world.obstacles, goal_radius)
        .map_err(|e| c.fail("crossing", e.to_string()))?;
    Ok(CrossingFamily { config, drive })
}
