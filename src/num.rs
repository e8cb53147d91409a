//! Portable numerics: every transcendental function the simulator and the learners use, computed
//! the same way on every CPU and with every C library, so that a run gives the same bits
//! anywhere (rapier's `enhanced-determinism` is the model).
//!
//! - `exp`, `sigmoid` and `tanh` are the project's own: a Cody–Waite reduction and a polynomial,
//!   written once and generic over f32 and f64, so that the per-sample forward pass, the batch
//!   kernels and the lanes all run this very code. Nothing here fuses a multiply-add: Rust never
//!   contracts `a * b + c`, so a vector kernel compiled for AVX-512 rounds every lane exactly as
//!   the scalar baseline does (measured in `results/bench`: fusing saved too little to pay for a
//!   software `fma` on the CPUs without one, which would be needed for the same bits there).
//! - `sin_cos`, `atan2`, `acos`, `hypot`, `ln` and `pow` come from the `libm` crate, a pure-Rust
//!   port of musl's libm: no platform libm, whose last bits differ between glibc, musl and macOS.
//!   `sin_cos_lanes` is its sincos across eight lanes, with libm's bits.
//! - `sqrt`, `+`, `−`, `×`, `÷` are IEEE 754 operations, exact to the last bit everywhere;
//!   `lane::dot` sums in a fixed order.
//!
//! ```
//! use qavoid::num::{exp, sigmoid, tanh};
//!
//! // e¹ and σ(ln 3) = 3/(3 + 1) = 0.75, each to within a few ulp.
//! assert!((exp(1.0f64) - std::f64::consts::E).abs() <= 4.0 * f64::EPSILON * std::f64::consts::E);
//! assert!((sigmoid(3f64.ln()) - 0.75).abs() < 1e-15);
//! assert!((tanh(2f64.ln()) - 0.6).abs() < 1e-15); // tanh(ln 2) = (4 − 1)/(4 + 1)
//! ```

#![warn(missing_docs)]

use crate::lane::{F64x8, Lane, M8, WIDTH};

/// A float type the kernels run in: f32 or f64 (the crate implements it for those two only); the
/// constants give [`sigmoid`] and [`tanh`] their per-type clamps.
pub trait Float:
    Copy
    + PartialOrd
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// |z| beyond which [`sigmoid`] is clamped: 1/(1 + e^CLAMP) stays a normal number (80 for
    /// f32, 700 for f64).
    const SIGMOID_CLAMP: Self;
    /// |z| beyond which [`tanh`] is ±1 to the last bit (10 for f32, 20 for f64).
    const TANH_CLAMP: Self;
    /// e^x: exact to a few ulp where the result is a normal number (f32: x in [−87, 88], f64:
    /// [−708, 709]), 0 below that range (where it would be subnormal), and e^88 or e^709 above
    /// (so `exp(+∞)` is finite). NaN gives NaN.
    fn exp(x: Self) -> Self;
    /// [`sigmoid`] in this type.
    fn sigmoid(z: Self) -> Self;
    /// [`tanh`] in this type.
    fn tanh(z: Self) -> Self;
}

/// `x` clamped to [lo, hi] by two comparisons (vector min/max; NaN passes through). Unlike
/// `f64::clamp` it never panics: with `lo > hi` the result is `hi`.
///
/// ```
/// use qavoid::num::clamp;
///
/// assert_eq!(clamp(5.0, -1.0, 1.0), 1.0);
/// assert_eq!(clamp(-0.5f32, -1.0, 1.0), -0.5);
/// assert!(clamp(f64::NAN, -1.0, 1.0).is_nan());
/// ```
#[inline(always)]
pub fn clamp<T: Float>(x: T, lo: T, hi: T) -> T {
    let x = if x < lo { lo } else { x };
    if x > hi {
        hi
    } else {
        x
    }
}

impl Float for f32 {
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    const SIGMOID_CLAMP: f32 = 80.0;
    const TANH_CLAMP: f32 = 10.0;

