//! The per-sample table (`samples.parquet`): one row per (sample, controller setting), with the
//! sample's seed, every parameter as the built plant holds it, the controller and its settings,
//! the outcome and every metric. Column names are snake_case with unit suffixes.

use polars::prelude::*;

use crate::campaign::NamedController;
use crate::control::ControllerSettings;
use crate::control::lqr::GainSource;
use crate::control::mrac::{LvSource, RegressorStructure};
use crate::runner::{FlightOutcome, SampleResult};
use crate::simulation::flight::RunResult;
use crate::simulation::metrics::METRIC_COLUMNS;

/// Reads one parameter of a vehicle.
pub type ParamGetter = fn(&crate::model::vehicle::VehicleParams) -> f64;

/// Plant parameter columns: (column name, accessor).
pub const PLANT_COLUMNS: [(&str, ParamGetter); 21] = [
    ("mass_kg", |p| p.mass),
    ("ixx_kg_m2", |p| p.ixx),
    ("iyy_kg_m2", |p| p.iyy),
    ("izz_kg_m2", |p| p.izz),
    ("ixy_kg_m2", |p| p.ixy),
    ("ixz_kg_m2", |p| p.ixz),
    ("iyz_kg_m2", |p| p.iyz),
    ("x_g_m", |p| p.x_g),
    ("y_g_m", |p| p.y_g),
    ("z_g_m", |p| p.z_g),
    ("k_f_u_n_s2_per_m2", |p| p.k_f_u),
    ("k_f_v_n_s2_per_m2", |p| p.k_f_v),
    ("k_f_w_n_s2_per_m2", |p| p.k_f_w),
    ("k_m_p_n_m_s2_per_rad2", |p| p.k_m_p),
    ("k_m_q_n_m_s2_per_rad2", |p| p.k_m_q),
    ("k_m_r_n_m_s2_per_rad2", |p| p.k_m_r),
    ("arm_length_m", |p| p.arm_length),
    ("k_t_n_s2_per_rad2", |p| p.k_t),
    ("k_q_n_m_s2_per_rad2", |p| p.k_q),
    ("tau_motor_s", |p| p.tau_motor),
    ("max_rotor_speed_rad_s", |p| p.max_rotor_speed),
];

