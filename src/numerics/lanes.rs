//! The inverse trigonometric functions of the Euler angles for several samples at once, bit for
//! bit equal to `libm`'s (a port of musl, which the scalar kernel calls): the building block a
//! lane-batched kernel needs to keep its results
//! identical to the scalar one's. In the scalar kernel `atan`, `asin` and `atan2` take about 16%
//! of a paired LQR + MRAC campaign's simulation time (perf, motor_faults.toml); left scalar per
//! lane they would cap a 4-lane kernel at about 2.7x.
//!
//! Each function evaluates musl's general path for every lane with the branches of its argument
//! reduction turned into per-lane selections of coefficients, performing exactly musl's
//! operations in musl's order (no fused multiply-add), so each lane rounds as the scalar
//! function does. Lanes outside the general path (NaN, zeros, infinities, |asin argument| >= 0.5,
//! extreme ratios) are rare in flight and take `libm` itself.
//!
//! Measured (`cargo bench --bench lanes`, 2-core Intel Xeon): the compiler does not vectorise the
//! portable functions (they run at 0.8x of `libm` per sample, with or without AVX2 enabled), while
//! [`avx2::atan2`], the same operations written with AVX2 intrinsics, computes the Euler angles'
//! atan2, asin, atan2 of 4 096 samples in 58 µs against 102 µs for `libm` per sample. A batched
//! kernel should therefore call [`avx2`] where the CPU has it and `libm` per lane elsewhere; the
//! portable functions state the branch-free formulation the intrinsics follow and test it.

// musl's constants exactly as its source writes them (so they can be checked against it); the
// nearest f64 of each is the value musl uses.
#![allow(clippy::excessive_precision, clippy::approx_constant)]

/// Lanes per batch.
pub const LANES: usize = 4;

/// One f64 per lane.
pub type Lanes = [f64; LANES];

const ATANHI: [f64; 4] = [
    4.63647609000806093515e-01,
    7.85398163397448278999e-01,
    9.82793723247329054082e-01,
    1.57079632679489655800e+00,
];
const ATANLO: [f64; 4] = [
    2.26987774529616870924e-17,
    3.06161699786838301793e-17,
    1.39033110312309984516e-17,
    6.12323399573676603587e-17,
];
pub(crate) const AT: [f64; 11] = [
    3.33333333333329318027e-01,
    -1.99999999998764832476e-01,
    1.42857142725034663711e-01,
    -1.11111104054623557880e-01,
    9.09088713343650656196e-02,
    -7.69187620504482999495e-02,
    6.66107313738753120669e-02,
    -5.83357013379057348645e-02,
    4.97687799461593236017e-02,
    -3.65315727442169155270e-02,
    1.62858201153657823623e-02,
];
/// musl atan's reduction t -> (a t + b) / (c t + d) and offset hi + lo, as rows a, b, c, d, hi,
/// lo over its five intervals (below 7/16, 11/16, 19/16, 39/16, and beyond).
pub(crate) const REDUCTION: [[f64; 5]; 6] = [
    [1.0, 2.0, 1.0, 1.0, 0.0],
    [0.0, -1.0, -1.0, -1.5, -1.0],
    [0.0, 1.0, 1.0, 1.5, 1.0],
    [1.0, 2.0, 1.0, 1.0, 0.0],
    [0.0, ATANHI[0], ATANHI[1], ATANHI[2], ATANHI[3]],
    [0.0, ATANLO[0], ATANLO[1], ATANLO[2], ATANLO[3]],
];
pub(crate) const PI: f64 = 3.1415926535897931160E+00;
/// 2^-27: musl's atan returns smaller arguments themselves.
pub(crate) const TINY: f64 = 7.450580596923828125e-9;
pub(crate) const PI_LO: f64 = 1.2246467991473531772E-16;

