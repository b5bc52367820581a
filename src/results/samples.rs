//! The per-sample table (`samples.parquet`): one row per (sample, controller setting), with the
//! sample's seed, every parameter of the registry as the built plant and scenario hold it, the
//! controller and its settings, the outcome and every metric. Column names are snake_case with
//! unit suffixes.

use polars::prelude::*;

use crate::campaign::controllers::NamedController;
use crate::control::ControllerSettings;
use crate::control::lqr::GainSource;
use crate::control::mrac::{LvSource, RegressorStructure};
use crate::model::parameters::{PARAMETERS, Parameter, Target};
use crate::runner::{FlightOutcome, SampleResult};
use crate::simulation::flight::RunResult;
use crate::simulation::metrics::METRIC_COLUMNS;

/// The settings of a controller as output columns (None where they do not apply).
struct SettingsColumns {
    gain: Option<&'static str>,
    gamma: Option<f64>,
    nu: Option<f64>,
    l_v: Option<&'static str>,
    regressor: Option<&'static str>,
    projection: Option<f64>,
}

fn settings_columns(s: &ControllerSettings) -> SettingsColumns {
    let gain = |g: GainSource| match g {
        GainSource::Computed => "computed",
        GainSource::Paper => "paper",
    };
    match s {
        ControllerSettings::Lqr(l) => SettingsColumns {
            gain: Some(gain(l.gain)),
            gamma: None,
            nu: None,
            l_v: None,
            regressor: None,
            projection: None,
        },
        ControllerSettings::Mrac(m) => SettingsColumns {
            gain: Some(gain(m.baseline.gain)),
            gamma: Some(m.gamma),
            nu: Some(m.nu),
            l_v: Some(match m.l_v {
                LvSource::Computed => "computed",
                LvSource::Paper => "paper",
                LvSource::Zero => "zero",
            }),
            regressor: Some(match m.regressor {
                RegressorStructure::Block => "block",
                RegressorStructure::Dense => "dense",
            }),
            projection: m.projection.map(|p| p.theta_max),
        },
    }
}