/// Columns describing the sampled scenario (fault and initial state).
pub const SCENARIO_COLUMNS: [&str; 10] = [
    "gamma_1",
    "gamma_2",
    "gamma_3",
    "gamma_4",
    "fault_time_s",
    "initial_phi_deg",
    "initial_theta_deg",
    "initial_psi_deg",
    "initial_p_deg_s",
    "initial_q_deg_s",
];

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
    let mut plant_cols: Vec<Vec<f64>> = (0..PLANT_COLUMNS.len()).map(|_| Vec::with_capacity(n)).collect();
    let mut gammas: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
    let mut fault_time: Vec<Option<f64>> = Vec::with_capacity(n);
    let mut fault_motors: Vec<String> = Vec::with_capacity(n);
    let mut initial: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(n)).collect();
    let mut payload: Vec<Vec<Option<f64>>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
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
        let init_values = [
            init.euler.x,
            init.euler.y,
            init.euler.z,
            init.rates.x,
            init.rates.y,
            init.rates.z,
        ]
        .map(f64::to_degrees);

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
            for (col, (_, get)) in plant_cols.iter_mut().zip(PLANT_COLUMNS.iter()) {
                col.push(get(&case.plant));
            }
            for (i, col) in gammas.iter_mut().enumerate() {
                col.push(gamma_after[i]);
            }
            fault_time.push(first_fault);
            fault_motors.push(motors.clone());
            for (col, v) in initial.iter_mut().zip(init_values) {
                col.push(v);
            }
            for (i, col) in payload.iter_mut().enumerate() {
                col.push(case.payload.map(|p| p[i]));
            }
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
    for ((name, _), col) in PLANT_COLUMNS.iter().zip(plant_cols) {
        columns.push(Column::new((*name).into(), col));
    }
    for (i, col) in gammas.into_iter().enumerate() {
        columns.push(Column::new(format!("gamma_{}", i + 1).into(), col));
    }
    columns.push(Column::new("fault_time_s".into(), fault_time));
    columns.push(Column::new("fault_motors".into(), fault_motors));
    for (name, col) in [
        "initial_phi_deg",
        "initial_theta_deg",
        "initial_psi_deg",
        "initial_p_deg_s",
        "initial_q_deg_s",
        "initial_r_deg_s",
    ]
    .iter()
    .zip(initial)
    {
        columns.push(Column::new((*name).into(), col));
    }
    for (name, col) in PAYLOAD_COLUMNS.iter().zip(payload) {
        columns.push(Column::new((*name).into(), col));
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

/// Payload columns (null without the payload model).
pub const PAYLOAD_COLUMNS: [&str; 4] = ["payload_mass_kg", "payload_x_m", "payload_y_m", "payload_z_m"];

/// The column holding an uncertain parameter (`[uncertainty]` key) of a campaign.
pub fn column_of(key: &str) -> Option<&'static str> {
    Some(match key {
        "mass" => "mass_kg",
        "ixx" => "ixx_kg_m2",
        "iyy" => "iyy_kg_m2",
        "izz" => "izz_kg_m2",
        "ixy" => "ixy_kg_m2",
        "ixz" => "ixz_kg_m2",
        "iyz" => "iyz_kg_m2",
        "x_g" => "x_g_m",
        "y_g" => "y_g_m",
        "z_g" => "z_g_m",
        "k_f_u" => "k_f_u_n_s2_per_m2",
        "k_f_v" => "k_f_v_n_s2_per_m2",
        "k_f_w" => "k_f_w_n_s2_per_m2",
        "k_m_p" => "k_m_p_n_m_s2_per_rad2",
        "k_m_q" => "k_m_q_n_m_s2_per_rad2",
        "k_m_r" => "k_m_r_n_m_s2_per_rad2",
        "arm_length" => "arm_length_m",
        "k_t" => "k_t_n_s2_per_rad2",
        "k_q" => "k_q_n_m_s2_per_rad2",
        "tau_motor" => "tau_motor_s",
        "max_rotor_speed" => "max_rotor_speed_rad_s",
        "gamma_1" => "gamma_1",
        "gamma_2" => "gamma_2",
        "gamma_3" => "gamma_3",
        "gamma_4" => "gamma_4",
        "fault_time" => "fault_time_s",
        "phi0" => "initial_phi_deg",
        "theta0" => "initial_theta_deg",
        "psi0" => "initial_psi_deg",
        "p0" => "initial_p_deg_s",
        "q0" => "initial_q_deg_s",
        "r0" => "initial_r_deg_s",
        "payload.mass" => "payload_mass_kg",
        "payload.x" => "payload_x_m",
        "payload.y" => "payload_y_m",
        "payload.z" => "payload_z_m",
        _ => return None,
    })
}

/// Columns of the parameters a campaign samples (its random uncertain inputs, in dimension order):
/// what sensitivity analyses and parameter plots use. Derived quantities (the payload model's
/// mass, inertia and CoG) are in the table but are not inputs.
pub fn sampled_columns(campaign: &crate::campaign::Campaign) -> Vec<&'static str> {
    campaign
        .uncertainty
        .parameters
        .iter()
        .filter(|p| p.distribution.is_random())
        .filter_map(|p| column_of(p.def.key))
        .collect()
}

/// Names of the sampled-parameter columns (plant and scenario), for sensitivity analyses.
pub fn parameter_columns() -> Vec<&'static str> {
    let mut v: Vec<&str> = PLANT_COLUMNS.iter().map(|(n, _)| *n).collect();
    v.extend(SCENARIO_COLUMNS);
    v.push("initial_r_deg_s");
    v
}
