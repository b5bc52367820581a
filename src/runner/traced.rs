//! One vehicle flown under every controller of a campaign with full time series (`simulate`,
//! `rerun`, and the traces of a campaign's chosen and worst samples).

use crate::campaign::Campaign;
use crate::model::parameters::ParamError;
use crate::model::plant::Plant;
use crate::model::scenario::Scenario;
use crate::model::vehicle::VehicleParams;
use crate::simulation::flight::{RunResult, TraceRecorder, TraceRow, simulate_catching};

/// One controller's flight with its time series.
pub struct TracedFlight {
    pub controller: String,
    pub kind: &'static str,
    pub result: RunResult,
    pub panic: Option<String>,
    /// The robustness margin (`simulation::margin`; NaN when the flight panicked).
    pub margin: f64,
    pub trace: Vec<TraceRow>,
}

/// Flies `plant_params` through `scenario` under every controller of the campaign; an error when
/// the parameters are not a physical vehicle.
pub fn fly_all(
    campaign: &Campaign,
    plant_params: &VehicleParams,
    scenario: &Scenario,
) -> Result<Vec<TracedFlight>, ParamError> {
    let plant = Plant::new(*plant_params)?;
    Ok(campaign
        .controllers()
        .iter()
        .map(|c| {
            let mut rec = TraceRecorder::new(&plant, scenario, campaign.record_every());
            let (result, panic) = simulate_catching(&plant, campaign.mixer(), &c.built, scenario, &mut rec);
            let margin = if panic.is_some() {
                f64::NAN
            } else {
                crate::simulation::margin::margin(&result, campaign.requirement(), scenario)
            };
            TracedFlight {
                margin,
                controller: c.name.clone(),
                kind: c.settings.kind(),
                result,
                panic,
                trace: rec.rows,
            }
        })
        .collect())
}