    #[inline(always)]
    fn exp(x: f32) -> f32 {
        let below = x < -87.0;
        let e = exp_in_range_f32(clamp(x, -87.0, 88.0));
        if below {
            0.0
        } else {
            e
        }
    }
    #[inline(always)]
    fn sigmoid(z: f32) -> f32 {
        let z = clamp(z, -Self::SIGMOID_CLAMP, Self::SIGMOID_CLAMP);
        // −z is inside exp's range, where `exp` is `exp_in_range_f32` (no clamp to apply).
        1.0 / (1.0 + exp_in_range_f32(-z))
    }
    #[inline(always)]
    fn tanh(z: f32) -> f32 {
        let z = clamp(z, -Self::TANH_CLAMP, Self::TANH_CLAMP);
        1.0 - 2.0 / (exp_in_range_f32(z + z) + 1.0)
    }
}

/// f32's [`exp`] for x in [−87, 88], where it neither clamps nor flushes: [`sigmoid`] and
/// [`tanh`] clamp their arguments well inside that range, so they call this and skip exp's own
/// clamp (the same bits as `exp` there).
///
/// x = k·ln2 + r, |r| ≤ ln2/2; e^x = 2^k · e^r, with e^r = 1 + r + r²·q(r) and q of degree 4,
/// fitted for the least maximum relative error of e^r on [−ln2/2, ln2/2] (3.1e-9 before
/// rounding, against f32's half ulp of 6e-8). Checked once over every f32 in [−87, 88]: within
/// one ulp of the correctly rounded e^x, as Cephes' degree-7 polynomial that it replaced, and
/// the sigmoid within three ulp (Cephes': two). q is taken in Estrin's order,
/// (q₀ + q₁r) + r²(q₂ + q₃r) + r⁴q₄, whose chain of dependent operations is shorter than
/// Horner's (the f32 batch kernels 1.13–1.2× faster, `results/bench/GAPS.md`). No committed
/// result computes in f32, so this changed no result.
#[inline(always)]
fn exp_in_range_f32(x: f32) -> f32 {
    const SHIFT: f32 = 12_582_912.0; // 1.5·2^23: adding it rounds to an integer in the low bits.
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const C1: f32 = 355.0 / 512.0; // ln2 = C1 + C2, C1 with few bits so k·C1 is exact.
    const C2: f32 = -2.121_944_4e-4;
    const Q: [f32; 5] = [0.499_999_94, 0.166_665_21, 0.041_668_39, 0.008_368_71, 0.001_381_461_3];
    let t = x * LOG2E + SHIFT;
    let k = t - SHIFT;
    let r = (x - k * C1) - k * C2;
    let r2 = r * r;
    let q = (Q[0] + Q[1] * r) + r2 * (Q[2] + Q[3] * r) + (r2 * r2) * Q[4];
    let e = (1.0 + r) + r2 * q;
    // t's mantissa holds 2^22 + k; shifting (k + 127) into the exponent field builds 2^k.
    let scale = f32::from_bits(t.to_bits().wrapping_add(127) << 23);
    e * scale
}

impl Float for f64 {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    const SIGMOID_CLAMP: f64 = 700.0;
    const TANH_CLAMP: f64 = 20.0;

    #[inline(always)]
    fn exp(x: f64) -> f64 {
        exp_lanes(x)
    }
    #[inline(always)]
    fn sigmoid(z: f64) -> f64 {
        sigmoid_lanes(z)
    }
    #[inline(always)]
    fn tanh(z: f64) -> f64 {
        tanh_lanes(z)
    }
}

/// `x` clamped to [lo, hi] lane by lane, exactly as [`clamp`] (NaN passes through).
#[inline(always)]
pub fn clamp_lanes<L: Lane>(x: L, lo: f64, hi: f64) -> L {
    let (lo, hi) = (L::splat(lo), L::splat(hi));
    let x = L::select(x.lt(lo), lo, x);
    L::select(x.gt(hi), hi, x)
}

/// f64's [`exp`] lane by lane, written once: `exp::<f64>` is the one-lane case, so every lane of
/// an `F64x8` gets the scalar bits, and the branches are selects, so the lanes run as vector
/// code. x = k·ln2 + r, |r| ≤ ln2/2; e^r by its Taylor series to r^12 (truncation < 3e-16).
#[inline(always)]
pub fn exp_lanes<L: Lane>(x: L) -> L {
    let below = x.lt(L::splat(-708.0));
    let e = exp_in_range_lanes(clamp_lanes(x, -708.0, 709.0));
    L::select(below, L::splat(0.0), e)
}

