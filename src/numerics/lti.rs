//! Small dense linear algebra for the setup of the turbulence filters: the matrix exponential, Van
//! Loan's discretisation of a linear stochastic system and the discrete Lyapunov equation.
//!
//! Everything here runs once per run at setup, never per step. It is plain IEEE arithmetic (no
//! transcendental function at all: the exponential is a Taylor series after scaling by a power of
//! two, found by halving, not by a logarithm), so it gives the same bits on every platform.

// Validation is written `!(x >= 0.0)` on purpose: it rejects NaN, which `x < 0.0` lets through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::SMatrix;

/// 1-norm (largest absolute column sum) of a square matrix.
pub fn norm1<const N: usize>(a: &SMatrix<f64, N, N>) -> f64 {
    (0..N)
        .map(|j| (0..N).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Number of Taylor terms after scaling: with ||A||_1 <= 1/2 the remainder of the degree-18 series
/// is below 0.5^19 / 19! ~ 1.6e-23 in norm, far under one rounding of the result.
const TAYLOR_DEGREE: i32 = 18;

/// The matrix exponential e^A by scaling and squaring: A is divided by 2^s (s the smallest integer
/// with ||A / 2^s||_1 <= 1/2, found by halving, which is exact), the exponential of the scaled
/// matrix is its Taylor series to degree 18 (evaluated by Horner's rule), and the result is squared
/// s times.
///
/// Panics if A has a non-finite entry (the callers validate their inputs first).
pub fn expm<const N: usize>(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    assert!(a.iter().all(|v| v.is_finite()), "expm: non-finite matrix entry");
    let mut norm = norm1(a);
    let mut squarings = 0u32;
    let mut scale = 1.0;
    while norm > 0.5 {
        norm *= 0.5;
        scale *= 0.5;
        squarings += 1;
    }
    let x = a * scale;
    // Horner: e^X ~ I + X (I + X/2 (I + X/3 (... (I + X/18)))).
    let id = SMatrix::<f64, N, N>::identity();
    let mut e = id;
    for k in (1..=TAYLOR_DEGREE).rev() {
        e = id + (x * e) / f64::from(k);
    }
    for _ in 0..squarings {
        e = e * e;
    }
    e
}

/// The exact discretisation of dx = A x dt + B dW (W a standard Wiener process, i.e. unit-intensity
/// white noise, E[dW dW^T] = I dt) over a step dt, by Van Loan's method (Van Loan 1978, "Computing
/// integrals involving the matrix exponential", IEEE TAC 23(3), Theorem 1):
///
///   exp([[-A, B B^T], [0, A^T]] dt) = [[F11, F12], [0, F22]],  Phi = F22^T,  Q_d = Phi F12,
///
/// with Phi = e^{A dt} and Q_d = integral_0^dt e^{A s} B B^T e^{A^T s} ds, returned symmetrised.
/// `M` must be `2 N` (const generics cannot say so).
pub fn van_loan<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    bbt: &SMatrix<f64, N, N>,
    dt: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
    assert_eq!(M, 2 * N, "van_loan: M must be 2 N");
    let mut big = SMatrix::<f64, M, M>::zeros();
    for i in 0..N {
        for j in 0..N {
            big[(i, j)] = -a[(i, j)] * dt;
            big[(i, N + j)] = bbt[(i, j)] * dt;
            big[(N + i, N + j)] = a[(j, i)] * dt;
        }
    }
    let e = expm(&big);
    let f12: SMatrix<f64, N, N> = e.fixed_view::<N, N>(0, N).into_owned();
    let f22: SMatrix<f64, N, N> = e.fixed_view::<N, N>(N, N).into_owned();
    let phi = f22.transpose();
    let q = phi * f12;
    let q = (q + q.transpose()) * 0.5;
    (phi, q)
}

/// Solves the discrete Lyapunov equation P = Phi P Phi^T + Q for a stable Phi by the Kronecker
/// form (I - Phi (x) Phi) vec(P) = vec(Q), for N = 1 or 2 (`NN` must be `N * N`). Returns `None`
/// if the system is singular (Phi not stable).
pub fn dlyap<const N: usize, const NN: usize>(
    phi: &SMatrix<f64, N, N>,
    q: &SMatrix<f64, N, N>,
) -> Option<SMatrix<f64, N, N>> {
    assert_eq!(NN, N * N, "dlyap: NN must be N * N");
    let mut k = SMatrix::<f64, NN, NN>::identity();
    // vec stacks columns: vec(Phi P Phi^T) = (Phi (x) Phi) vec(P).
    for i1 in 0..N {
        for j1 in 0..N {
            for i2 in 0..N {
                for j2 in 0..N {
                    k[(i1 * N + i2, j1 * N + j2)] -= phi[(i1, j1)] * phi[(i2, j2)];
                }
            }
        }
    }
    let mut rhs = [0.0; NN];
    for j in 0..N {
        for i in 0..N {
            rhs[j * N + i] = q[(i, j)];
        }
    }
    let sol = solve_dense(k, rhs)?;
    let mut p = SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        for i in 0..N {
            p[(i, j)] = sol[j * N + i];
        }
    }
    Some((p + p.transpose()) * 0.5)
}

