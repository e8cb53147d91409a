//! The one training and evaluation loop. Every experiment runs through `run`; it returns the run's
//! data (`log::RunLog`) and touches no file, clock or global state.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::log::{
    Counterfactual, CounterfactualRun, Diverged, EpisodeKind, EpisodeStats, EvalRecord, RunLog, SeedLog,
    StepRecord, Trace, TracedEpisode,
};
use super::spec::Plan;
use super::{lockstep, qmap};
use crate::agent::batch::BatchMlp;
use crate::agent::behaviour::{nearest_turn, BehaviourSet};
use crate::agent::controller::Controller;
use crate::agent::explore::{greedy, sample, Rule};
use crate::agent::mlp::Mlp;
use crate::agent::nnq::Transition;
use crate::agent::planners::Command;
use crate::agent::Learner;
use crate::lane::WIDTH;
use crate::seed::{stream, Purpose};
use crate::sim::env::{Body, Env, Outcome, Perception, RewardTerms};
use crate::sim::layout::Layout;
use crate::work::{self as units, compute_all, fnv1a64, UnitKey, Work};

/// How many held-out layouts seed 0 records step by step (for the trajectory panels).
pub const HELDOUT_TRACED: usize = 6;

/// Which episodes are recorded step by step: every seed's evaluations before training and after
/// the last epoch, and for seed 0 the first and last training episodes, unless those ran on
/// generated layouts (the plots and the recording draw traces on the experiment's own layout).
pub fn is_traced(plan: &Plan, seed: u32, kind: EpisodeKind, epoch: u32) -> bool {
    let generated = plan.generalisation.as_ref().is_some_and(|g| !g.train.is_empty());
    match kind {
        EpisodeKind::Eval => epoch == 0 || epoch == plan.epochs,
        EpisodeKind::Train => !generated && seed == 0 && (epoch == 1 || epoch == plan.epochs),
    }
}

/// Runs every seed of the plan and of its variants, in parallel on the current rayon pool. The
/// result does not depend on the number of threads. `progress` is called once per finished
/// training episode.
pub fn run(plan: &Plan, progress: &(dyn Fn() + Sync)) -> RunLog {
    plan.log(compute_all(plan, progress))
}

impl Plan {
    /// The plan and its variants' plans, in unit order.
    fn parts(&self) -> impl Iterator<Item = &Plan> {
        std::iter::once(self).chain(self.variants.iter().map(|v| &v.plan))
    }

    /// The part (0 = the plan itself, k = variant k − 1) and seed of unit `u`.
    fn locate(&self, u: usize) -> (&Plan, u32) {
        let (part, seed) = units::locate(self.parts().map(|p| p.seeds), u);
        (self.parts().nth(part).expect("located"), seed)
    }

    /// The run log from every unit, in unit order: the plan's seeds, then each variant's.
    pub fn log(&self, units: Vec<SeedLog>) -> RunLog {
        let mut units = units.into_iter();
        let mut take = |p: &Plan| units.by_ref().take(p.seeds as usize).collect::<Vec<_>>();
        let seeds = take(self);
        let variants =
            self.variants.iter().map(|v| RunLog { seeds: take(&v.plan), variants: Vec::new() }).collect();
        RunLog { seeds, variants }
    }
}

/// The fingerprint of a plan's seeds of kind `kind`: FNV-1a of the resolved configuration (with
/// the seed count left out, since one seed's result does not depend on how many others run, and
/// the id, the title and the plot's presentation, which no unit depends on: fig9 is fig8's run
/// drawn at the arrival) and of the kind. Two plans with the same fingerprint compute the same
/// units.
pub fn plan_fingerprint(plan: &Plan, kind: &str) -> u64 {
    let mut spec = plan.spec.clone();
    spec.run.seeds = 0;
    spec.id.clear();
    spec.title.clear();
    spec.plot = Default::default();
    let text = toml::to_string(&spec).expect("a validated spec serialises");
    fnv1a64(format!("{text}\n# unit: {kind}\n").as_bytes())
}

