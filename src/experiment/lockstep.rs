//! Seed lanes: up to eight seeds of one plan trained in lockstep, one seed per lane of an
//! [`F64x8`]. Every seed keeps its own environment, streams and log (a `run::Seat`, walked through
//! its episodes by the same `before`/`after` as the one-seed loop); the Q-network's arithmetic,
//! eq. 1 and the environment's walk run across the lanes: each step, one laned forward pass of
//! every seed's state, Boltzmann's probabilities of every exploring seed at its own
//! temperature, one walk of every seed whose episode is in the plan's world (`sim::walk`, each
//! lane with its own movers; a generated layout steps alone), one forward pass of every
//! training seed's next state, and one laned back-propagation step. A lane rounds exactly as
//! its seed alone does (`agent::mlp`, `agent::explore`, `sim::walk`), and draws exactly what it
//! draws alone, so each seed's log is the one `run::train_seed` gives, bit for bit
//! (`tests/lanes.rs`).
//!
//! Every NN-Q learner can be laned ([`training`]): the paper's online update, and with
//! experience replay, a target network or double Q, each lane replays its own buffer (its
//! minibatch drawn from its own stream) and keeps its own target network. Tabular Q keeps the
//! one-seed loop, and a run says so ([`describe`]).

use super::log::{Diverged, EpisodeKind, Trace};
use super::run::{begin_trace, exploration, finished, record_step, Next, Seat};
use super::spec::Plan;
use crate::agent::explore::{boltzmann_with, greedy, Rule};
use crate::agent::mlp::{backprop_lanes, forward_lanes, Mlp};
use crate::agent::nnq::{td_target, BootstrapKind, NnQ, Transition};
use crate::agent::Learner;
use crate::lane::{F64x8, Kernel, Lane, M8, WIDTH};
use crate::sim::env::{Env, StepResult};
use crate::sim::walk::{step_lanes, Slots};

/// How a plan's seeds train.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Training {
    /// Up to eight seeds in lockstep, one per lane: an NN-Q learner, online (the paper's) or
    /// with replay, a target network or double Q.
    Lanes,
    /// One seed at a time, because the learner has this, which the lanes do not run.
    Alone(&'static str),
}

/// How the plan's seeds train: in lanes unless the learner is tabular.
pub fn training(plan: &Plan) -> Training {
    match plan.learner.nn() {
        None => Training::Alone("tabular Q"),
        Some(_) => Training::Lanes,
    }
}

/// Whether the plan's seeds train in lanes ([`training`]).
pub fn laneable(plan: &Plan) -> bool {
    training(plan) == Training::Lanes
}

/// How the seeds of the named plans train, in one line: which train in lanes and which one
/// seed at a time, and why (the names are left out when there is one plan).
pub fn describe(plans: &[(&str, &Plan)]) -> String {
    if let [(_, plan)] = plans {
        return match training(plan) {
            Training::Lanes => format!("seeds train in lanes of up to {WIDTH}"),
            Training::Alone(why) => format!("seeds train one at a time ({why} is not laned)"),
        };
    }
    let (mut lanes, mut alone) = (Vec::new(), Vec::new());
    for (n, p) in plans {
        match training(p) {
            Training::Lanes => lanes.push(format!("`{n}`")),
            Training::Alone(why) => alone.push(format!("`{n}` ({why})")),
        }
    }
    let mut parts = Vec::new();
    if !lanes.is_empty() {
        parts.push(format!("in lanes of up to {WIDTH}: {}", lanes.join(", ")));
    }
    if !alone.is_empty() {
        parts.push(format!("one seed at a time, not laned: {}", alone.join(", ")));
    }
    format!("seeds train {}", parts.join("; "))
}

/// A lane's episode in progress.
struct Episode {
    kind: EpisodeKind,
    epoch: u32,
    /// The rule a training episode explores by (`None`: an evaluation, greedy).
    rule: Option<Rule>,
    trace: Option<Trace>,
    /// Whether its environment steps in lanes with the others that do: it is the plan's world
    /// this episode (`Env::walks_in`).
    walks: bool,
    /// The state the next action is chosen on, and the one the step leads to.
    s: Vec<f64>,
    s_next: Vec<f64>,
    ret: f64,
}

