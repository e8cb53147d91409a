//! The sonar ring: cones mounted on the robot's rim that report the nearest echo.
//!
//! The paper's robot carries six sonar transducers on its front (§II.A, Fig. 2) whose readings
//! d_rs = {d_rs1, …, d_rs6} tell it how far the static obstacles are; they feed eq. 8 and the
//! network's input. Here each transducer is a [`Cone`] whose reading is the distance from its
//! apex to the nearest wall or obstacle surface inside the cone. Moving obstacles are not echoed
//! (the camera sees those).

use super::geometry::{Cone, V2};
use super::robot::Pose;
use super::world::World;
use crate::lane::{F64x8, Kernel, Lane, WIDTH};

/// Sonar geometry, validated by the experiment plan (not by [`Sonar::new`]). Angles in radians,
/// relative to the robot's heading (robot frame); distances in metres.
///
/// ```
/// use qavoid::sim::geometry::{Arena, V2};
/// use qavoid::sim::robot::Pose;
/// use qavoid::sim::sonar::Sonar;
/// use qavoid::sim::world::World;
///
/// // Two beams, straight ahead and 90° to the left, 15° half-width, 0.1–6 m, on a 0.15 m rim.
/// let sonar = Sonar::new(vec![0.0, std::f64::consts::FRAC_PI_2], 15f64.to_radians(), 0.1, 6.0, 0.15);
/// let world = World { arena: Arena { width: 10.0, height: 10.0 }, obstacles: vec![] };
/// // At (5, 8) facing +x: the front transducer sits at (5.15, 8) and faces the right wall
/// // squarely, 10 − 5.15 = 4.85 m away; the left one sits at (5, 8.15), 1.85 m below the top wall.
/// let mut out = [0.0; 2];
/// sonar.read(&world, Pose { pos: V2::new(5.0, 8.0), heading: 0.0 }, &mut out);
/// assert!((out[0] - 4.85).abs() < 1e-12 && (out[1] - 1.85).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Sonar {
    /// Heading of each transducer's beam axis relative to the robot's heading (rad, positive =
    /// left). Readings come out in this order.
    pub headings: Vec<f64>,
    /// Half of the beam's full opening angle (rad); the same for every transducer. Expected in
    /// (0, π/2) (see [`Cone`]).
    pub half_width: f64,
    /// Readings below this (m) are reported as this (the transducer's blind zone).
    pub min_range: f64,
    /// No echo within this range (m) reads as this; nearer echoes are clamped to at most it.
    pub max_range: f64,
    /// Distance (m) of the transducers from the robot's centre (they sit on the rim): the beam
    /// of heading h starts at `pos + mount_radius·(cos(θ+h), sin(θ+h))`, θ the robot's heading.
    pub mount_radius: f64,
    /// (cos, sin) of each heading and of the half width: a reading then needs one sine and
    /// cosine (of the robot's heading), not one per beam.
    trig: Vec<(f64, f64)>,
    half_trig: (f64, f64),
    /// (cos, sin) of the half-angle of the ring's wedge: the cone from the robot's centre,
    /// around its heading, that holds every beam ([`Sonar::wedge`]); `None` when that half-angle
    /// is not below 90° (a ring reaching sideways or back), or the half width or the mount
    /// radius is negative (the wedge's argument needs both ≥ 0), and then nothing is skipped.
    wedge_trig: Option<(f64, f64)>,
}

impl Sonar {
    /// A sonar ring with the given transducer `headings` (rad, robot frame), beam `half_width`
    /// (rad), `min_range` and `max_range` (m) and `mount_radius` (m); precomputes the cosine and
    /// sine of every heading and of the half-width. Checks nothing: [`Sonar::read`] panics later
    /// if `min_range > max_range`.
    pub fn new(
        headings: Vec<f64>,
        half_width: f64,
        min_range: f64,
        max_range: f64,
        mount_radius: f64,
    ) -> Self {
        let cs = |a: f64| {
            let (s, c) = crate::num::sin_cos(a);
            (c, s)
        };
        let wedge = Sonar::wedge(&headings, half_width);
        Sonar {
            trig: headings.iter().map(|&h| cs(h)).collect(),
            half_trig: cs(half_width),
            wedge_trig: (wedge < std::f64::consts::FRAC_PI_2 - WEDGE_SLACK
                && half_width >= 0.0
                && mount_radius >= 0.0)
                .then(|| cs(wedge)),
            headings,
            half_width,
            min_range,
            max_range,
            mount_radius,
        }
    }

