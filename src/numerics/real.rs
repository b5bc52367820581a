//! The number type the simulation is written over: `f64` for one sample (the scalar kernel), or
//! [`Wide`], one `f64` per SIMD lane for several samples at once (the batched kernel). The plant,
//! the controllers and RK4 are generic over [`Real`], so both kernels run the same source: every
//! lane performs exactly the scalar kernel's IEEE operations in the same order, and so rounds the
//! same way. No operation here fuses a multiply and an add.
//!
//! Branches of the scalar code that depend on the sample (saturation, projection, divergence
//! checks) are written as [`Real::select`] on a [`Mask`]; for `f64` the mask is a `bool`. The
//! lane types of AVX2 and AVX-512 registers are in [`x86`]; musl's inverse trigonometry stated
//! with `Real`'s operations, for any lane type, in [`trig`].

use std::fmt::Debug;
use std::marker::PhantomData;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, DivAssign, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use num_traits::{One, Zero};

pub(crate) mod trig;
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86;

/// The most lanes a lane type has (AVX-512: 8 doubles).
pub const MAX_LANES: usize = 8;

/// Per-lane truth values.
pub trait Mask: Copy + Debug + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// True when any lane holds.
    fn any(self) -> bool;
    /// True when every lane holds.
    fn all(self) -> bool;
    /// Lane `i`.
    fn lane(self, i: usize) -> bool;
}

impl Mask for bool {
    #[inline(always)]
    fn any(self) -> bool {
        self
    }

    #[inline(always)]
    fn all(self) -> bool {
        self
    }

    #[inline(always)]
    fn lane(self, _i: usize) -> bool {
        self
    }
}

/// A real number, or one per lane, with the operations the simulation uses.
pub trait Real:
    nalgebra::Scalar
    + Copy
    + Send
    + Sync
    + Zero
    + One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    type Mask: Mask;
    /// One f64 per lane.
    type Array: Copy + AsRef<[f64]>;
    /// Lanes (1 for `f64`).
    const LANES: usize;

    /// `v` in every lane.
    fn splat(v: f64) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> f64;
    /// Every lane.
    fn to_lanes(self) -> Self::Array;
    /// Sets lane `i`.
    fn set_lane(&mut self, i: usize, v: f64);
    /// Every lane from `lanes[..LANES]` (one load, where `set_lane` per lane would be a store and
    /// a reload each).
    fn from_lanes(lanes: &[f64]) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    /// `f64::clamp` per lane (NaN stays NaN).
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// `libm::atan2(self, x)` per lane, bit for bit.
    fn atan2(self, x: Self) -> Self;
    /// `libm::asin` per lane, bit for bit.
    fn asin(self) -> Self;
    fn lt(self, other: Self) -> Self::Mask;
    fn gt(self, other: Self) -> Self::Mask;
    fn le(self, other: Self) -> Self::Mask;
    /// Not equal, true when either is NaN (`!=` on `f64`).
    fn ne(self, other: Self) -> Self::Mask;
    fn is_finite(self) -> Self::Mask;
    /// `a` where `m` holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
    type Array = [f64; 1];
    const LANES: usize = 1;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn lane(self, _i: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn to_lanes(self) -> [f64; 1] {
        [self]
    }
    #[inline(always)]
    fn set_lane(&mut self, _i: usize, v: f64) {
        *self = v;
    }
    #[inline(always)]
    fn from_lanes(lanes: &[f64]) -> Self {
        lanes[0]
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        f64::clamp(self, lo, hi)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        // libm (a port of musl) rather than the platform's libm: the same bits on every machine.
        libm::atan2(self, x)
    }
    #[inline(always)]
    fn asin(self) -> Self {
        libm::asin(self)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn ne(self, other: Self) -> bool {
        self != other
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
}

/// How a [`Wide`] computes its inverse trigonometry. Every flavour gives `libm`'s bits.
pub trait Isa: Copy + Debug + PartialEq + Send + Sync + 'static {
    fn atan2<const N: usize>(y: [f64; N], x: [f64; N]) -> [f64; N];
    fn asin<const N: usize>(x: [f64; N]) -> [f64; N];
}

/// Any CPU: `libm` per lane (the batched kernel's fallback; the x86-64 kernels use the vector
/// register types of the `x86` module).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Portable;

impl Isa for Portable {
    #[inline(always)]
    fn atan2<const N: usize>(y: [f64; N], x: [f64; N]) -> [f64; N] {
        std::array::from_fn(|i| libm::atan2(y[i], x[i]))
    }
    #[inline(always)]
    fn asin<const N: usize>(x: [f64; N]) -> [f64; N] {
        std::array::from_fn(|i| libm::asin(x[i]))
    }
}

/// `N` samples' values of one quantity, one per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Wide<const N: usize, I: Isa>(pub [f64; N], PhantomData<I>);

/// Per-lane truth values of a [`Wide`]: all ones or all zeros, as the compare instructions give.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct WideMask<const N: usize>(pub [u64; N]);

impl<const N: usize, I: Isa> Wide<N, I> {
    #[inline(always)]
    pub fn new(v: [f64; N]) -> Self {
        Self(v, PhantomData)
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self::new(std::array::from_fn(|i| f(self.0[i])))
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self::new(std::array::from_fn(|i| f(self.0[i], o.0[i])))
    }

    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f64, f64) -> bool) -> WideMask<N> {
        WideMask(std::array::from_fn(|i| if f(self.0[i], o.0[i]) { !0 } else { 0 }))
    }
}

