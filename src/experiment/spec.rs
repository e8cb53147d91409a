//! Experiment files: the TOML as written (`ExperimentSpec`, unknown keys denied), and its
//! validation into a `Plan` whose values can no longer be wrong. Every error names the file and
//! the key.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::agent::behaviour::{Behaviour, BehaviourSet};
use crate::agent::explore::{Exploration, Schedule};
use crate::agent::mlp::Activation;
use crate::agent::nnq::{NnQConfig, Replay};
use crate::agent::tabular::TabularConfig;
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
    #[error("{file}: cannot read: {message}")]
    Io { file: PathBuf, message: String },
    #[error("{file}:{line}:{column}: {message}")]
    Syntax { file: PathBuf, line: usize, column: usize, message: String },
    #[error("{file}: key `{key}`: {message}")]
    Key { file: PathBuf, key: String, message: String },
}

/// The whole experiment file as written.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// Short id; `reproduce <id>` finds `experiments/<id>.toml`.
    pub id: String,
    pub title: String,
    pub run: RunSpec,
    /// Overrides applied by `--quick`.
    pub quick: QuickSpec,
    pub arena: ArenaSpec,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Moving obstacles (none in fig7).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub movers: Vec<MoverSpec>,
    pub start: StartSpec,
    pub target: TargetSpec,
    pub robot: RobotSpec,
    pub sonar: SonarSpec,
    pub actions: ActionsSpec,
    pub reward: RewardSpec,
    pub learner: LearnerSpec,
    pub exploration: ExplorationSpec,
    pub stats: StatsSpec,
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
    pub name: String,
    /// What the control lacks, and which claim it should therefore fail.
    pub why: String,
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
    Straight,
    Course,
}

/// Procedural layouts (src/sim/layout.rs) in the experiment's arena, with its robot and target
/// radius. Layout seeds are plain integers: training draws from `0 .. train_layouts`, held-out
/// evaluation uses `heldout_first ..` and the two ranges may not overlap.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GeneralisationSpec {
    /// "fixed": train on the experiment's own layout (the paper); "generated": each training
    /// episode on a layout drawn uniformly from the training seeds.
    pub train: String,
    pub train_layouts: u32,
    pub heldout_first: u64,
    pub heldout_layouts: u32,
    /// Inclusive range of the number of static obstacles.
    pub static_count: [u32; 2],
    pub rect_fraction: f64,
    pub circle_radius: [f64; 2],
    pub rect_side: [f64; 2],
    pub min_start_target: f64,
    pub margin: f64,
    pub movers: u32,
    pub mover_radius: f64,
    pub mover_speed: f64,
    pub mover_phase_jitter: f64,
    pub grid_cell: f64,
    pub max_attempts: u32,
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

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Snapshots {
    #[default]
    Encounter,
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

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Seed index i of the run uses the streams of (master_seed, i).
    pub master_seed: u64,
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

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct QuickSpec {
    pub seeds: u32,
    pub epochs: u32,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    pub width: f64,
    pub height: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "lowercase")]
pub enum ObstacleSpec {
    Circle { center: [f64; 2], radius: f64 },
    Rect { min: [f64; 2], max: [f64; 2] },
}

