//! Plane geometry for the simulator: vectors, circles, axis-aligned boxes and the arena walls, with
//! closed-form ray and cone queries. A miss is `None`, never an error.
//!
//! The ray and cone queries are written once over [`Lane`]: with `f64` they are the scalar
//! queries of the public API, with [`crate::lane::F64x8`] the sonar asks them for up to eight
//! beams at once (`sim::sonar`), each lane rounding exactly as the scalar query does. A lane's
//! answer is a [`Hit`]: a mask (the scalar `Some`) and a distance.

use std::ops::{Add, Mul, Neg, Sub};

use crate::lane::{Lane, Mask};

/// A point or vector in the plane (m), in the world frame unless an item says otherwise.
/// `Default` is the origin. Supports `+`, `−` (binary and unary) and scaling by an `f64` on the
/// right (`v * k`).
///
/// # Examples
///
/// ```
/// use qavoid::sim::geometry::V2;
///
/// let v = V2::new(3.0, 4.0);
/// assert_eq!(v.norm(), 5.0);
/// assert_eq!(v.norm2(), 25.0);
/// assert_eq!(v.dot(V2::new(1.0, 0.0)), 3.0);
/// // +x × +y = +1: the cross product is positive when `o` lies counter-clockwise of `self`.
/// assert_eq!(V2::new(1.0, 0.0).cross(V2::new(0.0, 1.0)), 1.0);
/// assert_eq!(v - V2::new(1.0, 1.0), V2::new(2.0, 3.0));
/// assert_eq!(-v * 2.0, V2::new(-6.0, -8.0));
/// ```
///
/// `V2<L>` with another [`Lane`] type holds one vector per lane (the sonar's beams).
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct V2<L = f64> {
    /// Abscissa (m): along the arena's width in the world frame.
    pub x: L,
    /// Ordinate (m): along the arena's height in the world frame.
    pub y: L,
}

impl<L: Lane> V2<L> {
    /// The point or vector `(x, y)`; usable in `const` items.
    pub const fn new(x: L, y: L) -> Self {
        V2 { x, y }
    }
    /// `v` in every lane.
    #[inline(always)]
    pub fn splat(v: V2) -> Self {
        V2::new(L::splat(v.x), L::splat(v.y))
    }
    /// Dot product `self.x·o.x + self.y·o.y`.
    #[inline(always)]
    pub fn dot(self, o: Self) -> L {
        self.x * o.x + self.y * o.y
    }
    /// The z-component of the 3-D cross product, `self.x·o.y − self.y·o.x`: positive when `o`
    /// points counter-clockwise (to the left) of `self`, negative clockwise, 0 when parallel.
    #[inline(always)]
    pub fn cross(self, o: Self) -> L {
        self.x * o.y - self.y * o.x
    }
    /// Euclidean length. `sqrt(x² + y²)` rather than `hypot`: glibc's `hypot` guards against
    /// overflow at ten times the cost, and arena coordinates are far from overflowing.
    #[inline(always)]
    pub fn norm(self) -> L {
        (self.x * self.x + self.y * self.y).sqrt()
    }
    /// Squared Euclidean length `x² + y²` (m²): no square root, for comparisons.
    #[inline(always)]
    pub fn norm2(self) -> L {
        self.dot(self)
    }
    /// Per lane, `a` where `m` holds and `b` elsewhere (both components).
    #[inline(always)]
    pub fn select(m: L::Mask, a: Self, b: Self) -> Self {
        V2::new(L::select(m, a.x, b.x), L::select(m, a.y, b.y))
    }
}

impl V2 {
    /// The unit vector at angle `a` (radians, counter-clockwise from +x): `(cos a, sin a)`,
    /// computed with the portable `num::sin_cos`.
    ///
    /// ```
    /// use qavoid::sim::geometry::V2;
    ///
    /// let up = V2::from_angle(std::f64::consts::FRAC_PI_2);
    /// assert!(up.x.abs() < 1e-15 && up.y == 1.0);
    /// ```
    pub fn from_angle(a: f64) -> Self {
        let (s, c) = crate::num::sin_cos(a);
        V2 { x: c, y: s }
    }
    /// Angle of the vector, radians in (−π, π], counter-clockwise from +x (`atan2(y, x)` from
    /// `num::atan2`; the zero vector gives 0). One exception from IEEE signed zeros: a `y` of
    /// −0.0 with `x < 0` (or `x` = −0.0) gives −π, not π; `wrap_angle` maps it to π.
    pub fn angle(self) -> f64 {
        crate::num::atan2(self.y, self.x)
    }
}