macro_rules! wide_binary {
    ($tr:ident, $f:ident, $tra:ident, $fa:ident, $op:tt) => {
        impl<const N: usize, I: Isa> $tr for Wide<N, I> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl<const N: usize, I: Isa> $tra for Wide<N, I> {
            #[inline(always)]
            fn $fa(&mut self, o: Self) {
                *self = self.zip(o, |a, b| a $op b);
            }
        }
    };
}
wide_binary!(Add, add, AddAssign, add_assign, +);
wide_binary!(Sub, sub, SubAssign, sub_assign, -);
wide_binary!(Mul, mul, MulAssign, mul_assign, *);
wide_binary!(Div, div, DivAssign, div_assign, /);

impl<const N: usize, I: Isa> Neg for Wide<N, I> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const N: usize, I: Isa> Zero for Wide<N, I> {
    #[inline(always)]
    fn zero() -> Self {
        Self::splat(0.0)
    }
    fn is_zero(&self) -> bool {
        self.0.iter().all(|v| *v == 0.0)
    }
}

impl<const N: usize, I: Isa> One for Wide<N, I> {
    #[inline(always)]
    fn one() -> Self {
        Self::splat(1.0)
    }
}

impl<const N: usize> BitAnd for WideMask<N> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        let mut r = self.0;
        for (r, o) in r.iter_mut().zip(o.0) {
            *r &= o;
        }
        Self(r)
    }
}

impl<const N: usize> BitOr for WideMask<N> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        let mut r = self.0;
        for (r, o) in r.iter_mut().zip(o.0) {
            *r |= o;
        }
        Self(r)
    }
}

impl<const N: usize> Not for WideMask<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Self(self.0.map(|m| !m))
    }
}

impl<const N: usize> Mask for WideMask<N> {
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |a, m| a | m) != 0
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.0.iter().all(|m| *m != 0)
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }
}

