//! The small-matrix operations of the simulation loop, written out entry by entry.
//!
//! nalgebra's operators (`+`, `-`, `*` and `/` by a scalar, `component_mul`, `dot`) and any
//! closure are functions of their own that the optimiser may leave out of line; out of line,
//! they run without the instruction set of the `#[target_feature]` kernel that calls them (each
//! vector operation becomes a call), which made the batched kernel six times slower whenever it
//! grew past the inliner's budget. These helpers are `#[inline(always)]`, use no closure, and
//! perform nalgebra's operations in nalgebra's order, so the results are the same bits
//! (`products_are_nalgebras_bit_for_bit`). The loop of every kernel uses them instead of the
//! operators. nalgebra's `fixed_rows(..).into_owned()` and `copy_from` go through strided view
//! code that the optimiser does not reduce to plain moves; [`rows`] and [`put`] do.

use nalgebra::{SMatrix, SVector};

use super::real::Real;

/// -v, entry by entry (nalgebra's `Neg` is a function the optimiser may leave out of line, and
/// out of a `#[target_feature]` kernel it runs without the kernel's instructions).
#[inline(always)]
pub fn neg<const N: usize, T: Real>(v: &SVector<T, N>) -> SVector<T, N> {
    let mut out = *v;
    for e in out.as_mut_slice() {
        *e = -*e;
    }
    out
}

/// a + b.
#[inline(always)]
pub fn add<T: Real, const R: usize, const C: usize>(a: &SMatrix<T, R, C>, b: &SMatrix<T, R, C>) -> SMatrix<T, R, C> {
    let mut out = *a;
    for (o, b) in out.as_mut_slice().iter_mut().zip(b.as_slice()) {
        *o += *b;
    }
    out
}

/// a - b.
#[inline(always)]
pub fn sub<T: Real, const R: usize, const C: usize>(a: &SMatrix<T, R, C>, b: &SMatrix<T, R, C>) -> SMatrix<T, R, C> {
    let mut out = *a;
    for (o, b) in out.as_mut_slice().iter_mut().zip(b.as_slice()) {
        *o -= *b;
    }
    out
}

/// a s, each entry times the scalar.
#[inline(always)]
pub fn scale<T: Real, const R: usize, const C: usize>(a: &SMatrix<T, R, C>, s: T) -> SMatrix<T, R, C> {
    let mut out = *a;
    for o in out.as_mut_slice() {
        *o *= s;
    }
    out
}

/// a / s, each entry divided by the scalar.
#[inline(always)]
pub fn div<T: Real, const R: usize, const C: usize>(a: &SMatrix<T, R, C>, s: T) -> SMatrix<T, R, C> {
    let mut out = *a;
    for o in out.as_mut_slice() {
        *o /= s;
    }
    out
}

/// a .* b (nalgebra's `component_mul`).
#[inline(always)]
pub fn component_mul<T: Real, const R: usize, const C: usize>(
    a: &SMatrix<T, R, C>,
    b: &SMatrix<T, R, C>,
) -> SMatrix<T, R, C> {
    let mut out = *a;
    for (o, b) in out.as_mut_slice().iter_mut().zip(b.as_slice()) {
        *o *= *b;
    }
    out
}

/// a . b in nalgebra's pairing: its special cases for 2, 3 and 4 entries, and otherwise eight
/// running sums over blocks of eight entries, folded pairwise, then the remaining entries one
/// by one.
#[inline(always)]
pub fn dot<T: Real, const N: usize>(a: &SVector<T, N>, b: &SVector<T, N>) -> T {
    let (a, b) = (a.as_slice(), b.as_slice());
    match N {
        2 => a[0] * b[0] + a[1] * b[1],
        3 => a[0] * b[0] + a[1] * b[1] + a[2] * b[2],
        4 => (a[0] * b[0] + a[2] * b[2]) + (a[1] * b[1] + a[3] * b[3]),
        _ => {
            let mut acc = [T::zero(); 8];
            let mut i = 0;
            while N - i >= 8 {
                for (k, s) in acc.iter_mut().enumerate() {
                    *s += a[i + k] * b[i + k];
                }
                i += 8;
            }
            let mut res = T::zero();
            for k in 0..4 {
                res += acc[k] + acc[k + 4];
            }
            for k in i..N {
                res += a[k] * b[k];
            }
            res
        }
    }
}

/// |v| as nalgebra's `norm()` forms it: sqrt(0 + v . v).
#[inline(always)]
pub fn norm<T: Real, const N: usize>(v: &SVector<T, N>) -> T {
    (T::zero() + dot(v, v)).sqrt()
}

/// Entries `at..at + N` of `v` as a vector.
#[inline(always)]
pub fn rows<const N: usize, T: Real>(v: &[T], at: usize) -> SVector<T, N> {
    SVector::<T, N>::from_column_slice(&v[at..at + N])
}

/// Writes `src` into entries `at..at + N` of `v`.
#[inline(always)]
pub fn put<const N: usize, T: Real>(v: &mut [T], at: usize, src: &SVector<T, N>) {
    v[at..at + N].copy_from_slice(src.as_slice());
}

