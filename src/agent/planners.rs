//! Classic local planners, the baselines a learned avoidance is measured against: an artificial
//! potential field (Khatib 1986), the Vector Field Histogram (Borenstein & Koren 1991) and the
//! Dynamic Window Approach (Fox, Burgard & Thrun 1997). Each decides on the same percepts as the
//! learner (sonar and camera, in the robot's frame: the robot's centre at the origin, its heading
//! along +x, angles positive to the left) and asks for one turn per control step at the robot's
//! constant forward speed; the robot can neither stop nor slow down. Deterministic, and nothing
//! is allocated per decision.
//!
//! All three are memoryless: an obstacle that leaves the sonar's field (±65° with the shipped
//! ring) counts as gone. Turning past a wall's corner, the robot's flank can clip it; in
//! closed-loop runs past short walls across the path this happened to VFH and to the continuous
//! DWA once each (of five wall widths), never past a round pillar.

use crate::agent::behaviour::nearest_turn;
use crate::sim::env::Percepts;
use crate::sim::geometry::{wrap_angle, V2};
use std::f64::consts::PI;

/// What a planner asks the robot to do for one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Take basic action `i` (an index into the basic actions' turns).
    Action(usize),
    /// Turn by this many radians (positive = left) over the control step, within the largest
    /// basic turn.
    Turn(f64),
}

/// A classic planner and its parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Planner {
    /// Artificial potential field (Khatib 1986).
    PotentialField(PotentialField),
    /// Vector Field Histogram (Borenstein & Koren 1991).
    Vfh(Vfh),
    /// Dynamic Window Approach (Fox, Burgard & Thrun 1997).
    Dwa(Dwa),
}

impl Planner {
    /// The command for one control step: `turns` are the basic actions' turns (rad; the largest
    /// |turn| is the kinematic limit per step) and `control_step` the step's duration (s).
    pub fn command(&self, p: &Percepts, turns: &[f64], control_step: f64) -> Command {
        match self {
            Planner::PotentialField(apf) => apf.command(p, turns),
            Planner::Vfh(vfh) => vfh.command(p, turns),
            Planner::Dwa(dwa) => dwa.command(p, turns, control_step),
        }
    }

    /// The name used in experiment files and outputs.
    pub fn name(&self) -> &'static str {
        match self {
            Planner::PotentialField(_) => "potential_field",
            Planner::Vfh(_) => "vfh",
            Planner::Dwa(_) => "dwa",
        }
    }
}

/// The largest |turn| among the basic actions (rad per control step).
fn max_turn(turns: &[f64]) -> f64 {
    turns.iter().fold(0.0, |m: f64, t| m.max(t.abs()))
}

/// A desired turn as a command: the nearest basic action, or the turn itself clamped to the
/// kinematic limit.
fn command_for(desired: f64, turns: &[f64], continuous: bool) -> Command {
    if continuous {
        let limit = max_turn(turns);
        Command::Turn(desired.clamp(-limit, limit))
    } else {
        Command::Action(nearest_turn(turns, desired))
    }
}

/// The target point t in the robot's frame, from the camera's d_rt and θ_rt.
fn target_point(p: &Percepts) -> V2 {
    V2::from_angle(p.theta_rt) * p.d_rt
}

/// The surface point a reading `r` on beam `heading` stands for if it lay at angle `delta` off
/// the beam's axis: the beam's apex on the rim plus `r` along `heading + delta`.
fn echo_point(p: &Percepts, heading: f64, r: f64, delta: f64) -> V2 {
    V2::from_angle(heading) * p.sonar_mount + V2::from_angle(heading + delta) * r
}

/// Whether a reading reports an echo (a reading equal to the maximum range means nothing seen).
fn is_echo(p: &Percepts, r: f64) -> bool {
    r < p.sonar_max
}

// ------------------------------------------------------------------------------------------------
// Artificial potential field
// ------------------------------------------------------------------------------------------------

/// Artificial potential field (Khatib 1986, "Real-time obstacle avoidance for manipulators and
/// mobile robots"), in the robot's frame with the robot at the origin:
///
/// - attraction, a conic well at the target t: `U_att(x) = k_att·|x − t|`, whose force has the
///   constant magnitude k_att;
/// - repulsion, Khatib's FIRAS potential `U_rep(x) = ½·k_rep·Σ_i (1/ρ_i(x) − 1/ρ0)²` over the
///   obstacles with ρ_i < ρ0 (0 beyond ρ0). Each beam with an echo (r < sonar_max) contributes a
///   point o_i on its axis at `sonar_mount + r` from the centre, with ρ_i(x) = |x − o_i|; the
///   seen mover contributes its centre c with ρ measured to its surface, |x − c| − radius.
///
/// The robot turns toward the force F = −∇U at its centre (the origin).
///
/// Defaults ([`PotentialField::DEFAULT`]): k_att = 1, k_rep = 0.25 m, ρ0 = 1 m. With these, an
/// echo at 0.4 m (its point 0.55 m from the centre) repels with 0.25·(1/0.55 − 1)/0.55² = 0.68,
/// two thirds of the attraction: the robot veers away from obstacles it approaches without the
/// force turning backwards until an obstacle is within about 0.5 m of the centre.
///
/// Known failure (the local minimum, Koren & Borenstein 1991): with the target straight behind an
/// obstacle that the sonar reads symmetrically, attraction and repulsion lie on one axis and the
/// force has no sideways component: nothing prefers going around. While attraction wins the robot
/// drives straight at the obstacle; when repulsion wins the force points straight back and the
/// turn saturates to one side, after which the attraction turns it back. Since the robot cannot
/// stop, it oscillates in front of the obstacle or runs into it. Exact symmetry is rare with real
/// readings: in a closed-loop run with a pillar centred on the straight path, the sonar's small
/// asymmetry was enough for the robot to get round it.
#[derive(Clone, Debug, PartialEq)]
pub struct PotentialField {
    /// k_att: the attractive force's magnitude (the conic potential's slope).
    pub attract: f64,
    /// k_rep: the repulsive gain (m).
    pub repulse: f64,
    /// ρ0: the distance of influence (m); obstacles farther than this do not repel.
    pub influence: f64,
    /// Command the force's direction clamped to the largest turn, instead of the nearest basic
    /// action.
    pub continuous: bool,
}

