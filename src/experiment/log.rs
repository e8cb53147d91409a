//! The data a run produces, and nothing else: per-episode statistics, step traces, greedy
//! evaluations, Q maps and counterfactual episodes, per seed (`SeedLog`) and per run (`RunLog`).
//! The run loop (`run`) writes these; the summaries, the Q-map figures and the outputs read them.
//! Plain data: no computation beyond selecting and copying.

use std::borrow::Cow;

use crate::agent::mlp::Mlp;
use crate::sim::env::{Body, Outcome, Perception, RewardTerms};
use crate::sim::geometry::V2;
use crate::sim::layout::Layout;
use crate::sim::robot::Pose;

/// What one episode came to.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeStats {
    /// Control steps taken before the episode ended (each `robot.control_step` s of simulated time).
    pub steps: u32,
    /// Undiscounted sum of rewards.
    pub ret: f64,
    /// How it ended: goal reached, collision (both terminate), or timeout (truncated).
    pub outcome: Outcome,
    /// What the robot hit, when `outcome` is a collision.
    pub collided_with: Option<Body>,
    /// Distance travelled by the robot's centre (m).
    pub path_length: f64,
    /// Smallest gap between the robot's disc and any wall or static obstacle (m; 0 on collision).
    pub min_clearance: f64,
    /// Smallest gap between the robot's disc and a moving obstacle's (m; 0 on collision; infinite
    /// without movers).
    pub min_moving_gap: f64,
    /// Where that closest approach happened: (time, robot position, mover position).
    pub closest_moving: Option<(f64, V2, V2)>,
}

/// One control step as the agent saw and did it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepRecord {
    /// Sonar ranges the action was chosen on (m).
    pub sonar: Vec<f64>,
    /// Q(s, ·) the action was chosen on (empty for a controller).
    pub q: Vec<f64>,
    /// The selection probabilities (one-hot for greedy; empty for a controller).
    pub probs: Vec<f64>,
    /// What the learner selected: an action, or a behaviour when the plan has behaviours.
    pub choice: usize,
    /// The basic action executed (equal to `choice` without behaviours; for a controller's
    /// continuous turn, the basic action nearest to it).
    pub action: usize,
    /// The step's reward split into its terms (eq. 6–8 and the goal bonus); their sum is the reward.
    pub terms: RewardTerms,
    /// The pose after the step.
    pub pose: Pose,
    /// Simulated time after the step (s).
    pub time: f64,
    /// Each mover's position after the step.
    pub movers: Vec<V2>,
}

/// A fully recorded episode.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Trace {
    /// The robot's pose at reset, before the first step.
    pub start: Pose,
    /// Each mover's position at the start.
    pub start_movers: Vec<V2>,
    /// Each mover's phase in this episode (s).
    pub phases: Vec<f64>,
    /// Every control step, in order; the last one ends the episode.
    pub steps: Vec<StepRecord>,
}

impl Trace {
    /// The robot's centre over the episode, the start included.
    pub fn path(&self) -> Vec<(f64, f64)> {
        std::iter::once(self.start)
            .chain(self.steps.iter().map(|s| s.pose))
            .map(|p| (p.pos.x, p.pos.y))
            .collect()
    }

    /// Mover `i`'s centre over the episode, the start included.
    pub(crate) fn mover_path(&self, i: usize) -> Vec<(f64, f64)> {
        std::iter::once(self.start_movers[i])
            .chain(self.steps.iter().map(|s| s.movers[i]))
            .map(|p| (p.x, p.y))
            .collect()
    }
}

/// Whether an episode learned (Boltzmann) or was a greedy evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum EpisodeKind {
    /// A training episode: Boltzmann exploration, the learner updated after every step.
    Train,
    /// A greedy evaluation (eq. 2): no exploration, no learning.
    Eval,
}

/// A recorded episode with its place in the run. `epoch` is the training epoch (1-based) for a
/// training episode, and the number of training epochs completed for an evaluation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TracedEpisode {
    /// Training or evaluation.
    pub kind: EpisodeKind,
    /// Training epoch (1-based) for a training episode; epochs completed (0 = before training) for an
    /// evaluation.
    pub epoch: u32,
    /// What the episode came to.
    pub stats: EpisodeStats,
    /// The episode step by step.
    pub trace: Trace,
}

/// A greedy evaluation after `epoch` training epochs.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalRecord {
    /// Training epochs completed when it ran (0 = the untrained network).
    pub epoch: u32,
    /// What the greedy episode came to.
    pub stats: EpisodeStats,
}

/// Everything one seed produced.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeedLog {
    /// The seed's index in the run (0-based); its random streams are keyed on it.
    pub index: u32,
    /// One per training epoch, in order (epoch = position + 1).
    pub train: Vec<EpisodeStats>,
    /// The greedy evaluations on the plan's cadence, in epoch order (epoch 0 first).
    pub eval: Vec<EvalRecord>,
    /// The episodes recorded step by step (see [`is_traced`](super::run::is_traced)), in the
    /// order they ran.
    pub traces: Vec<TracedEpisode>,
    /// With generalisation: the greedy policy after the last epoch on each held-out layout, in
    /// the plan's order.
    pub heldout: Vec<EpisodeStats>,
    /// Seed 0's held-out episodes, step by step, for the first
    /// [`HELDOUT_TRACED`](super::run::HELDOUT_TRACED) layouts.
    pub heldout_traces: Vec<Trace>,
    /// With a crossing family and a learner that sees the mover: the final greedy policy again on
    /// every held-out draw, with its view of the mover replaced (see [`Counterfactual`]).
    #[serde(default)]
    pub counterfactuals: Vec<CounterfactualRun>,
    /// Seed 0's final policy over the arena (empty for the other seeds).
    pub q_maps: Vec<QMap>,
    /// The trained network, for an NN-Q learner that did not diverge (`None` otherwise): what
    /// the baselines run greedily, so that they evaluate the experiment's own trained seeds
    /// rather than train them again.
    pub policy: Option<Mlp>,
    /// The training epoch in which the learner's parameters or Q-values stopped being finite
    /// (0: before training, at the first evaluation). Training stopped there: `train` and
    /// `eval` end at it, and there are no held-out episodes or Q maps.
    pub diverged: Option<u32>,
}