impl<L: Lane> Add for V2<L> {
    type Output = V2<L>;
    #[inline(always)]
    fn add(self, o: V2<L>) -> V2<L> {
        V2::new(self.x + o.x, self.y + o.y)
    }
}
impl<L: Lane> Sub for V2<L> {
    type Output = V2<L>;
    #[inline(always)]
    fn sub(self, o: V2<L>) -> V2<L> {
        V2::new(self.x - o.x, self.y - o.y)
    }
}
impl<L: Lane> Mul<L> for V2<L> {
    type Output = V2<L>;
    #[inline(always)]
    fn mul(self, k: L) -> V2<L> {
        V2::new(self.x * k, self.y * k)
    }
}
impl<L: Lane> Neg for V2<L> {
    type Output = V2<L>;
    #[inline(always)]
    fn neg(self) -> V2<L> {
        V2::new(-self.x, -self.y)
    }
}

/// A query's answer per lane: `hit` where the scalar query gives `Some(t)`, and the distance
/// `t` (meaningless where `hit` is false).
#[derive(Clone, Copy, Debug)]
pub struct Hit<L: Lane> {
    /// Per lane: whether there is an answer.
    pub hit: L::Mask,
    /// Per lane: the answer where `hit` holds.
    pub t: L,
}

impl<L: Lane> Hit<L> {
    /// `Some(t)` where `hit`, else `None`.
    #[inline(always)]
    fn when(hit: L::Mask, t: L) -> Self {
        Hit { hit, t }
    }
    /// The nearer of two answers: `self.t.min(o.t)` where both hit, the one that hits otherwise
    /// (the scalar `match (a, b) { (Some(x), Some(y)) => Some(x.min(y)), … }`, in that order).
    #[inline(always)]
    fn or_min(self, o: Self) -> Self {
        let t = L::select(self.hit & o.hit, self.t.min(o.t), L::select(self.hit, self.t, o.t));
        Hit { hit: self.hit | o.hit, t }
    }
    /// This answer where it hits below `bound`, none elsewhere (`Option::filter(|&t| t < bound)`).
    #[inline(always)]
    fn below(self, bound: L) -> Self {
        Hit { hit: self.hit & self.t.lt(bound), t: self.t }
    }
}

impl Hit<f64> {
    /// The scalar answer.
    #[inline(always)]
    fn option(self) -> Option<f64> {
        self.hit.then_some(self.t)
    }
}

/// Per lane `x.clamp(lo, hi)` for `lo ≤ hi` (`f64::clamp`'s two comparisons, without its panic).
#[inline(always)]
fn clamp<L: Lane>(x: L, lo: L, hi: L) -> L {
    L::select(x.lt(lo), lo, L::select(x.gt(hi), hi, x))
}

/// Wraps an angle (rad) to (−π, π]: the result differs from `a` by a whole number of turns.
/// −π maps to +π. NaN and infinities give NaN.
///
/// # Examples
///
/// ```
/// use qavoid::sim::geometry::wrap_angle;
/// use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
///
/// // 270° is −90°; −315° is +45°.
/// assert!((wrap_angle(3.0 * PI / 2.0) + FRAC_PI_2).abs() < 1e-12);
/// assert!((wrap_angle(-7.0 * PI / 4.0) - FRAC_PI_4).abs() < 1e-12);
/// // The interval is half-open: −π becomes +π, +π stays.
/// assert_eq!(wrap_angle(-PI), PI);
/// assert_eq!(wrap_angle(PI), PI);
/// ```
pub fn wrap_angle(a: f64) -> f64 {
    wrap_angle_in(a)
}

/// [`wrap_angle`] per lane.
#[inline(always)]
pub(crate) fn wrap_angle_in<L: Lane>(a: L) -> L {
    use std::f64::consts::{PI, TAU};
    // [0, 2π) first, as `rem_euclid` gives it. Within one turn of 0 (every heading the
    // simulator makes: a wrapped heading plus one step's turn) `a % TAU` is `a` exactly, so
    // `rem_euclid` is one conditional addition: the same bits without the `fmod` call.
    let w = if a.abs().lt(L::splat(TAU)).all() {
        L::select(a.lt(L::splat(0.0)), a + L::splat(TAU), a)
    } else {
        a.each(|a| {
            if a.abs() < TAU {
                if a < 0.0 {
                    a + TAU
                } else {
                    a
                }
            } else {
                a.rem_euclid(TAU)
            }
        })
    };
    L::select(w.gt(L::splat(PI)), w - L::splat(TAU), w)
}

/// A static obstacle shape in the world frame: a solid disc or a solid axis-aligned box. Every
/// query treats the shape as filled, so a point inside is at distance 0 and a ray starting inside
/// hits at 0.
///
/// # Examples
///
/// ```
/// use qavoid::sim::geometry::{Shape, V2};
///
/// let disc = Shape::Circle { center: V2::new(0.0, 0.0), radius: 5.0 };
/// // (6, 8) is 10 m from the centre, so 5 m from the surface; the nearest surface point is
/// // halfway, (3, 4).
/// assert_eq!(disc.distance(V2::new(6.0, 8.0)), 5.0);
/// assert_eq!(disc.closest_point(V2::new(6.0, 8.0)), V2::new(3.0, 4.0));
/// assert_eq!(disc.distance(V2::new(1.0, 0.0)), 0.0); // inside
///
/// let square = Shape::Rect { min: V2::new(0.0, 0.0), max: V2::new(1.0, 1.0) };
/// // From (4, 5) the nearest point is the corner (1, 1): √(3² + 4²) = 5.
/// assert_eq!(square.distance(V2::new(4.0, 5.0)), 5.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A solid disc.
    Circle {
        /// Centre of the disc (m, world frame).
        center: V2,
        /// Radius of the disc (m); expected positive.
        radius: f64,
    },
    /// An axis-aligned box `[min.x, max.x] × [min.y, max.y]`.
    Rect {
        /// The lower-left corner (m, world frame): smallest x and smallest y.
        min: V2,
        /// The upper-right corner (m, world frame): `max.x ≥ min.x`, `max.y ≥ min.y`.
        max: V2,
    },
}

