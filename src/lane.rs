//! Lanes: one piece of arithmetic written once, run on a single f64 or on eight at a time.
//!
//! A [`Lane`] is a number type whose operations act lane by lane: `f64` is the one-lane case,
//! [`F64x8`] holds eight. Code written over `L: Lane` (the sonar's six beams in `sim::geometry`,
//! eight seeds' Q-networks in `agent::mlp`) runs as scalar code with `L = f64` and as vector code with `L = F64x8`, and each lane of the
//! vector rounds exactly as the scalar code does: every operation is an IEEE 754 `+ − × ÷ √` or
//! `f64::min`/`max` per lane, and nothing fuses a multiply-add (Rust never contracts `a * b + c`).
//! Branches become masks: both sides are computed and [`Lane::select`] keeps one, so a lane's
//! value is the one the scalar branch would have produced.
//!
//! [`Kernel`] says which compiled copy of a vectorised loop runs (AVX-512, AVX2 or the
//! baseline); all give the same bits. `QAVOID_KERNEL` in the CLI forces one.
//!
//! ```
//! use qavoid::lane::{F64x8, Lane};
//!
//! // √(x² + 1) on eight values at once equals the scalar expression lane by lane, bit for bit.
//! let xs = [0.5, 1.0, 2.0, 3.0, 1e-3, 7.25, 1e150, -4.0];
//! let v = F64x8::from_array(xs);
//! let r = (v * v + F64x8::splat(1.0)).sqrt().to_array();
//! for (x, r) in xs.iter().zip(r) {
//!     assert_eq!(r.to_bits(), (x * x + 1.0).sqrt().to_bits());
//! }
//! // A branch is a mask and a select: |x| lane by lane.
//! let abs = F64x8::select(v.lt(F64x8::splat(0.0)), -v, v).to_array();
//! assert_eq!(abs[7], 4.0);
//! ```

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};
use std::sync::atomic::{AtomicU8, Ordering};

/// The lanes' comparison result: one bool per lane.
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Every lane `b`.
    fn splat(b: bool) -> Self;
    /// Whether every lane holds: lets a query skip work that no lane's answer uses.
    fn all(self) -> bool;
}

/// A number type whose operations act lane by lane (see the module documentation).
pub trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// One bool per lane.
    type Mask: Mask;
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// √ per lane (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
    /// `f64::min` per lane (a NaN operand gives the other).
    fn min(self, o: Self) -> Self;
    /// `f64::max` per lane (a NaN operand gives the other).
    fn max(self, o: Self) -> Self;
    /// `f64::abs` per lane (the sign bit cleared).
    fn abs(self) -> Self;
    /// The scalar function `f` applied lane by lane: a rare path that has no lane form
    /// (`sim::geometry::wrap_angle` beyond one turn).
    fn each(self, f: impl Fn(f64) -> f64) -> Self;
    /// `self < o` per lane.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self <= o` per lane.
    fn le(self, o: Self) -> Self::Mask;
    /// `self > o` per lane.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self >= o` per lane.
    fn ge(self, o: Self) -> Self::Mask;
    /// `self == o` per lane.
    fn eq(self, o: Self) -> Self::Mask;
    /// Per lane: `a` where `m` holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Which element each lane reads or writes in [`Lane::gather`] and [`Lane::scatter`]: one
    /// `usize` for `f64`, one per lane for [`F64x8`] (each lane's network updates its own row).
    type Index: Copy;
    /// 2^k per lane, where `t` = k + 1.5·2^52 holds the integer k (|k| < 1023) in its low
    /// mantissa bits: t's bits plus 1023, shifted into the exponent field (`num::exp_lanes`).
    fn pow2_of_shifted(t: Self) -> Self;
    /// Per lane `l`: lane `l` of `v[row_l · stride + col]`.
    fn gather(v: &[Self], row: Self::Index, stride: usize, col: usize) -> Self;
    /// Per lane `l`: lane `l` of `v[row_l · stride + col]` becomes lane `l` of `x` (the other
    /// lanes of that element are kept).
    fn scatter(v: &mut [Self], row: Self::Index, stride: usize, col: usize, x: Self);
}

