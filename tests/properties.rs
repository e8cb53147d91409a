//! Property tests (proptest): geometry, kinematics and the config parser on arbitrary input.

mod common;

use std::path::Path;

use proptest::prelude::*;
use qavoid::experiment::spec::{parse, Overrides};
use qavoid::sim::geometry::{Arena, Cone, Shape, V2};
use qavoid::sim::robot::{integrate, wheel_speeds, Pose};
use qavoid::sim::sonar::Sonar;
use qavoid::sim::world::World;

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        (0.5..9.5f64, 0.5..9.5f64, 0.05..2.0f64)
            .prop_map(|(x, y, r)| Shape::Circle { center: V2::new(x, y), radius: r }),
        (0.5..9.0f64, 0.5..9.0f64, 0.05..2.0f64, 0.05..2.0f64)
            .prop_map(|(x, y, w, h)| Shape::Rect { min: V2::new(x, y), max: V2::new(x + w, y + h) }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// A ray never reports a hit behind its origin, and a reported hit lies on the shape.
    #[test]
    fn rays_hit_ahead_on_the_surface(s in shape(), ox in 0.0..10.0f64, oy in 0.0..10.0f64, a in -3.2..3.2f64) {
        let (o, d) = (V2::new(ox, oy), V2::from_angle(a));
        if let Some(t) = s.ray(o, d) {
            prop_assert!(t >= 0.0);
            prop_assert!(s.distance(o + d * t) < 1e-9, "the hit point is on the shape");
        }
        prop_assert!(s.distance(o) >= 0.0, "distances are never negative");
    }

    /// A cone's reading is never more than the minimum of the rays inside it, nor less than
    /// the distance to the shape.
    #[test]
    fn a_cone_reads_no_more_than_its_rays(s in shape(), ox in 0.0..10.0f64, oy in 0.0..10.0f64,
                                          a in -3.2..3.2f64, half in 0.01..1.4f64) {
        let (o, axis) = (V2::new(ox, oy), V2::from_angle(a));
        let cone = s.cone(&Cone::new(o, axis, half));
        for k in 0..=16 {
            let b = a - half + 2.0 * half * f64::from(k) / 16.0;
            if let Some(t) = s.ray(o, V2::from_angle(b)) {
                let c = cone.expect("a ray inside the cone hits, so the cone does");
                prop_assert!(c <= t + 1e-9, "cone {c} > ray {t}");
            }
        }
        if let Some(c) = cone {
            prop_assert!(c >= s.distance(o) - 1e-9);
        }
    }

    /// A sonar reading stays within [min_range, max_range] and never exceeds the straight-line
    /// range to the nearest thing ahead along its axis.
    #[test]
    fn sonar_readings_stay_in_range(shapes in prop::collection::vec(shape(), 0..5),
                                    x in 0.5..9.5f64, y in 0.5..9.5f64, h in -3.2..3.2f64) {
        let world = World { arena: Arena { width: 10.0, height: 10.0 }, obstacles: shapes };
        let sonar = Sonar::new(vec![0.5, 0.1, -0.3], 0.26, 0.1, 5.0, 0.15);
        let mut out = [0.0; 3];
        sonar.read(&world, Pose { pos: V2::new(x, y), heading: h }, &mut out);
        for (r, &bh) in out.iter().zip(&sonar.headings) {
            prop_assert!((0.1..=5.0).contains(r));
            let axis = V2::from_angle(h + bh);
            let apex = V2::new(x, y) + axis * 0.15;
            let along = world.obstacles.iter().filter_map(|s| s.ray(apex, axis)).fold(
                world.arena.ray(apex, axis).unwrap_or(f64::INFINITY), f64::min);
            prop_assert!(*r <= along.clamp(0.1, 5.0) + 1e-9, "reading {r} beyond the axis ray {along}");
        }
    }

    /// Kinematics: the centre moves no farther than speed × time, along the arc whose chord is
    /// shorter; the heading changes by exactly the commanded turn (wrapped).
    #[test]
    fn kinematics_invariants(x in -5.0..5.0f64, y in -5.0..5.0f64, h in -3.2..3.2f64,
                             turn in -1.5..1.5f64, speed in 0.0..1.0f64, dt in 0.01..2.0f64) {
        let p = Pose { pos: V2::new(x, y), heading: h };
        let (vl, vr) = wheel_speeds(speed, turn, dt, 0.2);
        let q = integrate(p, vl, vr, 0.2, dt);
        prop_assert!((q.pos - p.pos).norm() <= speed * dt + 1e-9);
        let dh = qavoid::sim::geometry::wrap_angle(q.heading - h - turn);
        prop_assert!(dh.abs() < 1e-9, "heading off by {dh}");
        prop_assert!(q.heading > -std::f64::consts::PI - 1e-12 && q.heading <= std::f64::consts::PI + 1e-12);
    }

    /// The config parser never panics: arbitrary text, and arbitrary edits of a valid file.
    #[test]
    fn the_parser_never_panics(text in ".{0,400}") {
        let _ = parse(&text, Path::new("x.toml"), &Overrides::default());
    }

    #[test]
    fn the_parser_never_panics_on_edited_files(at in 0usize..4000, cut in 0usize..40, insert in "[ -~]{0,12}") {
        let base = common::fig7_text();
        let at = at.min(base.len());
        let mut text: String = base.chars().take(at).collect();
        text.push_str(&insert);
        text.extend(base.chars().skip(at + cut));
        let _ = parse(&text, Path::new("x.toml"), &Overrides::default());
    }
}