impl Shape {
    /// The point of the shape nearest to `p` (`p` itself when inside or on the boundary).
    pub fn closest_point(&self, p: V2) -> V2 {
        if let Shape::Rect { min, max } = *self {
            // `f64::clamp` panics on a box with min > max; the lanes' clamp would not.
            assert!(min.x <= max.x && min.y <= max.y, "a box needs min ≤ max: {min:?}, {max:?}");
        }
        self.closest_point_in(p)
    }

    /// [`Shape::closest_point`] per lane.
    #[inline(always)]
    fn closest_point_in<L: Lane>(&self, p: V2<L>) -> V2<L> {
        match *self {
            Shape::Circle { center, radius } => {
                let (center, radius) = (V2::splat(center), L::splat(radius));
                let d = p - center;
                let n = d.norm();
                let outside = center + d * (radius / n);
                let inside = n.le(radius);
                V2::select(inside, p, outside)
            }
            Shape::Rect { min, max } => V2::new(
                clamp(p.x, L::splat(min.x), L::splat(max.x)),
                clamp(p.y, L::splat(min.y), L::splat(max.y)),
            ),
        }
    }

    /// Euclidean distance (m) from `p` to the shape; 0 inside or on the boundary.
    pub fn distance(&self, p: V2) -> f64 {
        if let Shape::Rect { min, max } = *self {
            assert!(min.x <= max.x && min.y <= max.y, "a box needs min ≤ max: {min:?}, {max:?}");
        }
        self.distance_in(p)
    }

    /// [`Shape::distance`] per lane (a box is not checked).
    #[inline(always)]
    pub(crate) fn distance_in<L: Lane>(&self, p: V2<L>) -> L {
        match *self {
            Shape::Circle { center, radius } => {
                ((p - V2::splat(center)).norm() - L::splat(radius)).max(L::splat(0.0))
            }
            Shape::Rect { .. } => (p - self.closest_point_in(p)).norm(),
        }
    }

    /// First distance `t ≥ 0` (m) at which the ray `origin + t·dir` (`dir` a unit vector) meets the
    /// shape; `Some(0)` when `origin` is inside; `None` when the ray misses it. Dispatches to
    /// [`ray_circle`] or [`ray_rect`].
    ///
    /// ```
    /// use qavoid::sim::geometry::{Shape, V2};
    ///
    /// let disc = Shape::Circle { center: V2::new(4.0, 0.0), radius: 1.0 };
    /// assert_eq!(disc.ray(V2::new(0.0, 0.0), V2::new(1.0, 0.0)), Some(3.0));
    /// assert_eq!(disc.ray(V2::new(0.0, 0.0), V2::new(0.0, 1.0)), None);
    /// ```
    pub fn ray(&self, origin: V2, dir: V2) -> Option<f64> {
        self.ray_in(origin, dir).option()
    }

    /// [`Shape::ray`] per lane.
    #[inline(always)]
    fn ray_in<L: Lane>(&self, origin: V2<L>, dir: V2<L>) -> Hit<L> {
        match *self {
            Shape::Circle { center, radius } => {
                ray_circle_in(origin, dir, V2::splat(center), L::splat(radius))
            }
            Shape::Rect { min, max } => ray_rect_in(origin, dir, V2::splat(min), V2::splat(max)),
        }
    }

