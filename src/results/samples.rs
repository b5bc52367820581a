//! The per-sample table (`samples.parquet`): one row per (sample, controller setting), with the
//! sample's seed, every parameter of the registry as the built plant and scenario hold it, the
//! controller and its settings, the outcome and every metric. Column names are snake_case with
//! unit suffixes.

use polars::prelude::*;

use crate::campaign::controllers::NamedController;
use crate::control::ControllerSettings;
use crate::control::lqr::GainSource;
use crate::control::mrac::{LvSource, RegressorStructure};
use crate::model::environment::Parts;
use crate::model::parameters::{PARAMETERS, Parameter, Target};
use crate::model::scenario::Scenario;
use crate::runner::{Flight, SampleResult};
use crate::sampling::SampledCase;
use crate::simulation::margin::{Requirement, margin};
use crate::simulation::metrics::{Limit, METRICS};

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
pub fn samples_frame(
    controllers: &[NamedController],
    results: &[SampleResult],
    requirement: &Requirement,
) -> PolarsResult<DataFrame> {
    let n = results.len() * controllers.len();
    let mut ids = Identity::with_capacity(n);
    let parts = results.first().map_or_else(Parts::default, |r| r.case.scenario.parts);
    let mut params = Parameters::with_capacity(n, parts);
    let mut outcomes = Outcomes::with_capacity(n);
    for r in results {
        let values = parameter_values(&r.case);
        let motors = failed_motors(&r.case);
        for (c, flight) in controllers.iter().zip(&r.flights) {
            ids.push(&r.case, c);
            params.push(&values, &motors);
            outcomes.push(flight, requirement, &r.case.scenario);
        }
    }
    let mut columns = ids.into_columns();
    columns.extend(params.into_columns());
    columns.extend(outcomes.into_columns());
    DataFrame::new_infer_height(columns)
}

/// The parameter columns of `samples.parquet` for points that were not flown as campaign samples
/// (a rare-event estimate's chains): one row per case.
pub fn parameter_frame(cases: &[SampledCase]) -> PolarsResult<DataFrame> {
    let parts = cases.first().map_or_else(Parts::default, |c| c.scenario.parts);
    let mut params = Parameters::with_capacity(cases.len(), parts);
    for case in cases {
        params.push(&parameter_values(case), &failed_motors(case));
    }
    DataFrame::new_infer_height(params.into_columns())
}

/// The parameters recorded per sample, in registry order: all with a column, except the
/// environment's parts the campaign does not use (`parts`, the same for all its samples).
fn recorded(parts: Parts) -> impl Iterator<Item = &'static Parameter> {
    PARAMETERS.iter().filter(move |p| {
        p.column.is_some()
            && match p.target {
                Target::Environment { part, .. } => parts.uses(part),
                _ => true,
            }
    })
}

/// Every recorded parameter's value as the sample's plant and scenario hold it (faults and initial
/// state from the scenario; None where it does not apply).
fn parameter_values(case: &SampledCase) -> Vec<Option<f64>> {
    let mut gamma_after = case.plant.gamma;
    for f in &case.scenario.faults {
        gamma_after[f.motor] = f.gamma;
    }
    let first_fault = case.scenario.first_fault_s();
    let init = &case.scenario.initial;
    recorded(case.scenario.parts)
        .map(|p| match p.target {
            Target::Vehicle { get, .. } => Some(get(&case.plant)),
            Target::FaultGamma(i) => Some(gamma_after[i]),
            Target::FaultTime => first_fault,
            Target::InitialAngle(i) => Some(init.euler[i].to_degrees()),
            Target::InitialRate(i) => Some(init.rates[i].to_degrees()),
            Target::PayloadMass => case.payload.map(|p| p.mass_kg),
            Target::PayloadPosition(i) => case.payload.map(|p| p.position_m[i]),
            Target::Environment { get, .. } => Some(get(&case.scenario.environment)),
        })
        .collect()
}

/// The failing motors of a sample, 1-based and comma-separated ("" without a fault).
/// The motors (1-based, ascending) that fail in the sample; None without a fault.
fn failed_motors(case: &SampledCase) -> Option<Vec<u32>> {
    let mut motors: Vec<u32> = case.scenario.faults.iter().map(|f| f.motor as u32 + 1).collect();
    motors.sort_unstable();
    motors.dedup();
    (!motors.is_empty()).then_some(motors)
}

/// Which sample and controller a row is: index, seed, name, type and settings.
struct Identity<'a> {
    sample: Vec<u64>,
    seed: Vec<u64>,
    controller: Vec<&'a str>,
    kind: Vec<&'static str>,
    gain: Vec<Option<&'static str>>,
    gamma: Vec<Option<f64>>,
    nu: Vec<Option<f64>>,
    l_v: Vec<Option<&'static str>>,
    regressor: Vec<Option<&'static str>>,
    projection: Vec<Option<f64>>,
}