/// What a lane did this step, for the update and the episode's end.
struct Stepped {
    /// The choice (the network output that learns), the reward, whether s' is terminal.
    choice: usize,
    reward: f64,
    terminated: bool,
    /// The episode ended: with these statistics, or diverged. Boxed, as an episode ends once
    /// in hundreds of steps: the lanes' `Stepped`s, moved every step, stay small.
    end: Option<Box<Result<super::log::EpisodeStats, Diverged>>>,
}

/// Trains the seeds `indices` (1 to 8) of `plan` in lockstep and returns each seed's log and
/// learner, in order: the same as `run::train_seed` on each. Panics if the plan is not
/// [`laneable`].
pub fn train_seeds(
    plan: &Plan,
    indices: &[u32],
    progress: &(dyn Fn() + Sync),
) -> Vec<(super::log::SeedLog, Learner)> {
    assert!(laneable(plan), "the plan's learner cannot be laned");
    assert!((1..=WIDTH).contains(&indices.len()), "{} seeds for {WIDTH} lanes", indices.len());
    let mut seats: Vec<Seat> = indices.iter().map(|&i| Seat::new(plan, i)).collect();
    let n = seats.len();
    let nets: Vec<&Mlp> = seats.iter().map(|s| nn(&s.agent).net()).collect();
    let mut lanes = Mlp::<F64x8>::from_lanes(&nets);
    let targets: Vec<&Mlp> = seats.iter().filter_map(|s| nn(&s.agent).target_net()).collect();
    let mut target_lanes = (!targets.is_empty()).then(|| Mlp::<F64x8>::from_lanes(&targets));
    let (lr, gamma) = nn(&seats[0].agent).rates();
    let kind = nn(&seats[0].agent).bootstrap_kind();
    let replay = plan.learner.nn().and_then(|c| c.replay).map(|r| r.batch.get());
    // With replay: each lane's minibatch (indices into its own buffer) and eq. 5's targets.
    let mut picks = vec![[0usize; WIDTH]; replay.unwrap_or(0)];
    let mut replay_targets = vec![[0.0; WIDTH]; replay.unwrap_or(0)];
    let kernel = Kernel::current();
    let behaviours = plan.behaviours.as_ref();
    let turns = plan.env.actions.clone();
    let (dim, outputs, hidden) = (lanes.inputs, lanes.outputs, lanes.hidden);

    let mut episodes: Vec<Option<Episode>> =
        seats.iter_mut().map(|seat| begin(plan, seat, Next::FIRST)).collect();
    let (mut x, mut x_next) = (vec![F64x8::splat(0.0); dim], vec![F64x8::splat(0.0); dim]);
    let (mut h, mut q) = (vec![F64x8::splat(0.0); hidden], vec![F64x8::splat(0.0); outputs]);
    let (mut h2, mut q2) = (h.clone(), q.clone());
    let (mut ql, mut probs) = (vec![0.0; outputs], vec![0.0; outputs]);
    let mut p = vec![F64x8::splat(0.0); outputs];
    let mut stepped: Vec<Option<Stepped>> = (0..WIDTH).map(|_| None).collect();
    let mut chosen: Vec<Option<Chosen>> = (0..WIDTH).map(|_| None).collect();
    let mut slots = Slots::default();
    while episodes.iter().any(Option::is_some) {
        #[cfg(test)]
        let allocated_before = tests::so_far();
        gather(&mut x, running(&episodes, |e| &e.s));
        forward_lanes(kernel, &lanes, &x, &mut h, &mut q);
        // eq. 1 across the lanes that explore by Boltzmann, each at its own temperature (the
        // others' lanes compute at T = 1, unused).
        let temperature: [Option<f64>; WIDTH] =
            std::array::from_fn(|l| match episodes.get(l).and_then(Option::as_ref).and_then(|e| e.rule) {
                Some(Rule::Boltzmann { temperature }) => Some(temperature),
                _ => None,
            });
        if temperature.iter().any(Option::is_some) {
            let t = F64x8::from_array(std::array::from_fn(|l| temperature[l].unwrap_or(1.0)));
            boltzmann_with(kernel, &q, t, &mut p);
        }
        for (l, (seat, slot)) in seats.iter_mut().zip(&mut episodes).enumerate() {
            chosen[l] = slot.as_mut().map(|e| {
                lane_values(&q, l, &mut ql);
                let laned = temperature[l].is_some();
                if laned {
                    lane_values(&p, l, &mut probs);
                }
                choose(seat, e, &ql, &mut probs, laned, behaviours, &turns)
            });
        }
        let results = step_envs(&mut seats, &episodes, &chosen, &mut slots);
        for (l, (seat, slot)) in seats.iter_mut().zip(&mut episodes).enumerate() {
            stepped[l] = match (slot.as_mut(), chosen[l].take(), results[l]) {
                (Some(e), Some(Chosen::Act(act)), Some(result)) => Some(finish(seat, e, act, result)),
                (Some(_), Some(Chosen::Diverged(d)), None) => {
                    Some(Stepped { choice: 0, reward: 0.0, terminated: false, end: Some(Box::new(Err(d))) })
                }
                (None, None, None) => None,
                _ => unreachable!("a lane runs, chooses and steps together"),
            };
        }
        // Step 4 for the training lanes, as `NnQ::update` takes it for each: online, eq. 5's
        // target from the next state's forward pass (before any weight changes), then eq. 4's
        // step, back-propagated in every lane at once; with replay, the same on each lane's
        // minibatch. Then each lane counts the update, and syncs its target network when due.
        let learning: [bool; WIDTH] = std::array::from_fn(|l| {
            let training =
                episodes.get(l).and_then(Option::as_ref).is_some_and(|e| e.kind == EpisodeKind::Train);
            training && stepped[l].as_ref().is_some_and(|s| !matches!(s.end.as_deref(), Some(Err(_))))
        });
        if learning.iter().any(|&b| b) {
            let mask = M8::from_array(learning);
            let learners = |l: usize| learning[l].then(|| l);
            match replay {
                None => {
                    gather(&mut x_next, running(&episodes, |e| &e.s_next));
                    let t = target_lanes.as_ref();
                    let max = bootstrap(kernel, kind, &lanes, t, &x_next, (&mut h2, &mut q2, &mut ql));
                    let (mut k, mut error) = ([0usize; WIDTH], [0.0; WIDTH]);
                    for l in (0..n).filter_map(learners) {
                        let s = stepped[l].as_ref().expect("a learning lane stepped");
                        k[l] = s.choice;
                        error[l] = td_target(s.reward, gamma, s.terminated, || max[l]) - q[s.choice].get(l);
                    }
                    backprop_lanes(kernel, &mut lanes, &x, &h, k, F64x8::from_array(error), lr, mask);
                }
                Some(_) => {
                    // Each learning lane stores its transition and draws its minibatch from its
                    // own agent stream, as `NnQ::update` does alone.
                    for l in (0..n).filter_map(learners) {
                        let (s, e) =
                            (stepped[l].as_ref().expect("a learning lane stepped"), episodes[l].as_ref());
                        let e = e.expect("a learning lane runs");
                        let t = Transition {
                            state: &e.s,
                            action: s.choice,
                            reward: s.reward,
                            next_state: &e.s_next,
                            terminated: s.terminated,
                        };
                        let Seat { agent, agent_rng, .. } = &mut seats[l];
                        let drawn = nn_mut(agent).remember(&t, agent_rng).expect("a replaying learner");
                        for (p, &i) in picks.iter_mut().zip(drawn) {
                            p[l] = i;
                        }
                    }
                    // Each learning lane's k-th sample of its minibatch, from its own buffer.
                    let sample = |p: &[usize; WIDTH]| -> [Option<Transition>; WIDTH] {
                        std::array::from_fn(|l| learning[l].then(|| nn(&seats[l].agent).replayed(p[l])))
                    };
                    // eq. 5's targets of the whole minibatch, before any of its steps.
                    for (p, targets) in picks.iter().zip(&mut replay_targets) {
                        let ts = sample(p);
                        gather(&mut x_next, ts.map(|t| t.map(|t| t.next_state)));
                        let t = target_lanes.as_ref();
                        let max = bootstrap(kernel, kind, &lanes, t, &x_next, (&mut h2, &mut q2, &mut ql));
                        for (l, t) in ts.iter().enumerate() {
                            if let Some(t) = t {
                                targets[l] = td_target(t.reward, gamma, t.terminated, || max[l]);
                            }
                        }
                    }
                    // eq. 4's step toward each, in the minibatch's order.
                    for (p, targets) in picks.iter().zip(&replay_targets) {
                        let ts = sample(p);
                        gather(&mut x, ts.map(|t| t.map(|t| t.state)));
                        forward_lanes(kernel, &lanes, &x, &mut h, &mut q);
                        let k = ts.map(|t| t.map_or(0, |t| t.action));
                        let error = std::array::from_fn(|l| targets[l] - q[k[l]].get(l));
                        backprop_lanes(kernel, &mut lanes, &x, &h, k, F64x8::from_array(error), lr, mask);
                    }
                }
            }
            for l in (0..n).filter_map(learners) {
                if nn_mut(&mut seats[l].agent).count_update() {
                    target_lanes
                        .as_mut()
                        .expect("a sync is due only with a target network")
                        .copy_lane(l, &lanes);
                }
            }
        }
        #[cfg(test)]
        tests::count_step(allocated_before, &episodes, &stepped);
        for l in 0..n {
            let Some(s) = stepped[l].take() else { continue };
            let e = episodes[l].as_mut().expect("a stepped lane runs");
            match s.end {
                None => std::mem::swap(&mut e.s, &mut e.s_next),
                Some(result) => {
                    let result = *result;
                    let e = episodes[l].take().expect("a stepped lane runs");
                    let finite =
                        lanes.lane_is_finite(l) && target_lanes.as_ref().is_none_or(|t| t.lane_is_finite(l));
                    let next = seats[l].after(plan, e.kind, e.epoch, result, e.trace, finite, progress);
                    episodes[l] = begin(plan, &mut seats[l], next);
                    // The new episode's movers are not the walk's slots'.
                    slots.invalidate();
                }
            }
        }
    }
    seats
        .into_iter()
        .enumerate()
        .map(|(l, mut seat)| {
            let q = nn_mut(&mut seat.agent);
            q.set_net(lanes.lane(l));
            if let Some(t) = &target_lanes {
                q.set_target_net(t.lane(l));
            }
            seat.finish(plan)
        })
        .collect()
}

