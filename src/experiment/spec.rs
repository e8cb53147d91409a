//! Experiment files: the TOML as written (`ExperimentSpec`, unknown keys denied), and its
//! validation into a `Plan` whose values can no longer be wrong. Every error names the file and
//! the key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::agent::explore::{Exploration, Schedule};
use crate::agent::mlp::Activation;
use crate::agent::nnq::NnQConfig;
use crate::sim::env::{EnvConfig, Input, RewardConfig, RobotConfig};
use crate::sim::geometry::{Arena, Shape, V2};
use crate::sim::robot::Pose;
use crate::sim::sonar::Sonar;
use crate::sim::world::World;
use crate::stats::BootstrapConfig;

/// A spec or plan error: which file, which key, what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        file: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{file}: key `{key}`: {message}")]
    Key {
        file: PathBuf,
        key: String,
        message: String,
    },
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
}

/// The paper's claim this experiment measures.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ClaimSpec {
    /// The paper's words.
    pub quote: String,
    /// The greedy success rate over seeds after the last epoch that counts as reproducing it.
    pub success_target: f64,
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
    /// Observation features in order: "sonar", "theta_rt", "d_rt".
    pub inputs: Vec<String>,
    pub hidden: usize,
    /// "sigmoid", "tanh" or "relu".
    pub activation: String,
    pub learning_rate: f64,
    pub gamma: f64,
    pub init_range: f64,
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
    pub exploration: Exploration,
    pub bootstrap: BootstrapConfig,
}

impl Plan {
    /// The training epochs after which a greedy evaluation runs: 0 (untrained), every
    /// `eval_every`, and the last.
    pub fn eval_epochs(&self) -> Vec<u32> {
        let mut v: Vec<u32> = (0..=self.epochs)
            .step_by(self.eval_every as usize)
            .collect();
        if v.last() != Some(&self.epochs) {
            v.push(self.epochs);
        }
        v
    }
}

/// Reads, parses and validates an experiment file.
pub fn load(path: &Path, overrides: &Overrides) -> Result<Plan, SpecError> {
    let text = std::fs::read_to_string(path).map_err(|source| SpecError::Io {
        file: path.to_owned(),
        source,
    })?;
    parse(&text, path, overrides)
}

/// Parses and validates experiment text; `file` is only used in messages.
pub fn parse(text: &str, file: &Path, overrides: &Overrides) -> Result<Plan, SpecError> {
    let value: toml::Table = toml::from_str(text).map_err(|e| syntax_error(text, file, &e))?;
    let spec: ExperimentSpec = serde_path_to_error::deserialize(toml::Value::Table(value))
        .map_err(|e| SpecError::Key {
            file: file.to_owned(),
            key: e.path().to_string(),
            message: strip_key_suffix(&one_line(&e.inner().to_string())),
        })?;
    validate(spec, file, overrides)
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
    SpecError::Syntax {
        file: file.to_owned(),
        line,
        column,
        message: one_line(e.message()),
    }
}

/// Collects the first validation failure with its key.
struct Check<'a> {
    file: &'a Path,
}

impl Check<'_> {
    fn fail(&self, key: &str, message: String) -> SpecError {
        SpecError::Key {
            file: self.file.to_owned(),
            key: key.to_owned(),
            message,
        }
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
                format!(
                    "[{}, {}] lies outside the arena {} × {}",
                    p[0], p[1], arena.width, arena.height
                ),
            ))
        }
    }
}