    /// Nearest distance (m) from the cone's apex to any point of the shape inside the cone (a
    /// sonar echo); `Some(0)` when the apex is inside the shape; `None` when no part of the shape
    /// lies in the cone. Closed form: the shape and the cone are convex, so the minimiser is the
    /// shape's closest point when that lies in the cone, and otherwise lies on the cone's edge
    /// ray on the side of the axis where that closest point lies.
    ///
    /// ```
    /// use qavoid::sim::geometry::{Cone, Shape, V2};
    ///
    /// // A 15° half-angle cone along +x from the origin.
    /// let cone = Cone::new(V2::new(0.0, 0.0), V2::new(1.0, 0.0), 15f64.to_radians());
    /// // A unit disc centred on the axis 4 m out: its nearest point (3, 0) is in the cone.
    /// let ahead = Shape::Circle { center: V2::new(4.0, 0.0), radius: 1.0 };
    /// assert_eq!(ahead.cone(&cone), Some(3.0));
    /// // A box whose nearest corner (2, 0.8) is at 21.8°, outside the cone: the upper edge ray
    /// // (at +15°) meets its bottom face y = 0.8 at t = 0.8 / sin 15° = 3.0910 m.
    /// let beside = Shape::Rect { min: V2::new(2.0, 0.8), max: V2::new(3.0, 2.0) };
    /// let t = beside.cone(&cone).unwrap();
    /// assert!((t - 0.8 / 15f64.to_radians().sin()).abs() < 1e-12 && (t - 3.0910).abs() < 1e-4);
    /// // Straight above the apex: outside the cone entirely.
    /// let above = Shape::Circle { center: V2::new(0.0, 4.0), radius: 0.5 };
    /// assert_eq!(above.cone(&cone), None);
    /// ```
    pub fn cone(&self, c: &Cone) -> Option<f64> {
        self.cone_below(c, f64::INFINITY)
    }

    /// [`Shape::cone`] when it is strictly below `bound` (m), `None` otherwise (also when the
    /// shape is out of the cone). Cheap when the shape is farther than `bound`: the distance to
    /// the shape's closest point is a lower bound of the cone query, so the edge rays are skipped.
    pub fn cone_below(&self, c: &Cone, bound: f64) -> Option<f64> {
        self.cone_below_in(c, bound).option()
    }

    /// [`Shape::cone_below`] per lane: every branch computed, each lane keeping the one the
    /// scalar query takes (far → none, apex inside → 0, closest point in the cone → its
    /// distance, else the edge ray on its side below `bound`).
    #[inline(always)]
    pub(crate) fn cone_below_in<L: Lane>(&self, c: &Cone<L>, bound: L) -> Hit<L> {
        let q = self.closest_point_in(c.apex);
        let v = q - c.apex;
        let d = v.norm();
        let far = d.ge(bound);
        let zero = d.eq(L::splat(0.0));
        let direct = v.dot(c.axis).ge(d * c.cos_half);
        let near = L::select(zero, L::splat(0.0), d);
        // The edge rays only where some lane's answer needs them (most shapes are beyond the
        // nearest hit in every lane).
        let settled = far | zero | direct;
        if settled.all() {
            return Hit::when(!far & (zero | direct), near);
        }
        // Of the two edge rays, only the one on the side of the axis where the closest point
        // lies: the nearest point of the shape in the cone is on that edge. (Say q lies left of
        // the cone, outside it, and m is the nearest point in the cone, on the right edge. The
        // segment from m to q is in the shape, and as q is the shape's closest point to the
        // apex, the segment subtends less than 90° from the apex; from m's angle to q's on the
        // left it therefore sweeps across the left edge, at a point m'. The distance to the apex
        // is convex along the segment and least at q, so m' is nearer than m, strictly unless
        // they coincide.) Written out rather than through a closure: a closure is its own
        // function, compiled without the caller's vector target features, and took about half
        // the reading's time.
        let left = c.axis.cross(v).gt(L::splat(0.0));
        let edge = self.ray_in(c.apex, V2::select(left, c.left, c.right)).below(bound);
        Hit::when(!far & (zero | direct | edge.hit), L::select(zero | direct, near, edge.t))
    }

    /// Distance (m) between the shape and the closed segment `a`–`b`; 0 when they touch or
    /// overlap (including a segment wholly inside). A degenerate segment (`a == b`) is the point.
    ///
    /// ```
    /// use qavoid::sim::geometry::{Shape, V2};
    ///
    /// let disc = Shape::Circle { center: V2::new(2.0, 1.0), radius: 0.5 };
    /// // The x axis from 0 to 4 passes 1 m below the centre: 0.5 m below the surface.
    /// assert_eq!(disc.segment_distance(V2::new(0.0, 0.0), V2::new(4.0, 0.0)), 0.5);
    /// let square = Shape::Rect { min: V2::new(1.0, 1.0), max: V2::new(2.0, 2.0) };
    /// // The diagonal through the box touches it.
    /// assert_eq!(square.segment_distance(V2::new(0.0, 0.0), V2::new(3.0, 3.0)), 0.0);
    /// ```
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