/// Σ aᵢ·bᵢ per lane, in index order (the first product alone, then each next one added), over
/// the shorter of the two slices (no length check); 0 when either is empty. The Q-network's
/// sums (`agent::mlp`), and the batch kernels compute theirs in this order too.
///
/// ```
/// use qavoid::lane::dot;
///
/// assert_eq!(dot(&[2.0, 3.0], &[4.0, 5.0]), 23.0);
/// // Left to right, (1e16 + 1) − 1e16 loses the 1.
/// assert_eq!(dot(&[1e16, 1.0, -1e16], &[1.0, 1.0, 1.0]), 0.0);
/// ```
#[inline(always)]
pub fn dot<L: Lane>(a: &[L], b: &[L]) -> L {
    let n = a.len().min(b.len());
    if n == 0 {
        return L::splat(0.0);
    }
    let mut acc = a[0] * b[0];
    for i in 1..n {
        acc = acc + a[i] * b[i];
    }
    acc
}

impl Mask for bool {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
}

impl Lane for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn each(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    type Index = usize;
    #[inline(always)]
    fn pow2_of_shifted(t: Self) -> Self {
        f64::from_bits(t.to_bits().wrapping_add(1023) << 52)
    }
    #[inline(always)]
    fn gather(v: &[Self], row: usize, stride: usize, col: usize) -> Self {
        v[row * stride + col]
    }
    #[inline(always)]
    fn scatter(v: &mut [Self], row: usize, stride: usize, col: usize, x: Self) {
        v[row * stride + col] = x;
    }
}

/// Lanes in one [`F64x8`]: one AVX-512 register of f64.
pub const WIDTH: usize = 8;

/// `[body(0), body(1), …, body(7)]`: one expression per lane, written out, with no loop. A loop
/// over `0..WIDTH` vectorises in the release profile, but with debug assertions on (the test
/// profile) the standard library checks each iteration's index step inside the loop, and that
/// kept the lanes scalar: the tests' sonar ran about nine times slower than the release build's.
/// Straight-line lanes vectorise at `opt-level = 3` in either profile.
macro_rules! each_lane {
    (|$i:ident| $body:expr) => {
        each_lane!(@lanes $i, $body, 0 1 2 3 4 5 6 7)
    };
    (@lanes $i:ident, $body:expr, $($lane:literal)*) => {
        [$({
            let $i = $lane;
            $body
        }),*]
    };
}
const _: () = assert!(WIDTH == 8, "each_lane! writes out eight lanes");

/// Eight f64 lanes (one AVX-512 register; two AVX2 or four SSE2 registers). Plain arrays,
/// element by element, so that the compiler emits vector instructions for whatever the
/// enclosing function is compiled for (see [`Kernel`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct F64x8([f64; WIDTH]);

/// The comparison result of [`F64x8`]: per lane all ones (true) or all zeros (false), a
/// bit mask that `select` applies with bitwise operations. (Not `[bool; 8]`: LLVM 20 fails to
/// compile bool-vector masks for AVX-512 at `opt-level = 3`, "Cannot select: v2i1 = bitcast".)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct M8([u64; WIDTH]);

impl F64x8 {
    /// The lanes `a`.
    #[inline(always)]
    pub fn from_array(a: [f64; WIDTH]) -> Self {
        F64x8(a)
    }
    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; WIDTH] {
        self.0
    }
    /// Lane `l`, read in place: `to_array()[l]` copied all eight lanes to the stack to read one
    /// (in the lockstep driver's per-lane reads).
    #[inline(always)]
    pub fn get(&self, l: usize) -> f64 {
        self.0[l]
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        F64x8(each_lane!(|i| f(self.0[i])))
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        F64x8(each_lane!(|i| f(self.0[i], o.0[i])))
    }
    #[inline(always)]
    fn cmp(self, o: Self, f: impl Fn(f64, f64) -> bool) -> M8 {
        M8(each_lane!(|i| (f(self.0[i], o.0[i]) as u64).wrapping_neg()))
    }
}

impl M8 {
    /// The mask holding in the lanes where `b` does.
    #[inline(always)]
    pub fn from_array(b: [bool; WIDTH]) -> Self {
        M8(b.map(|b| (b as u64).wrapping_neg()))
    }
    /// The lanes as an array of bools.
    #[inline(always)]
    pub fn to_array(self) -> [bool; WIDTH] {
        self.0.map(|m| m != 0)
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(u64, u64) -> u64) -> Self {
        M8(each_lane!(|i| f(self.0[i], o.0[i])))
    }
}