/// The keys of `plan`'s trained seeds, one [`SeedLog`] each: an experiment's units, and the
/// baselines' learned contenders' (the same plan gives the same units, whichever study asks).
pub(crate) fn seed_keys(plan: &Plan) -> impl Iterator<Item = UnitKey> {
    let fingerprint = plan_fingerprint(plan, "seed log");
    (0..plan.seeds).map(move |seed| UnitKey { fingerprint, seed })
}

/// An experiment's work units: its seeds, then its variants' seeds.
impl Work for Plan {
    type Unit = SeedLog;
    fn units(&self) -> Vec<UnitKey> {
        self.parts().flat_map(seed_keys).collect()
    }
    fn episodes(&self, u: usize) -> u64 {
        u64::from(self.locate(u).0.epochs)
    }
    fn compute(&self, u: usize, progress: &(dyn Fn() + Sync)) -> SeedLog {
        let (plan, seed) = self.locate(u);
        run_seed(plan, seed, progress)
    }
    fn together(&self, u: usize) -> Option<(usize, usize)> {
        let (part, _) = units::locate(self.parts().map(|p| p.seeds), u);
        lockstep::laneable(self.locate(u).0).then_some((part, WIDTH))
    }
    fn compute_together(&self, us: &[usize], progress: &(dyn Fn() + Sync)) -> Vec<SeedLog> {
        seeds_together(us.iter().map(|&u| self.locate(u)), progress)
    }
}

/// The seeds `(plan, seed)` (of one plan when more than one), trained: several in lanes
/// (`lockstep::train_seeds`), one alone (`train_seed`); each with its learner.
pub(crate) fn train_together<'a>(
    seeds: impl Iterator<Item = (&'a Plan, u32)>,
    progress: &(dyn Fn() + Sync),
) -> Vec<(SeedLog, Learner)> {
    let seeds: Vec<(&Plan, u32)> = seeds.collect();
    match &seeds[..] {
        [(plan, seed)] => vec![train_seed(plan, *seed, progress)],
        [(plan, _), ..] => {
            let indices: Vec<u32> = seeds.iter().map(|s| s.1).collect();
            lockstep::train_seeds(plan, &indices, progress)
        }
        [] => Vec::new(),
    }
}

/// [`train_together`]'s logs.
pub(crate) fn seeds_together<'a>(
    seeds: impl Iterator<Item = (&'a Plan, u32)>,
    progress: &(dyn Fn() + Sync),
) -> Vec<SeedLog> {
    train_together(seeds, progress).into_iter().map(|(log, _)| log).collect()
}

/// One seed: initialise, then train epoch by epoch with greedy evaluations on the plan's cadence.
pub fn run_seed(plan: &Plan, index: u32, progress: &(dyn Fn() + Sync)) -> SeedLog {
    train_seed(plan, index, progress).0
}

/// `run_seed`, also returning the trained learner (for evaluations beyond the plan's own).
pub fn train_seed(plan: &Plan, index: u32, progress: &(dyn Fn() + Sync)) -> (SeedLog, Learner) {
    let mut seat = Seat::new(plan, index);
    let behaviours = plan.behaviours.as_ref();
    let mut next = Next::FIRST;
    while let Next::Episode(kind, epoch) = next {
        let mut trace = seat.before(plan, kind, epoch);
        let (env, agent, mode, reset_rng) = seat.parts(exploration(plan, kind, epoch));
        let result = episode(env, Policy::Learner { agent, behaviours, mode }, reset_rng, trace.as_mut());
        let finite = seat.agent.is_finite();
        next = seat.after(plan, kind, epoch, result, trace, finite, progress);
    }
    seat.finish(plan)
}

/// The rule the episode (`kind`, `epoch`) explores by, its schedule evaluated once for the
/// episode: the plan's at the schedule's epoch (training epoch − 1) in training, `None` (greedy)
/// in an evaluation.
pub(crate) fn exploration(plan: &Plan, kind: EpisodeKind, epoch: u32) -> Option<Rule> {
    (kind == EpisodeKind::Train).then(|| plan.exploration.at(epoch - 1))
}

