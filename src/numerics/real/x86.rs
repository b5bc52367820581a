//! [`Real`] in x86-64 vector registers: four samples in an AVX2 `__m256d`, eight in an AVX-512
//! `__m512d`. Every operation is the IEEE instruction the scalar code's operation compiles to,
//! applied per lane (add, sub, mul, div, sqrt; sign-bit and, xor for abs and negation; ordered
//! compares, unordered not-equal as `!=` is), so each lane rounds as `f64` does.
//!
//! The methods are `#[inline(always)]` and call the intrinsics: they are only ever executed inside
//! the batched kernel's entry points compiled with `#[target_feature]` for the instruction set,
//! which are reached after the CPU was checked for it. The types are private to the crate for
//! that reason.

use std::arch::x86_64::*;
use std::fmt;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, DivAssign, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use num_traits::{One, Zero};

use super::{Mask, Real};
use crate::numerics::lanes;

/// Four f64 in an AVX2 register.
#[derive(Clone, Copy)]
pub(crate) struct Avx2x4(__m256d);

/// Per-lane truth of an [`Avx2x4`]: all ones or all zeros per lane, as compares give.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx2Mask(__m256d);

/// Eight f64 in an AVX-512 register.
#[derive(Clone, Copy)]
pub(crate) struct Avx512x8(__m512d);

/// Per-lane truth of an [`Avx512x8`]: one bit per lane.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx512Mask(__mmask8);

// SAFETY (every `unsafe` block below): these values exist only inside the kernels compiled for
// AVX2 (and AVX-512F for the 8-lane type), entered after `is_x86_feature_detected!`.

impl Avx2x4 {
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        let mut a = [0.0; 4];
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs); the pointer is to an array of the register's length.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    fn from_array(a: [f64; 4]) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs); the pointer is to an array of the register's length.
        Self(unsafe { _mm256_loadu_pd(a.as_ptr()) })
    }
}

impl Avx512x8 {
    #[inline(always)]
    fn to_array(self) -> [f64; 8] {
        let mut a = [0.0; 8];
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs); the pointer is to an array of the register's length.
        unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    fn from_array(a: [f64; 8]) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs); the pointer is to an array of the register's length.
        Self(unsafe { _mm512_loadu_pd(a.as_ptr()) })
    }
}

macro_rules! common {
    ($t:ident, $add:ident, $sub:ident, $mul:ident, $div:ident) => {
        impl fmt::Debug for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                self.to_array().fmt(f)
            }
        }
        impl PartialEq for $t {
            fn eq(&self, o: &Self) -> bool {
                self.to_array() == o.to_array()
            }
        }
        impl Add for $t {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
                Self(unsafe { $add(self.0, o.0) })
            }
        }
        impl Sub for $t {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
                Self(unsafe { $sub(self.0, o.0) })
            }
        }
        impl Mul for $t {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
                Self(unsafe { $mul(self.0, o.0) })
            }
        }
        impl Div for $t {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
                Self(unsafe { $div(self.0, o.0) })
            }
        }
        impl AddAssign for $t {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }
        impl SubAssign for $t {
            #[inline(always)]
            fn sub_assign(&mut self, o: Self) {
                *self = *self - o;
            }
        }
        impl MulAssign for $t {
            #[inline(always)]
            fn mul_assign(&mut self, o: Self) {
                *self = *self * o;
            }
        }
        impl DivAssign for $t {
            #[inline(always)]
            fn div_assign(&mut self, o: Self) {
                *self = *self / o;
            }
        }
        impl Zero for $t {
            #[inline(always)]
            fn zero() -> Self {
                Self::splat(0.0)
            }
            fn is_zero(&self) -> bool {
                self.to_array().iter().all(|v| *v == 0.0)
            }
        }
        impl One for $t {
            #[inline(always)]
            fn one() -> Self {
                Self::splat(1.0)
            }
        }
    };
}

common!(Avx2x4, _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd);
common!(Avx512x8, _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd, _mm512_div_pd);

impl Neg for Avx2x4 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
}

impl Neg for Avx512x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // xor of the sign bit through the integer unit (AVX-512F has no f64 xor without DQ).
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(self.0),
                _mm512_castpd_si512(_mm512_set1_pd(-0.0)),
            ))
        })
    }
}

impl BitAnd for Avx2Mask {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_and_pd(self.0, o.0) })
    }
}
impl BitOr for Avx2Mask {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_or_pd(self.0, o.0) })
    }
}
impl Not for Avx2Mask {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_xor_pd(self.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
    }
}
impl Mask for Avx2Mask {
    #[inline(always)]
    fn any(self) -> bool {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        unsafe { _mm256_movemask_pd(self.0) != 0 }
    }
    #[inline(always)]
    fn all(self) -> bool {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        unsafe { _mm256_movemask_pd(self.0) == 0b1111 }
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        unsafe { (_mm256_movemask_pd(self.0) >> i) & 1 != 0 }
    }
}

impl BitAnd for Avx512Mask {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Self(self.0 & o.0)
    }
}
impl BitOr for Avx512Mask {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        Self(self.0 | o.0)
    }
}
impl Not for Avx512Mask {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Self(!self.0)
    }
}
impl Mask for Avx512Mask {
    #[inline(always)]
    fn any(self) -> bool {
        self.0 != 0
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.0 == 0xff
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        (self.0 >> i) & 1 != 0
    }
}

