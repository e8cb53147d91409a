//! Q maps: a picture of what a trained network does. Over a grid of robot positions in the arena
//! and a few headings, the greedy choice (action or behaviour) and max_a Q(s, a), with s the
//! observation the robot would have there. One batched forward pass per heading (faer).

use super::log::{EpisodeKind, QMap, SeedLog};
use super::spec::Plan;
use crate::agent::batch::BatchMlp;
use crate::agent::explore::greedy;
use crate::agent::Learner;
use crate::sim::env::Env;
use crate::sim::geometry::V2;
use crate::sim::robot::Pose;

/// Cells along the arena's longer side; the other side gets as many square cells as fit.
pub(crate) const CELLS: usize = 256;
/// Headings drawn, relative to the start heading (degrees).
pub const HEADINGS_DEG: [f64; 4] = [0.0, 90.0, 180.0, 270.0];

/// Where the movers are frozen in the maps: the episode phases and the time (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frozen<'a> {
    /// Each mover's phase (s), as in the episode the moment comes from.
    pub phases: &'a [f64],
    /// Simulated time into that episode (s); a mover stands where it is at `time + phase`.
    pub time: f64,
}

/// The moment the maps freeze the movers at: the seed's final greedy evaluation, at its closest
/// approach to a mover (time 0 without movers). With a crossing family, whose evaluations each
/// meet another encounter, the family's nominal crossing (the plan's own mover) as it passes the
/// crossing point.
pub fn frozen_moment(plan: &Plan, log: &SeedLog) -> (Vec<f64>, f64) {
    if plan.crossing.is_some() {
        let m = &plan.env.movers[0];
        return (vec![m.phase_offset], -m.phase_offset);
    }
    match log.trace(EpisodeKind::Eval, plan.epochs) {
        Some(t) => (t.trace.phases.clone(), t.stats.closest_moving.map_or(0.0, |c| c.0)),
        None => (vec![0.0; plan.env.movers.len()], 0.0),
    }
}

/// Where each mover is at [`frozen_moment`] of seed 0's log (world frame, m): what the Q-map
/// figure draws over the maps.
pub(crate) fn frozen_movers(plan: &Plan, seed0: &SeedLog) -> Vec<V2> {
    let env = &plan.env;
    let (phases, time) = frozen_moment(plan, seed0);
    env.movers.iter().zip(&phases).map(|(m, phase)| m.state(&env.world.arena, time + phase).pos).collect()
}

/// The Q maps of `agent` on the plan's own layout, one per heading of [`HEADINGS_DEG`].
pub fn compute(plan: &Plan, agent: &mut Learner, frozen: Frozen) -> Vec<QMap> {
    let arena = plan.env.world.arena;
    let cell = arena.width.max(arena.height) / CELLS as f64;
    let (nx, ny) = ((arena.width / cell).round() as usize, (arena.height / cell).round() as usize);
    let mut env = Env::new(plan.env.clone());
    env.reset_with_phases(frozen.phases);
    let dim = env.obs_dim();
    let radius = plan.env.robot.radius;
    let mut batch = match agent {
        Learner::Nn(q) => Some(BatchMlp::<f64>::from_mlp(q.net())),
        Learner::Tabular(_) => None,
    };
    HEADINGS_DEG
        .iter()
        .map(|&deg| {
            let heading = plan.env.start.heading + deg.to_radians();
            // Observations of every free cell, row-major, and where each goes.
            let mut states = Vec::with_capacity(nx * ny * dim);
            let mut cells = Vec::with_capacity(nx * ny);
            let mut obs = vec![0.0; dim];
            for j in 0..ny {
                for i in 0..nx {
                    let pos = crate::sim::geometry::V2::new((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                    if plan.env.world.collides(pos, radius) {
                        continue;
                    }
                    env.place(Pose { pos, heading }, frozen.time);
                    env.observe(&mut obs);
                    states.extend_from_slice(&obs);
                    cells.push(j * nx + i);
                }
            }
            let n = cells.len();
            let mut best = vec![0usize; n];
            let mut max_q = vec![0.0; n];
            match (&mut batch, &mut *agent) {
                (Some(b), _) => b.greedy_and_max(&states, n, &mut best, &mut max_q),
                (None, a) => {
                    for (k, s) in states.chunks(dim).enumerate() {
                        let q = a.q_values(s);
                        best[k] = greedy(q);
                        max_q[k] = q[best[k]];
                    }
                }
            }
            let mut map =
                QMap { heading, nx, ny, greedy: vec![f64::NAN; nx * ny], max_q: vec![f64::NAN; nx * ny] };
            for (k, &c) in cells.iter().enumerate() {
                map.greedy[c] = best[k] as f64;
                map.max_q[c] = max_q[k];
            }
            map
        })
        .collect()
}

#[cfg(test)]
mod tests {
    /// A Q map's greedy cells travel as one byte each and come back exactly, the masked ones
    /// as NaN.
    #[test]
    fn q_maps_round_trip() {
        use crate::experiment::log::QMap;
        use crate::work::store::{decode, encode};
        use crate::work::UnitKey;
        let map = QMap {
            heading: 0.5,
            nx: 2,
            ny: 2,
            greedy: vec![0.0, f64::NAN, 6.0, 3.0],
            max_q: vec![0.25, f64::NAN, -1.0, 2.0],
        };
        let key = UnitKey { fingerprint: 1, seed: 0 };
        let back: QMap = decode(&encode(1, &key, &map).unwrap(), 1, &key).unwrap();
        assert_eq!((back.nx, back.ny, back.heading), (2, 2, 0.5));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.greedy), bits(&[0.0, f64::NAN, 6.0, 3.0]));
        assert_eq!(bits(&back.max_q), bits(&map.max_q));
        let bad = QMap { greedy: vec![300.0, 0.0, 0.0, 0.0], ..map };
        assert!(encode(1, &key, &bad).is_err(), "a choice that does not fit a byte is refused");
    }
}
