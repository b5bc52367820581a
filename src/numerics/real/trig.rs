//! `libm`'s `atan2` and `asin` for any [`Real`] lane type, with only its operations: musl's
//! general paths for every lane at once, the branches of the argument reduction as per-lane
//! selects, exactly as [`crate::numerics::lanes`] states them (and its AVX2 functions perform
//! them); lanes off the general path take `libm` one by one. The AVX-512 type uses these, eight
//! lanes per instruction.

use super::{Mask, Real};
use crate::numerics::lanes::{
    ASIN_TINY, AT, P_S0, P_S1, P_S2, P_S3, P_S4, P_S5, PI, PI_LO, Q_S1, Q_S2, Q_S3, Q_S4, RATIO_LIMIT, REDUCTION, TINY,
    atan2_special,
};

/// One of the five values of a row of [`REDUCTION`], by interval.
#[inline(always)]
fn pick<T: Real>(v: [f64; 5], r: [T::Mask; 4]) -> T {
    let x = T::select(r[3], T::splat(v[3]), T::splat(v[4]));
    let x = T::select(r[2], T::splat(v[2]), x);
    let x = T::select(r[1], T::splat(v[1]), x);
    T::select(r[0], T::splat(v[0]), x)
}

#[inline(always)]
fn at<T: Real>(i: usize) -> T {
    T::splat(AT[i])
}

/// musl's atan on its general path for t = |x| (`lanes::atan_general`).
#[inline(always)]
fn atan_general<T: Real>(t: T) -> T {
    let first = t.lt(T::splat(0.4375));
    let (x, hi, lo) = if first.all() {
        // Every lane in the first interval (the Euler angles below 23 degrees): there the
        // reduction (1 t + 0) / (0 t + 1) is t exactly and hi = lo = 0, so the selects and the
        // division are skipped with the same result.
        (t, T::zero(), T::zero())
    } else {
        let r = [
            first,
            t.lt(T::splat(0.6875)),
            t.lt(T::splat(1.1875)),
            t.lt(T::splat(2.4375)),
        ];
        let (a, b, c, d) = (
            pick::<T>(REDUCTION[0], r),
            pick::<T>(REDUCTION[1], r),
            pick::<T>(REDUCTION[2], r),
            pick::<T>(REDUCTION[3], r),
        );
        let (hi, lo) = (pick::<T>(REDUCTION[4], r), pick::<T>(REDUCTION[5], r));
        ((a * t + b) / (c * t + d), hi, lo)
    };
    let z = x * x;
    let w = z * z;
    let s1 =
        z * (at::<T>(0) + w * (at::<T>(2) + w * (at::<T>(4) + w * (at::<T>(6) + w * (at::<T>(8) + w * at::<T>(10))))));
    let s2 = w * (at::<T>(1) + w * (at::<T>(3) + w * (at::<T>(5) + w * (at::<T>(7) + w * at::<T>(9)))));
    hi - ((x * (s1 + s2) - lo) - x)
}

/// `libm::atan2(y, x)` per lane, bit for bit.
#[inline(always)]
pub fn atan2<T: Real>(y: T, x: T) -> T {
    let t = (y / x).abs();
    let z = T::select(t.lt(T::splat(TINY)), t, atan_general(t));
    // Quadrants: on the general path x and y are nonzero, so their signs are comparisons with 0.
    let zero = T::zero();
    let r = T::select(x.lt(zero), T::splat(PI) - (z - T::splat(PI_LO)), z);
    let mut r = T::select(y.lt(zero), -r, r);
    let inf = T::splat(f64::INFINITY);
    let ordinary = x.abs().lt(inf)
        & y.abs().lt(inf)
        & x.abs().gt(zero)
        & y.abs().gt(zero)
        & t.lt(T::splat(RATIO_LIMIT))
        & t.gt(T::splat(1.0 / RATIO_LIMIT));
    if (!ordinary).any() {
        for i in 0..T::LANES {
            let (yi, xi) = (y.lane(i), x.lane(i));
            if atan2_special(yi, xi) {
                r.set_lane(i, libm::atan2(yi, xi));
            }
        }
    }
    r
}

/// `libm::asin` per lane, bit for bit: musl's path for |x| < 0.5 (x itself for
/// 2^-1022 <= |x| < 2^-26, else x + x R(x^2)); other lanes through `libm`.
#[inline(always)]
pub fn asin<T: Real>(v: T) -> T {
    let k = T::splat;
    let z = v * v;
    let p = z * (k(P_S0) + z * (k(P_S1) + z * (k(P_S2) + z * (k(P_S3) + z * (k(P_S4) + z * k(P_S5))))));
    let q = k(1.0) + z * (k(Q_S1) + z * (k(Q_S2) + z * (k(Q_S3) + z * k(Q_S4))));
    let general = v + v * (p / q);
    let a = v.abs();
    let itself = a.lt(k(ASIN_TINY)) & !a.lt(k(f64::MIN_POSITIVE));
    let mut r = T::select(itself, v, general);
    let beyond = !a.lt(k(0.5));
    if beyond.any() {
        for i in 0..T::LANES {
            if beyond.lane(i) {
                r.set_lane(i, libm::asin(v.lane(i)));
            }
        }
    }
    r
}
