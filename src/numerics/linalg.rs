//! Dense solvers for the design equations: the continuous algebraic Riccati equation (CARE) and the
//! continuous Lyapunov equation. Used once per controller design, never in the simulation loop, so
//! they work on heap matrices and favour robustness over speed.
//!
//! No maintained Rust crate solves the CARE (nalgebra has the decompositions but no Riccati solver),
//! so the standard methods are implemented here:
//! - CARE: the matrix sign function of the Hamiltonian (Newton iteration with determinant scaling,
//!   Byers 1987; Gardiner and Laub 1986), refined by Newton-Kleinman steps to a residual near
//!   machine precision;
//! - Lyapunov: the Kronecker-product linear system, exact up to rounding and fine for n <= 20.
//!
//! Both are tested by residual and against SciPy's `solve_continuous_are` / `solve_continuous_lyapunov`
//! (`tests/reference/`).

use nalgebra::DMatrix;

/// A design equation that has no stabilising solution, or a numerical failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinalgError {
    #[error("matrix dimensions do not agree: {0}")]
    Dimensions(String),
    #[error(
        "the Hamiltonian has eigenvalues on or near the imaginary axis: (A, B) is not stabilisable or (A, Q) not detectable"
    )]
    NoStabilisingSolution,
    #[error("a linear system in the {0} solve is singular")]
    Singular(&'static str),
    #[error("the {0} iteration did not converge")]
    NoConvergence(&'static str),
    #[error("the {0} couples the z, roll, pitch and yaw channels, which the design model keeps apart")]
    Coupled(&'static str),
}

/// Solves A^T X + X A + Q = 0 for X. A is n x n, Q n x n symmetric. The solution is unique when no
/// two eigenvalues of A sum to zero (in particular when A is Hurwitz).
pub fn solve_lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = a.nrows();
    if a.ncols() != n || q.shape() != (n, n) {
        return Err(LinalgError::Dimensions(format!(
            "A is {:?}, Q is {:?}",
            a.shape(),
            q.shape()
        )));
    }
    // vec(A^T X + X A) = (I kron A^T + A^T kron I) vec(X), column-major vec.
    let at = a.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    let big = eye.kronecker(&at) + at.kronecker(&eye);
    let rhs = -DMatrix::from_column_slice(n * n, 1, q.as_slice());
    let sol = big.lu().solve(&rhs).ok_or(LinalgError::Singular("Lyapunov"))?;
    let x = DMatrix::from_column_slice(n, n, sol.as_slice());
    Ok(symmetrize(&x))
}

/// Solves A^T P + P A - P B R^-1 B^T P + Q = 0 for the stabilising P (A - B R^-1 B^T P Hurwitz).
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(LinalgError::Dimensions(format!(
            "A {:?}, B {:?}, Q {:?}, R {:?}",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    let r_inv = r.clone().try_inverse().ok_or(LinalgError::Singular("R inverse"))?;
    let g = b * &r_inv * b.transpose();

    // Hamiltonian H = [[A, -G], [-Q, -A^T]]; its stable invariant subspace spans [I; P].
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    let w = matrix_sign(&h)?;
    // sign(H) = [[W11, W12], [W21, W22]]; P solves [W12; W22 + I] P = -[W11 + I; W21].
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w.view((n, 0), (n, n))));
    // nalgebra's `svd` with its tolerance (5 eps), and an iteration cap it does not have.
    let svd = nalgebra::SVD::try_new(lhs, true, true, 5.0 * f64::EPSILON, max_iterations(2 * n))
        .ok_or(LinalgError::NoConvergence("SVD of the CARE subspace"))?;
    let p0 = svd
        .solve(&rhs, 1e-14)
        .map_err(|_| LinalgError::Singular("CARE subspace"))?;
    let mut p = symmetrize(&p0);

    // Newton-Kleinman refinement: each step solves a Lyapunov equation with the current closed loop.
    let mut best = care_residual(a, b, q, r, &p);
    for _ in 0..8 {
        let k = &r_inv * b.transpose() * &p;
        let a_cl = a - b * &k;
        let q_cl = q + k.transpose() * r * &k;
        let p_next = solve_lyapunov(&a_cl, &q_cl)?;
        let res = care_residual(a, b, q, r, &p_next);
        if res < best {
            p = p_next;
            let improved_enough = res > 0.5 * best;
            best = res;
            if improved_enough {
                break;
            }
        } else {
            break;
        }
    }
    // A Hamiltonian without imaginary-axis eigenvalues can still give a non-stabilising P when
    // (A, B) is not stabilisable: check the closed loop.
    let a_cl = a - &g * &p;
    if !is_hurwitz(&a_cl) {
        return Err(LinalgError::NoStabilisingSolution);
    }
    Ok(p)
}

/// Max-abs residual of the CARE, max |A^T P + P A - P B R^-1 B^T P + Q|.
pub fn care_residual(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    let r_inv = r.clone().try_inverse().expect("R invertible");
    let res = a.transpose() * p + p * a - p * b * r_inv * b.transpose() * p + q;
    res.amax()
}

/// Max-abs residual of the Lyapunov equation, max |A^T X + X A + Q|.
pub fn lyapunov_residual(a: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    (a.transpose() * x + x * a + q).amax()
}

/// Matrix sign function by the scaled Newton iteration Z <- (c Z + (c Z)^-1) / 2,
/// c = |det Z|^(-1/n). Fails when Z has eigenvalues on the imaginary axis.
fn matrix_sign(h: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = h.nrows() as f64;
    let mut z = h.clone();
    for iter in 0..100 {
        let lu = z.clone().lu();
        let det = lu.determinant();
        let z_inv = lu.try_inverse().ok_or(LinalgError::NoStabilisingSolution)?;
        let c = if iter < 20 && det.is_finite() && det != 0.0 {
            det.abs().powf(-1.0 / n)
        } else {
            1.0
        };
        let z_next = (&z * c + z_inv / c) * 0.5;
        let change = (&z_next - &z).norm() / z_next.norm();
        z = z_next;
        if !change.is_finite() {
            return Err(LinalgError::NoStabilisingSolution);
        }
        if change < 1e-13 {
            // sign(H)^2 = I for a Hamiltonian with no imaginary-axis eigenvalues.
            let sq = &z * &z - DMatrix::<f64>::identity(h.nrows(), h.nrows());
            if sq.amax() > 1e-6 {
                return Err(LinalgError::NoStabilisingSolution);
            }
            return Ok(z);
        }
    }
    Err(LinalgError::NoConvergence("matrix sign"))
}

fn symmetrize(x: &DMatrix<f64>) -> DMatrix<f64> {
    (x + x.transpose()) * 0.5
}

/// The iteration budget of a QR-type decomposition of an n x n (or 2n x n) matrix: LAPACK's 30
/// per eigenvalue, at least 300. nalgebra's own methods iterate without a cap, and its Schur
/// iteration can cycle without converging on ordinary design matrices (an MRAC with nu = 0.013
/// ran for minutes); capped, a design always ends in bounded time.
fn max_iterations(n: usize) -> usize {
    30 * n.max(10)
}

/// Eigenvalues of a real square matrix, as (real, imaginary) pairs sorted by real part then
/// imaginary part; an error when the Schur iteration does not converge within its budget.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<(f64, f64)>, LinalgError> {
    let schur = nalgebra::Schur::try_new(a.clone(), f64::EPSILON, max_iterations(a.nrows()))
        .ok_or(LinalgError::NoConvergence("Schur eigenvalue"))?;
    let mut ev: Vec<(f64, f64)> = schur.complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect();
    ev.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    Ok(ev)
}