impl BitAnd for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitand(self, o: M8) -> M8 {
        self.zip(o, |a, b| a & b)
    }
}
impl BitOr for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitor(self, o: M8) -> M8 {
        self.zip(o, |a, b| a | b)
    }
}
impl Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        self.zip(self, |a, _| !a)
    }
}
impl Mask for M8 {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        M8([(b as u64).wrapping_neg(); WIDTH])
    }
    #[inline(always)]
    fn all(self) -> bool {
        let m = self.0;
        (m[0] & m[1] & m[2] & m[3] & m[4] & m[5] & m[6] & m[7]) != 0
    }
}

impl Add for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn add(self, o: F64x8) -> F64x8 {
        self.zip(o, |a, b| a + b)
    }
}
impl Sub for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn sub(self, o: F64x8) -> F64x8 {
        self.zip(o, |a, b| a - b)
    }
}
impl Mul for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn mul(self, o: F64x8) -> F64x8 {
        self.zip(o, |a, b| a * b)
    }
}
impl Div for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn div(self, o: F64x8) -> F64x8 {
        self.zip(o, |a, b| a / b)
    }
}
impl Neg for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn neg(self) -> F64x8 {
        self.map(|a| -a)
    }
}

impl Lane for F64x8 {
    type Mask = M8;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64x8([x; WIDTH])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, f64::min)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, f64::max)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn each(self, f: impl Fn(f64) -> f64) -> Self {
        self.map(f)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M8 {
        self.cmp(o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> M8 {
        self.cmp(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M8 {
        self.cmp(o, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> M8 {
        self.cmp(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M8 {
        self.cmp(o, |a, b| a == b)
    }
    #[inline(always)]
    fn select(m: M8, a: Self, b: Self) -> Self {
        F64x8(each_lane!(|i| f64::from_bits((a.0[i].to_bits() & m.0[i]) | (b.0[i].to_bits() & !m.0[i]))))
    }
    type Index = [usize; WIDTH];
    #[inline(always)]
    fn pow2_of_shifted(t: Self) -> Self {
        F64x8(each_lane!(|i| f64::from_bits(t.0[i].to_bits().wrapping_add(1023) << 52)))
    }
    #[inline(always)]
    fn gather(v: &[Self], row: [usize; WIDTH], stride: usize, col: usize) -> Self {
        let mut r = [0.0; WIDTH];
        for l in 0..WIDTH {
            r[l] = v[row[l] * stride + col].0[l];
        }
        F64x8(r)
    }
    #[inline(always)]
    fn scatter(v: &mut [Self], row: [usize; WIDTH], stride: usize, col: usize, x: Self) {
        for l in 0..WIDTH {
            v[row[l] * stride + col].0[l] = x.0[l];
        }
    }
}

/// Which compiled copy of the vectorised loops runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kernel {
    /// The target's baseline (SSE2 on x86-64), always available.
    Baseline,
    /// AVX2 (with FMA on the CPU, though no kernel fuses a multiply-add).
    Avx2,
    /// AVX-512F (512-bit vectors).
    Avx512,
}

/// The kernel level forced for this process (0: none; else 1 + the kernel's index).
static FORCED: AtomicU8 = AtomicU8::new(0);
/// [`Kernel::detect`]'s answer (0: not asked yet; else 1 + the kernel's index).
static DETECTED: AtomicU8 = AtomicU8::new(0);

impl Kernel {
    /// Every kernel, narrowest first (in the order of their indices).
    const ALL: [Kernel; 3] = [Kernel::Baseline, Kernel::Avx2, Kernel::Avx512];

    /// The kernel the vectorised loops run with: the one forced by [`Kernel::force`], else the
    /// widest this CPU runs. Every kernel gives the same bits; only the speed differs.
    #[inline]
    pub fn current() -> Kernel {
        Kernel::decode(FORCED.load(Ordering::Relaxed)).unwrap_or_else(Kernel::detect)
    }

    /// The kernel a static holds as 1 + its index; `None` for 0 (unset).
    #[inline]
    fn decode(code: u8) -> Option<Kernel> {
        Kernel::ALL.get(usize::from(code).checked_sub(1)?).copied()
    }

    /// Runs every vectorised loop of this process with `kernel` (the CLI's `QAVOID_KERNEL`; the
    /// tests compare every output byte across kernels). Fails if the CPU lacks it.
    pub fn force(kernel: Kernel) -> Result<(), String> {
        if kernel > Kernel::detect() {
            return Err(format!(
                "the {kernel:?} kernel is not supported by this CPU (best: {:?})",
                Kernel::detect()
            ));
        }
        FORCED.store(1 + kernel as u8, Ordering::Relaxed);
        Ok(())
    }

    /// Parses a kernel name: `baseline`, `avx2` or `avx512`.
    pub fn parse(name: &str) -> Result<Kernel, String> {
        match name {
            "baseline" => Ok(Kernel::Baseline),
            "avx2" => Ok(Kernel::Avx2),
            "avx512" => Ok(Kernel::Avx512),
            other => Err(format!("unknown kernel {other:?} (known: baseline, avx2, avx512)")),
        }
    }

    /// The widest kernel this CPU runs (asked of the CPU once per process: every dispatched
    /// call checks it).
    #[inline]
    pub fn detect() -> Kernel {
        Kernel::decode(DETECTED.load(Ordering::Relaxed)).unwrap_or_else(|| {
            let best = Kernel::ask_cpu();
            DETECTED.store(1 + best as u8, Ordering::Relaxed);
            best
        })
    }

    fn ask_cpu() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Kernel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Kernel::Avx2;
            }
        }
        Kernel::Baseline
    }

    /// Every kernel this CPU runs, narrowest first.
    pub fn available() -> Vec<Kernel> {
        let best = Kernel::detect();
        Kernel::ALL.into_iter().filter(|&k| k <= best).collect()
    }

    /// Panics unless this CPU runs `self`.
    #[inline]
    pub fn assert_available(self) {
        assert!(self <= Kernel::detect(), "{self:?} kernel is not supported by this CPU");
    }
}

/// Defines `fn $name(kernel: Kernel, args…) -> R` that runs `$body(args…)` compiled for AVX-512,
/// for AVX2 or for the baseline, as `kernel` says (panicking if the CPU lacks it). `$body` must be
/// `#[inline(always)]` so that it is compiled inside each copy.
macro_rules! dispatch_kernels {
    ($($(#[$meta:meta])* $vis:vis fn $name:ident$(<$g:ident: $bound:path>)?($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $body:ident;)*) => {
        $(
            $(#[$meta])*
            $vis fn $name$(<$g: $bound>)?(kernel: $crate::lane::Kernel, $($arg: $ty),*) $(-> $ret)? {
                #[cfg(target_arch = "x86_64")]
                #[target_feature(enable = "avx512f")]
                fn avx512$(<$g: $bound>)?($($arg: $ty),*) $(-> $ret)? {
                    $body$(::<$g>)?($($arg),*)
                }
                #[cfg(target_arch = "x86_64")]
                #[target_feature(enable = "avx2")]
                fn avx2$(<$g: $bound>)?($($arg: $ty),*) $(-> $ret)? {
                    $body$(::<$g>)?($($arg),*)
                }
                kernel.assert_available();
                match kernel {
                    // SAFETY: assert_available checked that the CPU has the target features.
                    #[cfg(target_arch = "x86_64")]
                    $crate::lane::Kernel::Avx512 => unsafe { avx512$(::<$g>)?($($arg),*) },
                    #[cfg(target_arch = "x86_64")]
                    $crate::lane::Kernel::Avx2 => unsafe { avx2$(::<$g>)?($($arg),*) },
                    _ => $body$(::<$g>)?($($arg),*),
                }
            }
        )*
    };
}

pub(crate) use dispatch_kernels;

#[cfg(test)]
mod tests {
    use super::*;

    /// Values that exercise every comparison edge: signed zeros, infinities, NaN, subnormals.
    const EDGES: [f64; 8] = [0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 5e-324, -1.5, 2.0];

    #[test]
    fn dot_sums_in_index_order_in_every_lane() {
        // (1e16 + 1) − 1e16 loses the 1 in f64: left to right gives 0, other orders 1.
        assert_eq!(dot(&[1e16, 1.0, -1e16], &[1.0, 1.0, 1.0]), 0.0);
        assert_eq!(dot(&[2.0, 3.0], &[4.0, 5.0]), 23.0);
        assert_eq!(dot::<f64>(&[], &[]), 0.0);
        let v = |x: f64| F64x8::from_array([x, 2.0 * x, -x, 0.5, 1.0, 3.0, x, 0.0]);
        let (a, b) = ([v(1e16), v(1.0), v(-1e16)], [v(1.0), v(1.0), v(1.0)]);
        let lanes = dot(&a, &b).to_array();
        for l in 0..WIDTH {
            let (al, bl) = (a.map(|x| x.to_array()[l]), b.map(|x| x.to_array()[l]));
            assert_eq!(lanes[l].to_bits(), dot(&al, &bl).to_bits(), "lane {l}");
        }
    }

    #[test]
    fn gather_and_scatter_address_each_lane_s_own_row() {
        let mut v: Vec<F64x8> =
            (0..6).map(|e| F64x8::from_array(std::array::from_fn(|l| (10 * e + l) as f64))).collect();
        // Rows of stride 2; lane l reads row l % 3, column 1: element 2·(l % 3) + 1.
        let row = std::array::from_fn(|l| l % 3);
        let got = F64x8::gather(&v, row, 2, 1).to_array();
        for l in 0..WIDTH {
            assert_eq!(got[l], (10 * (2 * (l % 3) + 1) + l) as f64);
        }
        F64x8::scatter(&mut v, row, 2, 1, F64x8::splat(-1.0));
        for (e, x) in v.iter().enumerate() {
            for (l, &y) in x.to_array().iter().enumerate() {
                let hit = e == 2 * (l % 3) + 1;
                assert_eq!(y, if hit { -1.0 } else { (10 * e + l) as f64 }, "element {e} lane {l}");
            }
        }
        assert_eq!(f64::gather(&[1.0, 2.0, 3.0, 4.0], 1, 2, 1), 4.0);
    }

    #[test]
    fn every_lane_is_the_scalar_operation_bit_for_bit() {
        let a = F64x8::from_array(EDGES);
        let mut rev = EDGES;
        rev.reverse();
        let b = F64x8::from_array(rev);
        let ops: [(fn(F64x8, F64x8) -> F64x8, fn(f64, f64) -> f64); 6] = [
            (|x, y| x + y, |x, y| x + y),
            (|x, y| x - y, |x, y| x - y),
            (|x, y| x * y, |x, y| x * y),
            (|x, y| x / y, |x, y| x / y),
            (Lane::min, f64::min),
            (Lane::max, f64::max),
        ];
        for (vector, scalar) in ops {
            let r = vector(a, b).to_array();
            for i in 0..WIDTH {
                assert_eq!(r[i].to_bits(), scalar(EDGES[i], rev[i]).to_bits(), "lane {i}");
            }
        }
        let r = a.sqrt().to_array();
        for i in 0..WIDTH {
            assert_eq!(r[i].to_bits(), EDGES[i].sqrt().to_bits());
        }
        let lt = a.lt(b).to_array();
        let eq = a.eq(b).to_array();
        for i in 0..WIDTH {
            assert_eq!(lt[i], EDGES[i] < rev[i]);
            assert_eq!(eq[i], EDGES[i] == rev[i]);
        }
        let s = F64x8::select(a.ge(b), a, b).to_array();
        for i in 0..WIDTH {
            let want = if EDGES[i] >= rev[i] { EDGES[i] } else { rev[i] };
            assert_eq!(s[i].to_bits(), want.to_bits());
        }
    }

    #[test]
    fn all_holds_only_when_every_lane_holds() {
        assert!(M8::splat(true).all() && !M8::splat(false).all());
        let one_false = F64x8::from_array([0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]).gt(F64x8::splat(0.5));
        assert!(!one_false.all() && (one_false | !one_false).all());
        assert!(true.all() && !false.all());
    }

    #[test]
    fn kernels_are_ordered_and_parsed() {
        assert!(Kernel::Baseline < Kernel::Avx2 && Kernel::Avx2 < Kernel::Avx512);
        assert_eq!(Kernel::parse("avx2"), Ok(Kernel::Avx2));
        assert!(Kernel::parse("sse9").unwrap_err().contains("known: baseline, avx2, avx512"));
        assert_eq!(Kernel::available()[0], Kernel::Baseline);
    }
}
