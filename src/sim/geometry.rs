//! Plane geometry for the simulator: vectors, circles, axis-aligned boxes and the arena walls, with
//! closed-form ray and cone queries. A miss is `None`, never an error.

use std::ops::{Add, Mul, Neg, Sub};

/// A point or vector in the plane, metres.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct V2 {
    pub x: f64,
    pub y: f64,
}

impl V2 {
    pub const fn new(x: f64, y: f64) -> Self {
        V2 { x, y }
    }
    /// The unit vector at angle `a` (radians, counter-clockwise from +x).
    pub fn from_angle(a: f64) -> Self {
        let (s, c) = crate::num::sin_cos(a);
        V2 { x: c, y: s }
    }
    pub fn dot(self, o: V2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    pub fn cross(self, o: V2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Euclidean length. `sqrt(x² + y²)` rather than `hypot`: glibc's `hypot` guards against
    /// overflow at ten times the cost, and arena coordinates are far from overflowing.
    pub fn norm(self) -> f64 {
        (self.x * self.x + self.y * self.y).sqrt()
    }
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }
    /// Angle of the vector, radians in (−π, π].
    pub fn angle(self) -> f64 {
        crate::num::atan2(self.y, self.x)
    }
}

impl Add for V2 {
    type Output = V2;
    fn add(self, o: V2) -> V2 {
        V2::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for V2 {
    type Output = V2;
    fn sub(self, o: V2) -> V2 {
        V2::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f64> for V2 {
    type Output = V2;
    fn mul(self, k: f64) -> V2 {
        V2::new(self.x * k, self.y * k)
    }
}
impl Neg for V2 {
    type Output = V2;
    fn neg(self) -> V2 {
        V2::new(-self.x, -self.y)
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut w = a.rem_euclid(TAU); // [0, 2π)
    if w > PI {
        w -= TAU;
    }
    w
}

/// A static obstacle shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Circle {
        center: V2,
        radius: f64,
    },
    /// An axis-aligned box `[min.x, max.x] × [min.y, max.y]`.
    Rect {
        min: V2,
        max: V2,
    },
}

impl Shape {
    /// The point of the shape nearest to `p` (`p` itself when inside).
    pub fn closest_point(&self, p: V2) -> V2 {
        match *self {
            Shape::Circle { center, radius } => {
                let d = p - center;
                let n = d.norm();
                if n <= radius {
                    p
                } else {
                    center + d * (radius / n)
                }
            }
            Shape::Rect { min, max } => V2::new(p.x.clamp(min.x, max.x), p.y.clamp(min.y, max.y)),
        }
    }

    /// Distance from `p` to the shape; 0 inside.
    pub fn distance(&self, p: V2) -> f64 {
        match *self {
            Shape::Circle { center, radius } => ((p - center).norm() - radius).max(0.0),
            Shape::Rect { .. } => (p - self.closest_point(p)).norm(),
        }
    }

    /// First distance `t ≥ 0` at which the ray `origin + t·dir` (`dir` a unit vector) meets the
    /// shape; `Some(0)` when `origin` is inside.
    pub fn ray(&self, origin: V2, dir: V2) -> Option<f64> {
        match *self {
            Shape::Circle { center, radius } => ray_circle(origin, dir, center, radius),
            Shape::Rect { min, max } => ray_rect(origin, dir, min, max),
        }
    }

    /// Nearest distance from the cone's apex to any point of the shape inside the cone. Closed
    /// form: the shape and the cone are convex, so the minimiser is the shape's closest point when
    /// that lies in the cone, and otherwise lies on one of the cone's two edge rays.
    pub fn cone(&self, c: &Cone) -> Option<f64> {
        self.cone_below(c, f64::INFINITY)
    }

    /// [`Shape::cone`] when it is below `bound`, `None` otherwise. Cheap when the shape is
    /// farther than `bound`: the distance to the shape's closest point is a lower bound of the
    /// cone query, so the edge rays are skipped.
    pub fn cone_below(&self, c: &Cone, bound: f64) -> Option<f64> {
        let q = self.closest_point(c.apex);
        let v = q - c.apex;
        let d = v.norm();
        if d >= bound {
            return None;
        }
        if d == 0.0 {
            return Some(0.0);
        }
        if v.dot(c.axis) >= d * c.cos_half {
            return Some(d);
        }
        c.edge_rays(|o, dir| self.ray(o, dir)).filter(|&x| x < bound)
    }

    /// Distance between the shape and the segment `a`–`b`; 0 when they touch.
    pub fn segment_distance(&self, a: V2, b: V2) -> f64 {
        match *self {
            Shape::Circle { center, radius } => (point_segment_distance(center, a, b) - radius).max(0.0),
            Shape::Rect { min, max } => {
                let ab = b - a;
                let len = ab.norm();
                if len > 0.0 {
                    if let Some(t) = ray_rect(a, ab * (1.0 / len), min, max) {
                        if t <= len {
                            return 0.0;
                        }
                    }
                }
                let corners = [min, V2::new(max.x, min.y), max, V2::new(min.x, max.y)];
                let from_ends = self.distance(a).min(self.distance(b));
                corners.iter().map(|&c| point_segment_distance(c, a, b)).fold(from_ends, f64::min)
            }
        }
    }
}

/// A cone of half-angle `half` (< π/2) around the unit direction `axis` from `apex`, with its
/// edge directions precomputed: a sonar beam. Building one costs one sine and cosine; a query
/// against it none.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub apex: V2,
    pub axis: V2,
    pub cos_half: f64,
    /// The unit directions of the left (axis rotated by +half) and right edge rays.
    pub left: V2,
    pub right: V2,
}

impl Cone {
    pub fn new(apex: V2, axis: V2, half: f64) -> Self {
        let (sin, cos) = crate::num::sin_cos(half);
        Cone::with_trig(apex, axis, cos, sin)
    }

    /// With the half-angle's cosine and sine already known.
    pub fn with_trig(apex: V2, axis: V2, cos_half: f64, sin_half: f64) -> Self {
        let (c, s) = (cos_half, sin_half);
        Cone {
            apex,
            axis,
            cos_half,
            left: V2::new(axis.x * c - axis.y * s, axis.x * s + axis.y * c),
            right: V2::new(axis.x * c + axis.y * s, -axis.x * s + axis.y * c),
        }
    }

    /// Minimum of `cast` over the two edge rays.
    fn edge_rays(&self, cast: impl Fn(V2, V2) -> Option<f64>) -> Option<f64> {
        match (cast(self.apex, self.left), cast(self.apex, self.right)) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, None) => x,
            (None, y) => y,
        }
    }
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: V2, a: V2, b: V2) -> f64 {
    let ab = b - a;
    let l2 = ab.norm2();
    let t = if l2 == 0.0 { 0.0 } else { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) };
    (p - (a + ab * t)).norm()
}

