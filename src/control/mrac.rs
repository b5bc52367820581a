//! Closed-loop reference model MRAC augmenting the LQR baseline (eq. 22-36), as implemented here
//! (`docs/model.md` §4 gives every choice and why):
//!
//! - reference model  x_ref_dot = A_ref x_ref + B_ref y_c + L_v (x - x_ref),  A_ref = A - B K_LQR
//!   (eq. 22 prints `A_ref x`; `x_ref` is meant, erratum E14);
//! - control  u = u_bl + u_ad,  u_bl = -K_LQR x,  u_ad = -Theta_hat^T Phi_bar,  Phi_bar = [u_bl; Phi(x)];
//! - adaptive law  Theta_hat_dot = Gamma Phi_bar e^T P B,  e = x - x_ref, optionally restricted to the
//!   block structure of eq. 16 and passed through a projection operator that bounds each column;
//! - P is P~_v = P_v^-1 from eq. 24 when L_v is computed (the matrix eq. 31-32 make a Lyapunov
//!   matrix; eq. 34's "P" is read as P~_v), otherwise the solution of A_v^T P + P A_v = -I.

use nalgebra::{SMatrix, SVector, Vector4};
use serde::{Deserialize, Serialize};

use super::blocks::{ChannelBlocks, ChannelGain};
use super::design::{self, DesignModel, Mat12, Mat12x4, N_X, l_v_paper};
use super::lqr::{Lqr, LqrSettings};
use super::{ControlOutput, Controller, design_state};
use crate::integrator::OdeState;
use crate::linalg::{self, LinalgError};
use crate::plant::Measurement;
use crate::vehicle::VehicleParams;

/// Number of regressor entries Phi(x) (eq. 16).
pub const N_PHI: usize = 13;
/// Number of extended regressor entries Phi_bar = [u_bl; Phi] (4 + 13).
pub const N_PHI_BAR: usize = 4 + N_PHI;

/// Adaptive parameter matrix Theta_hat (17 x 4): one column per input channel.
pub type ThetaHat = SMatrix<f64, N_PHI_BAR, 4>;

/// Where the observer-like gain L_v comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LvSource {
    /// From the Riccati equation of eq. 24 with nu (default).
    #[default]
    Computed,
    /// The printed diag(10 I4, 5 I4, I4) of eq. 25.
    Paper,
    /// L_v = 0: the classical open-loop reference model MRAC.
    Zero,
}

/// Which entries of Theta_hat adapt.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RegressorStructure {
    /// The structure of eq. 16: the u_bl rows adapt in every channel; each entry of Phi adapts only
    /// in the channel whose dynamics it appears in (g in z; |p|p, qr, f_z, f_y in roll; |q|q, rp,
    /// f_x, f_z in pitch; |r|r, pq, f_y, f_x in yaw). Default.
    #[default]
    Block,
    /// Every entry adapts in every channel (the literal eq. 34 without structure).
    Dense,
}

/// Projection operator bounding each column of Theta_hat (Lavretsky and Wise, ch. 11), applied in
/// the adaptive law and, after every integration step, as a radial clamp of each column onto
/// |column| <= theta_max.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectionSettings {
    /// Bound on the Euclidean norm of each column of Theta_hat.
    pub theta_max: f64,
    /// Width of the boundary layer, as a fraction (the projection starts acting at
    /// theta_max / sqrt(1 + epsilon)).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
}

fn default_epsilon() -> f64 {
    0.1
}

/// Settings of the MRAC augmentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MracSettings {
    /// Adaptation gain Gamma (Gamma_Theta = gamma I_17; the paper uses 500).
    pub gamma: f64,
    /// nu of eq. 24 (the paper uses 0.1).
    pub nu: f64,
    /// Q_0 = q0 I in eq. 24 (unspecified in the paper; 0).
    pub q0: f64,
    /// R_0 = r0 I in eq. 24 (unspecified in the paper; 0).
    pub r0: f64,
    pub l_v: LvSource,
    pub regressor: RegressorStructure,
    pub projection: Option<ProjectionSettings>,
    /// The LQR baseline the MRAC augments.
    pub baseline: LqrSettings,
}