/// The learner's network, of a seat of a laneable plan.
fn nn(agent: &Learner) -> &NnQ {
    match agent {
        Learner::Nn(q) => q,
        Learner::Tabular(_) => unreachable!("a laneable plan's learner is a network"),
    }
}

/// [`nn`], mutable.
fn nn_mut(agent: &mut Learner) -> &mut NnQ {
    match agent {
        Learner::Nn(q) => q,
        Learner::Tabular(_) => unreachable!("a laneable plan's learner is a network"),
    }
}

/// max_{a'} Q(s', a') of eq. 5 in every lane, `x` holding each lane's s', as `NnQ` bootstraps
/// (`kind`): the greedy value of the online network, or of the target network, or (double Q)
/// the target network's value of the online network's greedy action. `h` and `q` are laned
/// scratch, `ql` one lane's Q-values.
fn bootstrap(
    kernel: Kernel,
    kind: BootstrapKind,
    online: &Mlp<F64x8>,
    target: Option<&Mlp<F64x8>>,
    x: &[F64x8],
    (h, q, ql): (&mut [F64x8], &mut [F64x8], &mut [f64]),
) -> [f64; WIDTH] {
    let target = || target.expect("only a learner with a target network bootstraps from one");
    let picks = if kind == BootstrapKind::Target { target() } else { online };
    forward_lanes(kernel, picks, x, h, q);
    if kind != BootstrapKind::Double {
        // The greatest value in every lane at once: `greedy`'s value, as a strict comparison
        // keeps the first of equal values (and a NaN never replaces the best so far).
        let mut best = q[0];
        for &v in &q[1..] {
            best = F64x8::select(v.gt(best), v, best);
        }
        return best.to_array();
    }
    let best: [usize; WIDTH] = std::array::from_fn(|l| {
        lane_values(q, l, ql);
        greedy(ql)
    });
    forward_lanes(kernel, target(), x, h, q);
    std::array::from_fn(|l| q[best[l]].get(l))
}

