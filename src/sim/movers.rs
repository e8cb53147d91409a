//! The movers of one episode, and their gap to the robot during a walk: written once over
//! [`Lane`], so that a walk in lanes (`sim::walk::step_lanes`) asks up to eight environments'
//! movers side by side, each lane rounding as its environment alone does.
//!
//! A walk asks, after each substep: bring a due encounter (and its ghost) into view, then the
//! smallest gap between the robot's disc and any mover's ([`nearest_disc`], the first of
//! equals), then record the episode's closest approach ([`Approach::record`]). Alone, the
//! movers are a list; in lanes, the k-th mover of every lane is one slot, its position in
//! lanes for a straight track ([`straight_at`]) and asked lane by lane otherwise.

use super::crossing::Crossing;
use super::env::{EnvConfig, RobotConfig, SeenMover};
use super::geometry::{Arena, V2};
use super::mover::{straight_at, Mover, MoverState, Straight, Track};
use super::robot::Pose;
use super::walk::Kin;
use super::world::World;
use crate::lane::{F64x8, Lane, Mask, M8, WIDTH};

/// A set of movers during an episode: some there from the start (at their phases), and perhaps
/// a course-aimed crossing that comes into view when its time comes and the robot's course is
/// clear ([`Crossing::course_mover`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct Movers {
    list: Vec<Mover>,
    /// Each mover's [`Track`] in the arena, asked every substep.
    tracks: Vec<Track>,
    phases: Vec<f64>,
    encounter: Option<Crossing>,
    /// Whether the encounter's mover has come into view (it is then the last of `list`).
    launched: bool,
}

impl Movers {
    /// Back to the episode's start: `fixed` at `phases` in `arena`, the encounter not yet in
    /// view. Reuses the buffers.
    pub(crate) fn restart(
        &mut self,
        fixed: &[Mover],
        phases: &[f64],
        encounter: Option<Crossing>,
        arena: &Arena,
    ) {
        self.list.clear();
        self.list.extend_from_slice(fixed);
        self.tracks.clear();
        self.tracks.extend(fixed.iter().map(|m| m.track(arena)));
        self.phases.clear();
        self.phases.extend_from_slice(phases);
        self.encounter = encounter;
        self.launched = false;
    }

    /// The movers in view, and their phases (s).
    pub(crate) fn list(&self) -> (&[Mover], &[f64]) {
        (&self.list, &self.phases)
    }

    /// From when (s of episode time) the encounter may come into view; infinite once it is in
    /// view, or without one.
    fn due_from(&self) -> f64 {
        match self.encounter {
            Some(c) if !self.launched => c.at,
            _ => f64::INFINITY,
        }
    }

    /// Brings the encounter's mover into view when its time has come and it can be aimed.
    pub(crate) fn launch_if_due(&mut self, pose: Pose, robot: &RobotConfig, time: f64, world: &World) {
        let Some(c) = self.encounter.filter(|c| !self.launched && time >= c.at) else { return };
        if let Some(m) = c.course_mover(pose, robot.speed, robot.radius, time, world) {
            self.phases.push(m.phase_offset);
            self.tracks.push(m.track(&world.arena));
            self.list.push(m);
            self.launched = true;
        }
    }

    /// Mover `i`'s state at episode time `time`.
    pub(crate) fn state(&self, i: usize, time: f64) -> MoverState {
        self.tracks[i].state(time + self.phases[i])
    }

    /// `self.state(i, time).pos`, without the heading.
    fn position(&self, i: usize, time: f64) -> V2 {
        self.tracks[i].position(time + self.phases[i])
    }

    /// The gap to the movers from `kin` (infinite without movers), recorded in `approach`.
    fn track_gap(&self, kin: &Kin, robot_radius: f64, approach: &mut Approach) -> f64 {
        let disc = |i: usize| (true, self.position(i, kin.time), self.list[i].radius);
        let (gap, at, any) = nearest_disc(kin.pos, robot_radius, self.list.len(), disc);
        approach.record(true, any, gap, kin, at);
        gap
    }