/// True when every eigenvalue of `a` has a negative real part. From the eigenvalues when their
/// iteration converges; otherwise by Lyapunov's theorem, which needs no iteration: `a` is Hurwitz
/// exactly when a^T X + X a = -I has a positive definite solution X.
pub fn is_hurwitz(a: &DMatrix<f64>) -> bool {
    match eigenvalues(a) {
        Ok(ev) => ev.iter().all(|&(re, _)| re < 0.0),
        Err(_) => {
            let n = a.nrows();
            solve_lyapunov(a, &DMatrix::identity(n, n)).is_ok_and(|x| x.cholesky().is_some())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_of_a_scalar_and_a_known_2x2() {
        // a x + x a + q = 0 -> x = -q / (2 a)
        let x = solve_lyapunov(&DMatrix::from_element(1, 1, -2.0), &DMatrix::from_element(1, 1, 3.0)).unwrap();
        assert!((x[(0, 0)] - 0.75).abs() < 1e-15);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
        let q = DMatrix::identity(2, 2);
        let x = solve_lyapunov(&a, &q).unwrap();
        // Closed form for this A (companion of s^2 + 3 s + 2) with Q = I.
        let expected = DMatrix::from_row_slice(2, 2, &[1.25, 0.25, 0.25, 0.25]);
        assert!((&x - expected).amax() < 1e-14, "{x}");
        assert!(lyapunov_residual(&a, &q, &x) < 1e-14);
    }

    #[test]
    fn care_of_a_double_integrator_matches_the_closed_form() {
        // x'' = u, Q = diag(q1, q2), R = r: P = [[sqrt(q1) s, sqrt(q1 r)], [sqrt(q1 r), r s]],
        // s = sqrt(q2 / r + 2 sqrt(q1 / r)).
        let (q1, q2, r) = (4.0f64, 3.0f64, 0.5f64);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![q1, q2]));
        let rm = DMatrix::from_element(1, 1, r);
        let p = solve_care(&a, &b, &q, &rm).unwrap();
        let s = (q2 / r + 2.0 * (q1 / r).sqrt()).sqrt();
        let p11 = (q1 * r).sqrt() * s;
        let p12 = (q1 * r).sqrt();
        let p22 = r * s;
        assert!(
            (p[(0, 0)] - p11).abs() < 1e-12 && (p[(0, 1)] - p12).abs() < 1e-12 && (p[(1, 1)] - p22).abs() < 1e-12,
            "{p}"
        );
        assert!(care_residual(&a, &b, &q, &rm, &p) < 1e-12);
    }

    #[test]
    fn care_rejects_an_unstabilisable_pair() {
        // An unstable mode that the input cannot reach.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        assert!(solve_care(&a, &b, &q, &r).is_err());
    }
}