/// musl's atan on its general path (2^-27 <= t < 2^66) for t = |x|, without branches: the
/// reduction t -> (a t + b) / (c t + d) of each interval, with (a, b, c, d) and the offset
/// atan(hi) + lo chosen per lane. Each choice performs musl's own operations, rounded alike:
/// (2t - 1)/(2 + t), (t - 1)/(t + 1), (t - 1.5)/(1 + 1.5t) and -1/t (multiplying by 1 and adding
/// 0 are exact), and below 7/16 t/1 = t with hi = lo = 0, where 0 - ((xS - 0) - x) is musl's
/// x - xS exactly (xS < x, so no signed zero arises). The caller applies the sign.
/// The intervals are compared as numbers (a high-word bound H is the number H 2^32 exactly), so
/// the lanes stay in floating-point registers.
#[inline(always)]
fn atan_general(t: f64) -> f64 {
    let (r0, r1, r2, r3) = (t < 0.4375, t < 0.6875, t < 1.1875, t < 2.4375);
    let pick = |v: [f64; 5]| {
        if r0 {
            v[0]
        } else if r1 {
            v[1]
        } else if r2 {
            v[2]
        } else if r3 {
            v[3]
        } else {
            v[4]
        }
    };
    let [a, b, c, d, hi, lo] = REDUCTION.map(pick);
    let x = (a * t + b) / (c * t + d);
    let z = x * x;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    hi - (x * (s1 + s2) - lo - x)
}

/// The high word of |v|.
#[inline(always)]
fn high(v: f64) -> u32 {
    ((v.to_bits() >> 32) as u32) & 0x7fff_ffff
}

/// `libm::atan` of every lane.
#[inline]
pub fn atan(x: Lanes) -> Lanes {
    let mut out = [0.0; LANES];
    for i in 0..LANES {
        let z = atan_general(x[i].abs());
        out[i] = if x[i].is_sign_negative() { -z } else { z };
    }
    for i in 0..LANES {
        if !(0x3e40_0000..0x4410_0000).contains(&high(x[i])) || x[i].is_nan() {
            out[i] = libm::atan(x[i]);
        }
    }
    out
}

/// Ratios |y / x| inside (1 / RATIO_LIMIT, RATIO_LIMIT) with finite, nonzero arguments are never
/// special (musl's limits are 2^+-64 on the high words).
pub(crate) const RATIO_LIMIT: f64 = 1152921504606846976.0; // 2^60

/// musl's special cases of atan2: NaN, a zero or an infinity, or a ratio beyond 2^64.
#[inline(always)]
pub(crate) fn atan2_special(y: f64, x: f64) -> bool {
    let (ix, iy) = (high(x), high(y));
    x.is_nan()
        || y.is_nan()
        || (x.to_bits() << 1) == 0
        || (y.to_bits() << 1) == 0
        || ix == 0x7ff0_0000
        || iy == 0x7ff0_0000
        || ix.wrapping_add(64 << 20) < iy
        // A ratio below 2^-64 with x < 0 (musl: 0 rather than atan of it).
        || (x.is_sign_negative() && iy.wrapping_add(64 << 20) < ix)
}

/// `libm::atan2(y, x)` of every lane.
#[inline]
pub fn atan2(y: Lanes, x: Lanes) -> Lanes {
    let mut out = [0.0; LANES];
    for i in 0..LANES {
        let t = (y[i] / x[i]).abs();
        // musl's atan returns an argument below 2^-27 itself.
        let z = if t < TINY { t } else { atan_general(t) };
        // Quadrants: z, -z, pi - (z - pi_lo) and (z - pi_lo) - pi = -(pi - (z - pi_lo)).
        let r = if x[i].is_sign_negative() { PI - (z - PI_LO) } else { z };
        out[i] = if y[i].is_sign_negative() { -r } else { r };
    }
    for i in 0..LANES {
        if atan2_special(y[i], x[i]) {
            out[i] = libm::atan2(y[i], x[i]);
        }
    }
    out
}