    /// Whether every point of the shape lies more than `margin` (m) to the left of the line
    /// through `p` along the unit direction `dir` (the side `dir` turned by +90° points to):
    /// cross(dir, x − p) > `margin` for every x of the shape. The disc's centre clears it by
    /// more than its radius; the box's corner nearest the line clears it (the cross product is
    /// linear in x, so its minimum over the box is at a corner, taken axis by axis).
    ///
    /// ```
    /// use qavoid::sim::geometry::{Shape, V2};
    ///
    /// let (p, north) = (V2::new(0.0, 0.0), V2::new(0.0, 1.0));
    /// // Left of a line heading north is west (x < 0).
    /// let disc = Shape::Circle { center: V2::new(-2.0, 5.0), radius: 1.5 };
    /// assert!(disc.left_of(p, north, 0.0) && !disc.left_of(p, north, 0.6));
    /// let square = Shape::Rect { min: V2::new(-3.0, -1.0), max: V2::new(-0.5, 1.0) };
    /// assert!(square.left_of(p, north, 0.4) && !square.left_of(p, north, 0.5));
    /// ```
    pub fn left_of(&self, p: V2, dir: V2, margin: f64) -> bool {
        match *self {
            Shape::Circle { center, radius } => dir.cross(center - p) > radius + margin,
            Shape::Rect { min, max } => {
                // cross(dir, x − p) = dir.x·(x.y − p.y) − dir.y·(x.x − p.x).
                let y = if dir.x >= 0.0 { min.y } else { max.y };
                let x = if dir.y >= 0.0 { max.x } else { min.x };
                dir.x * (y - p.y) - dir.y * (x - p.x) > margin
            }
        }
    }
}

/// A cone of half-angle `half` (< π/2) around the unit direction `axis` from `apex`, with its
/// edge directions precomputed: a sonar beam. Building one costs one sine and cosine; a query
/// against it none. The queries ([`Shape::cone`], [`Arena::cone`]) rely on the half-angle being
/// below π/2 (a convex cone) and on `axis` being a unit vector; neither is checked.
///
/// ```
/// use qavoid::sim::geometry::{Cone, V2};
///
/// let c = Cone::new(V2::new(1.0, 2.0), V2::new(0.0, 1.0), std::f64::consts::FRAC_PI_4);
/// // Facing +y with a 45° half-angle: the left edge points along −x+y, the right along +x+y.
/// let h = 0.5f64.sqrt();
/// assert!((c.left.x + h).abs() < 1e-15 && (c.left.y - h).abs() < 1e-15);
/// assert!((c.right.x - h).abs() < 1e-15 && (c.right.y - h).abs() < 1e-15);
/// ```
///
/// `Cone<L>` with another [`Lane`] type holds one cone per lane (the sonar's beams).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone<L = f64> {
    /// The cone's tip (m, world frame): where a sonar transducer sits.
    pub apex: V2<L>,
    /// Unit direction of the cone's centre line (world frame).
    pub axis: V2<L>,
    /// Cosine of the half-angle: a direction `u` (unit) is inside when `u·axis ≥ cos_half`.
    pub cos_half: L,
    /// The unit directions of the left (axis rotated by +half) and right edge rays.
    pub left: V2<L>,
    /// Unit direction of the right edge ray: `axis` rotated by −half (clockwise).
    pub right: V2<L>,
}

impl Cone {
    /// The cone from `apex` around the unit direction `axis` with half-angle `half` (rad,
    /// expected in (0, π/2)), its trigonometry computed with `num::sin_cos`.
    pub fn new(apex: V2, axis: V2, half: f64) -> Self {
        let (sin, cos) = crate::num::sin_cos(half);
        Cone::with_trig(apex, axis, cos, sin)
    }
}

impl<L: Lane> Cone<L> {
    /// [`Cone::new`] with the half-angle's cosine and sine already known (the sonar reuses them
    /// across beams and steps). They are taken as given, not checked to be consistent.
    #[inline(always)]
    pub fn with_trig(apex: V2<L>, axis: V2<L>, cos_half: L, sin_half: L) -> Self {
        let (c, s) = (cos_half, sin_half);
        Cone {
            apex,
            axis,
            cos_half,
            left: V2::new(axis.x * c - axis.y * s, axis.x * s + axis.y * c),
            right: V2::new(axis.x * c + axis.y * s, -axis.x * s + axis.y * c),
        }
    }
}

/// Distance (m) from `p` to the closed segment `a`–`b` (to `a` when the segment is degenerate).
///
/// ```
/// use qavoid::sim::geometry::{point_segment_distance, V2};
///
/// let (a, b) = (V2::new(0.0, 0.0), V2::new(2.0, 0.0));
/// // Above the middle: the perpendicular distance.
/// assert_eq!(point_segment_distance(V2::new(1.0, 1.0), a, b), 1.0);
/// // Beyond the end b: the distance to b, √(3² + 4²).
/// assert_eq!(point_segment_distance(V2::new(5.0, 4.0), a, b), 5.0);
/// ```
pub fn point_segment_distance(p: V2, a: V2, b: V2) -> f64 {
    let ab = b - a;
    let l2 = ab.norm2();
    let t = if l2 == 0.0 { 0.0 } else { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) };
    (p - (a + ab * t)).norm()
}