/// [`exp_lanes`] for x in [−708, 709], where it neither clamps nor flushes: the sigmoid and tanh
/// clamp their arguments well inside that range, so they call this and skip exp's own clamp
/// (the same bits as `exp_lanes` there).
#[inline(always)]
fn exp_in_range_lanes<L: Lane>(x: L) -> L {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5·2^52
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const C1: f64 = 6.931_457_519_531_25e-1; // ln2 = C1 + C2 (Cody–Waite)
    const C2: f64 = 1.428_606_820_309_417_3e-6;
    const INV_FACT: [f64; 11] = [
        1.0 / 479_001_600.0, // 1/12!
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        1.0 / 2.0,
    ];
    let t = x * L::splat(LOG2E) + L::splat(SHIFT);
    let k = t - L::splat(SHIFT);
    let r = x - k * L::splat(C1);
    let r = r - k * L::splat(C2);
    let mut p = L::splat(INV_FACT[0]);
    for &c in &INV_FACT[1..] {
        p = p * r + L::splat(c);
    }
    let e = p * (r * r) + r + L::splat(1.0);
    e * L::pow2_of_shifted(t)
}

/// f64's [`sigmoid`] lane by lane (the one-lane case is `sigmoid::<f64>`).
#[inline(always)]
pub fn sigmoid_lanes<L: Lane>(z: L) -> L {
    let c = <f64 as Float>::SIGMOID_CLAMP;
    let z = clamp_lanes(z, -c, c);
    L::splat(1.0) / (L::splat(1.0) + exp_in_range_lanes(-z))
}

/// f64's [`tanh`] lane by lane (the one-lane case is `tanh::<f64>`).
#[inline(always)]
pub fn tanh_lanes<L: Lane>(z: L) -> L {
    let c = <f64 as Float>::TANH_CLAMP;
    let z = clamp_lanes(z, -c, c);
    L::splat(1.0) - L::splat(2.0) / (exp_in_range_lanes(z + z) + L::splat(1.0))
}

/// e^x (see [`Float::exp`]): a Cody–Waite range reduction x = k·ln 2 + r, |r| ≤ ln 2 / 2, then a
/// polynomial for e^r (degree 6 fitted for f32, Taylor to r¹² for f64) scaled by 2^k.
///
/// ```
/// use qavoid::num::exp;
///
/// // Against the correctly rounded e and e⁻¹⁰ = 4.5399929762484854e-5.
/// let e = std::f64::consts::E;
/// assert!((exp(1.0f64) - e).abs() <= 4.0 * f64::EPSILON * e);
/// assert!((exp(-10.0f64) / 4.5399929762484854e-5 - 1.0).abs() < 2e-15);
/// assert!((exp(1.0f32) - std::f32::consts::E).abs() <= 2e-7 * std::f32::consts::E);
/// assert_eq!(exp(0.0f64), 1.0);
/// // Below the normal range: 0, not a subnormal.
/// assert_eq!(exp(-800.0f64), 0.0);
/// ```
#[inline(always)]
pub fn exp<T: Float>(x: T) -> T {
    T::exp(x)
}

/// The logistic sigmoid 1 / (1 + e^−z), its argument clamped so that no intermediate is
/// subnormal or infinite: the activation of the Q-network's hidden layer (§III: "Sigmoid
/// function is used in hidden layer"). The result is in (0, 1] (exactly 1 for large z, never 0);
/// NaN gives NaN.
///
/// ```
/// use qavoid::num::sigmoid;
///
/// assert_eq!(sigmoid(0.0f64), 0.5);
/// // σ(ln 3) = 1 / (1 + 1/3) = 0.75.
/// assert!((sigmoid(3f64.ln()) - 0.75).abs() < 1e-15);
/// assert!((sigmoid(3f32.ln()) - 0.75).abs() < 1e-6);
/// assert_eq!(sigmoid(1e6f64), 1.0);
/// assert!(sigmoid(-1e6f64) > 0.0);
/// ```
#[inline(always)]
pub fn sigmoid<T: Float>(z: T) -> T {
    T::sigmoid(z)
}