/// Distances to an obstacle below this (m) are taken as this, so that U and F stay finite.
const RHO_MIN: f64 = 1e-6;

impl PotentialField {
    /// attract 1, repulse 0.25 m, influence 1 m, discrete (see the type's documentation).
    pub const DEFAULT: Self =
        PotentialField { attract: 1.0, repulse: 0.25, influence: 1.0, continuous: false };

    /// Calls `f(o, r)` for each obstacle the percepts report: a centre o and the radius r that
    /// ρ is measured beyond (0 for a sonar point, the disc's radius for the mover).
    fn for_each_obstacle(p: &Percepts, mut f: impl FnMut(V2, f64)) {
        for (&r, &h) in p.sonar.iter().zip(p.sonar_headings) {
            if is_echo(p, r) {
                f(echo_point(p, h, r, 0.0), 0.0);
            }
        }
        if let Some(m) = &p.mover {
            f(V2::from_angle(m.bearing) * m.distance, m.radius);
        }
    }

    /// U(x) = U_att(x) + U_rep(x) at point `x` of the robot's frame.
    pub fn potential(&self, p: &Percepts, x: V2) -> f64 {
        let mut u = self.attract * (x - target_point(p)).norm(); // U_att = k_att·|x − t|
        Self::for_each_obstacle(p, |o, radius| {
            let rho = ((x - o).norm() - radius).max(RHO_MIN);
            if rho < self.influence {
                u += 0.5 * self.repulse * (1.0 / rho - 1.0 / self.influence).powi(2);
                // FIRAS
            }
        });
        u
    }

    /// F(x) = −∇U(x), analytically: k_att·(t − x)/|t − x| plus, per obstacle within ρ0,
    /// k_rep·(1/ρ − 1/ρ0)/ρ² · ∇ρ with ∇ρ = (x − o)/|x − o|. Zero attraction at the target itself.
    pub fn force(&self, p: &Percepts, x: V2) -> V2 {
        let to_target = target_point(p) - x;
        let d = to_target.norm();
        let mut f = if d > 0.0 { to_target * (self.attract / d) } else { V2::default() };
        Self::for_each_obstacle(p, |o, radius| {
            let away = x - o;
            let dist = away.norm();
            let rho = (dist - radius).max(RHO_MIN);
            if rho < self.influence && dist > 0.0 {
                let magnitude = self.repulse * (1.0 / rho - 1.0 / self.influence) / (rho * rho);
                f = f + away * (magnitude / dist);
            }
        });
        f
    }

    /// The turn the field asks for: the angle of F at the robot's centre.
    pub fn desired_turn(&self, p: &Percepts) -> f64 {
        self.force(p, V2::default()).angle()
    }

    /// The nearest basic action to [`Self::desired_turn`], or the turn itself clamped to the largest
    /// basic turn when `continuous`.
    pub fn command(&self, p: &Percepts, turns: &[f64]) -> Command {
        command_for(self.desired_turn(p), turns, self.continuous)
    }
}

impl Default for PotentialField {
    fn default() -> Self {
        Self::DEFAULT
    }
}

// ------------------------------------------------------------------------------------------------
// Vector Field Histogram
// ------------------------------------------------------------------------------------------------

/// The most sonar beams [`Vfh`] handles (its sectors sit in a fixed array, so nothing is allocated).
pub const MAX_BEAMS: usize = 32;

/// Vector Field Histogram (Borenstein & Koren 1991, "The vector field histogram — fast obstacle
/// avoidance for mobile robots") on the sonar ring, one polar sector per beam, ordered by heading.
///
/// 1. Sector obstacle density (the polar histogram): `h_k = max(0, (window − r_k)/window)`: a
///    reading has certainty 1 and VFH's magnitude `a − b·d` falls linearly to 0 at `window`.
/// 2. Threshold: sector k is free when `h_k < threshold`; a valley is a run of adjacent free
///    sectors, wide when it spans at least `wide_valley` sectors (VFH's s_max).
/// 3. Steering: the target direction θ_rt is clamped into the covered field ±(largest heading +
///    half width). The target's sectors are those whose cone contains it (the nearest sector if
///    none does). If they are all free and lie in a wide valley, steer straight at the target.
///    Otherwise take the valley whose border sector nearest the target is closest to it in angle
///    (ties: the smaller resulting turn, then the rightmost valley): for a wide valley steer to
///    the sector `wide_valley/2` sectors in from that border (the centre of the s_max sectors
///    next to the border, VFH's (k_n + k_f)/2); for a narrow one to its centre.
/// 4. No free sector: the largest turn toward the side (left: headings > 0) whose readings sum
///    higher; on a tie toward the target's side (left when straight ahead).
///
/// Defaults ([`Vfh::DEFAULT`]): window 1.5 m, threshold 0.5 (so a sector is free when its reading
/// exceeds 0.75 m, five robot radii), wide_valley 3 sectors (so the sector steered to in a wide
/// valley has a free neighbour on either side).
///
/// VFH steers to a direction, not a continuous rate, so it always commands the nearest basic
/// action.
#[derive(Clone, Debug, PartialEq)]
pub struct Vfh {
    /// The distance (m) at which a reading stops counting as an obstacle (density 0).
    pub window: f64,
    /// τ: sectors whose density is below this are free.
    pub threshold: f64,
    /// s_max: valleys of at least this many sectors are wide.
    pub wide_valley: usize,
}

impl Vfh {
    /// window 1.5 m, threshold 0.5, wide_valley 3 (see the type's documentation).
    pub const DEFAULT: Self = Vfh { window: 1.5, threshold: 0.5, wide_valley: 3 };

    /// h_k for a reading `r` (m).
    pub fn density(&self, r: f64) -> f64 {
        ((self.window - r) / self.window).max(0.0)
    }

