//! Fixed-size copies in and out of state vectors. nalgebra's `fixed_rows(..).into_owned()` and
//! `copy_from` go through strided view code that the optimiser does not reduce to plain moves;
//! these slice copies do, and the inner loop uses them everywhere.

use nalgebra::SVector;

/// Entries `at..at + N` of `v` as a vector.
#[inline(always)]
pub fn rows<const N: usize>(v: &[f64], at: usize) -> SVector<f64, N> {
    SVector::<f64, N>::from_column_slice(&v[at..at + N])
}

/// Writes `src` into entries `at..at + N` of `v`.
#[inline(always)]
pub fn put<const N: usize>(v: &mut [f64], at: usize, src: &SVector<f64, N>) {
    v[at..at + N].copy_from_slice(src.as_slice());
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
        assert_eq!(rows::<3>(&v, 2), Vector3::new(1.0, 2.0, 3.0));
    }
}