/// Ray against circle; `Some(0)` when the origin is inside.
pub fn ray_circle(origin: V2, dir: V2, center: V2, radius: f64) -> Option<f64> {
    let m = origin - center;
    let c = m.norm2() - radius * radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let b = m.dot(dir);
    if b > 0.0 {
        return None; // outside and pointing away
    }
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    Some(-b - disc.sqrt())
}

/// Ray against an axis-aligned box (slab method); `Some(0)` when the origin is inside.
pub fn ray_rect(origin: V2, dir: V2, min: V2, max: V2) -> Option<f64> {
    let mut t0 = 0.0_f64;
    let mut t1 = f64::INFINITY;
    for (o, d, lo, hi) in [(origin.x, dir.x, min.x, max.x), (origin.y, dir.y, min.y, max.y)] {
        if d == 0.0 {
            if o < lo || o > hi {
                return None;
            }
        } else {
            let inv = 1.0 / d;
            let (mut a, mut b) = ((lo - o) * inv, (hi - o) * inv);
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            t0 = t0.max(a);
            t1 = t1.min(b);
            if t0 > t1 {
                return None;
            }
        }
    }
    Some(t0)
}

/// The rectangular arena `[0, width] × [0, height]`, bounded by walls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arena {
    pub width: f64,
    pub height: f64,
}

impl Arena {
    /// Distance from an interior point to the nearest wall; 0 on or outside the boundary.
    pub fn clearance(&self, p: V2) -> f64 {
        p.x.min(self.width - p.x).min(p.y).min(self.height - p.y).max(0.0)
    }

    /// Distance along the ray from an interior point to the first wall; `Some(0)` outside.
    pub fn ray(&self, origin: V2, dir: V2) -> Option<f64> {
        if self.clearance(origin) == 0.0 {
            return Some(0.0);
        }
        let mut best = f64::INFINITY;
        if dir.x > 0.0 {
            best = best.min((self.width - origin.x) / dir.x);
        } else if dir.x < 0.0 {
            best = best.min(-origin.x / dir.x);
        }
        if dir.y > 0.0 {
            best = best.min((self.height - origin.y) / dir.y);
        } else if dir.y < 0.0 {
            best = best.min(-origin.y / dir.y);
        }
        best.is_finite().then_some(best)
    }