    /// The direction (rad, robot frame) VFH steers to; with no free sector, the largest basic
    /// turn toward the more open side. Panics with more than [`MAX_BEAMS`] beams.
    pub fn desired_turn(&self, p: &Percepts, turns: &[f64]) -> f64 {
        let n = p.sonar.len();
        assert!(n > 0 && n <= MAX_BEAMS, "VFH handles 1..={MAX_BEAMS} beams, got {n}");
        // Sectors ordered by heading, right (negative) to left.
        let mut order = [0usize; MAX_BEAMS];
        for (i, o) in order[..n].iter_mut().enumerate() {
            *o = i;
        }
        let order = &mut order[..n];
        order.sort_by(|&a, &b| p.sonar_headings[a].total_cmp(&p.sonar_headings[b]));
        let heading = |k: usize| p.sonar_headings[order[k]];
        // Steps 1–2: densities against the threshold.
        let free = |k: usize| self.density(p.sonar[order[k]]) < self.threshold;

        // Step 3: the target direction within the covered field, and the sectors that hold it.
        let edge = p.sonar_half_width;
        let theta = p.theta_rt.clamp(heading(0) - edge, heading(n - 1) + edge);
        let covers = |k: usize| (theta - heading(k)).abs() <= edge;
        let nearest =
            (1..n)
                .fold(0, |b, k| if (theta - heading(k)).abs() < (theta - heading(b)).abs() { k } else { b });
        let in_target = |k: usize| covers(k) || (k == nearest && !(0..n).any(covers));

        // Walk the valleys (runs of free sectors [a, b]) and keep the best steering direction.
        let mut best: Option<(f64, f64)> = None; // (border distance, direction)
        let mut k = 0;
        while k < n {
            if !free(k) {
                k += 1;
                continue;
            }
            let a = k;
            while k + 1 < n && free(k + 1) {
                k += 1;
            }
            let b = k;
            k += 1;
            let width = b - a + 1;
            let wide = width >= self.wide_valley;
            let holds_target = (0..n).filter(|&s| in_target(s)).all(|s| (a..=b).contains(&s));
            if wide && holds_target {
                return theta;
            }
            let (da, db) = ((heading(a) - theta).abs(), (heading(b) - theta).abs());
            let direction = if !wide {
                0.5 * (heading(a) + heading(b))
            } else if da <= db {
                heading(a + self.wide_valley / 2)
            } else {
                heading(b - self.wide_valley / 2)
            };
            let candidate = (da.min(db), direction);
            let better = match best {
                None => true,
                Some((d, dir)) => candidate.0 < d || (candidate.0 == d && direction.abs() < dir.abs()),
            };
            if better {
                best = Some(candidate);
            }
        }
        if let Some((_, direction)) = best {
            return direction;
        }

        // Step 4: everything blocked: the largest turn toward the more open side.
        let side = |left: bool| {
            p.sonar
                .iter()
                .zip(p.sonar_headings)
                .filter(|(_, &h)| (h > 0.0) == left && h != 0.0)
                .map(|(r, _)| r)
                .sum::<f64>()
        };
        let (left, right) = (side(true), side(false));
        let go_left = left > right || (left == right && p.theta_rt >= 0.0);
        let extreme = |pick: fn(f64, f64) -> f64| turns.iter().copied().fold(turns[0], pick);
        if go_left {
            extreme(f64::max)
        } else {
            extreme(f64::min)
        }
    }

    /// The nearest basic action to [`Self::desired_turn`].
    pub fn command(&self, p: &Percepts, turns: &[f64]) -> Command {
        Command::Action(nearest_turn(turns, self.desired_turn(p, turns)))
    }
}

impl Default for Vfh {
    fn default() -> Self {
        Self::DEFAULT
    }
}

// ------------------------------------------------------------------------------------------------
// Dynamic Window Approach
// ------------------------------------------------------------------------------------------------

/// Dynamic Window Approach (Fox, Burgard & Thrun 1997, "The dynamic window approach to collision
/// avoidance") within the robot's kinematic limits. The forward speed v is fixed (the robot cannot
/// brake), so the dynamic window is over the turn rate alone: ω ∈ [−ω_max, ω_max] with
/// ω_max = largest basic turn / control step.
///
/// 1. Candidates: each basic action's ω = turn / control step, or with `continuous` `samples`
///    evenly spaced ω over the window (0 among them when `samples` is odd).
/// 2. Each candidate's circular arc (constant v, ω) is rolled forward over `horizon` seconds in
///    steps of `rollout_step` with the exact arc formula.
/// 3. Obstacles: each echo (r < sonar_max) as 5 points spread across its cone at r from the
///    beam's apex (the reading says some surface point lies in the cone at that range; spreading
///    it is conservative), fixed in the current frame; the seen mover as its disc, predicted at
///    constant velocity.
/// 4. Clearance = the smallest gap over the rollout between the robot's disc and any obstacle
///    (point: distance − robot radius; mover: distance − both radii). Admissible (the paper's
///    V_a) when clearance > `safety`.
/// 5. Objective (the paper's G(v, ω), without the velocity term since v is fixed):
///    `heading_weight·heading + clearance_weight·min(clearance, cap)/cap`, with heading =
///    1 − |angle from the robot's heading to the target|/π, both taken at the pose after one
///    control step. The best admissible candidate wins (ties: the smaller |ω|, then the first);
///    with none admissible, the one with the largest clearance.
///
/// Where the heading is measured: Fox et al. take it at the pose the robot reaches after the
/// next interval (and then braking, which this robot cannot do), so here after one control step.
/// Measured at the end of the `horizon` arc instead, it misleads near the target: once the target
/// is nearer than the arc is long (0.6 m), every arc ends past it, and in a closed-loop run the
/// robot circled the target at about 0.5 m for the rest of the episode instead of reaching it.
///
/// Defaults ([`Dwa::DEFAULT`]): horizon 2 s (0.6 m of travel at 0.3 m/s: twice the robot's
/// diameter, and at ω_max ≈ 100°/s a full tight circle of radius 0.17 m, the escape manoeuvre of a
/// robot that cannot stop), rollout step 0.05 s (1.5 cm of travel), 21 samples (10°/s apart: 5°
/// of turn per 0.5 s step), heading weight 1.0 and clearance weight 0.6 (the target dominates
/// once the clearance exceeds the cap), clearance cap 1.0 m, safety 0.05 m.
#[derive(Clone, Debug, PartialEq)]
pub struct Dwa {
    /// How far ahead each arc is rolled (s).
    pub horizon: f64,
    /// The rollout's time step (s).
    pub rollout_step: f64,
    /// Candidates over the window in continuous mode.
    pub samples: usize,
    /// Weight of the target-heading term.
    pub heading_weight: f64,
    /// Weight of the clearance term.
    pub clearance_weight: f64,
    /// Clearances beyond this (m) score as this.
    pub clearance_cap: f64,
    /// Candidates whose clearance is not above this (m) are inadmissible.
    pub safety: f64,
    /// Sample the window evenly and command the chosen turn itself, instead of choosing among
    /// the basic actions.
    pub continuous: bool,
}

