//! The environment: reset and step with a Gymnasium-shaped result, the robot's percepts, and the
//! shaped reward of the paper's eq. 6 (target) and eq. 8 (static obstacles).

use super::geometry::{wrap_angle, V2};
use super::robot::{integrate, wheel_speeds, Pose};
use super::sonar::Sonar;
use super::world::World;

/// The robot body and its motion per control step.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotConfig {
    /// Radius of the robot's disc (m).
    pub radius: f64,
    /// Distance between the drive wheels (m); 0.2 in the paper.
    pub wheel_base: f64,
    /// Forward speed of the robot's centre during every action (m/s).
    pub speed: f64,
    /// Duration of one control step (s).
    pub control_step: f64,
    /// Collision and goal checks per control step.
    pub substeps: u32,
}

/// The reward of eq. 6 and eq. 8, and where the paper leaves "closer" open, how it is measured.
#[derive(Clone, Debug, PartialEq)]
pub struct RewardConfig {
    /// eq. 6: closer to the target (+0.3).
    pub target_closer: f64,
    /// eq. 6: farther from the target (−0.3).
    pub target_farther: f64,
    /// A change of the target distance within ± this (m) is "otherwise" (0).
    pub target_dead_band: f64,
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

/// One feature of the learner's input vector, each normalised to about [−1, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// Every sonar range divided by the sonar's maximum range: [0, 1] each.
    Sonar,
    /// θ_rt / π: (−1, 1].
    ThetaRt,
    /// d_rt divided by the arena's diagonal: [0, 1].
    DistanceRt,
}

/// Everything that defines one environment. Built by the experiment plan.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvConfig {
    pub world: World,
    pub start: Pose,
    pub target: V2,
    /// The target is reached when the robot's centre is within this distance (m).
    pub goal_radius: f64,
    pub robot: RobotConfig,
    pub sonar: Sonar,
    pub reward: RewardConfig,
    /// The turn (rad, positive = left) that each action makes over one control step.
    pub actions: Vec<f64>,
    /// Episodes are truncated after this many control steps.
    pub max_steps: u32,
    /// The learner's observation, in order.
    pub inputs: Vec<Input>,
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Outcome {
    Goal,
    Collision,
    Timeout,
}

impl Outcome {
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Goal => "goal",
            Outcome::Collision => "collision",
            Outcome::Timeout => "timeout",
        }
    }
}

/// The reward's parts; `total()` is what the learner receives.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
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
    pub fn total(&self) -> f64 {
        self.rt + self.rd + self.rs + self.goal
    }
}

/// The result of one step, Gymnasium-shaped: `terminated` (goal or collision, no bootstrap) and
/// `truncated` (step limit, bootstrap) are never both true.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    pub terms: RewardTerms,
    pub terminated: bool,
    pub truncated: bool,
    /// Set on the last step of an episode.
    pub outcome: Option<Outcome>,
}

/// eq. 6: +closer when the target distance fell by more than the dead band, farther when it rose
/// by more, 0 otherwise.
pub fn target_reward(prev: f64, now: f64, cfg: &RewardConfig) -> f64 {
    if now < prev - cfg.target_dead_band {
        cfg.target_closer
    } else if now > prev + cfg.target_dead_band {
        cfg.target_farther
    } else {
        0.0
    }
}

/// eq. 8 on the obstacle distances before and after a step (each already clamped to the sensing
/// range): collision overrides; then closer / farther beyond the dead band; 0 otherwise.
pub fn static_reward(prev: f64, now: f64, collided: bool, cfg: &RewardConfig) -> f64 {
    if collided {
        cfg.static_collision
    } else if now < prev - cfg.static_dead_band {
        cfg.static_closer
    } else if now > prev + cfg.static_dead_band {
        cfg.static_farther
    } else {
        0.0
    }
}

/// A running episode. Owns its configuration; allocates only in `new`.
#[derive(Clone, Debug)]
pub struct Env {
    cfg: EnvConfig,
    pose: Pose,
    steps: u32,
    sonar: Vec<f64>,
    path_length: f64,
    min_clearance: f64,
    done: bool,
}