    /// The nearest by centre distance from `pose` (the first of equals), as the camera sees it;
    /// its bearing NaN unless `bearing` ([`SeenMover::of`]).
    pub(crate) fn nearest(&self, pose: Pose, time: f64, bearing: bool) -> Option<SeenMover> {
        // By index, not `min_by` over an iterator, whose fold the compiler called out of line
        // with the running minimum in memory: a third of the search's time with one mover.
        let mut nearest: Option<(usize, MoverState, f64)> = None;
        for i in 0..self.list.len() {
            let st = self.state(i, time);
            let d = (st.pos - pose.pos).norm();
            // The first of equals, as `min_by` keeps it: only a smaller distance in
            // `total_cmp`'s order takes its place.
            if nearest.as_ref().is_none_or(|n| d.total_cmp(&n.2).is_lt()) {
                nearest = Some((i, st, d));
            }
        }
        let (i, st, _) = nearest?;
        Some(SeenMover::of(pose, &self.list[i], &st, bearing))
    }
}

/// The smallest gap between the robot's disc (centre `robot`, radius `robot_radius`) and the
/// discs `disc(i)` = (present, centre, radius) for i below `discs`, in the lanes each is present
/// in, with that disc's centre (the first of equals, as `min_by` takes it), and in which lanes
/// any disc was present. The gap is infinite (and the centre NaN) in a lane without one. By
/// surface, not by centre (what collisions and clearances use): a large mover can be nearer by
/// surface than the mover nearest by centre, which the camera sees ([`Movers::nearest`]).
#[inline(always)]
fn nearest_disc<L: Lane>(
    robot: V2<L>,
    robot_radius: L,
    discs: usize,
    disc: impl Fn(usize) -> (L::Mask, V2<L>, L),
) -> (L, V2<L>, L::Mask) {
    let (mut gap, mut at, mut any) =
        (L::splat(f64::INFINITY), V2::splat(V2::new(f64::NAN, f64::NAN)), L::Mask::splat(false));
    // Disc by index, not an iterator: the compiler left the iterator's `next` out of line,
    // compiled for the baseline rather than for the walk's kernel.
    for i in 0..discs {
        let (present, centre, radius) = disc(i);
        let g = (centre - robot).norm() - radius - robot_radius;
        // The gaps are finite, never −0 (a norm less a positive radius): `<` is `total_cmp`'s.
        let nearer = present & g.lt(gap);
        gap = L::select(nearer, g, gap);
        at = V2::select(nearer, centre, at);
        any = any | present;
    }
    (gap, at, any)
}

/// The episode's closest approach to a mover so far, at substep resolution, in lanes or not.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Approach<L: Lane = f64> {
    /// Whether a mover has been in view at a substep (or at the episode's start).
    pub seen: L::Mask,
    /// The smallest gap (m, ≥ 0; infinite until `seen`).
    pub gap: L,
    /// When it happened (s), where the robot's centre was and where the mover's.
    pub time: L,
    pub robot: V2<L>,
    pub mover: V2<L>,
}

impl Approach {
    /// Before any mover is seen.
    pub(crate) fn none() -> Self {
        let nan = V2::new(f64::NAN, f64::NAN);
        Approach { seen: false, gap: f64::INFINITY, time: f64::NAN, robot: nan, mover: nan }
    }

    /// (time, robot position, mover position) once a mover has been seen.
    pub(crate) fn closest(&self) -> Option<(f64, V2, V2)> {
        self.seen.then_some((self.time, self.robot, self.mover))
    }
}

impl<L: Lane> Approach<L> {
    /// Records `gap` (to the mover at `at`, the robot at `kin`) in the lanes `live` where a mover
    /// is in view (`any`): the first, and then each smaller than the smallest so far.
    #[inline(always)]
    fn record(&mut self, live: L::Mask, any: L::Mask, gap: L, kin: &Kin<L>, at: V2<L>) {
        let gap = gap.max(L::splat(0.0));
        let closer = live & any & (!self.seen | gap.lt(self.gap));
        self.seen = self.seen | closer;
        self.gap = L::select(closer, gap, self.gap);
        self.time = L::select(closer, kin.time, self.time);
        self.robot = V2::select(closer, kin.pos, self.robot);
        self.mover = V2::select(closer, at, self.mover);
    }
}

/// One environment's movers during a walk: brought into view when due, and their gap recorded
/// (alone, [`MoverGap::at`]; in lanes, [`LanedGaps`]).
pub(crate) struct MoverGap<'a> {
    pub cfg: &'a EnvConfig,
    pub movers: &'a mut Movers,
    pub ghost: &'a mut Movers,
    pub approach: &'a mut Approach,
}