fn validate(mut spec: ExperimentSpec, file: &Path, o: &Overrides) -> Result<Plan, SpecError> {
    let c = Check { file };
    if spec.id.is_empty()
        || !spec
            .id
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
    {
        return Err(c.fail(
            "id",
            format!(
                "must be a non-empty name of letters, digits, '_' or '-' (got {:?})",
                spec.id
            ),
        ));
    }
    c.at_least("quick.seeds", spec.quick.seeds, 1)?;
    c.at_least("quick.epochs", spec.quick.epochs, 1)?;
    if o.quick {
        spec.run.seeds = spec.quick.seeds;
        spec.run.epochs = spec.quick.epochs;
    }
    if let Some(n) = o.seeds {
        if n == 0 {
            return Err(c.fail("--seeds", "must be ≥ 1 (got 0)".into()));
        }
        spec.run.seeds = n;
    }
    let seeds = c.at_least("run.seeds", spec.run.seeds, 1)?;
    let epochs = c.at_least("run.epochs", spec.run.epochs, 1)?;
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
                    V2::new(
                        c.finite(&key("min"), min[0])?,
                        c.finite(&key("min"), min[1])?,
                    ),
                    V2::new(
                        c.finite(&key("max"), max[0])?,
                        c.finite(&key("max"), max[1])?,
                    ),
                );
                if !(lo.x < hi.x && lo.y < hi.y) {
                    return Err(c.fail(
                        &key("max"),
                        format!("must exceed `min` in both coordinates (min {min:?}, max {max:?})"),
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
    let max_steps = c.at_least("robot.max_steps", r.max_steps, 1)?;

    let start = Pose {
        pos: c.point("start.position", spec.start.position, arena)?,
        heading: crate::sim::geometry::wrap_angle(
            c.finite("start.heading_deg", spec.start.heading_deg)?
                .to_radians(),
        ),
    };
    if world.collides(start.pos, robot.radius) {
        return Err(c.fail(
            "start.position",
            "the robot's disc overlaps a wall or an obstacle there".into(),
        ));
    }
    let target = c.point("target.position", spec.target.position, arena)?;
    let goal_radius = c.positive("target.radius", spec.target.radius)?;
    if (target - start.pos).norm() <= goal_radius {
        return Err(c.fail(
            "target.position",
            "lies within the goal radius of the start".into(),
        ));
    }
    if world.clearance(target) < goal_radius.min(robot.radius) {
        return Err(c.fail(
            "target.position",
            "lies inside or against an obstacle: unreachable".into(),
        ));
    }

    let s = &spec.sonar;
    if s.headings_deg.is_empty() {
        return Err(c.fail("sonar.headings_deg", "needs at least one transducer".into()));
    }
    let beam = c.positive("sonar.beam_width_deg", s.beam_width_deg)?;
    if beam >= 180.0 {
        return Err(c.fail(
            "sonar.beam_width_deg",
            format!("must be < 180 (got {beam})"),
        ));
    }
    let min_range = c.non_negative("sonar.min_range", s.min_range)?;
    let max_range = c.positive("sonar.max_range", s.max_range)?;
    if min_range >= max_range {
        return Err(c.fail(
            "sonar.min_range",
            format!("must be below sonar.max_range ({min_range} ≥ {max_range})"),
        ));
    }
    let mut headings = Vec::new();
    for (i, &h) in s.headings_deg.iter().enumerate() {
        headings.push(
            c.finite(&format!("sonar.headings_deg[{i}]"), h)?
                .to_radians(),
        );
    }
    let sonar = Sonar {
        headings,
        half_width: (beam / 2.0).to_radians(),
        min_range,
        max_range,
        mount_radius: robot.radius,
    };

    if spec.actions.turns_deg.len() < 2 {
        return Err(c.fail("actions.turns_deg", "needs at least two actions".into()));
    }
    let mut actions = Vec::new();
    for (i, &t) in spec.actions.turns_deg.iter().enumerate() {
        let t = c.finite(&format!("actions.turns_deg[{i}]"), t)?;
        if t.abs() >= 180.0 {
            return Err(c.fail(
                &format!("actions.turns_deg[{i}]"),
                format!("must lie in (−180, 180) (got {t})"),
            ));
        }
        actions.push(t.to_radians());
    }

    let w = &spec.reward;
    let reward = RewardConfig {
        target_closer: c.finite("reward.target_closer", w.target_closer)?,
        target_farther: c.finite("reward.target_farther", w.target_farther)?,
        target_dead_band: c.non_negative("reward.target_dead_band", w.target_dead_band)?,
        static_closer: c.finite("reward.static_closer", w.static_closer)?,
        static_farther: c.finite("reward.static_farther", w.static_farther)?,
        static_collision: c.finite("reward.static_collision", w.static_collision)?,
        static_sense_range: c.positive("reward.static_sense_range", w.static_sense_range)?,
        static_dead_band: c.non_negative("reward.static_dead_band", w.static_dead_band)?,
        goal: c.finite("reward.goal", w.goal)?,
    };

    let l = &spec.learner;
    if l.kind != "nn" {
        return Err(c.fail(
            "learner.kind",
            format!("unknown learner {:?} (known: \"nn\")", l.kind),
        ));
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
            other => {
                return Err(c.fail(
                    &format!("learner.inputs[{i}]"),
                    format!("unknown input {other:?} (known: \"sonar\", \"theta_rt\", \"d_rt\")"),
                ))
            }
        };
        if inputs.contains(&input) {
            return Err(c.fail(
                &format!("learner.inputs[{i}]"),
                format!("{name:?} is listed twice"),
            ));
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
    if l.hidden == 0 {
        return Err(c.fail("learner.hidden", "must be ≥ 1 (got 0)".into()));
    }
    let learner = NnQConfig {
        hidden: l.hidden,
        activation,
        learning_rate: c.positive("learner.learning_rate", l.learning_rate)?,
        gamma: c.open_unit("learner.gamma", l.gamma)?,
        init_range: c.positive("learner.init_range", l.init_range)?,
    };

    let x = &spec.exploration;
    let start_v = c.positive("exploration.start", x.start)?;
    let schedule = match x.schedule.as_str() {
        "constant" => Schedule::Constant(start_v),
        kind @ ("linear" | "exponential") => {
            let end = c.positive(
                "exploration.end",
                x.end.ok_or_else(|| {
                    c.fail("exploration.end", format!("required by schedule {kind:?}"))
                })?,
            )?;
            let epochs = c.at_least(
                "exploration.decay_epochs",
                x.decay_epochs.ok_or_else(|| {
                    c.fail(
                        "exploration.decay_epochs",
                        format!("required by schedule {kind:?}"),
                    )
                })?,
                1,
            )?;
            if kind == "linear" {
                Schedule::Linear {
                    start: start_v,
                    end,
                    epochs,
                }
            } else {
                Schedule::Exponential {
                    start: start_v,
                    end,
                    epochs,
                }
            }
        }
        other => {
            return Err(c.fail(
                "exploration.schedule",
                format!(
                    "unknown schedule {other:?} (known: \"constant\", \"linear\", \"exponential\")"
                ),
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
        return Err(c.fail(
            "claim.success_target",
            format!("must lie in [0, 1] (got {t})"),
        ));
    }
    let st = &spec.stats;
    let bootstrap = BootstrapConfig {
        reps: st.bootstrap_reps,
        level: c.open_unit("stats.ci_level", st.ci_level)?,
    };

    let env = EnvConfig {
        world,
        start,
        target,
        goal_radius,
        robot,
        sonar,
        reward,
        actions,
        max_steps,
        inputs,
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
        exploration,
        bootstrap,
        spec,
    })
}
