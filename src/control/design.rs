//! The linear design model of eq. 13-15 and the design computations on it: the LQR gain from the
//! CARE (eq. 18-20), the observer-like gain L_v of the closed-loop reference model (eq. 24), and the
//! Lyapunov matrix of the adaptive law (eq. 31-34).
//!
//! State order (eq. 15): x = [e_zI, e_phiI, e_thetaI, e_psiI, z, phi, theta, psi, z_dot, p, q, r],
//! with z the altitude positive up (erratum E10: the paper's z is NED-down but its B_p and gains
//! have the altitude sign). Inputs u = [dF, M_x, M_y, M_z]: thrust deviation from the nominal hover
//! thrust (N, positive up) and body moments (N m).

use nalgebra::{DMatrix, SMatrix, SVector, Vector4};
use serde::{Deserialize, Serialize};

use crate::model::vehicle::VehicleParams;
use crate::numerics::linalg::{self, LinalgError};
use crate::numerics::real::Real;

/// Design-state dimension n.
pub const N_X: usize = 12;
/// Input dimension m.
pub const N_U: usize = 4;

pub type Mat12 = SMatrix<f64, N_X, N_X>;
pub type Mat12x4 = SMatrix<f64, N_X, N_U>;
pub type Mat4x12 = SMatrix<f64, N_U, N_X>;

/// The LQR gain printed in eq. 21 (rows are input channels; the paper prints the transpose).
/// It does not follow from the weights of eq. 18 (erratum E12); offered as `gain = "paper"`.
pub fn k_lqr_paper() -> Mat4x12 {
    let mut k = Mat4x12::zeros();
    let rows: [[f64; 3]; 4] = [
        [17.3, 15.7, 5.4],
        [5.3, 2.61, 0.425],
        [5.3, 2.61, 0.425],
        [5.3, 2.61, 0.68],
    ];
    for (ch, g) in rows.iter().enumerate() {
        k[(ch, ch)] = g[0];
        k[(ch, 4 + ch)] = g[1];
        k[(ch, 8 + ch)] = g[2];
    }
    k
}

/// The observer-like gain printed in eq. 25, diag(10 I4, 5 I4, I4); it does not follow from eq. 24
/// (erratum E16). Offered as `l_v = "paper"`.
pub fn l_v_paper() -> Mat12 {
    let mut l = Mat12::zeros();
    for i in 0..4 {
        l[(i, i)] = 10.0;
        l[(4 + i, 4 + i)] = 5.0;
        l[(8 + i, 8 + i)] = 1.0;
    }
    l
}

/// Diagonal LQR weights. Defaults are eq. 18: Q = diag(350 I4, 10 I4, I4), R = I4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrWeights {
    /// Q entries of the integrated errors e_zI .. e_psiI.
    pub q_integral: [f64; 4],
    /// Q entries of z, phi, theta, psi.
    pub q_position: [f64; 4],
    /// Q entries of z_dot, p, q, r.
    pub q_rate: [f64; 4],
    /// R entries of dF, M_x, M_y, M_z.
    pub r: [f64; 4],
}

impl Default for LqrWeights {
    fn default() -> Self {
        Self {
            q_integral: [350.0; 4],
            q_position: [10.0; 4],
            q_rate: [1.0; 4],
            r: [1.0; 4],
        }
    }
}

impl LqrWeights {
    pub fn q(&self) -> DMatrix<f64> {
        let d: Vec<f64> = self
            .q_integral
            .iter()
            .chain(&self.q_position)
            .chain(&self.q_rate)
            .copied()
            .collect();
        DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d))
    }
    pub fn r(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&self.r))
    }
}

/// The extended linear model x_dot = A x + B u + B_ref y_c of eq. 13-15 at hover.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignModel {
    pub a: Mat12,
    pub b: Mat12x4,
    pub b_ref: Mat12x4,
}

impl DesignModel {
    /// Linearises at hover with the nominal parameters (mass and diagonal inertia).
    pub fn new(nominal: &VehicleParams) -> Self {
        let mut a = Mat12::zeros();
        let mut b = Mat12x4::zeros();
        let mut b_ref = Mat12x4::zeros();
        for i in 0..4 {
            a[(i, 4 + i)] = 1.0; // e_I_dot = y - y_c
            a[(4 + i, 8 + i)] = 1.0; // y_dot = rate
            b_ref[(i, i)] = -1.0;
        }
        b[(8, 0)] = 1.0 / nominal.mass;
        b[(9, 1)] = 1.0 / nominal.ixx;
        b[(10, 2)] = 1.0 / nominal.iyy;
        b[(11, 3)] = 1.0 / nominal.izz;
        Self { a, b, b_ref }
    }

    /// LQR gain K = R^-1 B^T P with P the stabilising CARE solution (eq. 19-20).
    pub fn lqr_gain(&self, weights: &LqrWeights) -> Result<Mat4x12, LinalgError> {
        let (a, b) = (dyn_of(&self.a), dyn_of(&self.b));
        let r = weights.r();
        let p = linalg::solve_care(&a, &b, &weights.q(), &r)?;
        let r_inv = r.try_inverse().ok_or(LinalgError::Singular("R inverse"))?;
        Ok(static_of(&(r_inv * b.transpose() * p)))
    }

    /// A_ref = A - B K (eq. 23; the paper's K^T is a typesetting slip, erratum E15).
    pub fn a_ref(&self, k_lqr: &Mat4x12) -> Mat12 {
        self.a - self.b * k_lqr
    }