/// How one candidate turn rate fares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rating {
    /// The smallest gap (m) to any obstacle over the rollout; infinite with none seen.
    pub clearance: f64,
    /// 1 − |angle to the target after one control step|/π, in [0, 1].
    pub heading: f64,
    /// The objective G (computed whether or not the candidate is admissible).
    pub score: f64,
    /// clearance > safety.
    pub admissible: bool,
}

/// The 5 points per echo, as fractions of the half width off the beam's axis.
const SPREAD: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];

/// Steps 3–4's obstacle points (robot frame): the [`SPREAD`] points of every echo, beam by beam.
fn echo_spread(p: &Percepts) -> Vec<V2> {
    let mut points = Vec::new();
    for (&r, &h) in p.sonar.iter().zip(p.sonar_headings) {
        if is_echo(p, r) {
            points.extend(SPREAD.map(|s| echo_point(p, h, r, s * p.sonar_half_width)));
        }
    }
    points
}

impl Dwa {
    /// horizon 2 s, rollout step 0.05 s, 21 samples, weights 1.0 / 0.6, cap 1 m, safety 0.05 m,
    /// discrete (see the type's documentation).
    pub const DEFAULT: Self = Dwa {
        horizon: 2.0,
        rollout_step: 0.05,
        samples: 21,
        heading_weight: 1.0,
        clearance_weight: 0.6,
        clearance_cap: 1.0,
        safety: 0.05,
        continuous: false,
    };

    /// The robot's pose (position, heading) after `t` seconds on the arc (v, ω) from the origin.
    fn arc(v: f64, omega: f64, t: f64) -> (V2, f64) {
        let th = omega * t;
        let pos = if th.abs() < 1e-9 {
            let (s, c) = crate::num::sin_cos(0.5 * th);
            V2::new(v * t * c, v * t * s)
        } else {
            let r = v / omega;
            let (s, c) = crate::num::sin_cos(th);
            V2::new(r * s, r * (1.0 - c))
        };
        (pos, th)
    }

    /// Steps 2–5 for turn rate `omega` (rad/s); the heading term is taken after `control_step` (s).
    pub fn evaluate(&self, p: &Percepts, omega: f64, control_step: f64) -> Rating {
        self.rate(p, &echo_spread(p), omega, control_step)
    }

    /// [`Self::evaluate`] with the echoes' spread points computed (they depend on neither the
    /// candidate nor the rollout time).
    fn rate(&self, p: &Percepts, echoes: &[V2], omega: f64, control_step: f64) -> Rating {
        // Step 2: the rollout's sample times t_j = j·Δt, the last one exactly at the horizon.
        let steps = (self.horizon / self.rollout_step).ceil().max(1.0) as usize;
        let mover = p
            .mover
            .map(|m| (V2::from_angle(m.bearing) * m.distance, V2::from_angle(m.heading) * m.speed, m.radius));
        let mut clearance = f64::INFINITY;
        for j in 1..=steps {
            let t = (j as f64 * self.rollout_step).min(self.horizon);
            let (q, _) = Self::arc(p.speed, omega, t);
            // Steps 3–4: gaps to the echoes' spread points and to the predicted mover.
            for &o in echoes {
                clearance = clearance.min((q - o).norm() - p.radius);
            }
            if let Some((c0, vel, radius)) = mover {
                clearance = clearance.min((q - (c0 + vel * t)).norm() - radius - p.radius);
            }
        }
        // Step 5: the heading after one control step, and the objective G.
        let (end, end_heading) = Self::arc(p.speed, omega, control_step.min(self.horizon));
        let off = wrap_angle((target_point(p) - end).angle() - end_heading);
        let heading = 1.0 - off.abs() / PI;
        let capped = clearance.min(self.clearance_cap) / self.clearance_cap;
        let score = self.heading_weight * heading + self.clearance_weight * capped;
        Rating { clearance, heading, score, admissible: clearance > self.safety }
    }