impl Default for MracSettings {
    fn default() -> Self {
        Self {
            gamma: 500.0,
            nu: 0.1,
            q0: 0.0,
            r0: 0.0,
            l_v: LvSource::Computed,
            regressor: RegressorStructure::Block,
            projection: None,
            baseline: LqrSettings::default(),
        }
    }
}

/// Length of the MRAC controller state: e_I (4), x_ref (12), Theta_hat (17 x 4, column-major).
pub const N_MRAC_STATE: usize = 4 + N_X + N_PHI_BAR * 4;
const X_REF: usize = 4;
const THETA: usize = 4 + N_X;

/// MRAC controller state: integrators, reference model state and adaptive parameters, stored as one
/// contiguous vector so the integrator works on it in single loops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MracState(pub SVector<f64, N_MRAC_STATE>);

impl MracState {
    pub fn new(e_i: &Vector4<f64>, x_ref: &SVector<f64, N_X>, theta_hat: &ThetaHat) -> Self {
        let mut v = SVector::<f64, N_MRAC_STATE>::zeros();
        v.fixed_rows_mut::<4>(0).copy_from(e_i);
        v.fixed_rows_mut::<N_X>(X_REF).copy_from(x_ref);
        v.as_mut_slice()[THETA..].copy_from_slice(theta_hat.as_slice());
        Self(v)
    }

    /// Integrated tracking errors e_I.
    pub fn e_i(&self) -> Vector4<f64> {
        self.0.fixed_rows::<4>(0).into_owned()
    }

    /// Reference model state x_ref.
    pub fn x_ref(&self) -> SVector<f64, N_X> {
        self.0.fixed_rows::<N_X>(X_REF).into_owned()
    }

    /// Theta_hat (17 x 4), a view into the state.
    pub fn theta_hat(&self) -> nalgebra::SMatrixView<'_, f64, N_PHI_BAR, 4> {
        nalgebra::SMatrixView::<f64, N_PHI_BAR, 4>::from_slice_generic(
            &self.0.as_slice()[THETA..],
            nalgebra::Const,
            nalgebra::Const,
        )
    }

    fn theta_hat_mut(&mut self) -> nalgebra::SMatrixViewMut<'_, f64, N_PHI_BAR, 4> {
        nalgebra::SMatrixViewMut::<f64, N_PHI_BAR, 4>::from_slice_generic(
            &mut self.0.as_mut_slice()[THETA..],
            nalgebra::Const,
            nalgebra::Const,
        )
    }
}

impl OdeState for MracState {
    #[inline]
    fn scaled_add(&self, h: f64, k: &Self) -> Self {
        Self(self.0.scaled_add(h, &k.0))
    }

    #[inline]
    fn rk4_combine(&self, h: f64, k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        Self(self.0.rk4_combine(h, &k1.0, &k2.0, &k3.0, &k4.0))
    }

    #[inline]
    fn is_finite(&self) -> bool {
        self.0.is_finite()
    }
}

/// The regressor Phi(x) of eq. 16, as reconstructed (`docs/model.md` §4.3):
/// [g, |p|p, qr, f_z, f_y, |q|q, rp, f_x, f_z, |r|r, pq, f_y, f_x], where f is the specific force at
/// the body origin, f = [u_dot - vr + wq + g sin(theta), v_dot - wp + ur - g cos(theta) sin(phi),
/// w_dot - uq + vp - g cos(theta) cos(phi)] (the brackets of eq. 9 and 16).
#[inline]
pub fn regressor(meas: &Measurement, gravity: f64) -> SVector<f64, N_PHI> {
    let (p, q, r) = (meas.rates.x, meas.rates.y, meas.rates.z);
    let f = &meas.specific_force;
    SVector::<f64, N_PHI>::from([
        gravity,
        p.abs() * p,
        q * r,
        f.z,
        f.y,
        q.abs() * q,
        r * p,
        f.x,
        f.z,
        r.abs() * r,
        p * q,
        f.y,
        f.x,
    ])
}

/// 0/1 mask of the adapting entries of Theta_hat.
pub fn structure_mask(structure: RegressorStructure) -> ThetaHat {
    match structure {
        RegressorStructure::Dense => ThetaHat::repeat(1.0),
        RegressorStructure::Block => {
            let mut m = ThetaHat::zeros();
            for row in 0..4 {
                for col in 0..4 {
                    m[(row, col)] = 1.0;
                }
            }
            m[(4, 0)] = 1.0;
            for row in 5..9 {
                m[(row, 1)] = 1.0;
            }
            for row in 9..13 {
                m[(row, 2)] = 1.0;
            }
            for row in 13..17 {
                m[(row, 3)] = 1.0;
            }
            m
        }
    }
}

