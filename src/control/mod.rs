//! Flight controllers. A controller is a value built from a vehicle's nominal ("design") parameters
//! and its settings; the same plant can be flown under every controller. Controllers see the plant
//! only through a [`crate::model::plant::Measurement`] and produce the virtual input u = [dF, M_x, M_y, M_z], which the
//! [`controller::Mixer`] turns into motor thrust commands with the inverse of the nominal allocation.
//!
//! - [`controller`]: the contract every controller meets, and the mixer;
//! - [`design`]: the linear design model at hover both controllers are designed on (eq. 15);
//! - [`blocks`]: its matrices stored by channel block for the simulation loop;
//! - [`lqr`]: LQR with integral action (eq. 13-21), the baseline;
//! - [`mrac`]: closed-loop reference model MRAC augmenting that LQR (eq. 22-36).

pub mod blocks;
pub mod controller;
pub mod design;
pub mod lqr;
pub mod mrac;

use serde::{Deserialize, Serialize};

use crate::model::vehicle::VehicleParams;
use crate::numerics::linalg::LinalgError;

/// Settings of one controller as a campaign file gives them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControllerSettings {
    /// LQR with integral action.
    Lqr(lqr::LqrSettings),
    /// Closed-loop reference model MRAC augmenting the LQR.
    Mrac(mrac::MracSettings),
}

/// A controller built for one design model; dispatches the simulation to the concrete type.
#[derive(Debug, Clone)]
pub enum BuiltController {
    Lqr(Box<lqr::Lqr>),
    MracBlock(Box<mrac::MracBlock>),
    MracDense(Box<mrac::MracDense>),
}

impl ControllerSettings {
    /// Designs the controller on the nominal parameters.
    pub fn build(&self, nominal: &VehicleParams) -> Result<BuiltController, LinalgError> {
        Ok(match self {
            ControllerSettings::Lqr(s) => BuiltController::Lqr(Box::new(lqr::Lqr::new(nominal, s)?)),
            ControllerSettings::Mrac(s) => match s.regressor {
                mrac::RegressorStructure::Block => {
                    BuiltController::MracBlock(Box::new(mrac::MracBlock::new(nominal, s)?))
                }
                mrac::RegressorStructure::Dense => {
                    BuiltController::MracDense(Box::new(mrac::MracDense::new(nominal, s)?))
                }
            },
        })
    }

    /// Short kind name: `lqr` or `mrac`.
    pub fn kind(&self) -> &'static str {
        match self {
            ControllerSettings::Lqr(_) => "lqr",
            ControllerSettings::Mrac(_) => "mrac",
        }
    }
}