    /// The half-angle (rad) of the ring's wedge: the largest |heading| (wrapped to [0, π]) plus
    /// the half width, plus a slack of 1e-6 rad. Every beam lies in the wedge of this half-angle
    /// at the robot's centre around its heading, when it is below 90°: a point a beam sees is
    /// its apex, `mount_radius` out along its axis, plus a distance along a direction of its
    /// cone; both directions are within the half-angle of the heading, and a sum of two vectors
    /// of a wedge narrower than a half-plane stays in it. So an obstacle outside the wedge
    /// (`World::beside`) is echoed by no beam, and the reading skips it.
    fn wedge(headings: &[f64], half_width: f64) -> f64 {
        let widest = headings.iter().map(|&h| super::geometry::wrap_angle(h).abs()).fold(0.0, f64::max);
        widest + half_width + WEDGE_SLACK
    }

    /// Writes one range per transducer into `out` (length = number of transducers, in the order
    /// of `headings`): the distance (m) from the transducer (on the rim, see `mount_radius`) to the
    /// nearest wall or static obstacle surface inside its cone, clamped to
    /// `[min_range, max_range]`; `max_range` when nothing is nearer. `pose` is in the world frame.
    /// Allocates nothing.
    ///
    /// # Panics
    ///
    /// If `min_range > max_range` or either is NaN (`f64::clamp`). A wrong `out` length is caught
    /// only by a `debug_assert!`: in release builds the extra slots (or transducers) are skipped.
    pub fn read(&self, world: &World, pose: Pose, out: &mut [f64]) {
        self.read_facing(world, pose, V2::from_angle(pose.heading), out);
    }

    /// [`Sonar::read`] with `facing`, the unit vector of `pose.heading` (`V2::from_angle`),
    /// known already (the environment keeps it with the pose).
    pub(crate) fn read_facing(&self, world: &World, pose: Pose, facing: V2, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.headings.len());
        read_with(Kernel::current(), self, world, pose.pos, facing, out);
    }
}

/// The slack (rad) of the ring's wedge beyond its beams ([`Sonar::wedge`]), for the rounding of
/// the beams' directions; far beyond it, far below any beam width.
const WEDGE_SLACK: f64 = 1e-6;

// The reading compiled for AVX-512, AVX2 and the baseline: the same bits from each.
crate::lane::dispatch_kernels! {
    fn read_with(sonar: &Sonar, world: &World, pos: V2, facing: V2, out: &mut [f64]) => read_lanes;
}