    /// A x using the structure of A (two shifted identity blocks): what the simulation loop uses
    /// instead of a dense 12 x 12 product. Equal to `self.a * x` exactly.
    #[inline(always)]
    pub fn a_times<T: Real>(&self, x: &SVector<T, N_X>) -> SVector<T, N_X> {
        let mut out = SVector::<T, N_X>::zeros();
        for i in 0..8 {
            out[i] = x[i + 4];
        }
        out
    }

    /// B u using the structure of B (diagonal in the rate rows). Equal to `self.b * u` exactly.
    #[inline(always)]
    pub fn b_times<T: Real>(&self, u: &Vector4<T>) -> SVector<T, N_X> {
        let mut out = SVector::<T, N_X>::zeros();
        for i in 0..4 {
            out[8 + i] = T::splat(self.b[(8 + i, i)]) * u[i];
        }
        out
    }

    /// B_ref y_c = [-y_c; 0]. Equal to `self.b_ref * y_c` exactly.
    #[inline(always)]
    pub fn b_ref_times<T: Real>(&self, y_c: &Vector4<T>) -> SVector<T, N_X> {
        let mut out = SVector::<T, N_X>::zeros();
        for i in 0..4 {
            out[i] = -y_c[i];
        }
        out
    }
}

/// Result of the closed-loop reference model design of eq. 24.
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverDesign {
    /// P_v, the solution of P_v A_ref^T + A_ref P_v - P_v R_v^-1 P_v + Q_v = 0.
    pub p_v: Mat12,
    /// L_v = P_v R_v^-1.
    pub l_v: Mat12,
    /// P~_v = P_v^-1, the Lyapunov matrix of eq. 31-34: A_v^T P~ + P~ A_v = -R_v^-1 - P~ Q_v P~.
    pub p_tilde: Mat12,
    /// Q_v, R_v used.
    pub q_v: Mat12,
    pub r_v: Mat12,
}

/// Solves eq. 24 with Q_v = Q_0 + (nu + 1)/nu I, R_v = R_0 + nu/(nu + 1) I, taking Q_0 = q0 I and
/// R_0 = r0 I (the paper leaves Q_0, R_0 unspecified; the defaults q0 = r0 = 0 are erratum E16).
pub fn observer_design(a_ref: &Mat12, nu: f64, q0: f64, r0: f64) -> Result<ObserverDesign, LinalgError> {
    let eye = Mat12::identity();
    let q_v = eye * (q0 + (nu + 1.0) / nu);
    let r_v = eye * (r0 + nu / (nu + 1.0));
    // The filter-form equation is the CARE of (A_ref^T, I).
    let p = linalg::solve_care(&dyn_of(&a_ref.transpose()), &dyn_of(&eye), &dyn_of(&q_v), &dyn_of(&r_v))?;
    let p_v: Mat12 = static_of(&p);
    let r_v_inv = r_v.try_inverse().ok_or(LinalgError::Singular("R_v inverse"))?;
    let p_tilde = p_v.try_inverse().ok_or(LinalgError::Singular("P_v inverse"))?;
    Ok(ObserverDesign {
        p_v,
        l_v: p_v * r_v_inv,
        p_tilde: (p_tilde + p_tilde.transpose()) * 0.5,
        q_v,
        r_v,
    })
}

/// Solves A^T P + P A = -Q for P (used for the adaptive law when L_v is not from eq. 24).
pub fn lyapunov(a: &Mat12, q: &Mat12) -> Result<Mat12, LinalgError> {
    Ok(static_of(&linalg::solve_lyapunov(&dyn_of(a), &dyn_of(q))?))
}

pub fn dyn_of<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

pub fn static_of<const R: usize, const C: usize>(m: &DMatrix<f64>) -> SMatrix<f64, R, C> {
    assert_eq!(m.shape(), (R, C));
    SMatrix::<f64, R, C>::from_column_slice(m.as_slice())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_gain_has_the_printed_structure() {
        let k = k_lqr_paper();
        assert_eq!(k[(0, 0)], 17.3);
        assert_eq!(k[(0, 4)], 15.7);
        assert_eq!(k[(0, 8)], 5.4);
        assert_eq!(k[(3, 11)], 0.68);
        assert_eq!(k.iter().filter(|v| **v != 0.0).count(), 12);
    }

    #[test]
    fn structured_products_equal_the_dense_ones_exactly() {
        let d = DesignModel::new(&VehicleParams::paper_true());
        let x = SVector::<f64, N_X>::from_fn(|i, _| (i as f64 * 0.37).sin() * 3.0);
        let u = Vector4::new(0.3, -1.7, 2.2, 0.01);
        assert_eq!(d.a_times(&x), d.a * x);
        assert_eq!(d.b_times(&u), d.b * u);
        assert_eq!(d.b_ref_times(&u), d.b_ref * u);
        // A (the design has no structure beyond these entries)
        assert_eq!(d.a.iter().filter(|v| **v != 0.0).count(), 8);
        assert_eq!(d.b.iter().filter(|v| **v != 0.0).count(), 4);
    }

    #[test]
    fn design_model_is_a_chain_of_integrators_per_channel() {
        let d = DesignModel::new(&VehicleParams::paper_nominal());
        assert_eq!(d.a.iter().filter(|v| **v != 0.0).count(), 8);
        assert!((d.b[(8, 0)] - 1.0 / 1.5).abs() < 1e-15);
        assert!((d.b[(11, 3)] - 1.0 / 0.04).abs() < 1e-15);
        assert_eq!(d.b_ref[(2, 2)], -1.0);
    }
}