/// A x, operation for operation as nalgebra's `Matrix * Vector` (gemv: y = A[:,0] x_0, then
/// y += A[:,j] x_j column by column), written here so the batched kernel inlines it whole.
#[inline(always)]
pub fn mat_vec<T: Real, const R: usize, const C: usize>(a: &SMatrix<T, R, C>, x: &SVector<T, C>) -> SVector<T, R> {
    let mut y = SVector::<T, R>::zeros();
    for i in 0..R {
        y[i] = a[(i, 0)] * x[0];
    }
    for j in 1..C {
        for i in 0..R {
            y[i] = a[(i, j)] * x[j] + y[i];
        }
    }
    y
}

/// [`mat_vec`] of a matrix of constants (the same in every lane).
#[inline(always)]
pub fn const_mat_vec<T: Real, const R: usize, const C: usize>(
    a: &SMatrix<f64, R, C>,
    x: &SVector<T, C>,
) -> SVector<T, R> {
    let mut y = SVector::<T, R>::zeros();
    for i in 0..R {
        y[i] = T::splat(a[(i, 0)]) * x[0];
    }
    for j in 1..C {
        for i in 0..R {
            y[i] = T::splat(a[(i, j)]) * x[j] + y[i];
        }
    }
    y
}

/// a x b, operation for operation as nalgebra's `cross` (inlined whole into the batched kernel).
#[inline(always)]
pub fn cross<T: Real>(a: &nalgebra::Vector3<T>, b: &nalgebra::Vector3<T>) -> nalgebra::Vector3<T> {
    nalgebra::Vector3::new(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

/// A matrix of constants with each entry in every lane.
#[inline(always)]
pub fn splat<T: Real, const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> SMatrix<T, R, C> {
    m.map(T::splat)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn rows_and_put_round_trip() {
        let mut v = [0.0; 6];
        put(&mut v, 2, &Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(v, [0.0, 0.0, 1.0, 2.0, 3.0, 0.0]);
        assert_eq!(rows::<3, f64>(&v, 2), Vector3::new(1.0, 2.0, 3.0));
    }

    /// The products equal nalgebra's bit for bit (they replace it in the simulation).
    #[test]
    fn products_are_nalgebras_bit_for_bit() {
        let mut s = 3u64;
        let mut next = || {
            s = crate::numerics::splitmix64(s);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((s % 7) as i32 - 3)
        };
        for _ in 0..2000 {
            let a = nalgebra::Matrix6::<f64>::from_fn(|_, _| next());
            let x = nalgebra::Vector6::<f64>::from_fn(|_, _| next());
            let b = nalgebra::Matrix3x4::<f64>::from_fn(|_, _| next());
            let z = nalgebra::Vector4::<f64>::from_fn(|_, _| next());
            for (m, n) in mat_vec(&a, &x).iter().zip((a * x).iter()) {
                assert_eq!(m.to_bits(), n.to_bits());
            }
            for (m, n) in const_mat_vec(&b, &z).iter().zip((b * z).iter()) {
                assert_eq!(m.to_bits(), n.to_bits());
            }
            let (u, w) = (x.fixed_rows::<3>(0).into_owned(), x.fixed_rows::<3>(3).into_owned());
            for (m, n) in cross(&u, &w).iter().zip(u.cross(&w).iter()) {
                assert_eq!(m.to_bits(), n.to_bits());
            }
            let s = next();
            let same = |m: &[f64], n: &[f64]| {
                assert!(
                    m.iter().zip(n).all(|(m, n)| m.to_bits() == n.to_bits()),
                    "{m:?} != {n:?}"
                );
            };
            same(add(&u, &w).as_slice(), (u + w).as_slice());
            same(sub(&u, &w).as_slice(), (u - w).as_slice());
            same(scale(&x, s).as_slice(), (x * s).as_slice());
            same(div(&x, s).as_slice(), (x / s).as_slice());
            same(component_mul(&z, &z).as_slice(), z.component_mul(&z).as_slice());
            same(&[norm(&x)], &[x.norm()]);
        }
    }

    /// The dot product pairs entries as nalgebra's does, for every size the simulation uses and
    /// sizes around its blocks of eight, with signed zeros (where the pairing decides the sign).
    #[test]
    fn dot_is_nalgebras_bit_for_bit() {
        fn check<const N: usize>(next: &mut impl FnMut() -> f64) {
            for _ in 0..500 {
                let pick = |v: f64, r: f64| {
                    if r < 0.1 {
                        -0.0
                    } else if r < 0.2 {
                        0.0
                    } else {
                        v
                    }
                };
                let a = SVector::<f64, N>::from_fn(|_, _| 0.0).map(|_| next());
                let r = SVector::<f64, N>::from_fn(|_, _| 0.0).map(|_| next().abs().fract());
                let a = a.zip_map(&r, pick);
                let b = SVector::<f64, N>::from_fn(|_, _| 0.0).map(|_| next());
                let (m, n) = (dot(&a, &b), a.dot(&b));
                assert_eq!(m.to_bits(), n.to_bits(), "N = {N}: {m} != {n}");
            }
        }
        let mut s = 11u64;
        let mut next = || {
            s = crate::numerics::splitmix64(s);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((s % 9) as i32 - 4)
        };
        check::<1>(&mut next);
        check::<2>(&mut next);
        check::<3>(&mut next);
        check::<4>(&mut next);
        check::<5>(&mut next);
        check::<7>(&mut next);
        check::<8>(&mut next);
        check::<9>(&mut next);
        check::<12>(&mut next);
        check::<16>(&mut next);
        check::<17>(&mut next);
        check::<29>(&mut next);
        check::<68>(&mut next);
    }
}