    /// Step 1: the candidate turn rates (rad/s): each basic action's, or `samples` evenly spaced
    /// over [−ω_max, ω_max] in continuous mode.
    pub fn candidates<'t>(&self, turns: &'t [f64], control_step: f64) -> impl Iterator<Item = f64> + 't {
        let omega_max = max_turn(turns) / control_step;
        let (n, continuous) =
            (if self.continuous { self.samples.max(1) } else { turns.len() }, self.continuous);
        (0..n).map(move |k| {
            if !continuous {
                turns[k] / control_step
            } else if n == 1 {
                0.0
            } else {
                // An integer numerator: the middle of an odd count is exactly 0, the ends ±ω_max.
                let steps_from_middle = 2 * k as i64 - (n - 1) as i64;
                omega_max * (steps_from_middle as f64 / (n - 1) as f64)
            }
        })
    }

    /// The chosen candidate: its index among [`Self::candidates`], its ω (rad/s) and rating.
    pub fn choose(&self, p: &Percepts, turns: &[f64], control_step: f64) -> (usize, f64, Rating) {
        let mut best: Option<(usize, f64, Rating)> = None;
        let echoes = echo_spread(p);
        for (k, omega) in self.candidates(turns, control_step).enumerate() {
            let rating = self.rate(p, &echoes, omega, control_step);
            let better = match &best {
                None => true,
                Some((_, w, b)) => {
                    // Admissible beats inadmissible; among admissible the score decides, among
                    // inadmissible the clearance; ties go to the smaller |ω|, then the first.
                    let key = |r: &Rating| if r.admissible { r.score } else { r.clearance };
                    (rating.admissible && !b.admissible)
                        || (rating.admissible == b.admissible
                            && (key(&rating) > key(b) || (key(&rating) == key(b) && omega.abs() < w.abs())))
                }
            };
            if better {
                best = Some((k, omega, rating));
            }
        }
        best.expect("DWA needs at least one candidate")
    }

    /// The chosen basic action, or in continuous mode the chosen turn (ω·control step, within the
    /// largest basic turn).
    pub fn command(&self, p: &Percepts, turns: &[f64], control_step: f64) -> Command {
        let (k, omega, _) = self.choose(p, turns, control_step);
        if self.continuous {
            command_for(omega * control_step, turns, true)
        } else {
            Command::Action(k)
        }
    }
}

impl Default for Dwa {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::env::SeenMover;
    use crate::sim::geometry::{Arena, Shape};
    use crate::sim::robot::{integrate, wheel_speeds, Pose};
    use crate::sim::sonar::Sonar;
    use crate::sim::world::World;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const STEP: f64 = 0.5;

    fn deg(d: f64) -> f64 {
        d.to_radians()
    }

    fn headings() -> Vec<f64> {
        [50.0, 30.0, 10.0, -10.0, -30.0, -50.0].map(deg).to_vec()
    }

    /// Forward, left 10/30/50, right 10/30/50.
    fn turns() -> Vec<f64> {
        [0.0, 10.0, 30.0, 50.0, -10.0, -30.0, -50.0].map(deg).to_vec()
    }

    fn percepts<'a>(sonar: &'a [f64], headings: &'a [f64], theta_rt: f64, d_rt: f64) -> Percepts<'a> {
        Percepts {
            sonar,
            sonar_headings: headings,
            sonar_half_width: deg(15.0),
            sonar_max: 5.0,
            sonar_mount: 0.15,
            d_rt,
            theta_rt,
            mover: None,
            speed: 0.3,
            radius: 0.15,
        }
    }

    // --- potential field ---------------------------------------------------------------------

    #[test]
    fn potential_field_pushes_away_from_an_echo_on_the_left() {
        let h = headings();
        // Target 3 m ahead; the +10° beam reads 0.4 m: an obstacle point 0.55 m out at 10°.
        let sonar = [5.0, 5.0, 0.4, 5.0, 5.0, 5.0];
        let p = percepts(&sonar, &h, 0.0, 3.0);
        let apf = PotentialField::DEFAULT;
        let f = apf.force(&p, V2::default());
        // Repulsion 0.25·(1/0.55 − 1)/0.55² = 0.676183 along −(cos 10°, sin 10°); attraction (1, 0).
        let rep: f64 = 0.25 * (1.0 / 0.55 - 1.0) / (0.55 * 0.55);
        assert!((rep - 0.676183).abs() < 1e-6);
        assert!((f.x - (1.0 - rep * deg(10.0).cos())).abs() < 1e-12, "{f:?}");
        assert!((f.y + rep * deg(10.0).sin()).abs() < 1e-12, "{f:?}");
        assert!(f.x > 0.3 && f.y < -0.1, "toward the target, pushed right: {f:?}");
        // F = (0.334089, −0.117418): −19.36°, nearest basic action right 10° (index 4).
        assert!((apf.desired_turn(&p).to_degrees() + 19.364).abs() < 1e-3, "{}", apf.desired_turn(&p));
        assert_eq!(apf.command(&p, &turns()), Command::Action(4));
        let continuous = PotentialField { continuous: true, ..PotentialField::DEFAULT };
        assert_eq!(continuous.command(&p, &turns()), Command::Turn(apf.desired_turn(&p)));
    }

    #[test]
    fn potential_field_force_is_minus_the_gradient_of_the_potential() {
        let h = headings();
        let sonar = [0.7, 5.0, 0.4, 0.9, 5.0, 0.3];
        let mut p = percepts(&sonar, &h, deg(20.0), 3.0);
        p.mover =
            Some(SeenMover { distance: 0.9, bearing: deg(-35.0), heading: PI, speed: 0.15, radius: 0.15 });
        let apf = PotentialField::DEFAULT;
        let e = 1e-6;
        let points = [V2::default(), V2::new(0.1, 0.05), V2::new(-0.2, 0.1), V2::new(0.15, -0.12)];
        for x in points {
            let f = apf.force(&p, x);
            let dx =
                (apf.potential(&p, x + V2::new(e, 0.0)) - apf.potential(&p, x - V2::new(e, 0.0))) / (2.0 * e);
            let dy =
                (apf.potential(&p, x + V2::new(0.0, e)) - apf.potential(&p, x - V2::new(0.0, e))) / (2.0 * e);
            let numeric = V2::new(-dx, -dy);
            let rel = (f - numeric).norm() / f.norm();
            assert!(rel < 1e-5, "at {x:?}: analytic {f:?}, numeric {numeric:?}, relative {rel:e}");
        }
        // Some point feels repulsion from every obstacle: the check covered the FIRAS terms.
        assert!(apf.force(&p, V2::default()).norm() > 1.5);
    }