/// tanh z = 1 − 2 / (e^{2z} + 1), its argument clamped where the result is ±1 anyway. Accurate
/// to a few ulp of 1 in absolute terms; near 0 the subtraction cancels, so the relative error of
/// tiny results is larger (`tanh(1e-10)` is off by about 1e-7 relative).
#[inline(always)]
pub fn tanh<T: Float>(z: T) -> T {
    T::tanh(z)
}

/// (sin a, cos a), `a` in radians (`libm::sincos`).
#[inline]
pub fn sin_cos(a: f64) -> (f64, f64) {
    libm::sincos(a)
}

/// [`sin_cos`] of each lane, bit for bit: libm's algorithm (FreeBSD's `s_sin.c`) across the lanes
/// for |a| up to about 5π/4, which holds every heading (−π, π]; a lane outside that, or near
/// ±π/2 or ±π where libm reduces the argument another way, or below 2⁻²⁷·√2, or not finite,
/// calls [`sin_cos`] itself. The lanes take each reduction by n·π/2 (n from −2 to 2, libm's
/// constants in two parts), both of libm's kernels and its quadrant's swap and signs, with the
/// same operations in the same order; nothing fuses.
pub fn sin_cos_lanes(a: F64x8) -> (F64x8, F64x8) {
    sin_cos_lanes_with(crate::lane::Kernel::current(), a)
}

// The lanes' sine and cosine compiled for AVX-512, AVX2 and the baseline: the same bits from each.
crate::lane::dispatch_kernels! {
    fn sin_cos_lanes_with(a: F64x8) -> (F64x8, F64x8) => sin_cos_lanes_body;
}