/// Distance `t ≥ 0` (m) along the ray `origin + t·dir` to the first point of the disc of `radius`
/// around `center`: the smaller root of |origin + t·dir − center|² = radius². `dir` must be a
/// unit vector (the quadratic's leading coefficient is taken as 1). `Some(0)` when the origin
/// is inside or on the circle; `None` when the ray misses it or points away from it.
///
/// # Examples
///
/// ```
/// use qavoid::sim::geometry::{ray_circle, V2};
///
/// let (centre, r) = (V2::new(6.0, 3.0), 5.0);
/// let (origin, east) = (V2::new(0.0, 0.0), V2::new(1.0, 0.0));
/// // Along the x axis the circle is entered where (x − 6)² + 3² = 5², at x = 6 − 4 = 2.
/// assert_eq!(ray_circle(origin, east, centre, r), Some(2.0));
/// // A circle of radius 2 around the same centre stays 3 m from the axis: a miss.
/// assert_eq!(ray_circle(origin, east, centre, 2.0), None);
/// // Pointing away (−x) misses too, although the line would meet the circle.
/// assert_eq!(ray_circle(origin, V2::new(-1.0, 0.0), centre, r), None);
/// // Starting inside: 0.
/// assert_eq!(ray_circle(V2::new(6.0, 4.0), east, centre, r), Some(0.0));
/// ```
pub fn ray_circle(origin: V2, dir: V2, center: V2, radius: f64) -> Option<f64> {
    ray_circle_in(origin, dir, center, radius).option()
}

/// [`ray_circle`] per lane.
#[inline(always)]
fn ray_circle_in<L: Lane>(origin: V2<L>, dir: V2<L>, center: V2<L>, radius: L) -> Hit<L> {
    let zero = L::splat(0.0);
    let m = origin - center;
    let c = m.norm2() - radius * radius;
    let inside = c.le(zero);
    let b = m.dot(dir);
    let away = b.gt(zero); // outside and pointing away
    let disc = b * b - c;
    let t = -b - disc.sqrt();
    Hit::when(inside | !(away | disc.lt(zero)), L::select(inside, zero, t))
}

/// Distance `t ≥ 0` (m) along the ray `origin + t·dir` to the first point of the box
/// `[min.x, max.x] × [min.y, max.y]` (slab method). `t` is in units of `|dir|`, so metres when
/// `dir` is a unit vector. `Some(0)` when the origin is inside or on the box; `None` when the
/// ray misses it (a ray parallel to a face and outside that face's slab always misses).
///
/// ```
/// use qavoid::sim::geometry::{ray_rect, V2};
///
/// let (min, max) = (V2::new(2.0, -1.0), V2::new(4.0, 1.0));
/// // Along +x from the origin: the left face x = 2.
/// assert_eq!(ray_rect(V2::new(0.0, 0.0), V2::new(1.0, 0.0), min, max), Some(2.0));
/// // Along +x at y = 2, above the box: a miss.
/// assert_eq!(ray_rect(V2::new(0.0, 2.0), V2::new(1.0, 0.0), min, max), None);
/// // From inside: 0.
/// assert_eq!(ray_rect(V2::new(3.0, 0.0), V2::new(0.0, 1.0), min, max), Some(0.0));
/// ```
pub fn ray_rect(origin: V2, dir: V2, min: V2, max: V2) -> Option<f64> {
    ray_rect_in(origin, dir, min, max).option()
}

/// [`ray_rect`] per lane. A lane that misses on the first axis goes on through the second; its
/// `t` is then meaningless, as its mask says.
#[inline(always)]
fn ray_rect_in<L: Lane>(origin: V2<L>, dir: V2<L>, min: V2<L>, max: V2<L>) -> Hit<L> {
    let mut t0 = L::splat(0.0);
    let mut t1 = L::splat(f64::INFINITY);
    let mut miss = L::Mask::splat(false);
    for (o, d, lo, hi) in [(origin.x, dir.x, min.x, max.x), (origin.y, dir.y, min.y, max.y)] {
        let parallel = d.eq(L::splat(0.0));
        let inv = L::splat(1.0) / d;
        let (a, b) = ((lo - o) * inv, (hi - o) * inv);
        let swap = a.gt(b);
        let (a, b) = (L::select(swap, b, a), L::select(swap, a, b));
        let (n0, n1) = (t0.max(a), t1.min(b));
        miss = miss | (parallel & (o.lt(lo) | o.gt(hi))) | (!parallel & n0.gt(n1));
        t0 = L::select(parallel, t0, n0);
        t1 = L::select(parallel, t1, n1);
    }
    Hit::when(!miss, t0)
}

/// The rectangular arena `[0, width] × [0, height]` (world frame, origin at the lower-left
/// corner), bounded by walls. Unlike a [`Shape`], the solid part is everything *outside* the
/// rectangle: queries from outside (or on the boundary) report contact, 0.
///
/// ```
/// use qavoid::sim::geometry::{Arena, V2};
///
/// let a = Arena { width: 8.0, height: 6.0 };
/// let p = V2::new(2.0, 3.0);
/// // The left wall is 2 m away, the others 3, 6 and 3 m.
/// assert_eq!(a.clearance(p), 2.0);
/// assert_eq!(a.ray(p, V2::new(1.0, 0.0)), Some(6.0));
/// // At 45° the top wall (3 m up) comes before the right wall: 3·√2.
/// let d = a.ray(p, V2::from_angle(std::f64::consts::FRAC_PI_4)).unwrap();
/// assert!((d - 3.0 * 2f64.sqrt()).abs() < 1e-12);
/// assert_eq!(a.clearance(V2::new(-1.0, 3.0)), 0.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arena {
    /// Extent along x (m): the walls are the lines x = 0 and x = `width`.
    pub width: f64,
    /// Extent along y (m): the walls are the lines y = 0 and y = `height`.
    pub height: f64,
}