    #[test]
    fn potential_field_without_obstacles_points_at_the_target() {
        let h = headings();
        let sonar = [5.0; 6];
        let p = percepts(&sonar, &h, 0.7, 2.5);
        let apf = PotentialField { attract: 1.7, ..PotentialField::DEFAULT };
        let f = apf.force(&p, V2::default());
        assert!((f.angle() - 0.7).abs() < 1e-12 && (f.norm() - 1.7).abs() < 1e-12, "{f:?}");
        // U_att at the origin is k_att·d_rt; at the target 0.
        assert!((apf.potential(&p, V2::default()) - 1.7 * 2.5).abs() < 1e-12);
        assert!(apf.potential(&p, V2::from_angle(0.7) * 2.5).abs() < 1e-12);
    }

    /// The documented failure: no sideways force in front of a symmetric obstacle.
    #[test]
    fn potential_field_local_minimum_has_no_sideways_force() {
        let h = headings();
        let apf = PotentialField::DEFAULT;
        // Target 3 m straight ahead behind an obstacle that the ±10° beams read at 0.6 m.
        let far = [5.0, 5.0, 0.6, 0.6, 5.0, 5.0];
        let p = percepts(&far, &h, 0.0, 3.0);
        let f = apf.force(&p, V2::default());
        assert_eq!(f.y, 0.0, "{f:?}");
        // Each point (0.75 m) repels with 0.25·(1/0.75 − 1)/0.75² = 0.148148; the attraction wins
        // and the robot drives straight at the obstacle: F.x = 1 − 2·0.148148·cos 10° = 0.708.
        assert!((f.x - (1.0 - 2.0 * 0.25 * (1.0 / 0.75 - 1.0) / 0.5625 * deg(10.0).cos())).abs() < 1e-12);
        assert_eq!(apf.command(&p, &turns()), Command::Action(0));
        // At 0.2 m the repulsion wins: the force points straight back, still with no side chosen.
        let near = [5.0, 5.0, 0.2, 0.2, 5.0, 5.0];
        let p = percepts(&near, &h, 0.0, 3.0);
        let f = apf.force(&p, V2::default());
        assert!(f.x < -6.0 && f.y == 0.0, "{f:?}");
        assert_eq!(apf.desired_turn(&p).abs(), PI);
    }

    // --- VFH ---------------------------------------------------------------------------------

    #[test]
    fn vfh_densities_and_threshold() {
        let vfh = Vfh::DEFAULT;
        assert_eq!(vfh.density(0.0), 1.0);
        assert!((vfh.density(0.75) - 0.5).abs() < 1e-15);
        assert_eq!(vfh.density(1.5), 0.0);
        assert_eq!(vfh.density(4.0), 0.0);
    }

    #[test]
    fn vfh_steers_into_the_open_valley() {
        let h = headings();
        let vfh = Vfh::DEFAULT;
        // Left beams (50, 30, 10°) at 0.4 m (density 0.73, blocked); right ones clear; target
        // ahead. 0° lies in the 10° cone (blocked), so the target is not free; the only valley is
        // {−50, −30, −10°}, wide (3 sectors); its border nearest the target is −10°, and one
        // sector (3/2) in from it is −30°.
        let sonar = [0.4, 0.4, 0.4, 5.0, 5.0, 5.0];
        let p = percepts(&sonar, &h, 0.0, 3.0);
        assert_eq!(vfh.desired_turn(&p, &turns()), deg(-30.0));
        assert_eq!(vfh.command(&p, &turns()), Command::Action(5));
    }

    #[test]
    fn vfh_steers_at_the_target_through_a_wide_valley() {
        let h = headings();
        let vfh = Vfh::DEFAULT;
        let sonar = [5.0; 6];
        let p = percepts(&sonar, &h, deg(-20.0), 3.0);
        assert_eq!(vfh.desired_turn(&p, &turns()), deg(-20.0));
        // −20° is halfway between −10° and −30° up to rounding: |−20° + 30°| is one ulp smaller
        // in radians, so the nearest action is right 30° (index 5), not the tie rule's right 10°.
        assert!(deg(-20.0) - deg(-30.0) < deg(-10.0) - deg(-20.0));
        assert_eq!(vfh.command(&p, &turns()), Command::Action(5));
        // A target far to the right is clamped into the covered field: −65°, right 50°.
        let p = percepts(&sonar, &h, deg(-120.0), 3.0);
        assert_eq!(vfh.desired_turn(&p, &turns()), deg(-50.0) - deg(15.0));
        assert_eq!(vfh.command(&p, &turns()), Command::Action(6));
    }

    #[test]
    fn vfh_steers_to_the_centre_of_a_narrow_valley() {
        let h = headings();
        let vfh = Vfh::DEFAULT;
        // A two-sector gap (±10°) straight ahead: free but narrow, so its centre, 0°.
        let gap = [0.4, 0.4, 2.0, 2.0, 0.4, 0.4];
        let p = percepts(&gap, &h, deg(5.0), 3.0);
        assert_eq!(vfh.desired_turn(&p, &turns()), 0.0);
        // A single free sector at −30° with the target at +40°: the only valley, its centre.
        let slot = [0.4, 0.4, 0.4, 0.4, 2.0, 0.4];
        let p = percepts(&slot, &h, deg(40.0), 3.0);
        assert_eq!(vfh.desired_turn(&p, &turns()), deg(-30.0));
        // Two valleys, {50°} and {−30, −50°}; the target at 20° is 30° from 50° and 50° from −30°.
        let two = [2.0, 0.4, 0.4, 0.4, 2.0, 2.0];
        let p = percepts(&two, &h, deg(20.0), 3.0);
        assert_eq!(vfh.desired_turn(&p, &turns()), deg(50.0));
    }

    #[test]
    fn vfh_all_blocked_turns_hard_toward_the_more_open_side() {
        let h = headings();
        let vfh = Vfh::DEFAULT;
        // Every reading below 0.75 m; left sums to 1.2 m, right to 1.8 m: right 50° (index 6).
        let sonar = [0.3, 0.4, 0.5, 0.5, 0.6, 0.7];
        let p = percepts(&sonar, &h, deg(30.0), 3.0);
        assert_eq!(vfh.desired_turn(&p, &turns()), deg(-50.0));
        assert_eq!(vfh.command(&p, &turns()), Command::Action(6));
        // Mirrored: left 50° (index 3).
        let mirrored = [0.7, 0.6, 0.5, 0.5, 0.4, 0.3];
        assert_eq!(vfh.command(&percepts(&mirrored, &h, deg(-30.0), 3.0), &turns()), Command::Action(3));
        // Equal sides: toward the target's side.
        let even = [0.5; 6];
        assert_eq!(vfh.command(&percepts(&even, &h, deg(-5.0), 3.0), &turns()), Command::Action(6));
        assert_eq!(vfh.command(&percepts(&even, &h, 0.0, 3.0), &turns()), Command::Action(3));
    }