/// One seed while it trains: its streams, its environment, its learner and its log. The one-seed
/// loop (`train_seed`) and the lockstep one (`lockstep::train_seeds`) both walk it through its
/// episodes with [`Seat::before`] and [`Seat::after`], so the sequence of episodes, what each
/// draws and what is logged are written once.
pub(crate) struct Seat {
    /// The seed's index.
    pub index: u32,
    /// Per-episode randomness of the environment (mover phases) in training episodes.
    pub env_rng: ChaCha8Rng,
    /// The agent stream: the learner's initial weights, exploration and Wander in training.
    pub agent_rng: ChaCha8Rng,
    /// Evaluation episodes draw their environment randomness from their own stream, so that the
    /// cadence of evaluation never shifts what training sees.
    pub eval_rng: ChaCha8Rng,
    /// Wander's draws in evaluations (training draws them from the agent stream, with
    /// exploration).
    pub eval_behaviour_rng: ChaCha8Rng,
    /// The seed's environment.
    pub env: Env,
    /// The learner.
    pub agent: Learner,
    /// What the seed has logged so far.
    pub log: SeedLog,
    /// The epochs evaluated on the plan's cadence.
    eval_epochs: Vec<u32>,
}

/// What a seed runs next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Next {
    /// An episode of this kind at this epoch (0: the evaluation before training).
    Episode(EpisodeKind, u32),
    /// Nothing: training has ended (or diverged).
    Done,
}

impl Next {
    /// The first episode of every seed: the greedy evaluation before training.
    pub const FIRST: Next = Next::Episode(EpisodeKind::Eval, 0);
}

impl Seat {
    /// Seed `index` before training: its streams, its environment, and the learner Step 1 of the
    /// paper's algorithm initialises at random.
    pub fn new(plan: &Plan, index: u32) -> Seat {
        let key = u64::from(index);
        let env_rng = stream(plan.master_seed, key, Purpose::Env);
        let mut agent_rng = stream(plan.master_seed, key, Purpose::Agent);
        let eval_rng = stream(plan.master_seed, key, Purpose::Eval);
        let eval_behaviour_rng = stream(plan.master_seed, key, Purpose::Behaviour);
        let env = Env::new(plan.env.clone());
        let agent = Learner::new(&plan.learner, env.obs_ranges(), plan.n_choices(), &mut agent_rng);
        let log = SeedLog {
            index,
            train: Vec::with_capacity(plan.epochs as usize),
            eval: Vec::new(),
            traces: Vec::new(),
            heldout: Vec::new(),
            heldout_traces: Vec::new(),
            counterfactuals: Vec::new(),
            q_maps: Vec::new(),
            policy: None,
            diverged: None,
        };
        Seat {
            index,
            env_rng,
            agent_rng,
            eval_rng,
            eval_behaviour_rng,
            env,
            agent,
            log,
            eval_epochs: plan.eval_epochs(),
        }
    }

    /// Sets the environment up for the episode (`kind`, `epoch`), and gives the trace to fill
    /// if the episode is traced. With a crossing family, every episode meets a drawn encounter:
    /// training episodes draw it from the environment stream, evaluations from the evaluation
    /// stream. Training on generated layouts: each training episode draws one; evaluations go
    /// back to the experiment's own layout.
    pub fn before(&mut self, plan: &Plan, kind: EpisodeKind, epoch: u32) -> Option<Trace> {
        let train_layouts = plan.generalisation.as_ref().map_or(&[][..], |g| &g.train[..]);
        let rng = match kind {
            EpisodeKind::Eval => {
                if !train_layouts.is_empty() {
                    self.env.set_layout(&plan.env.layout());
                }
                &mut self.eval_rng
            }
            EpisodeKind::Train => {
                if !train_layouts.is_empty() {
                    let l = &train_layouts[self.env_rng.random_range(0..train_layouts.len())];
                    self.env.set_layout(l);
                }
                &mut self.env_rng
            }
        };
        if let Some(family) = &plan.crossing {
            let (movers, encounter) = family.episode(family.draw(rng));
            self.env.set_movers(&movers, encounter);
        }
        is_traced(plan, self.index, kind, epoch).then(Trace::default)
    }