impl Arena {
    /// Distance (m) from an interior point to the nearest wall; 0 on or outside the boundary.
    pub fn clearance(&self, p: V2) -> f64 {
        self.clearance_in(p)
    }

    /// [`Arena::clearance`] per lane.
    #[inline(always)]
    pub(crate) fn clearance_in<L: Lane>(&self, p: V2<L>) -> L {
        let (w, h) = (L::splat(self.width), L::splat(self.height));
        p.x.min(w - p.x).min(p.y).min(h - p.y).max(L::splat(0.0))
    }

    /// Distance (m) along the ray `origin + t·dir` (`dir` a unit vector) from an interior point to
    /// the first wall; `Some(0)` on or outside the boundary; `None` only for a zero `dir`.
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

    /// Nearest distance (m) from the cone's apex to a wall point inside the cone; `Some(0)` when
    /// the apex is on or outside the boundary. Never `None` for finite inputs: from an interior
    /// apex each edge ray reaches some wall. Each wall is the half-plane
    /// beyond one side (convex), so per wall the perpendicular foot is the answer when it lies in
    /// the cone, and otherwise an edge ray gives it.
    pub fn cone(&self, c: &Cone) -> Option<f64> {
        self.cone_in(c).option()
    }

    /// [`Arena::cone`] per lane.
    #[inline(always)]
    pub(crate) fn cone_in<L: Lane>(&self, c: &Cone<L>) -> Hit<L> {
        let zero = L::splat(0.0);
        let apex = c.apex;
        let (w, h) = (L::splat(self.width), L::splat(self.height));
        // Each wall's outward normal is ±x or ±y, so a direction's dot with it is one component,
        // maybe negated: what the dot product gives but for the sign of a zero, which neither
        // the comparison nor the edge rays' test below tells apart. (The dot product itself
        // multiplies by 0 and adds, which the compiler must keep: 3 % of fig7's training in lanes.)
        let (axis, l, r) = (c.axis, c.left, c.right);
        let walls = [
            (axis.x, l.x, r.x, w - apex.x),
            (-axis.x, -l.x, -r.x, apex.x),
            (axis.y, l.y, r.y, h - apex.y),
            (-axis.y, -l.y, -r.y, apex.y),
        ];
        let mut best = Hit::when(L::Mask::splat(false), zero);
        for (along, left, right, dist) in walls {
            let direct = along.ge(c.cos_half);
            // The nearer edge ray's hit, min(dist/left, dist/right) over the rays heading into the
            // wall, with one division: for dist ≥ 0 a rounded quotient never grows with its
            // divisor, so the larger component gives the smaller quotient, bit for bit (dist < 0
            // is an apex beyond the wall, where the answer is 0 whatever this gives).
            let into = left.max(right);
            let edge = Hit::when(into.gt(zero), dist / into);
            let hit = Hit::when(direct | edge.hit, L::select(direct, dist, edge.t));
            best = best.or_min(hit);
        }
        let on_wall = self.clearance_in(apex).eq(zero);
        Hit::when(on_wall | best.hit, L::select(on_wall, zero, best.t))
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
    fn wrap_angle_without_fmod_gives_rem_euclids_bits() {
        // The reference: the definition through `rem_euclid`, for angles inside and outside one
        // turn, both signed zeros, the interval's ends and their neighbours.
        let reference = |a: f64| {
            let w = a.rem_euclid(std::f64::consts::TAU);
            if w > PI {
                w - std::f64::consts::TAU
            } else {
                w
            }
        };
        let tau = std::f64::consts::TAU;
        let mut cases = vec![0.0, -0.0, PI, -PI, tau, -tau, 1e-300, -1e-300, 7.5, -7.5, 1e6, -1e6];
        cases.extend(
            [PI, -PI, tau, -tau]
                .iter()
                .flat_map(|&x: &f64| [f64::from_bits(x.to_bits() + 1), f64::from_bits(x.to_bits() - 1)]),
        );
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..10_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            cases.push((x >> 11) as f64 / (1u64 << 53) as f64 * 30.0 - 15.0);
        }
        for a in &cases {
            assert_eq!(wrap_angle(*a).to_bits(), reference(*a).to_bits(), "{a:e}");
        }
        assert!(wrap_angle(f64::NAN).is_nan() && wrap_angle(f64::INFINITY).is_nan());
        // Eight at a time, as the lanes wrap: chunks within one turn, and chunks that mix in an
        // angle beyond it (the lanes' scalar fallback).
        use crate::lane::F64x8;
        for chunk in cases.chunks_exact(8) {
            let lanes = wrap_angle_in(F64x8::from_array(chunk.try_into().expect("eight"))).to_array();
            for (a, w) in chunk.iter().zip(lanes) {
                assert_eq!(w.to_bits(), reference(*a).to_bits(), "lanes: {a:e}");
            }
        }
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

    /// The cone query asks only the edge ray on the closest point's side: the same bits as
    /// asking both and taking the nearer hit, on random discs and boxes, apexes (inside shapes
    /// included), axes, half-angles up to 80° and bounds. Fails with the other side's ray.
    #[test]
    fn the_cone_query_on_one_edge_is_the_nearer_of_both() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let both = |shape: &Shape, c: &Cone, bound: f64| -> Option<f64> {
            let v = shape.closest_point(c.apex) - c.apex;
            let d = v.norm();
            if d >= bound {
                return None;
            }
            if d == 0.0 || v.dot(c.axis) >= d * c.cos_half {
                return Some(d);
            }
            let t = match (shape.ray(c.apex, c.left), shape.ray(c.apex, c.right)) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            t.filter(|&t| t < bound)
        };
        let mut by_an_edge = 0;
        for case in 0..200_000 {
            let at = V2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
            let shape = if case % 2 == 0 {
                Shape::Circle { center: at, radius: rng.random_range(0.01..3.0) }
            } else {
                let e = V2::new(rng.random_range(0.0..4.0), rng.random_range(0.0..4.0));
                Shape::Rect { min: at, max: at + e }
            };
            let apex = V2::new(rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0));
            let cone =
                Cone::new(apex, V2::from_angle(rng.random_range(-3.2..3.2)), rng.random_range(0.01..1.4));
            let bound = if rng.random_bool(0.5) { f64::INFINITY } else { rng.random_range(0.1..8.0) };
            let (got, want) = (shape.cone_below(&cone, bound), both(&shape, &cone, bound));
            assert_eq!(
                got.map(f64::to_bits),
                want.map(f64::to_bits),
                "case {case}: {shape:?} {cone:?} {bound}"
            );
            let v = shape.closest_point(apex) - apex;
            by_an_edge += usize::from(want.is_some() && v.dot(cone.axis) < v.norm() * cone.cos_half);
        }
        assert!(by_an_edge > 10_000, "only {by_an_edge} answers came from an edge ray");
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