pub(crate) const P_S0: f64 = 1.66666666666666657415e-01;
pub(crate) const P_S1: f64 = -3.25565818622400915405e-01;
pub(crate) const P_S2: f64 = 2.01212532134862925881e-01;
pub(crate) const P_S3: f64 = -4.00555345006794114027e-02;
pub(crate) const P_S4: f64 = 7.91534994289814532176e-04;
pub(crate) const P_S5: f64 = 3.47933107596021167570e-05;
pub(crate) const Q_S1: f64 = -2.40339491173441421878e+00;
pub(crate) const Q_S2: f64 = 2.02094576023350569471e+00;
pub(crate) const Q_S3: f64 = -6.88283971605453293030e-01;
pub(crate) const Q_S4: f64 = 7.70381505559019352791e-02;

/// 2^-26: musl's asin returns arguments from 2^-1022 up to this themselves.
pub(crate) const ASIN_TINY: f64 = 1.4901161193847656e-8;

/// `libm::asin` of every lane (its path for 2^-26 <= |x| < 0.5 here, the rest through libm).
#[inline]
pub fn asin(x: Lanes) -> Lanes {
    let mut out = [0.0; LANES];
    for i in 0..LANES {
        let v = x[i];
        let z = v * v;
        let p = z * (P_S0 + z * (P_S1 + z * (P_S2 + z * (P_S3 + z * (P_S4 + z * P_S5)))));
        let q = 1.0 + z * (Q_S1 + z * (Q_S2 + z * (Q_S3 + z * Q_S4)));
        out[i] = v + v * (p / q);
    }
    for i in 0..LANES {
        if !(0x3e50_0000..0x3fe0_0000).contains(&high(x[i])) {
            out[i] = libm::asin(x[i]);
        }
    }
    out
}

/// The general paths with AVX2 instructions: the same operations in the same order, four lanes
/// per instruction (no fused multiply-add), selected per lane with blends.
///
/// [`avx2::atan2_m256`] and [`avx2::asin_m256`] work on registers and are `#[inline(always)]`
/// without a `#[target_feature]` of their own, so the batched kernel's AVX2 entry point compiles
/// them into its body (no call, no round trip of the lanes through memory); they must only run
/// inside such a function. [`avx2::atan2`] and [`avx2::asin`] are the callable forms.
#[cfg(target_arch = "x86_64")]
pub mod avx2 {
    use std::arch::x86_64::*;

    use super::{ASIN_TINY, RATIO_LIMIT, REDUCTION, TINY};
    use super::{AT, LANES, Lanes, P_S0, P_S1, P_S2, P_S3, P_S4, P_S5, PI, PI_LO, Q_S1, Q_S2, Q_S3, Q_S4};

    // SAFETY (every `unsafe` block below): the functions run only where the CPU has AVX2 (inside
    // a `#[target_feature(enable = "avx2")]` function, entered after the CPU was checked).