/// [`Sonar::read`] up to eight beams at a time, one per lane of an [`F64x8`] (a ring of six
/// fills six lanes; the spare lanes repeat the first beam and are dropped). Each lane computes
/// what a one-beam scalar query would: the beam's axis, its apex on the rim, the cone, and the
/// world's nearest echo below the maximum range. The obstacles beside the ring's wedge, which no
/// beam can echo, are skipped (`World::beside`).
#[inline(always)]
fn read_lanes(sonar: &Sonar, world: &World, pos: V2, facing: V2, out: &mut [f64]) {
    let unseen = sonar.wedge_trig.map_or(0, |(c, s)| world.beside(&Cone::with_trig(pos, facing, c, s)));
    let (fx, fy) = (F64x8::splat(facing.x), F64x8::splat(facing.y));
    let (cos_half, sin_half) = (F64x8::splat(sonar.half_trig.0), F64x8::splat(sonar.half_trig.1));
    let max_range = F64x8::splat(sonar.max_range);
    for (out, trig) in out.chunks_mut(WIDTH).zip(sonar.trig.chunks(WIDTH)) {
        let (mut c, mut s) = ([trig[0].0; WIDTH], [trig[0].1; WIDTH]);
        for (k, &(ck, sk)) in trig.iter().enumerate() {
            (c[k], s[k]) = (ck, sk);
        }
        let (c, s) = (F64x8::from_array(c), F64x8::from_array(s));
        // The beam's axis: the robot's heading rotated by the transducer's heading.
        let axis = V2::new(fx * c - fy * s, fx * s + fy * c);
        let apex = V2::splat(pos) + axis * F64x8::splat(sonar.mount_radius);
        let cone = Cone::with_trig(apex, axis, cos_half, sin_half);
        let hit = world.cone_below_in(&cone, max_range, unseen);
        let ranges = F64x8::select(hit.hit, hit.t, max_range).to_array();
        for (r, hit) in out.iter_mut().zip(ranges) {
            *r = hit.clamp(sonar.min_range, sonar.max_range);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::{Arena, Shape};

    fn sonar() -> Sonar {
        Sonar::new(
            [50.0f64, 30.0, 10.0, -10.0, -30.0, -50.0].iter().map(|d| d.to_radians()).collect(),
            15f64.to_radians(),
            0.1,
            5.0,
            0.15,
        )
    }

    #[test]
    fn ring_reads_a_circle_ahead_and_the_walls() {
        // Robot at (2, 5) facing +x in a 20 × 10 arena; circle r = 0.5 at (4, 5).
        let world = World {
            arena: Arena { width: 20.0, height: 10.0 },
            obstacles: vec![Shape::Circle { center: V2::new(4.0, 5.0), radius: 0.5 }],
        };
        let pose = Pose { pos: V2::new(2.0, 5.0), heading: 0.0 };
        let mut out = [0.0; 6];
        sonar().read(&world, pose, &mut out);
        // ±10° transducers: apex at 0.15 (cos 10°, ±sin 10°) from the centre; the circle centre
        // lies inside their cones ([−5°, 25°] contains the direction to (4, 5)), so the reading is
        // |centre − apex| − r.
        let apex = V2::new(2.0, 5.0) + V2::from_angle(10f64.to_radians()) * 0.15;
        let expected = (V2::new(4.0, 5.0) - apex).norm() - 0.5;
        assert!((out[2] - expected).abs() < 1e-12 && (out[3] - expected).abs() < 1e-12);
        assert!((expected - 1.3525).abs() < 1e-3, "{expected}");
        // ±50° transducers see nothing within 5 m but the walls: the left one's cone spans
        // [35°, 65°]; the top wall is 5 − 0.15 sin 50° = 4.8851 away, its perpendicular is
        // outside the cone, so along the 65° edge: 4.8851 / sin 65° = 5.390 > 5 → max range.
        assert_eq!(out[0], 5.0);
        assert_eq!(out[5], 5.0);
    }

    /// The lanes' reading equals the scalar query beam by beam, bit for bit, at every kernel
    /// level: random rings (1 to 11 beams, so one or two lane chunks), boxes and discs, and
    /// poses anywhere in the arena, touching walls and inside obstacles included. Half the rings
    /// face forward within a wedge narrower than 90°, where the reading skips the obstacles
    /// beside it (`World::beside`), as it does for the paper's ring: the scalar queries skip
    /// nothing, so a skip of an obstacle some beam echoes fails the test.
    #[test]
    fn lanes_read_what_the_scalar_query_reads_at_every_kernel() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut skipped, mut narrow) = (0, 0);
        for case in 0..800 {
            let n = rng.random_range(1..12);
            let forward = case % 2 == 0;
            let reach = if forward { 1.2 } else { 3.2 };
            let headings: Vec<f64> = (0..n).map(|_| rng.random_range(-reach..reach)).collect();
            let half = if forward { rng.random_range(0.02..0.35) } else { rng.random_range(0.05..1.5) };
            let sonar = Sonar::new(headings, half, 0.1, rng.random_range(0.5..8.0), 0.15);
            let (w, h) = (rng.random_range(2.0..20.0), rng.random_range(2.0..20.0));
            let mut obstacles = Vec::new();
            for _ in 0..rng.random_range(0..6) {
                let c = V2::new(rng.random_range(0.0..w), rng.random_range(0.0..h));
                obstacles.push(if rng.random_bool(0.5) {
                    Shape::Circle { center: c, radius: rng.random_range(0.05..2.0) }
                } else {
                    let e = V2::new(rng.random_range(0.0..2.0), rng.random_range(0.0..2.0));
                    Shape::Rect { min: c, max: c + e }
                });
            }
            let world = World { arena: Arena { width: w, height: h }, obstacles };
            // Some poses on or just outside the walls.
            let pos = V2::new(rng.random_range(-0.2..w + 0.2), rng.random_range(-0.2..h + 0.2));
            let pose = Pose { pos, heading: rng.random_range(-3.2..3.2) };
            let facing = V2::from_angle(pose.heading);
            if let Some((c, s)) = sonar.wedge_trig {
                narrow += 1;
                skipped += world.beside(&Cone::with_trig(pos, facing, c, s)).count_ones();
            }
            let scalar: Vec<f64> = sonar
                .trig
                .iter()
                .map(|&(c, s)| {
                    let axis = V2::new(facing.x * c - facing.y * s, facing.x * s + facing.y * c);
                    let cone = Cone::with_trig(
                        pos + axis * sonar.mount_radius,
                        axis,
                        sonar.half_trig.0,
                        sonar.half_trig.1,
                    );
                    let hit = world.cone_below(&cone, sonar.max_range).unwrap_or(sonar.max_range);
                    hit.clamp(sonar.min_range, sonar.max_range)
                })
                .collect();
            for kernel in Kernel::available() {
                let mut lanes = vec![0.0; n];
                read_with(kernel, &sonar, &world, pose.pos, V2::from_angle(pose.heading), &mut lanes);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&lanes), bits(&scalar), "case {case}, {kernel:?}: {lanes:?} vs {scalar:?}");
            }
        }
        // The skip ran, and often.
        assert!(narrow > 200 && skipped > 200, "{narrow} narrow rings, {skipped} obstacles skipped");
    }

    /// The paper's ring of six (±50°, 30° beams) reaches 65° to each side: a disc just beyond
    /// that, or behind the robot, is skipped; one just inside it is not, and a beam echoes it.
    #[test]
    fn the_wedge_skips_what_no_beam_can_echo() {
        let ring = sonar();
        assert!((Sonar::wedge(&ring.headings, ring.half_width) - 65f64.to_radians()).abs() < 1e-5);
        let at = |deg: f64, radius: f64| -> World {
            let c = V2::from_angle(deg.to_radians()) * 3.0 + V2::new(10.0, 10.0);
            World {
                arena: Arena { width: 20.0, height: 20.0 },
                obstacles: vec![Shape::Circle { center: c, radius }],
            }
        };
        let pose = Pose { pos: V2::new(10.0, 10.0), heading: 0.0 };
        let (c, s) = ring.wedge_trig.expect("the paper's ring is narrower than 90°");
        let wedge = Cone::with_trig(pose.pos, V2::new(1.0, 0.0), c, s);
        // A disc of radius 0.2 at 3 m subtends asin(0.2 / 3) = 3.82°.
        for (deg, skipped) in
            [(70.0, true), (-70.0, true), (180.0, true), (67.0, false), (-67.0, false), (0.0, false)]
        {
            let world = at(deg, 0.2);
            assert_eq!(world.beside(&wedge) == 1, skipped, "disc at {deg}°");
        }
        // At 67° the disc reaches into the 65° edge of the outermost beam, which echoes it.
        let mut out = [0.0; 6];
        ring.read(&at(67.0, 0.2), pose, &mut out);
        assert!(out[0] < 3.0, "{out:?}");
    }

    #[test]
    fn blind_zone_and_max_range_clamp() {
        let world = World { arena: Arena { width: 100.0, height: 100.0 }, obstacles: vec![] };
        let mut out = [0.0; 6];
        sonar().read(&world, Pose { pos: V2::new(50.0, 50.0), heading: 0.3 }, &mut out);
        assert!(out.iter().all(|&r| r == 5.0));
        // Touching the wall: the rim transducer is at the wall, reading clamps to 0.1.
        sonar().read(&world, Pose { pos: V2::new(99.85, 50.0), heading: 0.0 }, &mut out);
        assert_eq!(out[2], 0.1);
    }
}