/// Starts the seat's episode `next` (reset, first observation, trace), or `None` when the seat
/// has no more episodes.
fn begin(plan: &Plan, seat: &mut Seat, next: Next) -> Option<Episode> {
    let Next::Episode(kind, epoch) = next else { return None };
    let mut trace = seat.before(plan, kind, epoch);
    let rule = exploration(plan, kind, epoch);
    let (env, _, _, reset_rng) = seat.parts(rule);
    env.reset(reset_rng);
    if let Some(t) = trace.as_mut() {
        begin_trace(t, env);
    }
    let mut s = vec![0.0; env.obs_dim()];
    env.observe(&mut s);
    let walks = env.walks_in(&plan.env);
    Some(Episode { kind, epoch, rule, trace, walks, s_next: s.clone(), s, ret: 0.0 })
}

/// What a lane chose this step.
enum Chosen {
    /// Its Q-values were not finite: the episode ends here, diverged.
    Diverged(Diverged),
    /// It acts.
    Act(Act),
}

/// A lane's choice and action, and what its trace keeps of the step before it is taken.
struct Act {
    choice: usize,
    action: usize,
    /// With a trace: the sonar before the step, the Q-values and the probabilities.
    /// Boxed, so that the lanes' choices, moved every step, stay small.
    seen: Option<Box<Seen>>,
}