impl<const N: usize, I: Isa> Real for Wide<N, I> {
    type Mask = WideMask<N>;
    type Array = [f64; N];
    const LANES: usize = N;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        Self::new([v; N])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn to_lanes(self) -> [f64; N] {
        self.0
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        self.0[i] = v;
    }
    #[inline(always)]
    fn from_lanes(lanes: &[f64]) -> Self {
        Self::new(core::array::from_fn(|i| lanes[i]))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        // f64::clamp: below lo becomes lo, then above hi becomes hi; NaN compares false and stays.
        let x = Self::select(self.lt(lo), lo, self);
        Self::select(x.gt(hi), hi, x)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        Self::new(I::atan2(self.0, x.0))
    }
    #[inline(always)]
    fn asin(self) -> Self {
        Self::new(I::asin(self.0))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> WideMask<N> {
        self.test(o, |a, b| a < b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> WideMask<N> {
        self.test(o, |a, b| a > b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> WideMask<N> {
        self.test(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> WideMask<N> {
        self.test(o, |a, b| a != b)
    }
    #[inline(always)]
    fn is_finite(self) -> WideMask<N> {
        // |x| < inf is false for NaN and the infinities.
        self.abs().test(Self::splat(f64::INFINITY), |a, b| a < b)
    }
    #[inline(always)]
    fn select(m: WideMask<N>, a: Self, b: Self) -> Self {
        Self::new(std::array::from_fn(|i| {
            f64::from_bits((a.0[i].to_bits() & m.0[i]) | (b.0[i].to_bits() & !m.0[i]))
        }))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    const SPECIAL: [f64; 12] = [
        0.0,
        -0.0,
        1.5,
        -2.25,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MIN_POSITIVE,
        -1e-310,
        1e300,
        0.999_999,
        -1.000_001,
    ];

    /// Every lane of every operation of `T` equals the f64 operation bit for bit, special values
    /// included (for the register types, call it where the CPU has their instruction set).
    pub(crate) fn check_lanewise<T: Real>() {
        let n = T::LANES;
        let make = |v: &dyn Fn(usize) -> f64| {
            let mut w = T::splat(0.0);
            for i in 0..n {
                w.set_lane(i, v(i));
            }
            w
        };
        let same = |w: T, f: &dyn Fn(usize) -> f64| {
            let all = w.to_lanes();
            assert_eq!(all.as_ref().len(), n);
            for i in 0..n {
                assert_eq!(w.lane(i).to_bits(), f(i).to_bits(), "lane {i}");
                assert_eq!(all.as_ref()[i].to_bits(), f(i).to_bits(), "to_lanes()[{i}]");
            }
        };
        for a0 in 0..SPECIAL.len() {
            let a = |i: usize| SPECIAL[(a0 + i) % SPECIAL.len()];
            let b = |i: usize| SPECIAL[(a0 + 5 * i + 3) % SPECIAL.len()];
            let (wa, wb) = (make(&a), make(&b));
            same(wa + wb, &|i| a(i) + b(i));
            same(wa - wb, &|i| a(i) - b(i));
            same(wa * wb, &|i| a(i) * b(i));
            same(wa / wb, &|i| a(i) / b(i));
            same(-wa, &|i| -a(i));
            same(wa.abs(), &|i| a(i).abs());
            same(wa.sqrt(), &|i| a(i).sqrt());
            same(wa.clamp(T::splat(-1.0), T::splat(1.0)), &|i| a(i).clamp(-1.0, 1.0));
            // Bounds that are signed zeros, as the motor saturation's lower bound is.
            same(wa.clamp(T::splat(0.0), T::splat(2.0)), &|i| a(i).clamp(0.0, 2.0));
            same(wa.clamp(T::splat(-0.0), T::splat(0.0)), &|i| a(i).clamp(-0.0, 0.0));
            same(wa.clamp(T::splat(0.0), T::splat(0.0)), &|i| a(i).clamp(0.0, 0.0));
            same(wa.atan2(wb), &|i| libm::atan2(a(i), b(i)));
            same(wa.asin(), &|i| libm::asin(a(i)));
            let m = wa.lt(wb);
            for i in 0..n {
                assert_eq!(m.lane(i), a(i) < b(i));
                assert_eq!((!m).lane(i), a(i).partial_cmp(&b(i)) != Some(std::cmp::Ordering::Less));
                assert_eq!(wa.gt(wb).lane(i), a(i) > b(i));
                assert_eq!(wa.le(wb).lane(i), a(i) <= b(i));
                assert_eq!(wa.ne(wb).lane(i), a(i) != b(i));
                assert_eq!(wa.is_finite().lane(i), a(i).is_finite());
                assert_eq!((m & wa.is_finite()).lane(i), a(i) < b(i) && a(i).is_finite());
                assert_eq!((m | wa.is_finite()).lane(i), a(i) < b(i) || a(i).is_finite());
            }
            assert_eq!(m.any(), (0..n).any(|i| a(i) < b(i)));
            same(T::select(m, wa, wb), &|i| if a(i) < b(i) { a(i) } else { b(i) });
        }
    }

    #[test]
    fn f64_and_portable_lanes_compute_what_f64_computes() {
        check_lanewise::<f64>();
        check_lanewise::<Wide<4, Portable>>();
        check_lanewise::<Wide<8, Portable>>();
    }
}
