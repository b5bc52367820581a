//! LQR with integral action (eq. 12-21): u_bl = -K_LQR x on the extended state of eq. 15, with
//! integrators e_I_dot = y - y_c on the four tracked outputs.

use nalgebra::Vector4;

use crate::numerics::integrator::LaneState;
use serde::{Deserialize, Serialize};

use super::blocks::ChannelGain;
use super::controller::{ControlOutput, Controller, design_state};
use super::design::{DesignModel, LqrWeights, Mat4x12, k_lqr_paper};
use crate::model::plant::Measurement;
use crate::model::vehicle::VehicleParams;
use crate::numerics::linalg::LinalgError;
use crate::numerics::real::Real;
use crate::numerics::small::{neg, sub};

/// Where K_LQR comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GainSource {
    /// From the CARE with the weights (default; eq. 18-20).
    #[default]
    Computed,
    /// The printed matrix of eq. 21 (which eq. 18 does not produce).
    Paper,
}

/// Settings of the LQR baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct LqrSettings {
    pub gain: GainSource,
    pub weights: LqrWeights,
}

/// The LQR-with-integral-action controller designed on one nominal model.
#[derive(Debug, Clone, PartialEq)]
pub struct Lqr {
    pub design: DesignModel,
    pub k_lqr: Mat4x12,
    /// K_LQR by channel, for the simulation loop.
    pub k_blocks: ChannelGain,
}

impl Lqr {
    pub fn new(nominal: &VehicleParams, settings: &LqrSettings) -> Result<Self, LinalgError> {
        let design = DesignModel::new(nominal);
        let k_lqr = match settings.gain {
            GainSource::Computed => design.lqr_gain(&settings.weights)?,
            GainSource::Paper => k_lqr_paper(),
        };
        let k_blocks = ChannelGain::from_dense(&k_lqr).ok_or(LinalgError::Coupled("LQR gain"))?;
        Ok(Self {
            design,
            k_lqr,
            k_blocks,
        })
    }

    /// u_bl = -K x for integrator state `e_i`, and e_I_dot = y - y_c.
    #[inline(always)]
    pub fn baseline<T: Real>(
        &self,
        meas: &Measurement<T>,
        y_c: &Vector4<T>,
        e_i: &Vector4<T>,
    ) -> (Vector4<T>, Vector4<T>) {
        let x = design_state(e_i, meas);
        (neg(&self.k_blocks.mul(&x)), sub(&meas.outputs(), y_c))
    }
}

impl Controller for Lqr {
    type State<T: Real> = Vector4<T>;

    fn initial_state(&self, _meas: &Measurement) -> Self::State<f64> {
        Vector4::zeros()
    }

    fn splat_state<T: Real>(one: &Vector4<f64>) -> Vector4<T> {
        one.map(T::splat)
    }

    fn load_lane<T: Real>(state: &mut Vector4<T>, i: usize, one: &Vector4<f64>) {
        state.load(i, one);
    }

    fn lane_state<T: Real>(state: &Vector4<T>, i: usize) -> Vector4<f64> {
        state.map(|v| v.lane(i))
    }

    #[inline(always)]
    fn evaluate<T: Real>(
        &self,
        meas: &Measurement<T>,
        y_c: &Vector4<T>,
        e_i: &Vector4<T>,
        d_e_i: &mut Vector4<T>,
    ) -> ControlOutput<T> {
        let (u_bl, e_i_dot) = self.baseline(meas, y_c, e_i);
        *d_e_i = e_i_dot;
        ControlOutput { u: u_bl, u_bl }
    }
}
