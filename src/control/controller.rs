//! The contract between a controller and the simulation loop ([`Controller`], [`ControlOutput`]),
//! the design state both controllers feed back, and the [`Mixer`] from virtual input to motor
//! thrust commands.

use nalgebra::{Matrix4, SVector, Vector4};

use super::design::N_X;
use crate::model::plant::{Measurement, allocation_matrix};
use crate::model::vehicle::VehicleParams;
use crate::numerics::integrator::OdeState;
use crate::numerics::real::Real;
use crate::numerics::small::{const_mat_vec, sub};

/// Everything a controller computes at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput<T: Real = f64> {
    /// Virtual input [dF (N), M_x, M_y, M_z (N m)].
    pub u: Vector4<T>,
    /// Baseline part u_bl = -K x.
    pub u_bl: Vector4<T>,
}

/// A continuous-time controller with internal state (integrators, reference model, adaptive
/// parameters) integrated together with the plant. Its gains are those of one design; the state
/// and the evaluation run over `f64` (one sample) or one `f64` per lane (several samples flown by
/// the same controller).
pub trait Controller: Sync {
    type State<T: Real>: OdeState<Real = T>;

    /// Controller state at t = 0 for the first measurement.
    fn initial_state(&self, meas: &Measurement) -> Self::State<f64>;

    /// A state of lanes, each set to `one`.
    fn splat_state<T: Real>(one: &Self::State<f64>) -> Self::State<T>;

    /// Puts `one` into lane `i` of `state`.
    fn load_lane<T: Real>(state: &mut Self::State<T>, i: usize, one: &Self::State<f64>);

    /// Lane `i` of `state`.
    fn lane_state<T: Real>(state: &Self::State<T>, i: usize) -> Self::State<f64>;

    /// Control output for a measurement and the command y_c = [z (m), phi, theta, psi (rad)];
    /// writes the controller-state derivative into `d_state`.
    fn evaluate<T: Real>(
        &self,
        meas: &Measurement<T>,
        y_c: &Vector4<T>,
        state: &Self::State<T>,
        d_state: &mut Self::State<T>,
    ) -> ControlOutput<T>;

    /// Applied to the controller state after every integration step (default: nothing). The MRAC
    /// clamps Theta_hat to its projection bound here, which makes the bound hold exactly in
    /// discrete time.
    fn after_step<T: Real>(&self, _state: &mut Self::State<T>) {}

    /// Told, in the lanes where the motors saturate (`saturated`), the part of the virtual input
    /// they could not deliver (delivered minus commanded); a controller that hedges its reference
    /// model adds its effect to `d_state` in those lanes (default: nothing).
    fn hedge<T: Real>(&self, _deficit: &Vector4<T>, _saturated: T::Mask, _d_state: &mut Self::State<T>) {}

    /// Frobenius norm of the adaptive parameters (0 for a non-adaptive controller).
    fn theta_hat_norm<T: Real>(&self, _state: &Self::State<T>) -> T {
        T::zero()
    }

    /// Outputs [z, phi, theta, psi] of the reference model, when the controller has one.
    fn reference_outputs(&self, _state: &Self::State<f64>) -> Option<Vector4<f64>> {
        None
    }
}

/// Design state x = [e_I; z, phi, theta, psi; z_dot, p, q, r] of eq. 15 from a measurement and the
/// integrated tracking errors.
#[inline(always)]
pub fn design_state<T: Real>(e_i: &Vector4<T>, meas: &Measurement<T>) -> SVector<T, N_X> {
    let (e, r) = (&meas.euler, &meas.rates);
    SVector::<T, N_X>::from([
        e_i[0], e_i[1], e_i[2], e_i[3], meas.z, e.x, e.y, e.z, meas.z_dot, r.x, r.y, r.z,
    ])
}

/// Maps the virtual input to motor thrust commands through the inverse of the nominal (healthy,
/// design-parameter) allocation: [F; M] = A_alloc T with F = m_hat g + dF.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    alloc: Matrix4<f64>,
    alloc_inv: Matrix4<f64>,
    hover_thrust_total: f64,
}

impl Mixer {
    pub fn new(nominal: &VehicleParams) -> Self {
        let alloc = allocation_matrix(nominal);
        let alloc_inv = alloc
            .try_inverse()
            .expect("the X-frame allocation is invertible for l, k_q > 0");
        Self {
            alloc,
            alloc_inv,
            hover_thrust_total: nominal.mass * nominal.gravity,
        }
    }

    /// Motor thrust commands (N) for a virtual input, before saturation.
    #[inline(always)]
    pub fn thrusts<T: Real>(&self, u: &Vector4<T>) -> Vector4<T> {
        const_mat_vec(
            &self.alloc_inv,
            &Vector4::new(T::splat(self.hover_thrust_total) + u[0], u[1], u[2], u[3]),
        )
    }

    /// The virtual input the clipped thrusts deliver minus the commanded one, through the same
    /// nominal allocation: A_alloc (T_clipped - T_commanded).
    #[inline(always)]
    pub fn deficit<T: Real>(&self, commanded: &Vector4<T>, clipped: &Vector4<T>) -> Vector4<T> {
        const_mat_vec(&self.alloc, &sub(clipped, commanded))
    }

    /// Per-motor thrust for u = 0 (the nominal trim), m_hat g / 4 (N).
    pub fn trim_thrust(&self) -> Vector4<f64> {
        self.thrusts(&Vector4::<f64>::zeros())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixer_inverts_the_nominal_allocation() {
        let p = VehicleParams::paper_nominal();
        let mixer = Mixer::new(&p);
        let u = Vector4::new(0.7, 0.12, -0.08, 0.03);
        let t = mixer.thrusts(&u);
        let w = allocation_matrix(&p) * t;
        assert!((w - Vector4::new(p.mass * p.gravity + u[0], u[1], u[2], u[3])).norm() < 1e-12);
        let trim = mixer.trim_thrust();
        assert!((trim - Vector4::repeat(p.hover_thrust_per_motor())).norm() < 1e-12);
    }
}
