//! The one training and evaluation loop. Every experiment runs through `run`; it returns the run's
//! data (`RunLog`) and touches no file, clock or global state.

use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::spec::Plan;
use crate::agent::explore::{greedy, sample, Exploration};
use crate::agent::nnq::{NnQ, Transition};
use crate::agent::tabular::TabularQ;
use crate::agent::Learner;
use crate::seed::{stream, Purpose};
use crate::sim::env::{Body, Env, Outcome, RewardTerms};
use crate::sim::geometry::V2;
use crate::sim::robot::Pose;

/// What one episode came to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStats {
    pub steps: u32,
    /// Undiscounted sum of rewards.
    pub ret: f64,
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
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// Sonar ranges the action was chosen on (m).
    pub sonar: Vec<f64>,
    /// Q(s, ·) the action was chosen on.
    pub q: Vec<f64>,
    /// The selection probabilities (one-hot for greedy).
    pub probs: Vec<f64>,
    pub action: usize,
    pub terms: RewardTerms,
    /// The pose after the step.
    pub pose: Pose,
    /// Simulated time after the step (s).
    pub time: f64,
    /// Each mover's position after the step.
    pub movers: Vec<V2>,
}

/// A fully recorded episode.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Trace {
    pub start: Pose,
    /// Each mover's position at the start.
    pub start_movers: Vec<V2>,
    /// Each mover's phase in this episode (s).
    pub phases: Vec<f64>,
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
    pub fn mover_path(&self, i: usize) -> Vec<(f64, f64)> {
        std::iter::once(self.start_movers[i])
            .chain(self.steps.iter().map(|s| s.movers[i]))
            .map(|p| (p.x, p.y))
            .collect()
    }
}

/// Whether an episode learned (Boltzmann) or was a greedy evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EpisodeKind {
    Train,
    Eval,
}

/// A recorded episode with its place in the run. `epoch` is the training epoch (1-based) for a
/// training episode, and the number of training epochs completed for an evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct TracedEpisode {
    pub kind: EpisodeKind,
    pub epoch: u32,
    pub stats: EpisodeStats,
    pub trace: Trace,
}

/// A greedy evaluation after `epoch` training epochs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalRecord {
    pub epoch: u32,
    pub stats: EpisodeStats,
}

/// Everything one seed produced.
#[derive(Clone, Debug, PartialEq)]
pub struct SeedLog {
    pub index: u32,
    /// One per training epoch, in order (epoch = position + 1).
    pub train: Vec<EpisodeStats>,
    pub eval: Vec<EvalRecord>,
    pub traces: Vec<TracedEpisode>,
}

impl SeedLog {
    /// The evaluation after `epoch` training epochs, if one ran.
    pub fn eval_at(&self, epoch: u32) -> Option<&EvalRecord> {
        self.eval.iter().find(|e| e.epoch == epoch)
    }
    pub fn trace(&self, kind: EpisodeKind, epoch: u32) -> Option<&TracedEpisode> {
        self.traces.iter().find(|t| t.kind == kind && t.epoch == epoch)
    }
}

/// The run's data: one log per seed, in seed order.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLog {
    pub seeds: Vec<SeedLog>,
}

/// Which episodes are recorded step by step: every seed's evaluations before training and after
/// the last epoch, and for seed 0 the first and last training episodes.
pub fn is_traced(plan: &Plan, seed: u32, kind: EpisodeKind, epoch: u32) -> bool {
    match kind {
        EpisodeKind::Eval => epoch == 0 || epoch == plan.epochs,
        EpisodeKind::Train => seed == 0 && (epoch == 1 || epoch == plan.epochs),
    }
}

/// Runs every seed of the plan, in parallel on the current rayon pool. The result does not depend
/// on the number of threads. `progress` is called once per finished training episode.
pub fn run(plan: &Plan, progress: &(dyn Fn() + Sync)) -> RunLog {
    let seeds = (0..plan.seeds).into_par_iter().map(|i| run_seed(plan, i, progress)).collect();
    RunLog { seeds }
}