    /// Nearest wall point inside a cone from an interior apex. Each wall is the half-plane
    /// beyond one side (convex), so per wall the perpendicular foot is the answer when it lies in
    /// the cone, and otherwise an edge ray gives it.
    pub fn cone(&self, c: &Cone) -> Option<f64> {
        let apex = c.apex;
        if self.clearance(apex) == 0.0 {
            return Some(0.0);
        }
        let walls = [
            (V2::new(1.0, 0.0), self.width - apex.x),
            (V2::new(-1.0, 0.0), apex.x),
            (V2::new(0.0, 1.0), self.height - apex.y),
            (V2::new(0.0, -1.0), apex.y),
        ];
        let mut best: Option<f64> = None;
        for (normal, dist) in walls {
            let hit = if c.axis.dot(normal) >= c.cos_half {
                Some(dist)
            } else {
                c.edge_rays(|_, dir| {
                    let along = dir.dot(normal);
                    (along > 0.0).then(|| dist / along)
                })
            };
            if let Some(h) = hit {
                best = Some(best.map_or(h, |b: f64| b.min(h)));
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, FRAC_PI_6, PI};

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-9, "{a} != {b}");
    }

    #[test]
    fn wrap_angle_into_half_open_interval() {
        close(wrap_angle(PI), PI);
        close(wrap_angle(-PI), PI);
        close(wrap_angle(3.0 * PI / 2.0), -FRAC_PI_2);
        close(wrap_angle(-7.0 * PI / 4.0), FRAC_PI_4);
        close(wrap_angle(0.0), 0.0);
    }

    #[test]
    fn ray_circle_hand_computed() {
        // From the origin along +x to a circle of radius 1 centred at (3, 0): hits at 2.
        close(ray_circle(V2::new(0.0, 0.0), V2::new(1.0, 0.0), V2::new(3.0, 0.0), 1.0).unwrap(), 2.0);
        // Offset by 0.6 in y: chord at x = 3 - sqrt(1 - 0.36) = 3 - 0.8 = 2.2.
        close(ray_circle(V2::new(0.0, 0.6), V2::new(1.0, 0.0), V2::new(3.0, 0.0), 1.0).unwrap(), 2.2);
        // Pointing away, or passing beside: no hit.
        assert_eq!(ray_circle(V2::new(0.0, 0.0), V2::new(-1.0, 0.0), V2::new(3.0, 0.0), 1.0), None);
        assert_eq!(ray_circle(V2::new(0.0, 1.5), V2::new(1.0, 0.0), V2::new(3.0, 0.0), 1.0), None);
        // Inside: zero.
        assert_eq!(ray_circle(V2::new(3.0, 0.2), V2::new(1.0, 0.0), V2::new(3.0, 0.0), 1.0), Some(0.0));
    }

    #[test]
    fn ray_rect_hand_computed() {
        let (min, max) = (V2::new(2.0, -1.0), V2::new(4.0, 1.0));
        close(ray_rect(V2::new(0.0, 0.0), V2::new(1.0, 0.0), min, max).unwrap(), 2.0);
        // At 45° from (0, -2): enters the bottom face y = -1 at x = 1 (outside), the left face
        // x = 2 at y = 0: distance 2·√2.
        let d = V2::from_angle(FRAC_PI_4);
        close(ray_rect(V2::new(0.0, -2.0), d, min, max).unwrap(), 2.0 * 2f64.sqrt());
        assert_eq!(ray_rect(V2::new(0.0, 2.0), V2::new(1.0, 0.0), min, max), None);
        assert_eq!(ray_rect(V2::new(3.0, 0.0), V2::new(0.0, 1.0), min, max), Some(0.0));
    }

    #[test]
    fn arena_ray_and_clearance() {
        let a = Arena { width: 8.0, height: 6.0 };
        close(a.ray(V2::new(2.0, 3.0), V2::new(1.0, 0.0)).unwrap(), 6.0);
        close(a.ray(V2::new(2.0, 3.0), V2::new(0.0, -1.0)).unwrap(), 3.0);
        // 45° from (2, 3): top wall y = 6 at distance 3·√2, right wall at 6·√2: top first.
        close(a.ray(V2::new(2.0, 3.0), V2::from_angle(FRAC_PI_4)).unwrap(), 3.0 * 2f64.sqrt());
        close(a.clearance(V2::new(2.0, 3.0)), 2.0);
        assert_eq!(a.clearance(V2::new(-1.0, 3.0)), 0.0);
    }

    #[test]
    fn cone_circle_centre_inside_cone() {
        // Circle r = 1 at (4, 0), cone along +x of half-angle 15°: the nearest point (3, 0).
        let c = Shape::Circle { center: V2::new(4.0, 0.0), radius: 1.0 };
        close(c.cone(&Cone::new(V2::new(0.0, 0.0), V2::new(1.0, 0.0), 15f64.to_radians())).unwrap(), 3.0);
    }