    /// What an episode runs on: the environment, the learner, the mode the learner acts in, and
    /// the stream the environment resets from. A training episode (`explore` is its rule,
    /// [`exploration`]) explores, drawing from the agent stream, and resets from the environment
    /// stream; an evaluation (`None`) is greedy, Wander drawing from the evaluation behaviour
    /// stream, and resets from the evaluation stream.
    pub fn parts(&mut self, explore: Option<Rule>) -> (&mut Env, &mut Learner, Mode<'_>, &mut ChaCha8Rng) {
        let Seat { env, agent, env_rng, agent_rng, eval_rng, eval_behaviour_rng, .. } = self;
        match explore {
            None => (env, agent, Mode::Greedy { rng: eval_behaviour_rng }, eval_rng),
            Some(rule) => (env, agent, Mode::Train { rule, rng: agent_rng }, env_rng),
        }
    }

    /// Logs the episode (`kind`, `epoch`) that just ended with `result` (and `trace`, if it was
    /// traced), and says what comes next; `finite` is whether the learner's parameters are
    /// finite now. A diverged learner (non-finite Q-values or weights) stops training, and the
    /// run goes on with the other seeds; the rest of its epochs still count as done for
    /// `progress`, which is called once per training epoch.
    #[allow(clippy::too_many_arguments)]
    pub fn after(
        &mut self,
        plan: &Plan,
        kind: EpisodeKind,
        epoch: u32,
        result: Result<EpisodeStats, Diverged>,
        trace: Option<Trace>,
        finite: bool,
        progress: &(dyn Fn() + Sync),
    ) -> Next {
        let stop = |log: &mut SeedLog, from: u32| {
            log.diverged = Some(epoch);
            (from..=plan.epochs).for_each(|_| progress());
            Next::Done
        };
        let Ok(stats) = result else {
            return stop(&mut self.log, epoch.max(1));
        };
        match kind {
            EpisodeKind::Eval => self.log.eval.push(EvalRecord { epoch, stats }),
            EpisodeKind::Train => self.log.train.push(stats),
        }
        if let Some(trace) = trace {
            self.log.traces.push(TracedEpisode { kind, epoch, stats, trace });
        }
        if epoch == 0 {
            return if plan.epochs >= 1 { Next::Episode(EpisodeKind::Train, 1) } else { Next::Done };
        }
        if kind == EpisodeKind::Train && self.eval_epochs.binary_search(&epoch).is_ok() {
            return Next::Episode(EpisodeKind::Eval, epoch);
        }
        if !finite {
            return stop(&mut self.log, epoch);
        }
        progress();
        if epoch < plan.epochs {
            Next::Episode(EpisodeKind::Train, epoch + 1)
        } else {
            Next::Done
        }
    }

    /// After training: the held-out evaluations of a generalisation plan and, for seed 0, the
    /// Q maps.
    pub fn finish(self, plan: &Plan) -> (SeedLog, Learner) {
        let Seat { index, mut eval_behaviour_rng, env, mut agent, mut log, .. } = self;
        if log.diverged.is_some() {
            return (log, agent);
        }
        let behaviours = plan.behaviours.as_ref();
        // Generalisation: the final greedy policy on every held-out layout. Each layout's mover
        // phases come from its own stream, so every seed and condition meets the same episodes.
        if let Some(g) = &plan.generalisation {
            let traced = if index == 0 { HELDOUT_TRACED.min(g.heldout.len()) } else { 0 };
            let own = |_: usize| plan.env.perception.clone();
            let run =
                heldout_all(&mut agent, &env, behaviours, &mut eval_behaviour_rng, &g.heldout, traced, &own);
            let Ok((stats, traces)) = run else {
                log.diverged = Some(plan.epochs);
                return (log, agent);
            };
            log.heldout = stats;
            log.heldout_traces = traces;
            // Counterfactuals: the same policy on the same draws, its view of the mover replaced.
            if plan.counterfactuals() {
                for kind in Counterfactual::ALL {
                    let view = |k: usize| kind.perception(&g.heldout, k);
                    let run = heldout_all(
                        &mut agent,
                        &env,
                        behaviours,
                        &mut eval_behaviour_rng,
                        &g.heldout,
                        0,
                        &view,
                    );
                    let Ok((heldout, _)) = run else {
                        log.diverged = Some(plan.epochs);
                        log.heldout.clear();
                        log.heldout_traces.clear();
                        log.counterfactuals.clear();
                        return (log, agent);
                    };
                    log.counterfactuals.push(CounterfactualRun { kind, heldout });
                }
            }
        }
        if index == 0 {
            let (phases, time) = qmap::frozen_moment(plan, &log);
            log.q_maps = qmap::compute(plan, &mut agent, qmap::Frozen { phases: &phases, time });
        }
        if let Learner::Nn(q) = &agent {
            log.policy = Some(q.net().clone());
        }
        (log, agent)
    }
}