impl<'a> Identity<'a> {
    fn with_capacity(n: usize) -> Self {
        Self {
            sample: Vec::with_capacity(n),
            seed: Vec::with_capacity(n),
            controller: Vec::with_capacity(n),
            kind: Vec::with_capacity(n),
            gain: Vec::with_capacity(n),
            gamma: Vec::with_capacity(n),
            nu: Vec::with_capacity(n),
            l_v: Vec::with_capacity(n),
            regressor: Vec::with_capacity(n),
            projection: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, case: &SampledCase, c: &'a NamedController) {
        self.sample.push(case.index);
        self.seed.push(case.seed);
        self.controller.push(c.name.as_str());
        self.kind.push(c.settings.kind());
        let sc = settings_columns(&c.settings);
        self.gain.push(sc.gain);
        self.gamma.push(sc.gamma);
        self.nu.push(sc.nu);
        self.l_v.push(sc.l_v);
        self.regressor.push(sc.regressor);
        self.projection.push(sc.projection);
    }

    fn into_columns(self) -> Vec<Column> {
        vec![
            Column::new("sample".into(), self.sample),
            Column::new("seed".into(), self.seed),
            Column::new("controller".into(), self.controller),
            Column::new("controller_type".into(), self.kind),
            Column::new("lqr_gain".into(), self.gain),
            Column::new("mrac_gamma".into(), self.gamma),
            Column::new("mrac_nu".into(), self.nu),
            Column::new("mrac_l_v".into(), self.l_v),
            Column::new("mrac_regressor".into(), self.regressor),
            Column::new("mrac_projection_theta_max".into(), self.projection),
        ]
    }
}

/// The sampled parameters of each row, and which motors failed.
struct Parameters {
    parts: Parts,
    values: Vec<Vec<Option<f64>>>,
    fault_motors: Vec<Option<Vec<u32>>>,
}

impl Parameters {
    fn with_capacity(n: usize, parts: Parts) -> Self {
        Self {
            parts,
            values: recorded(parts).map(|_| Vec::with_capacity(n)).collect(),
            fault_motors: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, values: &[Option<f64>], motors: &Option<Vec<u32>>) {
        for (col, v) in self.values.iter_mut().zip(values) {
            col.push(*v);
        }
        self.fault_motors.push(motors.clone());
    }

    /// Parameters in registry order; which motors failed (not a parameter) follows the fault time.
    fn into_columns(self) -> Vec<Column> {
        let mut columns = Vec::new();
        // A list of motor numbers (UInt32), null without a fault.
        let mut fault_motors = Some(
            self.fault_motors
                .into_iter()
                .map(|m| m.map(|m| Series::new(PlSmallStr::EMPTY, m)))
                .collect::<ListChunked>()
                .with_name("fault_motors".into())
                .into_series()
                .cast(&DataType::List(Box::new(DataType::UInt32)))
                .expect("a list of u32 casts to itself"),
        );
        for (p, col) in recorded(self.parts).zip(self.values) {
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
                columns.push(fault_motors.take().expect("one fault time").into());
            }
        }
        columns
    }
}

/// How each row's flight ended and its metrics.
struct Outcomes {
    outcome: Vec<&'static str>,
    reason: Vec<Option<&'static str>>,
    t_div: Vec<Option<f64>>,
    message: Vec<Option<String>>,
    /// Null where a metric does not apply (NaN: no fault to measure after, no final window reached,
    /// nothing flown).
    metrics: Vec<Vec<Option<f64>>>,
    bounded: Vec<bool>,
    limit_use: [Vec<Option<f64>>; 4],
    limit_use_max: Vec<Option<f64>>,
    margin: Vec<Option<f64>>,
}

impl Outcomes {
    fn with_capacity(n: usize) -> Self {
        Self {
            outcome: Vec::with_capacity(n),
            reason: Vec::with_capacity(n),
            t_div: Vec::with_capacity(n),
            message: Vec::with_capacity(n),
            metrics: (0..METRICS.len()).map(|_| Vec::with_capacity(n)).collect(),
            bounded: Vec::with_capacity(n),
            limit_use: std::array::from_fn(|_| Vec::with_capacity(n)),
            limit_use_max: Vec::with_capacity(n),
            margin: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, flight: &Flight, requirement: &Requirement, scenario: &Scenario) {
        let result = flight.result;
        self.outcome.push(result.outcome.as_str());
        self.reason.push(result.outcome.reason().map(|r| r.as_str()));
        self.t_div
            .push(result.outcome.divergence_time_s().filter(|t| t.is_finite()));
        self.message.push(flight.message.clone());
        for (col, v) in self.metrics.iter_mut().zip(result.metrics.values) {
            col.push(Some(v).filter(|v| !v.is_nan()));
        }
        self.bounded.push(result.metrics.bounded);
        for (col, v) in self.limit_use.iter_mut().zip(result.metrics.limit_use) {
            col.push(Some(v).filter(|v| !v.is_nan()));
        }
        self.limit_use_max
            .push(Some(result.metrics.limit_use_max).filter(|v| !v.is_nan()));
        let margin = margin(&result, requirement, scenario);
        self.margin.push(Some(margin).filter(|v| !v.is_nan()));
    }

    fn into_columns(self) -> Vec<Column> {
        let mut columns = vec![
            Column::new("outcome".into(), self.outcome),
            Column::new("divergence_reason".into(), self.reason),
            Column::new("divergence_time_s".into(), self.t_div),
            Column::new("message".into(), self.message),
        ];
        for (def, col) in METRICS.iter().zip(self.metrics) {
            columns.push(Column::new(def.column.into(), col));
        }
        columns.push(Column::new("bounded".into(), self.bounded));
        for (limit, col) in Limit::ALL.into_iter().zip(self.limit_use) {
            columns.push(Column::new(limit.column().into(), col));
        }
        columns.push(Column::new("limit_use_max".into(), self.limit_use_max));
        columns.push(Column::new("margin".into(), self.margin));
        columns
    }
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