    #[test]
    fn cone_circle_seen_only_by_an_edge() {
        // Circle r = 0.5 at (4, 1.5): its direction is atan(1.5/4) = 20.56°, outside a 15° cone,
        // so the nearest visible point is on the upper edge ray; a single ray along the axis misses.
        let c = Shape::Circle { center: V2::new(4.0, 1.5), radius: 0.5 };
        let half = 15f64.to_radians();
        let edge = V2::from_angle(half);
        let expected = ray_circle(V2::default(), edge, V2::new(4.0, 1.5), 0.5).unwrap();
        // Hand check of that edge hit: |m|² − r² = 18, b = −(4 cos15° + 1.5 sin15°) = −4.25193,
        // t = −b − sqrt(b² − 18) = 4.25193 − sqrt(0.07891) = 3.97102.
        assert!((expected - 3.97102).abs() < 1e-4, "{expected}");
        close(c.cone(&Cone::new(V2::default(), V2::new(1.0, 0.0), half)).unwrap(), expected);
        assert_eq!(c.ray(V2::default(), V2::new(1.0, 0.0)), None);
        // Outside the cone entirely: miss.
        let far = Shape::Circle { center: V2::new(0.0, 4.0), radius: 0.5 };
        assert_eq!(far.cone(&Cone::new(V2::default(), V2::new(1.0, 0.0), half)), None);
    }

    #[test]
    fn cone_rect_corner_and_face() {
        let half = 15f64.to_radians();
        // Face straight ahead: box x in [2, 3], y in [-1, 1]; nearest point (2, 0).
        let face = Shape::Rect { min: V2::new(2.0, -1.0), max: V2::new(3.0, 1.0) };
        close(face.cone(&Cone::new(V2::default(), V2::new(1.0, 0.0), half)).unwrap(), 2.0);
        // Box above the axis, x in [2, 3], y in [0.3, 2]: closest point (2, 0.3) at 8.53° lies in
        // the cone: distance sqrt(4 + 0.09).
        let corner = Shape::Rect { min: V2::new(2.0, 0.3), max: V2::new(3.0, 2.0) };
        close(corner.cone(&Cone::new(V2::default(), V2::new(1.0, 0.0), half)).unwrap(), 4.09f64.sqrt());
        // Box x in [2, 3], y in [0.8, 2]: closest point (2, 0.8) at 21.8°, outside; the upper
        // edge at 15° enters the bottom face y = 0.8 at t = 0.8 / sin 15° = 3.0910, x = 2.986.
        let edge = Shape::Rect { min: V2::new(2.0, 0.8), max: V2::new(3.0, 2.0) };
        close(edge.cone(&Cone::new(V2::default(), V2::new(1.0, 0.0), half)).unwrap(), 0.8 / half.sin());
    }

    #[test]
    fn cone_walls_perpendicular_and_oblique() {
        let a = Arena { width: 8.0, height: 6.0 };
        let half = 15f64.to_radians();
        // Facing the right wall from (2, 3): 6.
        close(a.cone(&Cone::new(V2::new(2.0, 3.0), V2::new(1.0, 0.0), half)).unwrap(), 6.0);
        // Facing 60° from (2, 1): the bottom wall is behind; the right wall's perpendicular (0°)
        // is outside the cone [45°, 75°]; the top wall's (90°) too. Top wall along the 75° edge:
        // 5 / sin 75° = 5.1764; right wall along the 45° edge: 6 / cos 45° = 8.485. Nearest 5.1764.
        let axis = V2::from_angle(60f64.to_radians());
        close(a.cone(&Cone::new(V2::new(2.0, 1.0), axis, half)).unwrap(), 5.0 / 75f64.to_radians().sin());
        // Facing 30° from (7.5, 3): right wall at 0°... axis·normal = cos 30° < cos 15°, so the
        // 15° edge: 0.5 / cos 15° = 0.51764.
        let axis = V2::from_angle(FRAC_PI_6);
        close(a.cone(&Cone::new(V2::new(7.5, 3.0), axis, half)).unwrap(), 0.5 / half.cos());
    }

    #[test]
    fn segment_distance_to_shapes() {
        let c = Shape::Circle { center: V2::new(2.0, 1.0), radius: 0.5 };
        close(c.segment_distance(V2::new(0.0, 0.0), V2::new(4.0, 0.0)), 0.5);
        close(c.segment_distance(V2::new(0.0, 1.0), V2::new(4.0, 1.0)), 0.0);
        let r = Shape::Rect { min: V2::new(1.0, 1.0), max: V2::new(2.0, 2.0) };
        close(r.segment_distance(V2::new(0.0, 0.0), V2::new(3.0, 3.0)), 0.0);
        // Segment y = 0 from x = 0 to 3: the box's bottom face is 1 away.
        close(r.segment_distance(V2::new(0.0, 0.0), V2::new(3.0, 0.0)), 1.0);
        // Diagonal segment below the box corner (2, 1): from (2, 0) to (3, 1), the corner is
        // at distance 1/√2 from the line x - y = 2.
        close(r.segment_distance(V2::new(2.0, 0.0), V2::new(3.0, 1.0)), 0.5f64.sqrt());
    }
}