/// What a trace keeps of a step before it is taken: the sonar, the Q-values, the probabilities.
type Seen = (Vec<f64>, Vec<f64>, Vec<f64>);

/// Step 2 of one lane, on its Q-values `q`: the choice (from `probs` when `laned`, eq. 1
/// already computed across the lanes) and the action (through the behaviours when the plan has
/// them).
fn choose(
    seat: &mut Seat,
    e: &mut Episode,
    q: &[f64],
    probs: &mut [f64],
    laned: bool,
    behaviours: Option<&crate::agent::behaviour::BehaviourSet>,
    turns: &[f64],
) -> Chosen {
    let (env, _, mut mode, _) = seat.parts(e.rule);
    if !q.iter().all(|v| v.is_finite()) {
        return Chosen::Diverged(Diverged { step: env.steps() });
    }
    let sonar = e.trace.as_ref().map(|_| env.sonar().to_vec());
    let choice = if laned { mode.draw(q, probs) } else { mode.choose(q, probs) };
    let seen = sonar.map(|sonar| Box::new((sonar, q.to_vec(), probs.to_vec())));
    let action = match behaviours {
        None => choice,
        Some(b) => b.action(choice, &env.percepts(), turns, mode.rng()),
    };
    Chosen::Act(Act { choice, action, seen })
}

/// Step 3's environment step of every lane that acts: the lanes whose environments walk in the
/// plan's world (`sim::walk`) side by side, the others one by one.
fn step_envs(
    seats: &mut [Seat],
    episodes: &[Option<Episode>],
    chosen: &[Option<Chosen>],
    slots: &mut Slots,
) -> [Option<StepResult>; WIDTH] {
    let mut results = [None; WIDTH];
    let (mut walking, mut n) = ([0; WIDTH], 0);
    // Each lane's environment and action when it walks with the others (no allocation per step).
    let mut together: [Option<(&mut Env, usize)>; WIDTH] = std::array::from_fn(|_| None);
    for (l, (seat, e)) in seats.iter_mut().zip(episodes).enumerate() {
        let (Some(e), Some(Chosen::Act(act))) = (e, &chosen[l]) else { continue };
        if e.walks {
            (walking[n], together[n]) = (l, Some((&mut seat.env, act.action)));
            n += 1;
        } else {
            results[l] = Some(seat.env.step(act.action));
        }
    }
    slots.walking(&walking[..n]);
    for (&l, result) in walking[..n].iter().zip(step_lanes(together.into_iter().flatten(), slots)) {
        results[l] = result;
    }
    results
}