#[inline(always)]
fn sin_cos_lanes_body(a: F64x8) -> (F64x8, F64x8) {
    // libm's π/2 in two parts (`rem_pio2`) and its kernels' coefficients (`k_sin`, `k_cos`), by
    // their bits as libm's source gives them.
    const PIO2_1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
    const PIO2_1T: f64 = f64::from_bits(0x3dd0_b461_1a62_6331);
    const S: [f64; 6] = [
        f64::from_bits(0xbfc5_5555_5555_5549),
        f64::from_bits(0x3f81_1111_1110_f8a6),
        f64::from_bits(0xbf2a_01a0_19c1_61d5),
        f64::from_bits(0x3ec7_1de3_57b1_fe7d),
        f64::from_bits(0xbe5a_e5e6_8a2b_9ceb),
        f64::from_bits(0x3de5_d93a_5acf_d57c),
    ];
    const C: [f64; 6] = [
        f64::from_bits(0x3fa5_5555_5555_554c),
        f64::from_bits(0xbf56_c16c_16c1_5177),
        f64::from_bits(0x3efa_01a0_19cb_1590),
        f64::from_bits(0xbe92_7e4f_809c_52ad),
        f64::from_bits(0x3e21_ee9e_bdb4_b1c4),
        f64::from_bits(0xbda8_fae9_be88_38d4),
    ];
    // Each lane's multiple n of π/2, as libm's `sincos` and `rem_pio2` choose it, and whether
    // the lanes' path is libm's there. Without branches, as the lanes' quadrants vary at
    // random; in plain loops, as a closure or an array `map` that the compiler leaves out of
    // line is compiled for the baseline, not for the calling kernel.
    let xs = a.to_array();
    let (mut n, mut ours) = ([0i32; WIDTH], [false; WIDTH]);
    let (mut c1, mut c1t) = ([0.0; WIDTH], [0.0; WIDTH]);
    for l in 0..WIDTH {
        let ix = (xs[l].to_bits() >> 32) as u32 & 0x7fff_ffff;
        let k = i32::from(ix > 0x3fe9_21fb) + i32::from(ix > 0x4002_d97c);
        ours[l] = (0x3e46_a09e..=0x400f_6a7a).contains(&ix) && !(k > 0 && ix & 0xfffff == 0x921fb);
        n[l] = if xs[l].is_sign_negative() { -k } else { k };
        (c1[l], c1t[l]) = (f64::from(n[l]) * PIO2_1, f64::from(n[l]) * PIO2_1T);
    }
    let mut masks = [[false; WIDTH]; 4];
    for l in 0..WIDTH {
        masks[0][l] = n[l] == 0;
        masks[1][l] = n[l] & 1 == 1;
        masks[2][l] = n[l] & 2 != 0;
        masks[3][l] = (n[l] + 1) & 2 != 0;
    }
    let [unreduced, swap, negate_sin, negate_cos] = masks.map(M8::from_array);
    // x − n·π/2 as y0 + y1; for n = 0, y0 = x and y1 = +0, what libm's kernels take unreduced
    // (x − 0 is x, and (x − x) − 0 is +0).
    let (c1, c1t) = (F64x8::from_array(c1), F64x8::from_array(c1t));
    let z = a - c1;
    let y0 = z - c1t;
    let y1 = (z - y0) - c1t;
    let sp = F64x8::splat;
    // k_sin(y0, y1, iy): iy = 0 unreduced, 1 reduced.
    let zz = y0 * y0;
    let ww = zz * zz;
    let r = sp(S[1]) + zz * (sp(S[2]) + zz * sp(S[3])) + zz * ww * (sp(S[4]) + zz * sp(S[5]));
    let v = zz * y0;
    let sin = F64x8::select(
        unreduced,
        y0 + v * (sp(S[0]) + zz * r),
        y0 - ((zz * (sp(0.5) * y1 - v * r) - y1) - v * sp(S[0])),
    );
    // k_cos(y0, y1).
    let r = zz * (sp(C[0]) + zz * (sp(C[1]) + zz * sp(C[2])))
        + ww * ww * (sp(C[3]) + zz * (sp(C[4]) + zz * sp(C[5])));
    let hz = sp(0.5) * zz;
    let w = sp(1.0) - hz;
    let cos = w + (((sp(1.0) - w) - hz) + (zz * r - y0 * y1));
    // The quadrant n & 3: 0 (s, c), 1 (c, −s), 2 (−s, −c), 3 (−c, s).
    let (s, c) = (F64x8::select(swap, cos, sin), F64x8::select(swap, sin, cos));
    let (s, c) = (F64x8::select(negate_sin, -s, s), F64x8::select(negate_cos, -c, c));
    if ours.iter().all(|&o| o) {
        return (s, c);
    }
    let (mut s, mut c) = (s.to_array(), c.to_array());
    for l in 0..WIDTH {
        if !ours[l] {
            (s[l], c[l]) = sin_cos(xs[l]);
        }
    }
    (F64x8::from_array(s), F64x8::from_array(c))
}

/// sin a, `a` in radians (`libm::sin`).
#[inline]
pub fn sin(a: f64) -> f64 {
    libm::sin(a)
}

/// cos a, `a` in radians (`libm::cos`).
#[inline]
pub fn cos(a: f64) -> f64 {
    libm::cos(a)
}

/// The angle of (x, y), in (−π, π] (rad, counter-clockwise from +x; note the argument order
/// `atan2(y, x)`; `libm::atan2`). Signed zeros follow C99: `y` = −0.0 with `x < 0` gives −π.
///
/// ```
/// use qavoid::num::atan2;
/// use std::f64::consts::PI;
///
/// assert!((atan2(1.0, -1.0) - 0.75 * PI).abs() < 1e-15);
/// assert_eq!(atan2(0.0, -1.0), PI);
/// assert_eq!(atan2(-0.0, -1.0), -PI);
/// ```
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// arccos x in [0, π] (rad); NaN outside [−1, 1] (`libm::acos`).
#[inline]
pub fn acos(x: f64) -> f64 {
    libm::acos(x)
}

/// √(x² + y²) without overflow (slower than `sqrt(x² + y²)`; for sizes, not for hot loops;
/// `libm::hypot`).
///
/// ```
/// assert_eq!(qavoid::num::hypot(3.0, 4.0), 5.0);
/// ```
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}

