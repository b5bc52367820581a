//! Fixed-size copies in and out of state vectors. nalgebra's `fixed_rows(..).into_owned()` and
//! `copy_from` go through strided view code that the optimiser does not reduce to plain moves;
//! these slice copies do, and the inner loop uses them everywhere.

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
        }
    }
}