impl SeedLog {
    /// The evaluation after `epoch` training epochs, if one ran.
    pub fn eval_at(&self, epoch: u32) -> Option<&EvalRecord> {
        self.eval.iter().find(|e| e.epoch == epoch)
    }
    /// The episode of `kind` at `epoch` recorded step by step, if it was traced.
    pub fn trace(&self, kind: EpisodeKind, epoch: u32) -> Option<&TracedEpisode> {
        self.traces.iter().find(|t| t.kind == kind && t.epoch == epoch)
    }
}

/// How a counterfactual evaluation changes what the trained policy sees of the mover, while the
/// real mover moves and collides as before.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Counterfactual {
    /// The mover's percepts held at their value when the episode starts.
    Frozen,
    /// The percepts of the next held-out draw's mover (the last draw takes the first's), which is
    /// not there.
    OtherDraw,
}

impl Counterfactual {
    /// Both counterfactuals, in the order the run evaluates and the outputs list them.
    pub const ALL: [Counterfactual; 2] = [Counterfactual::Frozen, Counterfactual::OtherDraw];

    /// The name used in the outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Counterfactual::Frozen => "frozen",
            Counterfactual::OtherDraw => "other_draw",
        }
    }

    /// What the policy sees on held-out layout `k` of `heldout`.
    pub fn perception(self, heldout: &[(u64, Layout)], k: usize) -> Perception {
        match self {
            Counterfactual::Frozen => Perception::Frozen,
            Counterfactual::OtherDraw => {
                let other = &heldout[(k + 1) % heldout.len()].1;
                Perception::Ghost { movers: other.movers.clone(), encounter: other.encounter }
            }
        }
    }
}

/// The final greedy policy on every held-out draw under one counterfactual, in the plan's order.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CounterfactualRun {
    /// Which view of the mover the policy was given.
    pub kind: Counterfactual,
    /// One episode per held-out draw, in the plan's order (the same draws as [`SeedLog::heldout`]).
    pub heldout: Vec<EpisodeStats>,
}

/// The run's data: one log per seed, in seed order, and one run log per variant of the plan
/// (its confirmation run and controls, in the plan's order).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RunLog {
    /// One log per seed, in seed order (index = position).
    pub seeds: Vec<SeedLog>,
    /// One run log per variant (confirmation run or control), in the plan's order; their own
    /// `variants` are empty.
    pub variants: Vec<RunLog>,
}

impl RunLog {
    /// The seeds whose learner did not diverge: the statistics are over these. Borrowed (no
    /// copy) when none diverged.
    pub fn healthy(&self) -> Cow<'_, RunLog> {
        if self.seeds.iter().all(|s| s.diverged.is_none()) {
            return Cow::Borrowed(self);
        }
        Cow::Owned(RunLog {
            seeds: self.seeds.iter().filter(|s| s.diverged.is_none()).cloned().collect(),
            variants: self.variants.clone(),
        })
    }

    /// The indices of the seeds that diverged.
    pub fn diverged(&self) -> Vec<u32> {
        self.seeds.iter().filter(|s| s.diverged.is_some()).map(|s| s.index).collect()
    }
}

/// A learner's Q-values stopped being finite during an episode (at control step `step`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Diverged {
    /// Control steps completed in the episode when a Q-value was first not finite.
    pub step: u32,
}

/// The policy over the arena at one heading. Cell (i, j) is centred at ((i + ½)·w/nx,
/// (j + ½)·h/ny), index j·nx + i; NaN where the robot's disc would touch a wall or obstacle.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct QMap {
    /// Heading (rad).
    pub heading: f64,
    /// Cells across the arena's width (x).
    pub nx: usize,
    /// Cells across the arena's height (y).
    pub ny: usize,
    /// The greedy choice's index (as f64, NaN when masked). Stored in a unit file as one byte a
    /// cell, which halves seed 0's unit.
    #[serde(with = "greedy_bytes")]
    pub greedy: Vec<f64>,
    /// max_a Q(s, a) (NaN when masked).
    pub max_q: Vec<f64>,
}

/// A greedy map as bytes: a choice index is a small integer (< 255), a masked cell is 255.
mod greedy_bytes {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    const MASKED: u8 = u8::MAX;

    pub fn serialize<S: Serializer>(cells: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let bytes = cells
            .iter()
            .map(|&c| match c {
                c if c.is_nan() => Ok(MASKED),
                c if (0.0..f64::from(MASKED)).contains(&c) && c.fract() == 0.0 => Ok(c as u8),
                c => Err(serde::ser::Error::custom(format!("greedy choice {c} does not fit a byte"))),
            })
            .collect::<Result<Vec<u8>, S::Error>>()?;
        bytes.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let bytes: Vec<u8> = <Vec<u8>>::deserialize(d)?;
        Ok(bytes.into_iter().map(|b| if b == MASKED { f64::NAN } else { f64::from(b) }).collect())
    }
}