/// The greedy policy on every held-out layout, in order, the learner's view of the movers on
/// layout `k` being `view(k)`; the first `traced` are recorded step by step. A network without
/// behaviours runs the untraced layouts in lockstep (one batched forward pass per step for all of
/// them); traced layouts, and other learners, run one by one.
fn heldout_all(
    agent: &mut Learner,
    template: &Env,
    behaviours: Option<&BehaviourSet>,
    rng: &mut ChaCha8Rng,
    layouts: &[(u64, Layout)],
    traced: usize,
    view: &dyn Fn(usize) -> Perception,
) -> Result<(Vec<EpisodeStats>, Vec<Trace>), Diverged> {
    let lockstep = matches!((&*agent, behaviours), (Learner::Nn(_), None));
    let sequential = if lockstep { traced } else { layouts.len() };
    let mut stats = Vec::with_capacity(layouts.len());
    let mut traces = Vec::new();
    let mut env = template.clone();
    for (k, (layout_seed, l)) in layouts[..sequential].iter().enumerate() {
        let mut trace = (k < traced).then(Trace::default);
        env.set_perception(view(k));
        let policy = Policy::Learner { agent, behaviours, mode: Mode::Greedy { rng } };
        stats.push(heldout_episode(&mut env, policy, *layout_seed, l, trace.as_mut())?);
        traces.extend(trace);
    }
    if let Learner::Nn(q) = &*agent {
        if lockstep {
            let mut envs = heldout_envs(template, &layouts[sequential..], &|k| view(sequential + k));
            stats.extend(lockstep_greedy(&mut envs, q.net()));
        }
    }
    Ok((stats, traces))
}

/// One environment per held-out layout, reset as `heldout_episode` resets it, the learner's
/// view of the movers on layout `k` being `view(k)`.
pub fn heldout_envs(
    template: &Env,
    layouts: &[(u64, Layout)],
    view: &dyn Fn(usize) -> Perception,
) -> Vec<Env> {
    layouts
        .iter()
        .enumerate()
        .map(|(k, (seed, l))| {
            let mut e = template.clone();
            e.set_layout(l);
            e.set_perception(view(k));
            e.reset(&mut stream(*seed, 0, Purpose::Eval));
            e
        })
        .collect()
}

/// One episode on held-out layout `layout` (seed `layout_seed`). Its mover phases come from the
/// layout's own stream, so every seed, condition and controller meets the same episode.
pub fn heldout_episode(
    env: &mut Env,
    policy: Policy,
    layout_seed: u64,
    layout: &Layout,
    trace: Option<&mut Trace>,
) -> Result<EpisodeStats, Diverged> {
    env.set_layout(layout);
    episode(env, policy, &mut stream(layout_seed, 0, Purpose::Eval), trace)
}

/// How a learner picks its actions.
#[derive(Debug)]
pub enum Mode<'a> {
    /// Explore by `rule`, drawing from `rng`, and learn from every transition.
    Train {
        /// The exploration rule, Boltzmann (eq. 1) or ε-greedy, with its schedule's value at the
        /// episode's epoch (0-based: training epoch − 1).
        rule: Rule,
        /// The agent stream: action sampling, Wander's draws and the learner's own randomness.
        rng: &'a mut ChaCha8Rng,
    },
    /// eq. 2, no learning; a behaviour that draws (Wander) draws from `rng`.
    Greedy {
        /// The stream Wander draws from (untouched without behaviours).
        rng: &'a mut ChaCha8Rng,
    },
}

