//! DataFrames built from simulation results. Column names are snake_case with unit suffixes; angles
//! in degrees, rates in deg/s.

use polars::prelude::*;

use crate::simulation::flight::{RunResult, TraceRow};
use crate::simulation::metrics::{Limit, METRICS};

/// Column-wise accumulator of f64 columns; NaN (no value, e.g. no reference model) is a null.
struct Columns {
    names: Vec<String>,
    data: Vec<Vec<Option<f64>>>,
}

impl Columns {
    fn new() -> Self {
        Self {
            names: Vec::new(),
            data: Vec::new(),
        }
    }

    fn push(&mut self, name: &str, v: f64) {
        let v = Some(v).filter(|v| !v.is_nan());
        match self.names.iter().position(|n| n == name) {
            Some(i) => self.data[i].push(v),
            None => {
                self.names.push(name.to_string());
                self.data.push(vec![v]);
            }
        }
    }

    fn into_columns(self) -> Vec<Column> {
        self.names
            .into_iter()
            .zip(self.data)
            .map(|(n, d)| Column::new(n.into(), d))
            .collect()
    }
}

/// One row per recorded grid point and controller: time, states, commands, reference model
/// outputs, virtual input, motor commands, thrusts, PWM and motor effectiveness; with an
/// environment, the wind and what the controller measured beside the true values.
pub fn timeseries(runs: &[(&str, &[TraceRow])]) -> PolarsResult<DataFrame> {
    let mut controller: Vec<&str> = Vec::new();
    let mut cols = Columns::new();
    for (name, rows) in runs {
        for r in rows.iter() {
            controller.push(name);
            cols.push("t_s", r.t_s);
            cols.push("pos_n_m", r.pos_ned.x);
            cols.push("pos_e_m", r.pos_ned.y);
            cols.push("pos_d_m", r.pos_ned.z);
            cols.push("u_m_s", r.vel_body.x);
            cols.push("v_m_s", r.vel_body.y);
            cols.push("w_m_s", r.vel_body.z);
            cols.push("z_m", r.z);
            cols.push("z_dot_m_s", r.z_dot);
            cols.push("phi_deg", r.euler.x.to_degrees());
            cols.push("theta_deg", r.euler.y.to_degrees());
            cols.push("psi_deg", r.euler.z.to_degrees());
            cols.push("p_deg_s", r.rates.x.to_degrees());
            cols.push("q_deg_s", r.rates.y.to_degrees());
            cols.push("r_deg_s", r.rates.z.to_degrees());
            cols.push("z_cmd_m", r.y_c[0]);
            cols.push("phi_cmd_deg", r.y_c[1].to_degrees());
            cols.push("theta_cmd_deg", r.y_c[2].to_degrees());
            cols.push("psi_cmd_deg", r.y_c[3].to_degrees());
            cols.push("z_ref_m", r.y_ref[0]);
            cols.push("phi_ref_deg", r.y_ref[1].to_degrees());
            cols.push("theta_ref_deg", r.y_ref[2].to_degrees());
            cols.push("psi_ref_deg", r.y_ref[3].to_degrees());
            cols.push("u_thrust_dev_n", r.u[0]);
            cols.push("u_mx_n_m", r.u[1]);
            cols.push("u_my_n_m", r.u[2]);
            cols.push("u_mz_n_m", r.u[3]);
            cols.push("u_bl_thrust_dev_n", r.u_bl[0]);
            cols.push("u_bl_mx_n_m", r.u_bl[1]);
            cols.push("u_bl_my_n_m", r.u_bl[2]);
            cols.push("u_bl_mz_n_m", r.u_bl[3]);
            for i in 0..4 {
                cols.push(&format!("thrust_cmd_{}_n", i + 1), r.thrust_cmd[i]);
            }
            for i in 0..4 {
                cols.push(&format!("thrust_{}_n", i + 1), r.thrust[i]);
            }
            for i in 0..4 {
                cols.push(&format!("pwm_{}_us", i + 1), r.pwm[i]);
            }
            for i in 0..4 {
                cols.push(&format!("gamma_{}", i + 1), r.gamma[i]);
            }
            cols.push("theta_hat_norm", r.theta_hat_norm);
            if let Some(e) = &r.environment {
                cols.push("wind_n_m_s", e.wind_ned.x);
                cols.push("wind_e_m_s", e.wind_ned.y);
                cols.push("wind_d_m_s", e.wind_ned.z);
                cols.push("f_x_m_s2", e.specific_force.x);
                cols.push("f_y_m_s2", e.specific_force.y);
                cols.push("f_z_m_s2", e.specific_force.z);
                let m = &e.seen;
                cols.push("z_meas_m", m.z);
                cols.push("z_dot_meas_m_s", m.z_dot);
                cols.push("phi_meas_deg", m.euler.x.to_degrees());
                cols.push("theta_meas_deg", m.euler.y.to_degrees());
                cols.push("psi_meas_deg", m.euler.z.to_degrees());
                cols.push("p_meas_deg_s", m.rates.x.to_degrees());
                cols.push("q_meas_deg_s", m.rates.y.to_degrees());
                cols.push("r_meas_deg_s", m.rates.z.to_degrees());
                cols.push("u_meas_m_s", m.velocity.x);
                cols.push("v_meas_m_s", m.velocity.y);
                cols.push("w_meas_m_s", m.velocity.z);
                cols.push("f_x_meas_m_s2", m.specific_force.x);
                cols.push("f_y_meas_m_s2", m.specific_force.y);
                cols.push("f_z_meas_m_s2", m.specific_force.z);
            }
        }
    }
    let mut columns = vec![Column::new("controller".into(), controller)];
    columns.extend(cols.into_columns());
    DataFrame::new_infer_height(columns)
}