    // --- DWA ---------------------------------------------------------------------------------

    #[test]
    fn dwa_goes_straight_at_a_visible_target_in_the_open() {
        let h = headings();
        let sonar = [5.0; 6];
        let p = percepts(&sonar, &h, 0.0, 3.0);
        let dwa = Dwa::DEFAULT;
        let r = dwa.evaluate(&p, 0.0, STEP);
        assert_eq!((r.clearance, r.heading, r.admissible), (f64::INFINITY, 1.0, true));
        assert!((r.score - 1.6).abs() < 1e-12);
        assert_eq!(dwa.command(&p, &turns(), STEP), Command::Action(0));
        // The target 90° left, 3 m away: after one step of left 50° (100°/s) the robot is at
        // (0.1317, 0.0614) m facing 50°, and the target lies 42.57° further left; after left 30°
        // 62.77°. Nothing near, so the clearance terms are equal: left 50° (index 3).
        let p = percepts(&sonar, &h, deg(90.0), 3.0);
        assert_eq!(dwa.command(&p, &turns(), STEP), Command::Action(3));
        let off = |omega: f64| (1.0 - dwa.evaluate(&p, omega, STEP).heading) * 180.0;
        assert!((off(deg(100.0)) - 42.57).abs() < 0.01 && (off(deg(60.0)) - 62.77).abs() < 0.01);
    }

    #[test]
    fn dwa_never_drives_into_a_wall_ahead() {
        let h = headings();
        // A wall-like row of echoes at 0.5 m on the 30°, 10° and −10° beams; the target ahead.
        let sonar = [5.0, 0.5, 0.5, 0.5, 5.0, 5.0];
        let p = percepts(&sonar, &h, 0.0, 3.0);
        for dwa in [Dwa::DEFAULT, Dwa { continuous: true, ..Dwa::DEFAULT }] {
            let straight = dwa.evaluate(&p, 0.0, STEP);
            // Straight on the robot's rim meets the row's spread points within 0.6 m of travel.
            assert!(!straight.admissible && straight.clearance < 0.0, "{straight:?}");
            let (_, omega, chosen) = dwa.choose(&p, &turns(), STEP);
            assert!(chosen.admissible && chosen.clearance > dwa.safety, "{omega}: {chosen:?}");
            // Away from the wall, to the open right.
            assert!(omega < 0.0, "{omega}");
        }
        // The basic actions' clearances: 0° −0.101 m and ±10° −0.089 m (inadmissible); left 30°
        // 0.068 m, right 30° 0.167 m, left/right 50° 0.226/0.283 m. Right 30° scores best:
        // 0.829 (heading after the step) + 0.6·0.167 = 0.929, against 0.885 for right 50°.
        let ratings: Vec<Rating> =
            turns().iter().map(|t| Dwa::DEFAULT.evaluate(&p, t / STEP, STEP)).collect();
        let admissible: Vec<bool> = ratings.iter().map(|r| r.admissible).collect();
        assert_eq!(admissible, [false, false, true, true, false, true, true]);
        assert!((ratings[5].clearance - 0.16655).abs() < 1e-4 && (ratings[5].score - 0.92899).abs() < 1e-4);
        assert_eq!(Dwa::DEFAULT.command(&p, &turns(), STEP), Command::Action(5));
    }

    #[test]
    fn dwa_predicts_an_oncoming_mover() {
        let h = headings();
        let sonar = [5.0; 6];
        let mut p = percepts(&sonar, &h, 0.0, 3.0);
        // 1.2 m ahead, coming at 0.15 m/s: straight on they close 0.45 m/s · 2 s = 0.9 m, leaving
        // 1.2 − 0.9 − 0.3 = 0 m.
        p.mover = Some(SeenMover { distance: 1.2, bearing: 0.0, heading: PI, speed: 0.15, radius: 0.15 });
        let dwa = Dwa::DEFAULT;
        let straight = dwa.evaluate(&p, 0.0, STEP);
        assert!(straight.clearance.abs() < 1e-12 && !straight.admissible, "{straight:?}");
        let (_, omega, chosen) = dwa.choose(&p, &turns(), STEP);
        assert!(chosen.admissible && omega != 0.0, "{omega}: {chosen:?}");
    }

    fn random_percepts<'a>(rng: &mut ChaCha8Rng, sonar: &'a mut [f64; 6], h: &'a [f64]) -> Percepts<'a> {
        for r in sonar.iter_mut() {
            *r = rng.random_range(0.2..=5.0);
        }
        let theta = rng.random_range(-PI..PI);
        let d = rng.random_range(0.5..6.0);
        let mover = rng.random_bool(0.5).then(|| SeenMover {
            distance: rng.random_range(0.4..3.0),
            bearing: rng.random_range(-PI..PI),
            heading: rng.random_range(-PI..PI),
            speed: rng.random_range(0.0..0.4),
            radius: 0.15,
        });
        Percepts { mover, ..percepts(sonar, h, theta, d) }
    }