/// Solves K z = r by Gaussian elimination with partial pivoting; `None` if K is singular.
fn solve_dense<const N: usize>(mut k: SMatrix<f64, N, N>, mut r: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let piv = (col..N).max_by(|&a, &b| k[(a, col)].abs().total_cmp(&k[(b, col)].abs()))?;
        if !(k[(piv, col)].abs() > 0.0) {
            return None;
        }
        if piv != col {
            k.swap_rows(piv, col);
            r.swap(piv, col);
        }
        for row in col + 1..N {
            let f = k[(row, col)] / k[(col, col)];
            for c in col..N {
                k[(row, c)] -= f * k[(col, c)];
            }
            r[row] -= f * r[col];
        }
    }
    let mut z = [0.0; N];
    for row in (0..N).rev() {
        let mut acc = r[row];
        for c in row + 1..N {
            acc -= k[(row, c)] * z[c];
        }
        z[row] = acc / k[(row, row)];
    }
    Some(z)
}

/// Lower Cholesky factor of a symmetric positive semi-definite 2x2 matrix [[a, b], [b, c]] as
/// (l11, l21, l22), so that L L^T = the matrix; a zero pivot gives a zero column (the matrix of a
/// filter with zero intensity). Returns `None` for a matrix that is not positive semi-definite.
pub fn chol2(a: f64, b: f64, c: f64) -> Option<(f64, f64, f64)> {
    if !(a >= 0.0) {
        return None;
    }
    let l11 = libm::sqrt(a);
    let l21 = if l11 > 0.0 { b / l11 } else { 0.0 };
    let d = c - l21 * l21;
    // A rounding-level negative remainder (a rank-one matrix) is taken as zero.
    if d < -1e-12 * c.abs().max(a.abs()) {
        return None;
    }
    Some((l11, l21, libm::sqrt(d.max(0.0))))
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Matrix2, Matrix4};

    fn rel(a: f64, b: f64) -> f64 {
        if a == b {
            0.0
        } else {
            (a - b).abs() / b.abs().max(1e-300)
        }
    }

    /// e^{x} - sum_{k<=n} x^k / k!, times e^{-x}, summed from its (all-positive) tail so that no
    /// cancellation occurs for small x: 1 - e^{-x} sum_{k<=n} x^k/k! = e^{-x} sum_{k>n} x^k/k!.
    pub(crate) fn gamma_tail(n: u32, x: f64) -> f64 {
        let mut term = 1.0;
        for k in 1..=n + 1 {
            term *= x / f64::from(k);
        }
        let mut sum = 0.0;
        let mut k = n + 1;
        loop {
            sum += term;
            k += 1;
            term *= x / f64::from(k);
            if term < 1e-18 * sum && f64::from(k) > x {
                break;
            }
        }
        sum * libm::exp(-x)
    }

    #[test]
    fn expm_scalar_matches_exp() {
        for &a in &[-1e-6, -0.37, -1.0, -2.5, -40.0, 3.0, 0.0] {
            let e = expm(&Matrix1::new(a))[(0, 0)];
            // Each of the s squarings (7 for a = -40) can double the relative error.
            assert!(rel(e, libm::exp(a)) < 2e-14, "a = {a}: {e} vs {}", libm::exp(a));
        }
    }

    /// The 2-state Dryden realisation A = p [[-1, 1], [0, -1]] (a repeated pole): e^{A t} =
    /// e^{-pt} [[1, pt], [0, 1]].
    #[test]
    fn expm_jordan_block_matches_closed_form() {
        for &(p, t) in &[(0.026, 1e-3), (2.3, 1e-3), (1.0, 1.0), (2.3, 0.5), (0.5, 12.0)] {
            let a = Matrix2::new(-p, p, 0.0, -p);
            let e = expm(&(a * t));
            let ept = libm::exp(-p * t);
            let want = Matrix2::new(ept, p * t * ept, 0.0, ept);
            for i in 0..2 {
                for j in 0..2 {
                    assert!(
                        (e[(i, j)] - want[(i, j)]).abs() <= 1e-14 * want.abs().max(),
                        "p={p} t={t} ({i},{j}): {} vs {}",
                        e[(i, j)],
                        want[(i, j)]
                    );
                }
            }
        }
    }

    /// Cross-check on a general 4x4 matrix against nalgebra's own Pade-based exponential.
    #[test]
    fn expm_agrees_with_nalgebra() {
        let a = Matrix4::new(
            -0.3, 1.2, 0.0, 0.4, //
            0.1, -2.0, 0.7, 0.0, //
            0.0, 0.5, -0.1, 1.5, //
            -0.6, 0.0, 0.2, -1.0,
        );
        for &s in &[1e-3, 0.3, 1.0, 5.0] {
            let ours = expm(&(a * s));
            let theirs = (a * s).exp();
            let err = (ours - theirs).abs().max() / theirs.abs().max();
            assert!(err < 1e-13, "s = {s}: relative difference {err}");
        }
    }

    /// Van Loan for the 1-state filter dx = -p x dt + sqrt(2p) dW: Phi = e^{-p dt}, Q_d = 1 -
    /// e^{-2 p dt}.
    #[test]
    fn van_loan_one_state_matches_closed_form() {
        for &(p, dt) in &[(0.026, 1e-3), (2.3, 1e-3), (1.0, 1.0), (0.1, 30.0)] {
            let (phi, q) = van_loan::<1, 2>(&Matrix1::new(-p), &Matrix1::new(2.0 * p), dt);
            assert!(rel(phi[(0, 0)], libm::exp(-p * dt)) < 1e-14);
            let want = gamma_tail(0, 2.0 * p * dt);
            assert!(rel(q[(0, 0)], want) < 1e-13, "p={p} dt={dt}: {} vs {want}", q[(0, 0)]);
        }
    }

    /// Van Loan for the 2-state (repeated pole) filter A = p [[-1, 1], [0, -1]], B = [0, sqrt(2p)]:
    /// with x = 2 p dt, Q_d = [[f2(x)/2, f1(x)/2], [f1(x)/2, f0(x)]] where f_n(x) = 1 - e^{-x} sum_{k<=n}
    /// x^k/k! (derivation in MODEL.md).
    #[test]
    fn van_loan_two_state_matches_closed_form() {
        for &(p, dt) in &[(0.026, 1e-3), (0.77, 1e-3), (2.3, 1e-3), (1.0, 1.0), (0.1, 30.0)] {
            let a = Matrix2::new(-p, p, 0.0, -p);
            let bbt = Matrix2::new(0.0, 0.0, 0.0, 2.0 * p);
            let (phi, q) = van_loan::<2, 4>(&a, &bbt, dt);
            let ept = libm::exp(-p * dt);
            assert!(rel(phi[(0, 0)], ept) < 1e-14 && rel(phi[(1, 1)], ept) < 1e-14);
            assert!(rel(phi[(0, 1)], p * dt * ept) < 1e-14 && phi[(1, 0)] == 0.0);
            let x = 2.0 * p * dt;
            let (q11, q12, q22) = (gamma_tail(2, x) / 2.0, gamma_tail(1, x) / 2.0, gamma_tail(0, x));
            let errs = [rel(q[(0, 0)], q11), rel(q[(0, 1)], q12), rel(q[(1, 1)], q22)];
            assert!(
                errs.iter().all(|&e| e < 1e-13),
                "p={p} dt={dt}: relative errors {errs:?}"
            );
        }
    }

    #[test]
    fn dlyap_recovers_stationary_covariance() {
        // For the exact discretisation of the unit-variance filters the stationary covariance is the
        // continuous one: 1 for the 1-state filter, [[1/2, 1/2], [1/2, 1]] for the 2-state one.
        for &(p, dt) in &[(0.026, 1e-3), (2.3, 1e-3), (1.0, 1.0)] {
            let (phi, q) = van_loan::<1, 2>(&Matrix1::new(-p), &Matrix1::new(2.0 * p), dt);
            let pm = dlyap::<1, 1>(&phi, &q).unwrap();
            assert!(rel(pm[(0, 0)], 1.0) < 1e-10, "p={p} dt={dt}: {}", pm[(0, 0)]);
            let a = Matrix2::new(-p, p, 0.0, -p);
            let (phi, q) = van_loan::<2, 4>(&a, &Matrix2::new(0.0, 0.0, 0.0, 2.0 * p), dt);
            let pm = dlyap::<2, 4>(&phi, &q).unwrap();
            let want = Matrix2::new(0.5, 0.5, 0.5, 1.0);
            let err = (pm - want).abs().max();
            assert!(err < 1e-10, "p={p} dt={dt}: {pm} (error {err})");
            let resid = (phi * pm * phi.transpose() + q - pm).abs().max();
            assert!(resid < 1e-14, "residual {resid}");
        }
    }

    #[test]
    fn chol2_factors() {
        let (l11, l21, l22) = chol2(4.0, 2.0, 5.0).unwrap();
        assert_eq!((l11, l21, l22), (2.0, 1.0, 2.0));
        assert!(chol2(1.0, 2.0, 1.0).is_none());
        assert_eq!(chol2(0.0, 0.0, 0.0), Some((0.0, 0.0, 0.0)));
    }
}