    /// The walls' cone query divides once per wall and reads each direction's component along
    /// the wall's normal: it must give what the two edge rays' own quotients give (the nearer of
    /// dist/left and dist/right over the rays heading into the wall, each a dot product with the
    /// normal), bit for bit, from apexes inside, on and beyond the walls, with cones of any
    /// width.
    #[test]
    fn arena_cone_is_the_nearer_edge_quotient_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let two_divisions = |a: &Arena, c: &Cone| -> Hit<f64> {
            let walls = [
                (V2::new(1.0, 0.0), a.width - c.apex.x),
                (V2::new(-1.0, 0.0), c.apex.x),
                (V2::new(0.0, 1.0), a.height - c.apex.y),
                (V2::new(0.0, -1.0), c.apex.y),
            ];
            let mut best = Hit::when(false, 0.0);
            for (n, dist) in walls {
                let direct = c.axis.dot(n) >= c.cos_half;
                let (l, r) = (c.left.dot(n), c.right.dot(n));
                let edge = Hit::when(l > 0.0, dist / l).or_min(Hit::when(r > 0.0, dist / r));
                best = best.or_min(Hit::when(direct | edge.hit, if direct { dist } else { edge.t }));
            }
            let on_wall = a.clearance(c.apex) == 0.0;
            Hit::when(on_wall | best.hit, if on_wall { 0.0 } else { best.t })
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let mut both_rays = 0;
        for case in 0..20_000 {
            let a = Arena { width: rng.random_range(0.5..20.0), height: rng.random_range(0.5..20.0) };
            let mut apex =
                V2::new(rng.random_range(-1.0..a.width + 1.0), rng.random_range(-1.0..a.height + 1.0));
            if case % 10 == 0 {
                apex.x = [0.0, a.width][case / 10 % 2];
            }
            let c = Cone::new(apex, V2::from_angle(rng.random_range(-3.2..3.2)), rng.random_range(0.01..1.5));
            let (got, want) = (a.cone_in(&c), two_divisions(&a, &c));
            let bits = |h: Hit<f64>| (h.hit, h.hit.then_some(h.t.to_bits()));
            assert_eq!(bits(got), bits(want), "case {case}: {c:?} in {a:?}");
            both_rays += [V2::new(1.0, 0.0), V2::new(0.0, 1.0)]
                .iter()
                .filter(|n| c.left.dot(**n) > 0.0 && c.right.dot(**n) > 0.0)
                .count();
        }
        assert!(both_rays > 1000, "few cones had both edge rays heading into a wall: {both_rays}");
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