/// The projection operator Proj(theta, y) for the convex function
/// f(theta) = ((1 + eps) |theta|^2 - theta_max^2) / (eps theta_max^2): where f > 0 and y points
/// outward, the outward component of y is scaled down by f, so |theta| never exceeds theta_max.
#[inline]
pub fn project(
    theta: &SVector<f64, N_PHI_BAR>,
    y: &SVector<f64, N_PHI_BAR>,
    settings: &ProjectionSettings,
) -> SVector<f64, N_PHI_BAR> {
    let tmax2 = settings.theta_max * settings.theta_max;
    let n2 = theta.norm_squared();
    let f = ((1.0 + settings.epsilon) * n2 - tmax2) / (settings.epsilon * tmax2);
    let outward = theta.dot(y);
    if f > 0.0 && outward > 0.0 {
        y - theta * (f * outward / n2)
    } else {
        *y
    }
}

/// The MRAC controller designed on one nominal model.
#[derive(Debug, Clone, PartialEq)]
pub struct Mrac {
    pub baseline: Lqr,
    pub a_ref: Mat12,
    pub l_v: Mat12,
    /// The Lyapunov matrix P of the adaptive law.
    pub p: Mat12,
    /// P B, precomputed (12 x 4).
    pub p_b: Mat12x4,
    /// L_v and (P B)ᵀ by channel, for the simulation loop.
    l_v_blocks: ChannelBlocks,
    p_b_t_blocks: ChannelGain,
    pub gamma: f64,
    pub mask: ThetaHat,
    pub projection: Option<ProjectionSettings>,
    gravity: f64,
}

impl Mrac {
    pub fn new(nominal: &VehicleParams, settings: &MracSettings) -> Result<Self, LinalgError> {
        let baseline = Lqr::new(nominal, &settings.baseline)?;
        let design: &DesignModel = &baseline.design;
        let a_ref = design.a_ref(&baseline.k_lqr);
        let (l_v, p) = match settings.l_v {
            LvSource::Computed => {
                let obs = design::observer_design(&a_ref, settings.nu, settings.q0, settings.r0)?;
                (obs.l_v, obs.p_tilde)
            }
            LvSource::Paper => {
                let l_v = l_v_paper();
                (l_v, design::lyapunov(&(a_ref - l_v), &Mat12::identity())?)
            }
            LvSource::Zero => (Mat12::zeros(), design::lyapunov(&a_ref, &Mat12::identity())?),
        };
        if !linalg::is_hurwitz(&design::dyn_of(&(a_ref - l_v))) {
            return Err(LinalgError::NoStabilisingSolution);
        }
        let p_b = p * design.b;
        Ok(Self {
            l_v_blocks: ChannelBlocks::from_dense(&l_v).ok_or(LinalgError::Coupled("observer-like gain L_v"))?,
            p_b_t_blocks: ChannelGain::from_dense_transpose(&p_b)
                .ok_or(LinalgError::Coupled("adaptive-law matrix P B"))?,
            p_b,
            baseline,
            a_ref,
            l_v,
            p,
            gamma: settings.gamma,
            mask: structure_mask(settings.regressor),
            projection: settings.projection,
            gravity: nominal.gravity,
        })
    }
}

impl Controller for Mrac {
    type State = MracState;

    fn initial_state(&self, meas: &Measurement) -> Self::State {
        // The reference model starts where the plant is, so e(0) = 0.
        MracState::new(
            &Vector4::zeros(),
            &design_state(&Vector4::zeros(), meas),
            &ThetaHat::zeros(),
        )
    }