/// Natural logarithm (`libm::log`): −∞ at 0, NaN below 0.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// Base-10 logarithm (`libm::log10`): −∞ at 0, NaN below 0.
#[inline]
pub fn log10(x: f64) -> f64 {
    libm::log10(x)
}

/// x^y (`libm::pow`, with C99's special cases, e.g. `pow(x, 0) = 1` for every x, NaN included).
///
/// ```
/// use qavoid::num::pow;
///
/// assert_eq!(pow(2.0, 10.0), 1024.0);
/// assert_eq!(pow(f64::NAN, 0.0), 1.0);
/// ```
#[inline]
pub fn pow(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// The largest f64 `t` whose rounded square root is at most `r`: for every f64 `x ≥ 0` (a
/// squared norm is one, or NaN), `x.sqrt() <= r` exactly when `x <= t`, so a distance test
/// `v.norm() <= r` may compare the squared norm instead and skip the square root, with the same
/// answer bit for bit. (An IEEE square root is correctly rounded, so `x ↦ x.sqrt()` never
/// decreases: the `x ≥ 0` it takes to at most `r` are all those up to some `t`, found here from
/// `r·r` in a few ulp steps. A NaN `x` fails both tests.) −∞ for a negative or NaN `r` (no
/// square root is at most it), +∞ for +∞.
///
/// ```
/// use qavoid::num::largest_square_within;
///
/// let t = largest_square_within(0.3);
/// assert!(t.sqrt() <= 0.3 && t.next_up().sqrt() > 0.3);
/// assert_eq!(largest_square_within(0.0), 0.0);
/// assert_eq!(largest_square_within(-1.0), f64::NEG_INFINITY);
/// ```
pub fn largest_square_within(r: f64) -> f64 {
    if r.is_nan() || r < 0.0 {
        return f64::NEG_INFINITY;
    }
    if r == f64::INFINITY {
        return f64::INFINITY;
    }
    let mut t = (r * r).min(f64::MAX);
    while t.sqrt() > r {
        t = t.next_down();
    }
    while t < f64::MAX && t.next_up().sqrt() <= r {
        t = t.next_up();
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes' sine and cosine are libm's, bit for bit: evenly spaced and random angles over
    /// [−4, 4] (beyond 5π/4 the lanes call libm), each of libm's thresholds and its neighbours
    /// (where the reduction or the kernel changes), ±π/2 and ±π (libm's other reduction), tiny,
    /// zero, huge and non-finite arguments; eight different cases in the lanes at once, at every
    /// kernel level.
    #[test]
    fn sin_cos_lanes_is_libm_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut xs: Vec<f64> = (0..=80_000).map(|k| -4.0 + 8.0 * f64::from(k) / 80_000.0).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        xs.extend((0..200_000).map(|_| rng.random_range(-4.0..4.0)));
        let pi = std::f64::consts::PI;
        for high in
            [0x3e46_a09e_u64, 0x3fe9_21fb, 0x3fe9_21fc, 0x4002_d97c, 0x4002_d97d, 0x400f_6a7a, 0x400f_6a7b]
        {
            for low in [0, 1, 0x5444_2d18, 0xffff_ffff] {
                xs.push(f64::from_bits(high << 32 | low));
            }
        }
        for x in [
            pi / 4.0,
            pi / 2.0,
            3.0 * pi / 4.0,
            pi,
            5.0 * pi / 4.0,
            1e-9,
            1e-300,
            0.0,
            1e6,
            f64::INFINITY,
            f64::NAN,
        ] {
            xs.extend([x, x.next_up(), x.next_down()]);
        }
        xs.extend(xs.clone().iter().map(|x| -x));
        let bits = |(s, c): (f64, f64)| (s.to_bits(), c.to_bits());
        let mut reduced = 0;
        for chunk in xs.chunks(WIDTH) {
            let a: [f64; WIDTH] = std::array::from_fn(|l| chunk[l % chunk.len()]);
            for kernel in crate::lane::Kernel::available() {
                let (s, c) = sin_cos_lanes_with(kernel, F64x8::from_array(a));
                for (l, &x) in a.iter().enumerate() {
                    let got = (s.get(l), c.get(l));
                    assert_eq!(bits(got), bits(sin_cos(x)), "{kernel:?}: sin_cos_lanes({x:e}) = {got:?}");
                }
            }
            reduced += a.iter().filter(|x| x.abs() > 0.8 && x.abs() < 3.9).count();
        }
        assert!(reduced > 100_000, "{reduced} lanes took a reduction");
    }

    #[test]
    fn exp_is_accurate_over_its_range() {
        // Against libm's exp (correctly rounded to within an ulp): f64 within 4 ulp, f32 within
        // 2e-7 relative.
        let mut worst: f64 = 0.0;
        for k in -6989..=6990 {
            let x = f64::from(k) * 0.1013;
            let (want, got) = (libm::exp(x), exp(x));
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 4.0 * f64::EPSILON, "f64 worst relative error {worst:e}");
        let mut worst: f64 = 0.0;
        for k in -870..=880 {
            let x = k as f32 * 0.1;
            let (want, got) = (libm::exp(f64::from(x)), f64::from(exp(x)));
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 2e-7, "f32 worst relative error {worst:e}");
        // f32 within one ulp of the correctly rounded value (libm's f64 exp rounded to f32) and
        // the sigmoid within three, on a million evenly spaced f32 of [−87, 88] (every f32 there
        // was checked once, with the same bounds; a degree-3 q fails the first).
        let ulps = |a: f32, b: f32| (i64::from(a.to_bits() as i32) - i64::from(b.to_bits() as i32)).abs();
        let (mut exp_ulps, mut sigmoid_ulps) = (0, 0);
        for k in 0..=1_000_000 {
            let x = -87.0 + 175.0 * k as f32 / 1e6;
            exp_ulps = exp_ulps.max(ulps(exp(x), libm::exp(f64::from(x)) as f32));
            if x.abs() <= <f32 as Float>::SIGMOID_CLAMP {
                let want = (1.0 / (1.0 + libm::exp(-f64::from(x)))) as f32;
                sigmoid_ulps = sigmoid_ulps.max(ulps(sigmoid(x), want));
            }
        }
        assert!(exp_ulps <= 1 && sigmoid_ulps <= 3, "f32 exp {exp_ulps} ulp, sigmoid {sigmoid_ulps} ulp");
        // Below the normal range: 0, not a subnormal.
        assert_eq!(exp(-710.0f64), 0.0);
        assert_eq!(exp(-1e300f64), 0.0);
        assert_eq!(exp(-90.0f32), 0.0);
    }

    #[test]
    fn sigmoid_and_tanh_hand_computed_and_saturating() {
        assert_eq!(sigmoid(0.0f64), 0.5);
        assert_eq!(tanh(0.0f64), 0.0);
        // σ(ln 3) = 3/4, tanh(ln 2) = 3/5.
        assert!((sigmoid(3f64.ln()) - 0.75).abs() < 1e-15);
        assert!((tanh(2f64.ln()) - 0.6).abs() < 1e-15);
        assert_eq!(sigmoid(1e6f64), 1.0);
        assert!(sigmoid(-1e6f64) > 0.0 && sigmoid(-1e6f64).is_normal());
        assert_eq!(tanh(1e6f64), 1.0);
        assert_eq!(tanh(-1e6f64), -1.0);
        assert!(sigmoid(f64::NAN).is_nan());
    }

    /// sigmoid and tanh are built on the project's exp, bit for bit, in both precisions, not on
    /// the platform's (an `f32` impl's `Self::exp` names the inherent `f32::exp`, glibc's `expf`,
    /// which once slipped in: it rounds differently and is 30× slower in the batch kernels).
    #[test]
    fn sigmoid_and_tanh_use_the_projects_exp() {
        // Their formulas over the public, clamping exp, bit for bit, past their clamps and at
        // NaN too (they call exp's core without its clamp, which their own clamps make a no-op).
        // A NaN only as a NaN: its sign is not fixed (the compiler may swap the operands of an
        // addition, and x86 returns the first operand's NaN), and no result holds one.
        fn same<T: Float + Into<f64>>(a: T, b: T, what: &str) {
            let (a, b): (f64, f64) = (a.into(), b.into());
            assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{what}: {a:e} vs {b:e}");
        }
        let (sc, tc) = (<f64 as Float>::SIGMOID_CLAMP, <f64 as Float>::TANH_CLAMP);
        let (sc32, tc32) = (<f32 as Float>::SIGMOID_CLAMP, <f32 as Float>::TANH_CLAMP);
        let zs = (-120_000..=120_000).map(|i| i as f64 * 1e-2).chain([0.0, -0.0, 1e300, -1e300, f64::NAN]);
        let mut platform_differs = 0;
        for z in zs {
            let (c, t) = (clamp(z, -sc, sc), clamp(z, -tc, tc));
            let e = <f64 as Float>::exp(-c);
            same(sigmoid(z), 1.0 / (1.0 + e), &format!("f64 sigmoid({z})"));
            let e2 = <f64 as Float>::exp(t + t);
            same(tanh(z), 1.0 - 2.0 / (e2 + 1.0), &format!("f64 tanh({z})"));
            let z = z as f32;
            let (c, t) = (clamp(z, -sc32, sc32), clamp(z, -tc32, tc32));
            let e = <f32 as Float>::exp(-c);
            same(sigmoid(z), 1.0 / (1.0 + e), &format!("f32 sigmoid({z})"));
            let e2 = <f32 as Float>::exp(t + t);
            same(tanh(z), 1.0 - 2.0 / (e2 + 1.0), &format!("f32 tanh({z})"));
            platform_differs += usize::from(z.abs() < sc32 && e.to_bits() != (-z).exp().to_bits());
        }
        // The check can fail: here the two exps differ in the last bit somewhere.
        assert!(platform_differs > 0, "the project's f32 exp equals the platform's everywhere sampled");
    }

    #[test]
    fn libm_functions_hand_computed() {
        let (s, c) = sin_cos(std::f64::consts::FRAC_PI_6);
        assert!((s - 0.5).abs() < 1e-15 && (c - 0.75f64.sqrt()).abs() < 1e-15);
        assert!((atan2(1.0, -1.0) - 0.75 * std::f64::consts::PI).abs() < 1e-15);
        assert_eq!(hypot(3.0, 4.0), 5.0);
        assert!((pow(0.02, 0.5) - 0.02f64.sqrt()).abs() < 1e-16);
        assert!((ln(std::f64::consts::E) - 1.0).abs() < 1e-15);
    }

    /// `largest_square_within(r)` is the boundary of `x.sqrt() <= r`: checked for random `r`
    /// over every scale (subnormal squares, near √f64::MAX) and hand-picked ones (exact squares,
    /// 0.3, 0.15), at `t` and its neighbours a few ulp either side; the boundary differs from
    /// `r·r` for some of them, so a bare `r·r` fails the test.
    #[test]
    fn largest_square_within_is_the_square_roots_boundary() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut rs = vec![0.0, 0.15, 0.3, 0.5, 2.0, 3.0, 1e-160, 5e-324, f64::MAX.sqrt(), f64::MAX];
        rs.extend(
            (0..20_000).map(|_| 10f64.powf(rng.random_range(-170.0..154.0)) * rng.random_range(1.0..10.0)),
        );
        let mut not_r_squared = 0;
        for r in rs {
            let t = largest_square_within(r);
            not_r_squared += usize::from(t != r * r);
            let (mut lo, mut hi) = (t, t);
            for _ in 0..4 {
                if lo >= 0.0 {
                    assert!(lo.sqrt() <= r, "r {r:e}: {lo:e} inside");
                }
                lo = lo.next_down();
                if hi < f64::MAX {
                    hi = hi.next_up();
                    assert!(hi.sqrt() > r, "r {r:e}: {hi:e} outside");
                }
            }
        }
        assert!(not_r_squared > 100, "only {not_r_squared} boundaries differ from r·r");
        for r in [-1.0, f64::NAN] {
            assert_eq!(largest_square_within(r), f64::NEG_INFINITY);
        }
        assert_eq!(largest_square_within(f64::INFINITY), f64::INFINITY);
    }
}