/// Builds the rows of `results` (in order: sample, then controller).
pub fn samples_frame(controllers: &[NamedController], results: &[SampleResult]) -> PolarsResult<DataFrame> {
    let n = results.len() * controllers.len();
    let mut sample = Vec::with_capacity(n);
    let mut seed = Vec::with_capacity(n);
    let mut controller = Vec::with_capacity(n);
    let mut kind = Vec::with_capacity(n);
    let mut gain = Vec::with_capacity(n);
    let mut m_gamma = Vec::with_capacity(n);
    let mut m_nu = Vec::with_capacity(n);
    let mut m_lv = Vec::with_capacity(n);
    let mut m_reg = Vec::with_capacity(n);
    let mut m_proj = Vec::with_capacity(n);
    let recorded: Vec<&Parameter> = PARAMETERS.iter().filter(|p| p.column.is_some()).collect();
    let mut param_cols: Vec<Vec<Option<f64>>> = recorded.iter().map(|_| Vec::with_capacity(n)).collect();
    let mut fault_motors: Vec<String> = Vec::with_capacity(n);
    let mut outcome = Vec::with_capacity(n);
    let mut reason: Vec<Option<&str>> = Vec::with_capacity(n);
    let mut t_div: Vec<Option<f64>> = Vec::with_capacity(n);
    let mut message: Vec<Option<String>> = Vec::with_capacity(n);
    let mut metrics: Vec<Vec<f64>> = (0..METRIC_COLUMNS.len()).map(|_| Vec::with_capacity(n)).collect();
    let mut bounded = Vec::with_capacity(n);

    for r in results {
        let case = &r.case;
        // Fault and initial state as the scenario of this sample holds them.
        let mut gamma_after = case.plant.gamma;
        for f in &case.scenario.faults {
            gamma_after[f.motor] = f.gamma;
        }
        let first_fault = case.scenario.first_fault_s();
        let mut motors: Vec<usize> = case.scenario.faults.iter().map(|f| f.motor + 1).collect();
        motors.sort_unstable();
        motors.dedup();
        let motors = motors.iter().map(|m| m.to_string()).collect::<Vec<_>>().join(",");
        let init = &case.scenario.initial;
        let values: Vec<Option<f64>> = recorded
            .iter()
            .map(|p| match p.target {
                Target::Vehicle { get, .. } => Some(get(&case.plant)),
                Target::FaultGamma(i) => Some(gamma_after[i]),
                Target::FaultTime => first_fault,
                Target::InitialAngle(i) => Some(init.euler[i].to_degrees()),
                Target::InitialRate(i) => Some(init.rates[i].to_degrees()),
                Target::PayloadMass => case.payload.map(|p| p[0]),
                Target::PayloadPosition(i) => case.payload.map(|p| p[i + 1]),
            })
            .collect();

        for (c, flight) in controllers.iter().zip(&r.flights) {
            sample.push(case.index);
            seed.push(case.seed);
            controller.push(c.name.as_str());
            kind.push(c.settings.kind());
            let sc = settings_columns(&c.settings);
            gain.push(sc.gain);
            m_gamma.push(sc.gamma);
            m_nu.push(sc.nu);
            m_lv.push(sc.l_v);
            m_reg.push(sc.regressor);
            m_proj.push(sc.projection);
            for (col, v) in param_cols.iter_mut().zip(&values) {
                col.push(*v);
            }
            fault_motors.push(motors.clone());
            let (result, msg, invalid) = match flight {
                FlightOutcome::Flown { result, panic } => (*result, panic.clone(), false),
                FlightOutcome::Invalid(m) => (RunResult::panicked(), Some(m.clone()), true),
            };
            outcome.push(if invalid { "invalid" } else { result.outcome.as_str() });
            reason.push(if invalid {
                None
            } else {
                result.outcome.reason().map(|r| r.as_str())
            });
            t_div.push(if invalid {
                None
            } else {
                result.outcome.divergence_time_s().filter(|t| t.is_finite())
            });
            message.push(msg);
            let values = result.metrics.values();
            for (col, v) in metrics.iter_mut().zip(values) {
                col.push(v);
            }
            bounded.push(result.metrics.bounded);
        }
    }

    let mut columns = vec![
        Column::new("sample".into(), sample),
        Column::new("seed".into(), seed),
        Column::new("controller".into(), controller),
        Column::new("controller_type".into(), kind),
        Column::new("lqr_gain".into(), gain),
        Column::new("mrac_gamma".into(), m_gamma),
        Column::new("mrac_nu".into(), m_nu),
        Column::new("mrac_l_v".into(), m_lv),
        Column::new("mrac_regressor".into(), m_reg),
        Column::new("mrac_projection_theta_max".into(), m_proj),
    ];
    // Parameters in registry order; which motors failed (not a parameter) follows the fault time.
    let mut fault_motors = Some(fault_motors);
    for (p, col) in recorded.iter().zip(param_cols) {
        let name = p.column.expect("recorded parameters have a column");
        columns.push(if p.nullable() {
            Column::new(name.into(), col)
        } else {
            Column::new(
                name.into(),
                col.into_iter().map(|v| v.expect("always set")).collect::<Vec<f64>>(),
            )
        });
        if matches!(p.target, Target::FaultTime) {
            columns.push(Column::new(
                "fault_motors".into(),
                fault_motors.take().expect("one fault time"),
            ));
        }
    }
    columns.push(Column::new("outcome".into(), outcome));
    columns.push(Column::new("divergence_reason".into(), reason));
    columns.push(Column::new("divergence_time_s".into(), t_div));
    columns.push(Column::new("message".into(), message));
    for (name, col) in METRIC_COLUMNS.iter().zip(metrics) {
        if *name == "bounded" {
            continue;
        }
        columns.push(Column::new((*name).into(), col));
    }
    columns.push(Column::new("bounded".into(), bounded));
    DataFrame::new_infer_height(columns)
}

/// Columns of the parameters a campaign samples (its random uncertain inputs, in dimension order):
/// what sensitivity analyses and parameter plots use. Derived quantities (the payload model's
/// mass, inertia and CoG) are in the table but are not inputs.
pub fn sampled_columns(campaign: &crate::campaign::Campaign) -> Vec<&'static str> {
    campaign
        .uncertainty()
        .parameters
        .iter()
        .filter(|p| p.distribution.is_random())
        .filter_map(|p| p.def.column)
        .collect()
}