/// A moving obstacle: a disc with one of three motions.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MoverSpec {
    pub radius: f64,
    /// m/s.
    pub speed: f64,
    /// "straight" (forward until a wall, then stop), "bounce" (reflects off walls) or
    /// "waypoints" (a closed loop).
    pub motion: String,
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

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    pub position: [f64; 2],
    pub heading_deg: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub position: [f64; 2],
    /// Reached when the robot's centre is this close (m).
    pub radius: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    pub radius: f64,
    pub wheel_base: f64,
    pub speed: f64,
    pub control_step: f64,
    pub substeps: u32,
    pub max_steps: u32,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SonarSpec {
    pub headings_deg: Vec<f64>,
    pub beam_width_deg: f64,
    pub min_range: f64,
    pub max_range: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActionsSpec {
    /// One action per entry: the turn in degrees over one control step, positive = left.
    pub turns_deg: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RewardSpec {
    pub target_closer: f64,
    pub target_farther: f64,
    pub target_dead_band: f64,
    pub dynamic_closer: f64,
    pub dynamic_farther: f64,
    pub dynamic_collision: f64,
    pub dynamic_sense_range: f64,
    pub dynamic_dead_band: f64,
    pub static_closer: f64,
    pub static_farther: f64,
    pub static_collision: f64,
    pub static_sense_range: f64,
    pub static_dead_band: f64,
    pub goal: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LearnerSpec {
    /// Only "nn" for now.
    pub kind: String,
    /// Observation features in order: "sonar", "theta_rt", "d_rt", "d_rd", "theta_rd", "v_do",
    /// and two not in the paper: "bearing_rd" (where the obstacle is) and "velocity_rd" (its
    /// velocity in the robot's frame).
    pub inputs: Vec<String>,
    pub hidden: usize,
    /// "sigmoid", "tanh" or "relu".
    pub activation: String,
    pub learning_rate: f64,
    pub gamma: f64,
    pub init_range: f64,
    /// Cells per input for `kind = "tabular"` (ignored by "nn").
    #[serde(default, skip_serializing_if = "is_zero")]
    pub bins: usize,
    /// Experience replay buffer size; 0 (the default) = the paper's online update.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub replay_capacity: usize,
    /// Transitions learned from per step with replay on.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub replay_batch: usize,
    /// Target network copied every this many updates; 0 (the default) = none, as in the paper.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub target_sync: u32,
    /// Double Q (needs `target_sync`); false by default, as in the paper.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub double: bool,
    /// What the learner's inputs show of the moving obstacle: "seen" (the default, the paper)
    /// or "constant" (the values they take without any mover: a blind control with the same
    /// inputs and network), in training and in evaluation.
    #[serde(default, skip_serializing_if = "is_seen")]
    pub obstacle_percepts: String,
}

fn is_seen(s: &str) -> bool {
    s.is_empty() || s == "seen"
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExplorationSpec {
    /// "boltzmann" (T) or "epsilon_greedy" (ε).
    pub kind: String,
    /// "constant", "linear" or "exponential".
    pub schedule: String,
    pub start: f64,
    /// Ignored for "constant".
    #[serde(default)]
    pub end: Option<f64>,
    /// Epochs over which the schedule goes from `start` to `end`.
    #[serde(default)]
    pub decay_epochs: Option<u32>,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StatsSpec {
    pub bootstrap_reps: usize,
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
    pub quick: bool,
    pub seeds: Option<u32>,
}

/// A validated experiment: everything the run loop and the writers need.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub id: String,
    pub title: String,
    /// The spec after overrides, as written to `config.toml`.
    pub spec: ExperimentSpec,
    pub master_seed: u64,
    pub seeds: u32,
    pub epochs: u32,
    pub eval_every: u32,
    pub env: EnvConfig,
    pub learner: NnQConfig,
    /// `Some` when `learner.kind = "tabular"`: the tabular baseline replaces the network.
    pub tabular: Option<TabularConfig>,
    /// `Some` when the learner selects behaviours instead of actions.
    pub behaviours: Option<BehaviourSet>,
    /// `Some` when the run is also evaluated on held-out layouts (generated, or crossings).
    pub generalisation: Option<Generalisation>,
    /// `Some` when every episode's moving obstacle is a drawn crossing.
    pub crossing: Option<CrossingFamily>,
    pub exploration: Exploration,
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
    pub kind: VariantKind,
    pub name: String,
    pub why: String,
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
    let text = std::fs::read_to_string(path)
        .map_err(|e| SpecError::Io { file: path.to_owned(), message: e.to_string() })?;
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

const INPUT_NAMES: [&str; 8] = [
    "\"sonar\"",
    "\"theta_rt\"",
    "\"d_rt\"",
    "\"d_rd\"",
    "\"theta_rd\"",
    "\"v_do\"",
    "\"bearing_rd\"",
    "\"velocity_rd\"",
];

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
        let inside = |k: &str, p: [f64; 2]| -> Result<V2, SpecError> {
            let v = c.point(k, p, arena)?;
            if arena.clearance(v) < radius {
                return Err(c.fail(k, format!("the disc at [{}, {}] overlaps a wall", p[0], p[1])));
            }
            Ok(v)
        };
        let line = |kind: &str| -> Result<(V2, f64), SpecError> {
            if m.waypoints.is_some() {
                return Err(c.fail(&key("waypoints"), format!("only for motion \"waypoints\", not {kind:?}")));
            }
            let p = m.start.ok_or_else(|| c.fail(&key("start"), format!("required by motion {kind:?}")))?;
            let h = m
                .heading_deg
                .ok_or_else(|| c.fail(&key("heading_deg"), format!("required by motion {kind:?}")))?;
            Ok((inside(&key("start"), p)?, c.finite(&key("heading_deg"), h)?.to_radians()))
        };
        let motion = match m.motion.as_str() {
            "straight" => {
                let (start, heading) = line("straight")?;
                Motion::Straight { start, heading }
            }
            "bounce" => {
                let (start, heading) = line("bounce")?;
                Motion::Bounce { start, heading }
            }
            "waypoints" => {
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
            other => {
                return Err(c.fail(
                    &key("motion"),
                    format!("unknown motion {other:?} (known: \"straight\", \"bounce\", \"waypoints\")"),
                ))
            }
        };
        let mover = Mover { radius, speed, motion, phase_jitter, phase_offset: 0.0 };
        // Sample the motion every 0.05 s over every time an episode can reach.
        let horizon = f64::from(max_steps) * robot.control_step + phase_jitter;
        let samples = ((horizon + phase_jitter) / 0.05).ceil() as u64 + 1;
        for k in 0..samples {
            let t = -phase_jitter + k as f64 * 0.05;
            let p = mover.state(&arena, t).pos;
            if let Some(j) = world.obstacles.iter().position(|o| o.distance(p) < radius) {
                return Err(c.fail(
                    &key("motion"),
                    format!(
                        "its path runs into obstacles[{j}] at t = {t:.2} s (movers pass through nothing)"
                    ),
                ));
            }
        }
        let steps = (2.0 * phase_jitter / 0.05).ceil() as u64 + 1;
        for k in 0..steps {
            let phase = -phase_jitter + k as f64 * 0.05;
            if (mover.state(&arena, phase).pos - start.pos).norm() <= radius + robot.radius {
                return Err(
                    c.fail(&key("motion"), format!("the disc starts on the robot (phase {phase:.2} s)"))
                );
            }
        }
        movers.push(mover);
    }
    Ok(movers)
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

fn validate_generalisation(
    c: &Check,
    g: &GeneralisationSpec,
    arena: Arena,
    robot: &RobotConfig,
    goal_radius: f64,
) -> Result<Generalisation, SpecError> {
    let generated = match g.train.as_str() {
        "fixed" => false,
        "generated" => true,
        other => {
            return Err(c.fail(
                "generalisation.train",
                format!("unknown training layout {other:?} (known: \"fixed\", \"generated\")"),
            ))
        }
    };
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
    let generator = GeneratorConfig {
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
    };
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

fn validate(mut spec: ExperimentSpec, file: &Path, o: &Overrides) -> Result<Plan, SpecError> {
    let c = Check { file };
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

    let arena = Arena {
        width: c.positive("arena.width", spec.arena.width)?,
        height: c.positive("arena.height", spec.arena.height)?,
    };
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
    let world = World { arena, obstacles };

    let r = &spec.robot;
    let robot = RobotConfig {
        radius: c.positive("robot.radius", r.radius)?,
        wheel_base: c.positive("robot.wheel_base", r.wheel_base)?,
        speed: c.positive("robot.speed", r.speed)?,
        control_step: c.positive("robot.control_step", r.control_step)?,
        substeps: c.at_least("robot.substeps", r.substeps, 1)?,
    };
    let max_steps = c.range_u("robot.max_steps", r.max_steps.into(), 1, 1_000_000)? as u32;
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

    let s = &spec.sonar;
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
    let sonar = Sonar::new(headings, (beam / 2.0).to_radians(), min_range, max_range, robot.radius);

    if spec.actions.turns_deg.len() < 2 {
        return Err(c.fail("actions.turns_deg", "needs at least two actions".into()));
    }
    let mut actions = Vec::new();
    for (i, &t) in spec.actions.turns_deg.iter().enumerate() {
        let t = c.finite(&format!("actions.turns_deg[{i}]"), t)?;
        if t.abs() >= 180.0 {
            return Err(
                c.fail(&format!("actions.turns_deg[{i}]"), format!("must lie in (−180, 180) (got {t})"))
            );
        }
        actions.push(t.to_radians());
    }

    let w = &spec.reward;
    let reward = RewardConfig {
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
    };

    let l = &spec.learner;
    if l.kind != "nn" && l.kind != "tabular" {
        return Err(
            c.fail("learner.kind", format!("unknown learner {:?} (known: \"nn\", \"tabular\")", l.kind))
        );
    }
    if l.inputs.is_empty() {
        return Err(c.fail("learner.inputs", "needs at least one input".into()));
    }
    let mut inputs = Vec::new();
    for (i, name) in l.inputs.iter().enumerate() {
        let input = match name.as_str() {
            "sonar" => Input::Sonar,
            "theta_rt" => Input::ThetaRt,
            "d_rt" => Input::DistanceRt,
            "d_rd" => Input::DistanceRd,
            "theta_rd" => Input::ThetaRd,
            "v_do" => Input::SpeedDo,
            "bearing_rd" => Input::BearingRd,
            "velocity_rd" => Input::VelocityRd,
            other => {
                return Err(c.fail(
                    &format!("learner.inputs[{i}]"),
                    format!("unknown input {other:?} (known: {})", INPUT_NAMES.join(", ")),
                ))
            }
        };
        if inputs.contains(&input) {
            return Err(c.fail(&format!("learner.inputs[{i}]"), format!("{name:?} is listed twice")));
        }
        inputs.push(input);
    }
    let activation = match l.activation.as_str() {
        "sigmoid" => Activation::Sigmoid,
        "tanh" => Activation::Tanh,
        "relu" => Activation::Relu,
        other => {
            return Err(c.fail(
                "learner.activation",
                format!("unknown activation {other:?} (known: \"sigmoid\", \"tanh\", \"relu\")"),
            ))
        }
    };
    c.range_u("learner.hidden", l.hidden as u64, 1, 4096)?;
    let learner = NnQConfig {
        hidden: l.hidden,
        activation,
        learning_rate: c.within(
            "learner.learning_rate",
            c.positive("learner.learning_rate", l.learning_rate)?,
            10.0,
        )?,
        gamma: c.open_unit("learner.gamma", l.gamma)?,
        init_range: c.within("learner.init_range", c.positive("learner.init_range", l.init_range)?, 100.0)?,
        replay: match (l.replay_capacity, l.replay_batch) {
            (0, 0) => None,
            (0, _) => {
                return Err(
                    c.fail("learner.replay_capacity", "must be ≥ 1 when learner.replay_batch is set".into())
                )
            }
            (_, 0) => {
                return Err(
                    c.fail("learner.replay_batch", "must be ≥ 1 when learner.replay_capacity is set".into())
                )
            }
            (cap, batch) => Some(Replay {
                capacity: c.range_u("learner.replay_capacity", cap as u64, 1, 10_000_000)? as usize,
                batch: c.range_u("learner.replay_batch", batch as u64, 1, 4096)? as usize,
            }),
        },
        target_sync: (l.target_sync > 0).then_some(l.target_sync),
        double: l.double,
    };
    let tabular = if l.kind == "tabular" {
        let bins = c.range_u("learner.bins", l.bins as u64, 2, 64)? as usize;
        let states =
            (bins as f64).powi(inputs.iter().map(|i| i.width(sonar.headings.len()) as i32).sum::<i32>());
        if states > 5e7 {
            return Err(c.fail(
                "learner.bins",
                format!("{bins} cells per input make {states:.0} states: too many for a table"),
            ));
        }
        Some(TabularConfig { bins, learning_rate: learner.learning_rate, gamma: learner.gamma })
    } else {
        None
    };
    if learner.double && learner.target_sync.is_none() {
        return Err(c.fail("learner.double", "needs a target network (learner.target_sync ≥ 1)".into()));
    }

    let x = &spec.exploration;
    let start_v = c.positive("exploration.start", x.start)?;
    let schedule = match x.schedule.as_str() {
        "constant" => Schedule::Constant(start_v),
        kind @ ("linear" | "exponential") => {
            let end = c.positive(
                "exploration.end",
                x.end.ok_or_else(|| c.fail("exploration.end", format!("required by schedule {kind:?}")))?,
            )?;
            let epochs = c.at_least(
                "exploration.decay_epochs",
                x.decay_epochs.ok_or_else(|| {
                    c.fail("exploration.decay_epochs", format!("required by schedule {kind:?}"))
                })?,
                1,
            )?;
            if kind == "linear" {
                Schedule::Linear { start: start_v, end, epochs }
            } else {
                Schedule::Exponential { start: start_v, end, epochs }
            }
        }
        other => {
            return Err(c.fail(
                "exploration.schedule",
                format!("unknown schedule {other:?} (known: \"constant\", \"linear\", \"exponential\")"),
            ))
        }
    };
    let exploration = match x.kind.as_str() {
        "boltzmann" => Exploration::Boltzmann(schedule),
        "epsilon_greedy" => {
            let hi = schedule.at(0).max(schedule.at(u32::MAX));
            if hi > 1.0 {
                return Err(c.fail("exploration.start", format!("ε must be ≤ 1 (got {hi})")));
            }
            Exploration::EpsilonGreedy(schedule)
        }
        other => {
            return Err(c.fail(
                "exploration.kind",
                format!("unknown exploration {other:?} (known: \"boltzmann\", \"epsilon_greedy\")"),
            ))
        }
    };

    let t = spec.claim.success_target;
    if !(0.0..=1.0).contains(&t) {
        return Err(c.fail("claim.success_target", format!("must lie in [0, 1] (got {t})")));
    }
    let st = &spec.stats;
    let bootstrap = BootstrapConfig {
        resampling: st.resampling,
        decision_reps: c.range_u("stats.decision_reps", st.decision_reps as u64, 100, 1_000_000)? as usize,
        reps: c.range_u("stats.bootstrap_reps", st.bootstrap_reps as u64, 100, 1_000_000)? as usize,
        level: c.open_unit("stats.ci_level", st.ci_level)?,
    };

    let behaviours = match &spec.behaviours {
        None => None,
        Some(b) => {
            if b.choices.is_empty() {
                return Err(c.fail("behaviours.choices", "needs at least one behaviour".into()));
            }
            let mut choices = Vec::new();
            for (i, name) in b.choices.iter().enumerate() {
                let key = format!("behaviours.choices[{i}]");
                let known = || Behaviour::ALL.map(|b| format!("{:?}", b.as_str())).join(", ");
                let beh = Behaviour::from_name(name).ok_or_else(|| {
                    c.fail(&key, format!("unknown behaviour {name:?} (known: {})", known()))
                })?;
                if choices.contains(&beh) {
                    return Err(c.fail(&key, format!("{name:?} is listed twice")));
                }
                choices.push(beh);
            }
            let avoid_range = c.within(
                "behaviours.avoid_range",
                c.positive("behaviours.avoid_range", b.avoid_range)?,
                max_range,
            )?;
            let p = c.within(
                "behaviours.wander_turn_probability",
                c.non_negative("behaviours.wander_turn_probability", b.wander_turn_probability)?,
                1.0,
            )?;
            Some(BehaviourSet { choices, avoid_range, wander_turn_probability: p })
        }
    };

    let perception = match l.obstacle_percepts.as_str() {
        "" | "seen" => Perception::Seen,
        "constant" => Perception::Constant,
        other => {
            return Err(c.fail(
                "learner.obstacle_percepts",
                format!("unknown value {other:?} (known: \"seen\", \"constant\")"),
            ))
        }
    };
    let mut movers = validate_movers(&c, &spec.movers, &world, start, &robot, max_steps)?;
    let crossing = match &spec.crossing {
        None => None,
        Some(x) => {
            if !movers.is_empty() {
                return Err(c.fail("crossing", "replaces [[movers]]: give one or the other".into()));
            }
            if spec.generalisation.is_some() {
                return Err(c.fail(
                    "crossing",
                    "defines its own held-out draws: it cannot be combined with [generalisation]".into(),
                ));
            }
            let family = validate_crossing(&c, x, &world, start, target, &robot, goal_radius)?;
            movers.push(family.nominal_mover(&world).ok_or_else(|| {
                c.fail("crossing", "the nominal crossing cannot be aimed at the straight way: its point lies in a wall or an obstacle".into())
            })?);
            Some(family)
        }
    };
    if movers.is_empty() {
        if let Some(i) =
            inputs.iter().position(|i| matches!(i, Input::DistanceRd | Input::ThetaRd | Input::SpeedDo))
        {
            return Err(c.fail(
                &format!("learner.inputs[{i}]"),
                format!("{:?} needs a moving obstacle ([[movers]])", l.inputs[i]),
            ));
        }
    }

    let generalisation = match (&spec.generalisation, &crossing) {
        (Some(g), _) => Some(validate_generalisation(&c, g, world.arena, &robot, goal_radius)?),
        (None, Some(family)) => {
            let x = spec.crossing.as_ref().expect("a family comes from its section");
            let seeds = x.heldout_first..x.heldout_first + u64::from(x.heldout_draws);
            let draws: Vec<Crossing> =
                seeds.clone().map(|k| family.draw(&mut stream(k, 0, Purpose::Crossing))).collect();
            let heldout = seeds
                .zip(&draws)
                .map(|(k, &c)| {
                    let (movers, encounter) = family.episode(c);
                    let layout = Layout {
                        obstacles: world.obstacles.clone(),
                        start,
                        target,
                        movers,
                        encounter,
                        attempts: 1,
                    };
                    (k, layout)
                })
                .collect();
            Some(Generalisation { train: Vec::new(), heldout, draws })
        }
        (None, None) => None,
    };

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
        tabular,
        behaviours,
        generalisation,
        crossing,
        exploration,
        bootstrap,
        spec,
        variants: Vec::new(),
    })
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