impl Mode<'_> {
    /// Step 2: the choice on the Q-values `q`, and its probabilities in `probs`: sampled from
    /// the exploration's (eq. 1 for Boltzmann) when training, greedy (eq. 2, one-hot) otherwise.
    pub(crate) fn choose(&mut self, q: &[f64], probs: &mut [f64]) -> usize {
        if let Mode::Train { rule, .. } = self {
            rule.probabilities(q, probs);
        }
        self.draw(q, probs)
    }

    /// [`Mode::choose`] once `probs` holds the training rule's probabilities for `q` (written
    /// by the caller, as the seed lanes do with eq. 1 across their lanes): the draw from them
    /// when training, greedy (eq. 2, one-hot into `probs`) otherwise.
    pub(crate) fn draw(&mut self, q: &[f64], probs: &mut [f64]) -> usize {
        match self {
            Mode::Train { rng, .. } => sample(probs, *rng),
            Mode::Greedy { .. } => {
                let a = greedy(q);
                probs.fill(0.0);
                probs[a] = 1.0;
                a
            }
        }
    }

    /// The stream this mode draws from (exploration when training, and Wander).
    pub(crate) fn rng(&mut self) -> &mut ChaCha8Rng {
        match self {
            Mode::Train { rng, .. } | Mode::Greedy { rng } => rng,
        }
    }
}

/// Who picks the commands of an episode.
#[derive(Debug)]
pub enum Policy<'a> {
    /// A learner: an action, or with `behaviours` a behaviour that picks the action, chosen on
    /// its Q-values as `mode` says.
    Learner {
        /// The Q-learner (network or table); updated in place when training.
        agent: &'a mut Learner,
        /// The basic behaviours its choices select among; `None`: it chooses basic actions.
        behaviours: Option<&'a BehaviourSet>,
        /// Training (explore and learn) or greedy.
        mode: Mode<'a>,
    },
    /// A hand-made controller; learns nothing.
    Controller(&'a Controller),
}

/// One episode from the start (Step 2–5 of the paper's algorithm when a learner trains).
/// `env_rng` draws the episode's environment randomness at reset. Fills `trace` step by step
/// when given (a controller's trace has no Q-values or probabilities). A learner whose Q-values
/// are not all finite ends the episode with `Diverged`; a controller never does.
pub fn episode(
    env: &mut Env,
    mut policy: Policy,
    env_rng: &mut ChaCha8Rng,
    mut trace: Option<&mut Trace>,
) -> Result<EpisodeStats, Diverged> {
    env.reset(env_rng);
    if let Some(t) = trace.as_mut() {
        begin_trace(t, env);
    }
    let turns = env.config().actions.clone();
    let control_step = env.config().robot.control_step;
    let n_choices = match &policy {
        Policy::Learner { behaviours, .. } => behaviours.map_or(turns.len(), |b| b.choices.len()),
        Policy::Controller(_) => 0,
    };
    let mut s = vec![0.0; env.obs_dim()];
    let mut s_next = s.clone();
    let mut probs = vec![0.0; n_choices];
    env.observe(&mut s);
    let mut ret = 0.0;
    loop {
        let sonar = trace.as_ref().map(|_| env.sonar().to_vec());
        // Step 2: select an action (or a behaviour, which then picks the action).
        let (choice, command, seen) = match &mut policy {
            Policy::Learner { agent, behaviours, mode } => {
                let q = agent.q_values(&s);
                if !q.iter().all(|v| v.is_finite()) {
                    return Err(Diverged { step: env.steps() });
                }
                let choice = mode.choose(q, &mut probs);
                let seen = trace.as_ref().map(|_| (q.to_vec(), probs.clone()));
                let action = match behaviours {
                    None => choice,
                    Some(b) => b.action(choice, &env.percepts(), &turns, mode.rng()),
                };
                (choice, Command::Action(action), seen)
            }
            Policy::Controller(c) => {
                let command = c.command(&env.percepts(), &turns, control_step);
                let index = match command {
                    Command::Action(a) => a,
                    Command::Turn(t) => nearest_turn(&turns, t),
                };
                (index, command, trace.as_ref().map(|_| (Vec::new(), Vec::new())))
            }
        };
        // Step 2–3: execute it; the environment returns the reinforcement signal (eq. 6–8).
        let (result, action) = match command {
            Command::Action(a) => (env.step(a), a),
            Command::Turn(t) => (env.step_turn(t), nearest_turn(&turns, t)),
        };
        env.observe(&mut s_next);
        ret += result.reward;
        // Step 4: update the network toward eq. 5.
        if let Policy::Learner { agent, mode: Mode::Train { rng, .. }, .. } = &mut policy {
            let t = Transition {
                state: &s,
                action: choice,
                reward: result.reward,
                next_state: &s_next,
                terminated: result.terminated,
            };
            agent.update(&t, *rng);
        }
        if let (Some(t), Some(sonar), Some((q, probs))) = (trace.as_mut(), sonar, seen) {
            record_step(t, env, sonar, (q, probs), choice, action, result.terms);
        }
        if let Some(outcome) = result.outcome {
            return Ok(finished(env, ret, outcome, result.collided_with));
        }
        std::mem::swap(&mut s, &mut s_next);
    }
}