impl Real for Avx2x4 {
    type Mask = Avx2Mask;
    type Array = [f64; 4];
    const LANES: usize = 4;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_set1_pd(v) })
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn to_lanes(self) -> Self::Array {
        self.to_array()
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        let mut a = self.to_array();
        a[i] = v;
        *self = Self::from_array(a);
    }
    #[inline(always)]
    fn from_lanes(lanes: &[f64]) -> Self {
        Self::from_array(lanes[..Self::LANES].try_into().expect("a value per lane"))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        // f64::clamp: below lo becomes lo, then above hi becomes hi; NaN compares false and stays.
        // maxpd(a, b) is `a > b ? a : b` and minpd(a, b) `a < b ? a : b`, signed zeros and NaN
        // included: exactly these two selects, in two instructions instead of four.
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_min_pd(hi.0, _mm256_max_pd(lo.0, self.0)) })
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { lanes::avx2::atan2_m256(self.0, x.0) })
    }
    #[inline(always)]
    fn asin(self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { lanes::avx2::asin_m256(self.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Avx2Mask {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Avx2Mask {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn le(self, o: Self) -> Avx2Mask {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn ne(self, o: Self) -> Avx2Mask {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_NEQ_UQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn is_finite(self) -> Avx2Mask {
        self.abs().lt(Self::splat(f64::INFINITY))
    }
    #[inline(always)]
    fn select(m: Avx2Mask, a: Self, b: Self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) })
    }
}

impl Real for Avx512x8 {
    type Mask = Avx512Mask;
    type Array = [f64; 8];
    const LANES: usize = 8;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm512_set1_pd(v) })
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn to_lanes(self) -> Self::Array {
        self.to_array()
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        let mut a = self.to_array();
        a[i] = v;
        *self = Self::from_array(a);
    }
    #[inline(always)]
    fn from_lanes(lanes: &[f64]) -> Self {
        Self::from_array(lanes[..Self::LANES].try_into().expect("a value per lane"))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm512_abs_pd(self.0) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        // As Avx2x4's: maxpd and minpd are exactly f64::clamp's two selects.
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm512_min_pd(hi.0, _mm512_max_pd(lo.0, self.0)) })
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        super::trig::atan2(self, x)
    }
    #[inline(always)]
    fn asin(self) -> Self {
        super::trig::asin(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Avx512Mask {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Avx512Mask {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn le(self, o: Self) -> Avx512Mask {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn ne(self, o: Self) -> Avx512Mask {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn is_finite(self) -> Avx512Mask {
        self.abs().lt(Self::splat(f64::INFINITY))
    }
    #[inline(always)]
    fn select(m: Avx512Mask, a: Self, b: Self) -> Self {
        // SAFETY: executed only inside a kernel compiled for this instruction set, after the CPU was checked (module docs).
        Self(unsafe { _mm512_mask_blend_pd(m.0, b.0, a.0) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::real::tests::check_lanewise;

    /// The AVX-512 type's atan2 and asin (the generic `trig` functions) against `libm`, bit for
    /// bit, on rotation-matrix entries, ratios across every reduction interval, raw bit patterns
    /// and the special values.
    #[test]
    fn avx512_inverse_trigonometry_equals_libm_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        if !(std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx2")) {
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let special = [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            5e-324,
            1e-300,
            1e300,
            0.5,
            -0.5,
            1.0,
        ];
        let mut pairs: Vec<(f64, f64)> = special
            .iter()
            .flat_map(|&y| special.iter().map(move |&x| (y, x)))
            .collect();
        for _ in 0..200_000 {
            pairs.push((2.0 * rng.random::<f64>() - 1.0, 2.0 * rng.random::<f64>() - 1.0));
            let s = 10f64.powf(-25.0 + 50.0 * rng.random::<f64>());
            pairs.push((s * (rng.random::<f64>() - 0.5), rng.random::<f64>() - 0.5));
            pairs.push((f64::from_bits(rng.random::<u64>()), f64::from_bits(rng.random::<u64>())));
        }
        pairs.extend(crate::numerics::lanes::tests::level_attitudes(&mut rng, 200_000));
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        #[target_feature(enable = "avx512f,avx2")]
        fn check(c: &[(f64, f64)], same: &dyn Fn(f64, f64) -> bool) {
            let mut y = [0.1; 8];
            let mut x = [0.7; 8];
            for (k, (a, b)) in c.iter().enumerate() {
                (y[k], x[k]) = (*a, *b);
            }
            let (wy, wx) = (Avx512x8::from_array(y), Avx512x8::from_array(x));
            let (a2, s) = (
                wy.atan2(wx).to_array(),
                wy.clamp(Avx512x8::splat(-1.0), Avx512x8::splat(1.0)).asin().to_array(),
            );
            for k in 0..8 {
                assert!(same(a2[k], libm::atan2(y[k], x[k])), "atan2({:e}, {:e})", y[k], x[k]);
                let v = y[k].clamp(-1.0, 1.0);
                assert!(same(s[k], libm::asin(v)), "asin({v:e})");
            }
        }
        for c in pairs.chunks(8) {
            // SAFETY: the CPU has AVX-512F and AVX2.
            unsafe { check(c, &same) };
        }
    }

    #[test]
    fn vector_registers_compute_what_f64_computes() {
        if std::is_x86_feature_detected!("avx2") {
            check_lanewise::<Avx2x4>();
        }
        if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx2") {
            check_lanewise::<Avx512x8>();
        }
    }
}