impl MoverGap<'_> {
    /// Brings a due encounter (and its ghost) into view for the robot at `kin`.
    #[inline(never)]
    fn launch_if_due(&mut self, kin: &Kin) {
        let (pose, cfg) = (Pose { pos: kin.pos, heading: kin.heading }, self.cfg);
        self.movers.launch_if_due(pose, &cfg.robot, kin.time, &cfg.world);
        self.ghost.launch_if_due(pose, &cfg.robot, kin.time, &cfg.world);
    }

    /// The gap (m) between the robot's disc at `kin` and the nearest mover's (infinite without
    /// one), after bringing a due encounter into view; records the episode's closest approach.
    #[inline]
    pub(crate) fn at(&mut self, kin: &Kin) -> f64 {
        if kin.time >= self.due_from() {
            self.launch_if_due(kin);
        }
        // No mover in view: the gap is infinite and nothing is recorded, as `track_gap` finds
        // over no discs (most steps of a static world, or before an encounter is due).
        if self.movers.list.is_empty() {
            return f64::INFINITY;
        }
        self.movers.track_gap(kin, self.cfg.robot.radius, self.approach)
    }

    /// From when (s) an encounter, real or ghost, may come into view.
    fn due_from(&self) -> f64 {
        self.movers.due_from().min(self.ghost.due_from())
    }
}

/// The k-th mover of each lane: a straight track's motion in lanes, and which lanes have one.
#[derive(Clone, Copy, Debug)]
struct Slot {
    /// The lanes with a k-th mover.
    present: M8,
    /// Whether some present lane's track is not straight (its position is then asked alone).
    other: bool,
    /// The straight tracks (zero in the other lanes).
    straight: Straight<F64x8>,
    phase: F64x8,
    radius: F64x8,
}

/// The slots of walks in lanes ([`LanedGaps`]), and each lane's closest approach and due time
/// as the last walk left them, kept by the caller from one walk to the next: a step allocates
/// nothing (a slot holds vectors, whose alignment `malloc` serves slowly), and what the last walk
/// left is used again while it holds: while the same environments walk in the same lanes and no
/// lane's movers changed but in the walk itself (an encounter brought into view rebuilds the
/// slots). The caller says when that ends ([`Slots::walking`], [`Slots::invalidate`]); debug
/// builds check every reuse against what is gathered afresh.
#[derive(Debug, Default)]
pub(crate) struct Slots {
    slots: Vec<Slot>,
    /// The lanes' closest approaches and due times that the last walk wrote back, while they
    /// and `slots` are their environments' now (`None`: both are gathered again).
    kept: Option<(Approach<F64x8>, F64x8)>,
    /// Who walks in each lane (the caller's numbers, `usize::MAX` past the last), as last said.
    walkers: [usize; WIDTH],
    /// Debug builds' check of a reuse: the kept slots, beside those built afresh.
    checked: Vec<Slot>,
}

impl Slots {
    /// The next walk's lanes hold the walkers `who` (the caller's numbers for its environments,
    /// in lane order): the slots are built again unless they are the last walk's.
    pub(crate) fn walking(&mut self, who: &[usize]) {
        let walkers = std::array::from_fn(|l| who.get(l).copied().unwrap_or(usize::MAX));
        if walkers != self.walkers {
            self.walkers = walkers;
            self.invalidate();
        }
    }

    /// Some walker's movers changed outside a walk (its episode restarted): the slots are built
    /// and the lanes' records gathered again.
    pub(crate) fn invalidate(&mut self) {
        self.kept = None;
    }
}