/// Step 3's rest for one lane, after its environment's step `result`: the next observation, the
/// return, the trace and the episode's end. The learning is the caller's, across the lanes.
fn finish(seat: &mut Seat, e: &mut Episode, act: Act, result: StepResult) -> Stepped {
    let env = &mut seat.env;
    env.observe(&mut e.s_next);
    e.ret += result.reward;
    if let (Some(t), Some((sonar, q, probs))) = (e.trace.as_mut(), act.seen.map(|s| *s)) {
        record_step(t, env, sonar, (q, probs), act.choice, act.action, result.terms);
    }
    let end = result.outcome.map(|outcome| Box::new(Ok(finished(env, e.ret, outcome, result.collided_with))));
    Stepped { choice: act.choice, reward: result.reward, terminated: result.terminated, end }
}

/// Lane `l` of the laned values `v`, into `out`.
fn lane_values(v: &[F64x8], l: usize, out: &mut [f64]) {
    for (o, x) in out.iter_mut().zip(v) {
        *o = x.get(l);
    }
}

/// The running lanes' `field` (a state), lane by lane, for [`gather`].
fn running<'a>(
    episodes: &'a [Option<Episode>],
    field: impl Fn(&'a Episode) -> &'a Vec<f64>,
) -> [Option<&'a [f64]>; WIDTH] {
    std::array::from_fn(|l| episodes.get(l).and_then(Option::as_ref).map(|e| &field(e)[..]))
}

/// The lanes' states `rows` side by side into `x`; a lane without one holds zeros.
fn gather(x: &mut [F64x8], rows: [Option<&[f64]>; WIDTH]) {
    for (i, xi) in x.iter_mut().enumerate() {
        *xi = F64x8::from_array(std::array::from_fn(|l| rows[l].map_or(0.0, |r| r[i])));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    pub(super) use crate::allocations::so_far;
    use crate::experiment::spec::{load, Overrides};
    use std::cell::Cell;

    thread_local! {
        /// The driver's steps counted on this thread, and their allocations.
        static STEPS: Cell<(u64, u64)> = const { Cell::new((0, 0)) };
    }

    /// Counts one step of the driver's loop, from choosing to learning, that `allocated_before`
    /// began: when no lane records its episode step by step (a trace allocates by design) and
    /// no lane's episode ends in it (an episode's end and the next one's start allocate).
    pub(super) fn count_step(
        allocated_before: u64,
        episodes: &[Option<Episode>],
        stepped: &[Option<Stepped>],
    ) {
        let allocated = so_far() - allocated_before;
        let traced = episodes.iter().flatten().any(|e| e.trace.is_some());
        let ending = stepped.iter().flatten().any(|s| s.end.is_some());
        if !traced && !ending {
            STEPS.with(|c| {
                let (steps, allocations) = c.get();
                c.set((steps + 1, allocations + allocated));
            });
        }
    }

    /// ARCHITECTURE's "no allocation per step", for the driver itself: eight seeds of fig8 and
    /// of fig7 (quick) trained in lanes, from the choice to the learning, allocate nothing in a
    /// step that neither traces nor ends an episode. Fails with the sonar read into a new buffer
    /// when only the reward asks for it (fig8's observation does not show it; checked).
    #[test]
    fn the_driver_allocates_nothing_per_step() {
        for id in ["fig8", "fig7"] {
            let path =
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("experiments/{id}.toml"));
            let plan = load(&path, &Overrides { quick: true, seeds: Some(9) }).unwrap();
            STEPS.with(|c| c.set((0, 0)));
            train_seeds(&plan, &[1, 2, 3, 4, 5, 6, 7, 8], &|| ());
            let (steps, allocations) = STEPS.with(Cell::get);
            assert!(steps > 1000, "{id}: {steps} steps counted");
            assert_eq!(allocations, 0, "{id}: allocations in {steps} steps");
        }
    }
}