/// A trace's start: the pose, the movers and their phases of the episode `env` was just reset
/// for.
pub(crate) fn begin_trace(t: &mut Trace, env: &Env) {
    t.start = env.pose();
    t.start_movers = env.mover_positions();
    t.phases = env.phases().to_vec();
    t.steps.clear();
}

/// Appends the step just taken: what it was chosen on (the sonar, the Q-values and the
/// probabilities), what was chosen and done, its reward terms, and where it left the robot, the
/// clock and the movers.
pub(crate) fn record_step(
    t: &mut Trace,
    env: &Env,
    sonar: Vec<f64>,
    (q, probs): (Vec<f64>, Vec<f64>),
    choice: usize,
    action: usize,
    terms: RewardTerms,
) {
    let (pose, time, movers) = (env.pose(), env.time(), env.mover_positions());
    t.steps.push(StepRecord { sonar, q, probs, choice, action, terms, pose, time, movers });
}

/// The statistics of an episode that has just ended.
pub(crate) fn finished(env: &Env, ret: f64, outcome: Outcome, collided_with: Option<Body>) -> EpisodeStats {
    EpisodeStats {
        steps: env.steps(),
        ret,
        outcome,
        collided_with,
        path_length: env.path_length(),
        min_clearance: env.min_clearance(),
        min_moving_gap: env.min_moving_gap(),
        closest_moving: env.closest_approach(),
    }
}

/// Greedy evaluation of a network on many episodes in lockstep, as one vectorised environment:
/// every step, the observations of all running episodes go through one batched forward pass
/// (faer), then each episode takes its greedy action. `envs` must be reset already; the result is
/// each episode's statistics, in order, the same as running `episode` in `Greedy` mode on each
/// in turn (the batch forward agrees with the per-sample one to rounding; a test compares them).
pub fn lockstep_greedy(envs: &mut [Env], net: &Mlp) -> Vec<EpisodeStats> {
    let mut batch = BatchMlp::<f64>::from_mlp(net);
    let dim = net.inputs;
    let mut done: Vec<Option<EpisodeStats>> = vec![None; envs.len()];
    let mut ret = vec![0.0; envs.len()];
    let mut running: Vec<usize> = (0..envs.len()).collect();
    let mut states = vec![0.0; envs.len() * dim];
    let mut actions = vec![0usize; envs.len()];
    let mut max_q = vec![0.0; envs.len()];
    while !running.is_empty() {
        let n = running.len();
        for (k, &e) in running.iter().enumerate() {
            envs[e].observe(&mut states[k * dim..(k + 1) * dim]);
        }
        batch.greedy_and_max(&states[..n * dim], n, &mut actions[..n], &mut max_q[..n]);
        for (k, &e) in running.iter().enumerate() {
            let result = envs[e].step(actions[k]);
            ret[e] += result.reward;
            if let Some(outcome) = result.outcome {
                done[e] = Some(finished(&envs[e], ret[e], outcome, result.collided_with));
            }
        }
        running.retain(|&e| done[e].is_none());
    }
    done.into_iter().map(|d| d.expect("every episode ends")).collect()
}