    #[test]
    fn dwa_chooses_an_admissible_command_whenever_there_is_one() {
        let h = headings();
        let turns = turns();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for dwa in [Dwa::DEFAULT, Dwa { continuous: true, ..Dwa::DEFAULT }] {
            let (mut some_admissible, mut some_rejected) = (0, 0);
            for case in 0..300 {
                let mut sonar = [0.0; 6];
                let p = random_percepts(&mut rng, &mut sonar, &h);
                let ratings: Vec<Rating> =
                    dwa.candidates(&turns, STEP).map(|w| dwa.evaluate(&p, w, STEP)).collect();
                let (k, omega, chosen) = dwa.choose(&p, &turns, STEP);
                assert_eq!(chosen, ratings[k], "case {case}");
                assert_eq!(chosen, dwa.evaluate(&p, omega, STEP));
                if ratings.iter().any(|r| r.admissible) {
                    some_admissible += 1;
                    assert!(chosen.admissible, "case {case}: {p:?} chose {omega} {chosen:?}");
                    let best =
                        ratings.iter().filter(|r| r.admissible).map(|r| r.score).fold(f64::MIN, f64::max);
                    assert_eq!(chosen.score, best, "case {case}");
                } else {
                    let best = ratings.iter().map(|r| r.clearance).fold(f64::MIN, f64::max);
                    assert_eq!(chosen.clearance, best, "case {case}");
                }
                some_rejected += usize::from(ratings.iter().any(|r| !r.admissible));
            }
            // The property was exercised both ways: cases with a choice to make among some
            // inadmissible candidates, and cases with none admissible.
            assert!(some_admissible > 100 && some_admissible < 300, "{some_admissible}");
            assert!(some_rejected > 100, "{some_rejected}");
        }
    }

    #[test]
    fn dwa_continuous_grid_spans_the_window_through_zero() {
        let dwa = Dwa { continuous: true, ..Dwa::DEFAULT };
        let omegas: Vec<f64> = dwa.candidates(&turns(), STEP).collect();
        assert_eq!(omegas.len(), 21);
        assert_eq!((omegas[0], omegas[10], omegas[20]), (-deg(50.0) / STEP, 0.0, deg(50.0) / STEP));
        assert!((omegas[11] - deg(10.0)).abs() < 1e-12, "10° per second apart: {}", omegas[11]);
        let discrete: Vec<f64> = Dwa::DEFAULT.candidates(&turns(), STEP).collect();
        assert_eq!(discrete, turns().iter().map(|t| t / STEP).collect::<Vec<_>>());
    }

    // --- all planners ------------------------------------------------------------------------

    fn planners() -> Vec<Planner> {
        vec![
            Planner::PotentialField(PotentialField::DEFAULT),
            Planner::PotentialField(PotentialField { continuous: true, ..PotentialField::DEFAULT }),
            Planner::Vfh(Vfh::DEFAULT),
            Planner::Dwa(Dwa::DEFAULT),
            Planner::Dwa(Dwa { continuous: true, ..Dwa::DEFAULT }),
        ]
    }

    fn is_continuous(planner: &Planner) -> bool {
        match planner {
            Planner::PotentialField(apf) => apf.continuous,
            Planner::Vfh(_) => false,
            Planner::Dwa(dwa) => dwa.continuous,
        }
    }

    #[test]
    fn commands_are_actions_or_turns_within_the_limit() {
        let h = headings();
        let turns = turns();
        let limit = deg(50.0);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut saturated = 0;
        for planner in planners() {
            for _ in 0..200 {
                let mut sonar = [0.0; 6];
                let p = random_percepts(&mut rng, &mut sonar, &h);
                match (planner.command(&p, &turns, STEP), is_continuous(&planner)) {
                    (Command::Action(a), false) => assert!(a < turns.len(), "{planner:?}: {a}"),
                    (Command::Turn(t), true) => {
                        assert!(t.abs() <= limit + 1e-12, "{planner:?}: {t}");
                        saturated += usize::from(t.abs() >= limit - 1e-12);
                    }
                    (c, _) => panic!("{}: {c:?}", planner.name()),
                }
            }
        }
        assert!(saturated > 0, "the clamp was exercised");
        let names: Vec<&str> = planners().iter().map(Planner::name).collect();
        assert_eq!(names, ["potential_field", "potential_field", "vfh", "dwa", "dwa"]);
    }

    /// Drives `planner` from (2, 5) facing +x toward (8, 5) past a pillar of radius 0.4 at
    /// `pillar`, with the simulator's sonar and kinematics; returns the steps to the goal, or None
    /// on a collision or after 120 steps (60 s; the straight path takes 20 s).
    fn drive(planner: &Planner, obstacle: Shape) -> Option<u32> {
        let world = World { arena: Arena { width: 10.0, height: 10.0 }, obstacles: vec![obstacle] };
        let sonar = Sonar::new(headings(), deg(15.0), 0.1, 5.0, 0.15);
        let (target, turns, radius) = (V2::new(8.0, 5.0), turns(), 0.15);
        let mut pose = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let mut ranges = [0.0; 6];
        for step in 1..=120 {
            sonar.read(&world, pose, &mut ranges);
            let to_target = target - pose.pos;
            let p = Percepts {
                sonar: &ranges,
                sonar_headings: &sonar.headings,
                theta_rt: wrap_angle(to_target.angle() - pose.heading),
                d_rt: to_target.norm(),
                ..percepts(&ranges, &sonar.headings, 0.0, 0.0)
            };
            let turn = match planner.command(&p, &turns, STEP) {
                Command::Action(a) => turns[a],
                Command::Turn(t) => t,
            };
            let (vl, vr) = wheel_speeds(0.3, turn, STEP, 0.2);
            for _ in 0..5 {
                pose = integrate(pose, vl, vr, 0.2, STEP / 5.0);
                if world.collides(pose.pos, radius) {
                    return None;
                }
                if (target - pose.pos).norm() <= 0.3 {
                    return Some(step);
                }
            }
        }
        None
    }

    #[test]
    fn every_planner_passes_an_off_axis_pillar_to_the_target() {
        // The pillar's centre 0.25 m to the left of the straight path: the path is blocked (the
        // discs overlap by 0.3 m) but the obstacle is not symmetric about it.
        for planner in planners() {
            let steps = drive(&planner, Shape::Circle { center: V2::new(5.0, 5.25), radius: 0.4 });
            assert!(steps.is_some_and(|s| s < 60), "{planner:?}: {steps:?}");
        }
    }
}