impl Env {
    pub fn new(cfg: EnvConfig) -> Self {
        let n = cfg.sonar.headings.len();
        let mut env = Env {
            pose: cfg.start,
            cfg,
            steps: 0,
            sonar: vec![0.0; n],
            path_length: 0.0,
            min_clearance: f64::INFINITY,
            done: false,
        };
        env.reset();
        env
    }

    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// Starts a new episode from the initial point (the paper restarts there after a collision).
    pub fn reset(&mut self) {
        self.pose = self.cfg.start;
        self.steps = 0;
        self.path_length = 0.0;
        self.done = false;
        self.min_clearance = self.surface_clearance();
        self.cfg
            .sonar
            .read(&self.cfg.world, self.pose, &mut self.sonar);
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }
    pub fn steps(&self) -> u32 {
        self.steps
    }
    /// Current sonar ranges (m).
    pub fn sonar(&self) -> &[f64] {
        &self.sonar
    }
    /// Distance travelled by the robot's centre in this episode (m).
    pub fn path_length(&self) -> f64 {
        self.path_length
    }
    /// Smallest gap between the robot's disc and any wall or obstacle in this episode (m).
    pub fn min_clearance(&self) -> f64 {
        self.min_clearance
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
    /// Length of the observation vector.
    pub fn obs_dim(&self) -> usize {
        self.cfg
            .inputs
            .iter()
            .map(|i| match i {
                Input::Sonar => self.sonar.len(),
                _ => 1,
            })
            .sum()
    }

    /// Writes the normalised observation into `out` (length `obs_dim()`).
    pub fn observe(&self, out: &mut [f64]) {
        let mut k = 0;
        for input in &self.cfg.inputs {
            match input {
                Input::Sonar => {
                    for &r in &self.sonar {
                        out[k] = r / self.cfg.sonar.max_range;
                        k += 1;
                    }
                }
                Input::ThetaRt => {
                    out[k] = self.theta_rt() / std::f64::consts::PI;
                    k += 1;
                }
                Input::DistanceRt => {
                    let a = self.cfg.world.arena;
                    out[k] = self.d_rt() / a.width.hypot(a.height);
                    k += 1;
                }
            }
        }
        debug_assert_eq!(k, out.len());
    }

    /// The obstacle distance that eq. 8 compares: the minimum sonar range, clamped to the sensing
    /// range.
    fn static_distance(&self) -> f64 {
        self.sonar
            .iter()
            .copied()
            .fold(self.cfg.reward.static_sense_range, f64::min)
    }

    /// Executes action `action` for one control step. Panics if the episode has already ended
    /// (call `reset`), or if `action` is out of range.
    pub fn step(&mut self, action: usize) -> StepResult {
        assert!(!self.done, "step after the episode ended; call reset()");
        let robot = &self.cfg.robot;
        let (vl, vr) = wheel_speeds(
            robot.speed,
            self.cfg.actions[action],
            robot.control_step,
            robot.wheel_base,
        );
        let h = robot.control_step / f64::from(robot.substeps);
        let d_prev = self.d_rt();
        let s_prev = self.static_distance();

        let (mut collided, mut reached) = (false, false);
        for _ in 0..robot.substeps {
            let next = integrate(self.pose, vl, vr, robot.wheel_base, h);
            self.path_length += (next.pos - self.pose.pos).norm();
            self.pose = next;
            let gap = self.surface_clearance();
            self.min_clearance = self.min_clearance.min(gap.max(0.0));
            if gap <= 0.0 {
                collided = true;
                break;
            }
            if self.d_rt() <= self.cfg.goal_radius {
                reached = true;
                break;
            }
        }
        self.steps += 1;
        self.cfg
            .sonar
            .read(&self.cfg.world, self.pose, &mut self.sonar);

        let rcfg = &self.cfg.reward;
        let terms = RewardTerms {
            rt: target_reward(d_prev, self.d_rt(), rcfg),
            rd: 0.0,
            rs: static_reward(s_prev, self.static_distance(), collided, rcfg),
            goal: if reached { rcfg.goal } else { 0.0 },
        };
        let terminated = collided || reached;
        let truncated = !terminated && self.steps >= self.cfg.max_steps;
        let outcome = if collided {
            Some(Outcome::Collision)
        } else if reached {
            Some(Outcome::Goal)
        } else if truncated {
            Some(Outcome::Timeout)
        } else {
            None
        };
        self.done = outcome.is_some();
        StepResult {
            reward: terms.total(),
            terms,
            terminated,
            truncated,
            outcome,
        }
    }
}