/// Each lane's closest approach so far and due time ([`MoverGap::due_from`]), field by field in
/// one pass (the lanes past the last: not seen, NaN, never due).
fn records(lanes: &[Option<MoverGap<'_>>; WIDTH]) -> (Approach<F64x8>, F64x8) {
    let mut seen = [false; WIDTH];
    let mut f = [[f64::NAN; WIDTH]; 6];
    let mut due = [f64::INFINITY; WIDTH];
    for (l, g) in lanes.iter().enumerate() {
        let Some(g) = g else { continue };
        let a = &*g.approach;
        seen[l] = a.seen;
        [f[0][l], f[1][l], f[2][l], f[3][l], f[4][l], f[5][l]] =
            [a.gap, a.time, a.robot.x, a.robot.y, a.mover.x, a.mover.y];
        due[l] = g.due_from();
    }
    let [gap, time, rx, ry, mx, my] = f.map(F64x8::from_array);
    let approach =
        Approach { seen: M8::from_array(seen), gap, time, robot: V2::new(rx, ry), mover: V2::new(mx, my) };
    (approach, F64x8::from_array(due))
}

/// Whether two sets of lanes hold the same masks and values, bit for bit (debug builds' checks
/// of what [`Slots`] keeps).
fn same_bits<const M: usize, const N: usize>(a: ([M8; M], [F64x8; N]), b: ([M8; M], [F64x8; N])) -> bool {
    let bits =
        |(m, v): ([M8; M], [F64x8; N])| (m.map(M8::to_array), v.map(|x| x.to_array().map(f64::to_bits)));
    bits(a) == bits(b)
}

/// A lanes' [`records`], for [`same_bits`].
fn record_lanes((a, due): &(Approach<F64x8>, F64x8)) -> ([M8; 1], [F64x8; 7]) {
    ([a.seen], [a.gap, a.time, a.robot.x, a.robot.y, a.mover.x, a.mover.y, *due])
}

impl Slot {
    /// The slot's lanes, for [`same_bits`] (whether some track is not straight as a mask).
    fn lanes(&self) -> ([M8; 2], [F64x8; 9]) {
        let s = &self.straight;
        (
            [self.present, M8::splat(self.other)],
            [s.start.x, s.start.y, s.dir.x, s.dir.y, s.min, s.max, s.speed, self.phase, self.radius],
        )
    }
}

/// Up to eight environments' movers during one walk in lanes: [`MoverGap::at`] in every lane
/// side by side. [`LanedGaps::finish`] writes each lane's closest approach back.
pub(crate) struct LanedGaps<'a> {
    lanes: [Option<MoverGap<'a>>; WIDTH],
    slots: &'a mut Slots,
    /// Each lane's [`MoverGap::due_from`].
    due: F64x8,
    robot_radius: F64x8,
    approach: Approach<F64x8>,
}

impl<'a> LanedGaps<'a> {
    /// The movers of `lanes` (the walk's lanes, in order; `None` past the last), sharing their
    /// robot; their slots those in `slots` when they still hold ([`Slots`]), else built there.
    pub(crate) fn new(lanes: [Option<MoverGap<'a>>; WIDTH], slots: &'a mut Slots) -> Self {
        let lead = lanes[0].as_ref().expect("lane 0 walks");
        let robot_radius = F64x8::splat(lead.cfg.robot.radius);
        let kept = slots.kept.take();
        let reused = kept.is_some();
        let (approach, due) = match kept {
            Some(kept) => {
                let fresh = || record_lanes(&records(&lanes));
                debug_assert!(same_bits(record_lanes(&kept), fresh()), "the kept records are out of date");
                kept
            }
            None => records(&lanes),
        };
        let mut gaps = LanedGaps { lanes, slots, due, robot_radius, approach };
        if !reused {
            gaps.build_slots();
        } else if cfg!(debug_assertions) {
            let s = &mut *gaps.slots;
            std::mem::swap(&mut s.slots, &mut s.checked);
            gaps.build_slots();
            let (kept, fresh) = (&gaps.slots.checked, &gaps.slots.slots);
            assert!(
                kept.len() == fresh.len()
                    && kept.iter().zip(fresh).all(|(a, b)| same_bits(a.lanes(), b.lanes())),
                "the kept slots are out of date"
            );
        }
        gaps
    }

    /// The lanes' world (lane 0's: the walk's lanes share it).
    #[inline(always)]
    pub(crate) fn world(&self) -> &World {
        &self.lanes[0].as_ref().expect("lane 0 walks").cfg.world
    }

    /// The slots of every lane's movers now, field by field in one pass over the lanes.
    fn build_slots(&mut self) {
        let k = self.lanes.iter().flatten().map(|g| g.movers.list.len()).max().unwrap_or(0);
        let slots = &mut self.slots.slots;
        slots.clear();
        for i in 0..k {
            let mut present = [false; WIDTH];
            let mut other = false;
            // A straight track's start, direction, travel bounds and speed (zero in the other
            // lanes), then every present mover's phase and radius.
            let mut f = [[0.0; WIDTH]; 9];
            for (l, g) in self.lanes.iter().enumerate() {
                let Some(g) = g.as_ref().filter(|g| i < g.movers.list.len()) else { continue };
                present[l] = true;
                match g.movers.tracks[i].straight() {
                    Some(s) => {
                        [f[0][l], f[1][l], f[2][l], f[3][l], f[4][l], f[5][l], f[6][l]] =
                            [s.start.x, s.start.y, s.dir.x, s.dir.y, s.min, s.max, s.speed];
                    }
                    None => other = true,
                }
                (f[7][l], f[8][l]) = (g.movers.phases[i], g.movers.list[i].radius);
            }
            let [sx, sy, dx, dy, min, max, speed, phase, radius] = f.map(F64x8::from_array);
            let straight = Straight { start: V2::new(sx, sy), dir: V2::new(dx, dy), min, max, speed };
            slots.push(Slot { present: M8::from_array(present), other, straight, phase, radius });
        }
    }

    /// Brings a due encounter into view in each lane `due` (out of line: it is rare), and the
    /// slots up to date.
    #[inline(never)]
    fn launch(&mut self, kin: &Kin<F64x8>, due: M8) {
        let due = due.to_array();
        let mut due_from = self.due.to_array();
        for (l, g) in self.lanes.iter_mut().enumerate() {
            let Some(g) = g.as_mut().filter(|_| due[l]) else { continue };
            g.launch_if_due(&kin.lane(l));
            due_from[l] = g.due_from();
        }
        self.due = F64x8::from_array(due_from);
        self.build_slots();
    }

    /// Slot `i`'s position at the lanes' episode time `time`: in lanes for straight tracks, lane
    /// by lane for the others.
    #[inline(always)]
    fn position(&self, i: usize, time: F64x8) -> V2<F64x8> {
        let slot = &self.slots.slots[i];
        let at = straight_at(&slot.straight, time + slot.phase);
        if !slot.other {
            return at;
        }
        self.others(i, time, at)
    }

    /// [`LanedGaps::position`]'s lanes whose track is not straight.
    #[inline(never)]
    fn others(&self, i: usize, time: F64x8, at: V2<F64x8>) -> V2<F64x8> {
        let (time, mut x, mut y) = (time.to_array(), at.x.to_array(), at.y.to_array());
        for (l, g) in self.lanes.iter().enumerate() {
            let Some(g) = g.as_ref().filter(|g| i < g.movers.list.len()) else { continue };
            if g.movers.tracks[i].straight().is_none() {
                let p = g.movers.position(i, time[l]);
                (x[l], y[l]) = (p.x, p.y);
            }
        }
        V2::new(F64x8::from_array(x), F64x8::from_array(y))
    }

    /// [`MoverGap::at`] in the lanes `live` (the others' gaps are not used, and nothing of
    /// theirs changes).
    #[inline(always)]
    pub(crate) fn at(&mut self, kin: &Kin<F64x8>, live: M8) -> F64x8 {
        let due = live & kin.time.ge(self.due);
        if !(!due).all() {
            self.launch(kin, due);
        }
        let slots = &self.slots.slots;
        let disc = |i: usize| (slots[i].present, self.position(i, kin.time), slots[i].radius);
        let (gap, at, any) = nearest_disc(kin.pos, self.robot_radius, slots.len(), disc);
        self.approach.record(live, any, gap, kin, at);
        gap
    }

    /// Writes each lane's closest approach back to its environment (and keeps it, with the due
    /// times, for the next walk: [`Slots`]).
    pub(crate) fn finish(self) {
        self.slots.kept = Some((self.approach, self.due));
        let a = &self.approach;
        let (seen, gap, time) = (a.seen.to_array(), a.gap.to_array(), a.time.to_array());
        let (rx, ry, mx, my) =
            (a.robot.x.to_array(), a.robot.y.to_array(), a.mover.x.to_array(), a.mover.y.to_array());
        for (l, g) in self.lanes.into_iter().enumerate() {
            let Some(g) = g else { continue };
            *g.approach = Approach {
                seen: seen[l],
                gap: gap[l],
                time: time[l],
                robot: V2::new(rx[l], ry[l]),
                mover: V2::new(mx[l], my[l]),
            };
        }
    }
}