/// One row per controller: name, kind, outcome, divergence reason and time, and every metric.
pub fn metrics(rows: &[(&str, &str, &RunResult, f64)]) -> PolarsResult<DataFrame> {
    let mut columns = vec![
        Column::new("controller".into(), rows.iter().map(|r| r.0).collect::<Vec<_>>()),
        Column::new("controller_type".into(), rows.iter().map(|r| r.1).collect::<Vec<_>>()),
        Column::new(
            "outcome".into(),
            rows.iter().map(|r| r.2.outcome.as_str()).collect::<Vec<_>>(),
        ),
        Column::new(
            "divergence_reason".into(),
            rows.iter()
                .map(|r| r.2.outcome.reason().map(|x| x.as_str()))
                .collect::<Vec<Option<&str>>>(),
        ),
        Column::new(
            "divergence_time_s".into(),
            rows.iter().map(|r| r.2.outcome.divergence_time_s()).collect::<Vec<_>>(),
        ),
    ];
    for def in &METRICS {
        columns.push(Column::new(
            def.column.into(),
            rows.iter()
                .map(|r| Some(r.2.metrics[def.metric]).filter(|v| !v.is_nan()))
                .collect::<Vec<_>>(),
        ));
    }
    columns.push(Column::new(
        "bounded".into(),
        rows.iter().map(|r| r.2.metrics.bounded).collect::<Vec<_>>(),
    ));
    for limit in Limit::ALL {
        columns.push(Column::new(
            limit.column().into(),
            rows.iter()
                .map(|r| Some(r.2.metrics.limit_use[limit as usize]).filter(|v| !v.is_nan()))
                .collect::<Vec<_>>(),
        ));
    }
    columns.push(Column::new(
        "limit_use_max".into(),
        rows.iter()
            .map(|r| Some(r.2.metrics.limit_use_max).filter(|v| !v.is_nan()))
            .collect::<Vec<_>>(),
    ));
    columns.push(Column::new(
        "margin".into(),
        rows.iter()
            .map(|r| Some(r.3).filter(|v| !v.is_nan()))
            .collect::<Vec<_>>(),
    ));
    DataFrame::new_infer_height(columns)
}
