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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::{Arena, Shape};

    fn reward() -> RewardConfig {
        RewardConfig {
            target_closer: 0.3,
            target_farther: -0.3,
            target_dead_band: 0.01,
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
            world: World {
                arena: Arena {
                    width: 10.0,
                    height: 10.0,
                },
                obstacles,
            },
            start,
            target,
            goal_radius: 0.3,
            robot: RobotConfig {
                radius: 0.15,
                wheel_base: 0.2,
                speed: 0.3,
                control_step: 0.5,
                substeps: 5,
            },
            sonar: Sonar {
                headings: [50.0f64, 30.0, 10.0, -10.0, -30.0, -50.0]
                    .iter()
                    .map(|d| d.to_radians())
                    .collect(),
                half_width: 15f64.to_radians(),
                min_range: 0.1,
                max_range: 5.0,
                mount_radius: 0.15,
            },
            reward: reward(),
            actions: [0.0f64, 10.0, 30.0, 50.0, -10.0, -30.0, -50.0]
                .iter()
                .map(|d| d.to_radians())
                .collect(),
            max_steps,
            inputs: vec![Input::Sonar, Input::ThetaRt],
        }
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
        let start = Pose {
            pos: V2::new(2.0, 5.0),
            heading: 0.0,
        };
        let mut env = Env::new(config(vec![], start, V2::new(8.0, 5.0), 100));
        assert!((env.theta_rt()).abs() < 1e-12);
        let r = env.step(0);
        assert_eq!(
            r.terms,
            RewardTerms {
                rt: 0.3,
                rd: 0.0,
                rs: 0.0,
                goal: 0.0
            }
        );
        assert!(!r.terminated && !r.truncated && r.outcome.is_none());
        assert!((env.pose().pos.x - 2.15).abs() < 1e-12);
        assert!((env.path_length() - 0.15).abs() < 1e-12);
        // A 50° left arc: R = 0.3 / 1.74533 = 0.171887 m, so the centre moves to
        // (2.15 + R sin 50°, 5 + R (1 − cos 50°)) = (2.281673, 5.061400); the target then lies at
        // atan2(−0.061400, 5.718327) = −0.6152° and θ_rt = −50.6152°. The arc still closes the
        // distance (5.85 → 5.718657), so eq. 6 pays +0.3.
        let r = env.step(3);
        assert!(
            (env.pose().pos.x - 2.281673).abs() < 1e-6
                && (env.pose().pos.y - 5.061400).abs() < 1e-6
        );
        assert!(
            (env.theta_rt().to_degrees() + 50.6152).abs() < 1e-3,
            "{}",
            env.theta_rt().to_degrees()
        );
        assert_eq!(r.terms.rt, 0.3);
    }

    #[test]
    fn driving_into_an_obstacle_terminates_with_eq8_collision() {
        // Circle r = 0.5 at (3, 5); the robot's disc (0.15) touches it when its centre is at 2.35.
        let start = Pose {
            pos: V2::new(2.0, 5.0),
            heading: 0.0,
        };
        let obstacle = Shape::Circle {
            center: V2::new(3.0, 5.0),
            radius: 0.5,
        };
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
        assert!(
            (env.pose().pos.x - 2.36).abs() < 1e-9,
            "{}",
            env.pose().pos.x
        );
        assert_eq!(env.min_clearance(), 0.0);
    }

    #[test]
    fn step_limit_truncates_without_terminating() {
        let start = Pose {
            pos: V2::new(5.0, 5.0),
            heading: 0.0,
        };
        let mut env = Env::new(config(vec![], start, V2::new(5.0, 8.0), 2));
        assert!(env.step(3).outcome.is_none());
        let r = env.step(3);
        assert!(r.truncated && !r.terminated);
        assert_eq!(r.outcome, Some(Outcome::Timeout));
    }

    #[test]
    fn reaching_the_goal_terminates() {
        let start = Pose {
            pos: V2::new(5.0, 5.0),
            heading: 0.0,
        };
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
        let start = Pose {
            pos: V2::new(5.0, 3.0),
            heading: std::f64::consts::FRAC_PI_2,
        };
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