    #[inline]
    fn evaluate(&self, meas: &Measurement, y_c: &Vector4<f64>, s: &Self::State) -> (ControlOutput, Self::State) {
        let x = design_state(&s.e_i(), meas);
        let x_ref = s.x_ref();
        let theta_hat = s.theta_hat();
        let k = &self.baseline.k_blocks;
        let u_bl = -k.mul(&x);

        let mut phi_bar = SVector::<f64, N_PHI_BAR>::zeros();
        phi_bar.fixed_rows_mut::<4>(0).copy_from(&u_bl);
        phi_bar
            .fixed_rows_mut::<N_PHI>(4)
            .copy_from(&regressor(meas, self.gravity));
        let u_ad = -(theta_hat.tr_mul(&phi_bar));

        let e = x - x_ref;
        // A_ref x_ref = A x_ref - B (K x_ref), with the structured products of the design model.
        let design = &self.baseline.design;
        let x_ref_dot =
            design.a_times(&x_ref) - design.b_times(&k.mul(&x_ref)) + design.b_ref_times(y_c) + self.l_v_blocks.mul(&e);

        // Theta_hat_dot = Gamma Phi_bar (e^T P B): column j is Gamma (B^T P e)_j Phi_bar, masked.
        let e_pb = self.p_b_t_blocks.mul(&e) * self.gamma;
        let mut d = SVector::<f64, N_MRAC_STATE>::zeros();
        d.fixed_rows_mut::<4>(0).copy_from(&(meas.outputs() - y_c));
        d.fixed_rows_mut::<N_X>(X_REF).copy_from(&x_ref_dot);
        for j in 0..4 {
            let mut col = phi_bar.component_mul(&self.mask.column(j)) * e_pb[j];
            if let Some(proj) = &self.projection {
                col = project(&theta_hat.column(j).into_owned(), &col, proj);
            }
            d.fixed_rows_mut::<N_PHI_BAR>(THETA + j * N_PHI_BAR).copy_from(&col);
        }
        (ControlOutput { u: u_bl + u_ad, u_bl }, MracState(d))
    }

    #[inline]
    fn after_step(&self, s: &mut Self::State) {
        // The projection operator bounds Theta_hat in continuous time only; a high-gain RK4 step
        // can still leave the ball, so each column is pulled back radially onto it.
        if let Some(proj) = &self.projection {
            let mut theta = s.theta_hat_mut();
            for j in 0..4 {
                let n = theta.column(j).norm();
                if n > proj.theta_max {
                    theta.column_mut(j).scale_mut(proj.theta_max / n);
                }
            }
        }
    }

    #[inline]
    fn theta_hat_norm(&self, s: &Self::State) -> f64 {
        s.theta_hat().norm()
    }

    fn reference_outputs(&self, s: &Self::State) -> Option<Vector4<f64>> {
        Some(s.0.fixed_rows::<4>(X_REF + 4).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_mask_follows_eq16() {
        let m = structure_mask(RegressorStructure::Block);
        assert_eq!(m.sum(), 16.0 + 1.0 + 4.0 * 3.0);
        assert_eq!(m[(4, 0)], 1.0);
        assert_eq!(m[(4, 1)], 0.0);
        assert_eq!(m[(12, 2)], 1.0);
        assert_eq!(m[(13, 2)], 0.0);
        assert_eq!(structure_mask(RegressorStructure::Dense).sum(), 68.0);
    }

    #[test]
    fn projection_keeps_the_norm_bounded_and_leaves_the_interior_alone() {
        let s = ProjectionSettings {
            theta_max: 2.0,
            epsilon: 0.1,
        };
        let mut theta = SVector::<f64, N_PHI_BAR>::zeros();
        theta[0] = 1.0;
        let y = SVector::<f64, N_PHI_BAR>::repeat(0.3);
        assert_eq!(
            project(&theta, &y, &s),
            y,
            "inside theta_max/sqrt(1+eps) nothing changes"
        );
        // On the outer boundary (f = 1) the outward component is removed entirely.
        theta[0] = 2.0;
        let py = project(&theta, &y, &s);
        assert!(theta.dot(&py).abs() < 1e-12);
        // Inward directions are never altered.
        let inward = -y;
        assert_eq!(project(&theta, &inward, &s), inward);
    }

    #[test]
    fn mrac_design_builds_for_every_lv_source() {
        let p = VehicleParams::paper_nominal();
        for l_v in [LvSource::Computed, LvSource::Paper, LvSource::Zero] {
            let m = Mrac::new(
                &p,
                &MracSettings {
                    l_v,
                    ..Default::default()
                },
            )
            .unwrap();
            assert!(
                m.p.symmetric_eigenvalues().min() > 0.0,
                "{l_v:?}: P must be positive definite"
            );
        }
    }
}