    #[inline(always)]
    fn splat(v: f64) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_set1_pd(v) }
    }

    /// `b` where `m` holds, else `a`.
    #[inline(always)]
    fn blend(a: __m256d, b: __m256d, m: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_blendv_pd(a, b, m) }
    }

    #[inline(always)]
    fn add(a: __m256d, b: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_add_pd(a, b) }
    }

    #[inline(always)]
    fn sub(a: __m256d, b: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_sub_pd(a, b) }
    }

    #[inline(always)]
    fn mul(a: __m256d, b: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_mul_pd(a, b) }
    }

    #[inline(always)]
    fn div(a: __m256d, b: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_div_pd(a, b) }
    }

    #[inline(always)]
    fn lt(a: __m256d, b: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(a, b) }
    }

    #[inline(always)]
    fn gt(a: __m256d, b: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(a, b) }
    }

    #[inline(always)]
    fn and(a: __m256d, b: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_and_pd(a, b) }
    }

    #[inline(always)]
    fn abs(a: __m256d) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_andnot_pd(splat(-0.0), a) }
    }

    #[inline(always)]
    fn all(m: __m256d) -> bool {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        unsafe { _mm256_movemask_pd(m) == 0b1111 }
    }

    #[inline(always)]
    fn to_array(v: __m256d) -> Lanes {
        let mut out = [0.0; LANES];
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked; the pointer is to an array of the register's length.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    }

    #[inline(always)]
    fn from_array(a: Lanes) -> __m256d {
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked; the pointer is to an array of the register's length.
        unsafe { _mm256_loadu_pd(a.as_ptr()) }
    }

    /// One of the five reduction values of a row of [`REDUCTION`], by interval.
    #[inline(always)]
    fn pick(v: [f64; 5], r: [__m256d; 4]) -> __m256d {
        let x = blend(splat(v[4]), splat(v[3]), r[3]);
        let x = blend(x, splat(v[2]), r[2]);
        let x = blend(x, splat(v[1]), r[1]);
        blend(x, splat(v[0]), r[0])
    }

    /// musl's coefficient aT[i] in every lane.
    #[inline(always)]
    fn at(i: usize) -> __m256d {
        splat(AT[i])
    }

    /// [`super::atan_general`] of four lanes.
    #[inline(always)]
    fn atan_general(t: __m256d) -> __m256d {
        let first = lt(t, splat(0.4375));
        let (x, hi, lo) = if all(first) {
            // Every lane in the first interval: the reduction is t exactly and hi = lo = 0
            // (`real::trig::atan_general`).
            (t, splat(0.0), splat(0.0))
        } else {
            let r = [first, lt(t, splat(0.6875)), lt(t, splat(1.1875)), lt(t, splat(2.4375))];
            // No closures here: a closure is a function of its own, compiled without AVX2.
            let (a, b, c, d) = (
                pick(REDUCTION[0], r),
                pick(REDUCTION[1], r),
                pick(REDUCTION[2], r),
                pick(REDUCTION[3], r),
            );
            let (hi, lo) = (pick(REDUCTION[4], r), pick(REDUCTION[5], r));
            (div(add(mul(a, t), b), add(mul(c, t), d)), hi, lo)
        };
        let z = mul(x, x);
        let w = mul(z, z);
        let s1 = mul(
            z,
            add(
                at(0),
                mul(
                    w,
                    add(
                        at(2),
                        mul(w, add(at(4), mul(w, add(at(6), mul(w, add(at(8), mul(w, at(10)))))))),
                    ),
                ),
            ),
        );
        let s2 = mul(
            w,
            add(
                at(1),
                mul(w, add(at(3), mul(w, add(at(5), mul(w, add(at(7), mul(w, at(9)))))))),
            ),
        );
        sub(hi, sub(sub(mul(x, add(s1, s2)), lo), x))
    }

    /// [`super::atan2`] of four lanes in registers, the general path four lanes at a time.
    ///
    /// # Safety
    /// Only inside a function compiled with AVX2 (see the module).
    #[inline(always)]
    pub unsafe fn atan2_m256(vy: __m256d, vx: __m256d) -> __m256d {
        let sign = splat(-0.0);
        let t = abs(div(vy, vx));
        let tiny = lt(t, splat(TINY));
        let z = blend(atan_general(t), t, tiny);
        // Quadrants by the signs of x and y.
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        let r = unsafe {
            let x_neg = _mm256_castsi256_pd(_mm256_srai_epi32::<31>(_mm256_castpd_si256(vx)));
            let x_neg = _mm256_castsi256_pd(_mm256_shuffle_epi32::<0xf5>(_mm256_castpd_si256(x_neg)));
            let r = blend(z, sub(splat(PI), sub(z, splat(PI_LO))), x_neg);
            _mm256_xor_pd(r, and(vy, sign))
        };
        // Lanes that may be special (a superset: non-finite or zero arguments, or a ratio beyond
        // 2^+-60, which contains musl's 2^+-64 by high words) are looked at one by one.
        let (ax, ay) = (abs(vx), abs(vy));
        let inf = splat(f64::INFINITY);
        let ordinary = and(
            and(lt(ax, inf), lt(ay, inf)),
            and(
                and(gt(ax, splat(0.0)), gt(ay, splat(0.0))),
                and(lt(t, splat(RATIO_LIMIT)), gt(t, splat(1.0 / RATIO_LIMIT))),
            ),
        );
        if all(ordinary) {
            return r;
        }
        let (y, x, mut out) = (to_array(vy), to_array(vx), to_array(r));
        for i in 0..LANES {
            if super::atan2_special(y[i], x[i]) {
                out[i] = libm::atan2(y[i], x[i]);
            }
        }
        from_array(out)
    }

    /// `libm::asin` of four lanes in registers: musl's path for |x| < 0.5 (x itself for
    /// 2^-1022 <= |x| < 2^-26, else x + x R(x^2)) four lanes at a time; other lanes (|x| >= 0.5,
    /// NaN) through `libm`.
    ///
    /// # Safety
    /// Only inside a function compiled with AVX2 (see the module).
    #[inline(always)]
    pub unsafe fn asin_m256(v: __m256d) -> __m256d {
        let z = mul(v, v);
        let k = splat;
        let p = mul(
            z,
            add(
                k(P_S0),
                mul(
                    z,
                    add(
                        k(P_S1),
                        mul(
                            z,
                            add(k(P_S2), mul(z, add(k(P_S3), mul(z, add(k(P_S4), mul(z, k(P_S5))))))),
                        ),
                    ),
                ),
            ),
        );
        let q = add(
            k(1.0),
            mul(
                z,
                add(k(Q_S1), mul(z, add(k(Q_S2), mul(z, add(k(Q_S3), mul(z, k(Q_S4))))))),
            ),
        );
        let general = add(v, mul(v, div(p, q)));
        let a = abs(v);
        // SAFETY: called only from functions compiled with AVX2, after the CPU was checked.
        let itself = and(lt(a, splat(ASIN_TINY)), unsafe {
            _mm256_cmp_pd::<_CMP_GE_OQ>(a, splat(f64::MIN_POSITIVE))
        });
        let r = blend(general, v, itself);
        if all(lt(a, splat(0.5))) {
            return r;
        }
        let (x, mut out) = (to_array(v), to_array(r));
        for i in 0..LANES {
            if x[i].abs() >= 0.5 || x[i].is_nan() {
                out[i] = libm::asin(x[i]);
            }
        }
        from_array(out)
    }

    /// `libm::atan2(y, x)` of every lane.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub unsafe fn atan2(y: Lanes, x: Lanes) -> Lanes {
        // SAFETY: this function is compiled with AVX2, and its caller checked that the CPU has it.
        unsafe { to_array(atan2_m256(from_array(y), from_array(x))) }
    }

    /// `libm::asin` of every lane.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub unsafe fn asin(x: Lanes) -> Lanes {
        // SAFETY: this function is compiled with AVX2, and its caller checked that the CPU has it.
        unsafe { to_array(asin_m256(from_array(x))) }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Values at and around every boundary of musl's branches, and the special values.
    fn edges() -> Vec<f64> {
        let mut v = vec![
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            5e-324,
            1.0,
            -1.0,
            0.5,
            0.975,
            f64::MAX,
        ];
        for hi in [
            0x3e40_0000u64,
            0x3e50_0000,
            0x3fdc_0000,
            0x3fe0_0000,
            0x3fe6_0000,
            0x3fef_3333,
            0x3ff0_0000,
            0x3ff3_0000,
            0x4003_8000,
            0x4410_0000,
        ] {
            let b = f64::from_bits(hi << 32);
            for x in [b, f64::from_bits(b.to_bits() - 1), f64::from_bits(b.to_bits() + 1)] {
                v.extend([x, -x]);
            }
        }
        v
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    fn check1(f: fn(Lanes) -> Lanes, g: fn(f64) -> f64, xs: &[f64]) {
        for c in xs.chunks(LANES) {
            let mut lanes = [0.3; LANES];
            lanes[..c.len()].copy_from_slice(c);
            let out = f(lanes);
            for (x, r) in lanes.iter().zip(out) {
                assert!(same(r, g(*x)), "x = {x:e} ({:#x}): {r:e} vs {:e}", x.to_bits(), g(*x));
            }
        }
    }

    /// Pairs (y, x) of the Euler angles' atan2 near level flight, in a row: ratios below 0.4375
    /// (where whole batches take the vector functions' shortcut for the first interval) with
    /// one in fifty just above it (batches that straddle the bound).
    pub(crate) fn level_attitudes(rng: &mut rand_chacha::ChaCha8Rng, n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|_| {
                let x = 0.5 + 0.5 * rng.random::<f64>();
                let u = if rng.random::<f64>() < 0.02 {
                    0.4375 + 0.01 * rng.random::<f64>()
                } else {
                    0.4375
                };
                let t = u * (2.0 * rng.random::<f64>() - 1.0);
                (t * x, if rng.random::<bool>() { x } else { -x })
            })
            .collect()
    }

    #[test]
    fn atan_and_asin_equal_libm_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut xs = edges();
        // Uniform over [-3, 3] (every reduction interval), log-uniform magnitudes, and bit
        // patterns drawn at random.
        for _ in 0..200_000 {
            xs.push(6.0 * rng.random::<f64>() - 3.0);
            xs.push((if rng.random::<bool>() { 1.0 } else { -1.0 }) * 10f64.powf(-30.0 + 60.0 * rng.random::<f64>()));
            xs.push(f64::from_bits(rng.random::<u64>()));
        }
        check1(atan, libm::atan, &xs);
        let xs: Vec<f64> = xs.iter().map(|x| x.clamp(-1.0, 1.0)).chain(edges()).collect();
        check1(asin, libm::asin, &xs);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            check1(|x| unsafe { avx2::asin(x) }, libm::asin, &xs);
        }
    }

    #[test]
    fn atan2_equals_libm_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let e = edges();
        let mut pairs: Vec<(f64, f64)> = e.iter().flat_map(|&y| e.iter().map(move |&x| (y, x))).collect();
        for _ in 0..300_000 {
            // Rotation-matrix entries, their ratios across every interval, and raw bit patterns.
            pairs.push((2.0 * rng.random::<f64>() - 1.0, 2.0 * rng.random::<f64>() - 1.0));
            let s = 10f64.powf(-25.0 + 50.0 * rng.random::<f64>());
            pairs.push((s * (rng.random::<f64>() - 0.5), rng.random::<f64>() - 0.5));
            pairs.push((f64::from_bits(rng.random::<u64>()), f64::from_bits(rng.random::<u64>())));
        }
        pairs.extend(level_attitudes(&mut rng, 200_000));
        for c in pairs.chunks(LANES) {
            let mut y = [0.1; LANES];
            let mut x = [0.7; LANES];
            for (k, (a, b)) in c.iter().enumerate() {
                (y[k], x[k]) = (*a, *b);
            }
            let out = atan2(y, x);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2.
                let wide = unsafe { avx2::atan2(y, x) };
                for k in 0..LANES {
                    assert!(same(wide[k], out[k]), "avx2 atan2({:e}, {:e})", y[k], x[k]);
                }
            }
            for k in 0..LANES {
                let r = libm::atan2(y[k], x[k]);
                assert!(same(out[k], r), "atan2({:e}, {:e}): {:e} vs {r:e}", y[k], x[k], out[k]);
            }
        }
    }
}