/// One seed: initialise, then train epoch by epoch with greedy evaluations on the plan's cadence.
pub fn run_seed(plan: &Plan, index: u32, progress: &(dyn Fn() + Sync)) -> SeedLog {
    let key = u64::from(index);
    // Per-episode randomness of the environment (mover phases) in training episodes.
    let mut env_rng = stream(plan.master_seed, key, Purpose::Env);
    let mut agent_rng = stream(plan.master_seed, key, Purpose::Agent);
    // Evaluation episodes draw their environment randomness from their own stream, so that the
    // cadence of evaluation never shifts what training sees.
    let mut eval_rng = stream(plan.master_seed, key, Purpose::Eval);

    let mut env = Env::new(plan.env.clone());
    // Step 1: initialise the network at random.
    let n_actions = plan.env.actions.len();
    let mut agent = match &plan.tabular {
        Some(cfg) => Learner::Tabular(TabularQ::new(env.obs_ranges(), n_actions, cfg)),
        None => Learner::Nn(Box::new(NnQ::new(env.obs_dim(), n_actions, &plan.learner, &mut agent_rng))),
    };
    let eval_epochs = plan.eval_epochs();
    let mut log = SeedLog {
        index,
        train: Vec::with_capacity(plan.epochs as usize),
        eval: Vec::new(),
        traces: Vec::new(),
    };

    let mut evaluate = |agent: &mut Learner, env: &mut Env, log: &mut SeedLog, epoch: u32| {
        let mut trace = is_traced(plan, index, EpisodeKind::Eval, epoch).then(Trace::default);
        let stats = episode(env, agent, Mode::Greedy, &mut eval_rng, trace.as_mut());
        log.eval.push(EvalRecord { epoch, stats });
        if let Some(trace) = trace {
            log.traces.push(TracedEpisode { kind: EpisodeKind::Eval, epoch, stats, trace });
        }
    };

    evaluate(&mut agent, &mut env, &mut log, 0);
    for epoch in 1..=plan.epochs {
        let mut trace = is_traced(plan, index, EpisodeKind::Train, epoch).then(Trace::default);
        let mode =
            Mode::Train { exploration: &plan.exploration, schedule_epoch: epoch - 1, rng: &mut agent_rng };
        let stats = episode(&mut env, &mut agent, mode, &mut env_rng, trace.as_mut());
        log.train.push(stats);
        if let Some(trace) = trace {
            log.traces.push(TracedEpisode { kind: EpisodeKind::Train, epoch, stats, trace });
        }
        if eval_epochs.binary_search(&epoch).is_ok() {
            evaluate(&mut agent, &mut env, &mut log, epoch);
        }
        progress();
    }
    log
}

/// How an episode picks its actions.
#[derive(Debug)]
pub enum Mode<'a> {
    /// Explore with `exploration` at the schedule's epoch, drawing from `rng`, and learn from
    /// every transition.
    Train { exploration: &'a Exploration, schedule_epoch: u32, rng: &'a mut ChaCha8Rng },
    /// eq. 2, no learning.
    Greedy,
}

/// One episode from the start (Step 2–5 of the paper's algorithm when training). `env_rng`
/// draws the episode's environment randomness at reset. Fills `trace` step by step when given.
pub fn episode(
    env: &mut Env,
    agent: &mut Learner,
    mut mode: Mode,
    env_rng: &mut ChaCha8Rng,
    mut trace: Option<&mut Trace>,
) -> EpisodeStats {
    env.reset(env_rng);
    let n_movers = env.config().movers.len();
    let movers_now = |env: &Env| -> Vec<V2> { (0..n_movers).map(|i| env.mover_state(i).pos).collect() };
    if let Some(t) = trace.as_mut() {
        t.start = env.pose();
        t.start_movers = movers_now(env);
        t.phases = env.phases().to_vec();
        t.steps.clear();
    }
    let n_actions = env.config().actions.len();
    let mut s = vec![0.0; env.obs_dim()];
    let mut s_next = s.clone();
    let mut probs = vec![0.0; n_actions];
    env.observe(&mut s);
    let mut ret = 0.0;
    loop {
        // Step 2: select an action.
        let q = agent.q_values(&s);
        let action = match &mut mode {
            Mode::Train { exploration, schedule_epoch, rng } => {
                exploration.probabilities(q, *schedule_epoch, &mut probs);
                sample(&probs, *rng)
            }
            Mode::Greedy => {
                let a = greedy(q);
                probs.fill(0.0);
                probs[a] = 1.0;
                a
            }
        };
        let seen = trace.as_ref().map(|_| (env.sonar().to_vec(), q.to_vec(), probs.clone()));
        // Step 2–3: execute it; the environment returns the reinforcement signal (eq. 6–8).
        let result = env.step(action);
        env.observe(&mut s_next);
        ret += result.reward;
        // Step 4: update the network toward eq. 5.
        if let Mode::Train { rng, .. } = &mut mode {
            let t = Transition {
                state: &s,
                action,
                reward: result.reward,
                next_state: &s_next,
                terminated: result.terminated,
            };
            agent.update(&t, *rng);
        }
        if let (Some(t), Some((sonar, q, probs))) = (trace.as_mut(), seen) {
            t.steps.push(StepRecord {
                sonar,
                q,
                probs,
                action,
                terms: result.terms,
                pose: env.pose(),
                time: env.time(),
                movers: movers_now(env),
            });
        }
        if let Some(outcome) = result.outcome {
            return EpisodeStats {
                steps: env.steps(),
                ret,
                outcome,
                collided_with: result.collided_with,
                path_length: env.path_length(),
                min_clearance: env.min_clearance(),
                min_moving_gap: env.min_moving_gap(),
                closest_moving: env.closest_approach(),
            };
        }
        std::mem::swap(&mut s, &mut s_next);
    }
}
