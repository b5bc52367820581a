//! The single-vehicle figures of `simulate` and `rerun`, like the paper's Figs 3-7: altitude and
//! Euler angles against the command, RMSE bars, PWM per motor, and the adaptive-parameter norm.
//! Input is the time-series and metrics tables (as written to Parquet), so the figures can be
//! rebuilt from files alone.

use std::path::{Path, PathBuf};

use polars::prelude::*;

use super::plot::{self, BarPanel, LinePanel, LineStyle, Series};
use crate::results::files::OutputError;

/// Values of an f64 column (NaN for nulls).
pub fn f64_column(df: &DataFrame, name: &str) -> PolarsResult<Vec<f64>> {
    Ok(df
        .column(name)?
        .cast(&DataType::Float64)?
        .f64()?
        .iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect())
}

/// Values of a string column ("" for nulls).
pub fn str_column(df: &DataFrame, name: &str) -> PolarsResult<Vec<String>> {
    Ok(df
        .column(name)?
        .str()?
        .iter()
        .map(|v| v.unwrap_or("").to_string())
        .collect())
}

/// Controllers in order of first appearance.
pub fn controllers_in(df: &DataFrame) -> PolarsResult<Vec<String>> {
    let mut out: Vec<String> = Vec::new();
    for c in str_column(df, "controller")? {
        if !out.contains(&c) {
            out.push(c);
        }
    }
    Ok(out)
}

struct Traces {
    controllers: Vec<String>,
    rows_of: Vec<Vec<usize>>,
    t: Vec<f64>,
}

impl Traces {
    fn new(ts: &DataFrame) -> PolarsResult<Self> {
        let controllers = controllers_in(ts)?;
        let names = str_column(ts, "controller")?;
        let rows_of = controllers
            .iter()
            .map(|c| {
                names
                    .iter()
                    .enumerate()
                    .filter(|(_, n)| *n == c)
                    .map(|(i, _)| i)
                    .collect()
            })
            .collect();
        Ok(Self {
            controllers,
            rows_of,
            t: f64_column(ts, "t_s")?,
        })
    }

    fn series(&self, ts: &DataFrame, column: &str, ctrl: usize) -> PolarsResult<Vec<(f64, f64)>> {
        let v = f64_column(ts, column)?;
        Ok(self.rows_of[ctrl].iter().map(|&i| (self.t[i], v[i])).collect())
    }
}

fn polars_err(path: &Path) -> impl Fn(PolarsError) -> OutputError + '_ {
    move |e| OutputError::polars(path, e)
}

/// Draws every figure into `dir`; returns the files written.
pub fn single_run_figures(
    dir: &Path,
    title: &str,
    ts: &DataFrame,
    metrics: &DataFrame,
) -> Result<Vec<PathBuf>, OutputError> {
    let err = polars_err(dir);
    let traces = Traces::new(ts).map_err(&err)?;
    let mut written = Vec::new();
    let names = str_column(metrics, "controller").map_err(&err)?;
    let diverged_at = f64_column(metrics, "divergence_time_s").map_err(&err)?;
    // Legend label of a controller, with its divergence time when it diverged.
    let label = |c: &str| -> String {
        match names.iter().position(|n| n == c).map(|i| diverged_at[i]) {
            Some(t) if t.is_finite() => format!("{c} (diverged at {t:.2} s)"),
            _ => c.to_string(),
        }
    };

    // Figs 3 and 5: altitude and Euler angles against the command.
    let channels = [
        ("z_m", "z_cmd_m", "Altitude z", "z (m, up)"),
        ("phi_deg", "phi_cmd_deg", "Roll angle φ", "φ (deg)"),
        ("theta_deg", "theta_cmd_deg", "Pitch angle θ", "θ (deg)"),
        ("psi_deg", "psi_cmd_deg", "Yaw angle ψ", "ψ (deg)"),
    ];
    let mut panels = Vec::new();
    for (col, cmd, name, unit) in channels {
        let mut series = Vec::new();
        for (i, c) in traces.controllers.iter().enumerate() {
            series.push(Series {
                label: label(c),
                color: plot::color(i),
                style: LineStyle::Solid,
                width: 2,
                points: traces.series(ts, col, i).map_err(&err)?,
            });
        }
        series.push(Series {
            label: "command".into(),
            color: plotters::style::BLACK,
            style: LineStyle::Dashed,
            width: 2,
            points: traces.series(ts, cmd, 0).map_err(&err)?,
        });
        panels.push(LinePanel {
            title: name.into(),
            x_label: "time (s)".into(),
            y_label: unit.into(),
            series,
            ..Default::default()
        });
    }
    let path = dir.join("fig_tracking.png");
    plot::line_grid(&path, &format!("{title}: altitude and attitude tracking"), &panels, 2)?;
    written.push(path);

    // Figs 4 and 7: RMSE per channel and controller (over the flown part for a diverged run).
    let mut bar_panels = Vec::new();
    for (col, label, unit) in [
        ("rmse_z_m", "RMSE of z", "RMSE (m)"),
        ("rmse_phi_deg", "RMSE of φ", "RMSE (deg)"),
        ("rmse_theta_deg", "RMSE of θ", "RMSE (deg)"),
        ("rmse_psi_deg", "RMSE of ψ", "RMSE (deg)"),
    ] {
        let values = f64_column(metrics, col).map_err(&err)?;
        let bars = names
            .iter()
            .zip(values)
            .enumerate()
            .map(|(i, (n, v))| {
                (
                    if diverged_at[i].is_finite() {
                        format!("{n} (diverged)")
                    } else {
                        n.clone()
                    },
                    v,
                    plot::color(i),
                )
            })
            .collect();
        bar_panels.push(BarPanel {
            title: label.into(),
            y_label: unit.into(),
            bars,
        });
    }
    let path = dir.join("fig_rmse.png");
    plot::bar_grid(&path, &format!("{title}: RMSE against the command"), &bar_panels, 2)?;
    written.push(path);

    // Fig 6: PWM of each motor.
    let mut panels = Vec::new();
    for m in 1..=4 {
        let mut series = Vec::new();
        for (i, c) in traces.controllers.iter().enumerate() {
            series.push(Series {
                label: label(c),
                color: plot::color(i),
                style: LineStyle::Solid,
                width: 2,
                points: traces.series(ts, &format!("pwm_{m}_us"), i).map_err(&err)?,
            });
        }
        let position = ["front-right", "front-left", "rear-left", "rear-right"][m - 1];
        panels.push(LinePanel {
            title: format!("Motor {m} ({position})"),
            x_label: "time (s)".into(),
            y_label: "PWM (µs)".into(),
            series,
            ..Default::default()
        });
    }
    let path = dir.join("fig_pwm.png");
    plot::line_grid(&path, &format!("{title}: motor PWM commands"), &panels, 2)?;
    written.push(path);

    // Adaptive-parameter norm, when any controller adapts.
    let mut series = Vec::new();
    for (i, c) in traces.controllers.iter().enumerate() {
        let pts = traces.series(ts, "theta_hat_norm", i).map_err(&err)?;
        if pts.iter().any(|p| p.1 != 0.0) {
            series.push(Series {
                label: label(c),
                color: plot::color(i),
                style: LineStyle::Solid,
                width: 2,
                points: pts,
            });
        }
    }
    if !series.is_empty() {
        let panel = LinePanel {
            title: "Adaptive parameters".into(),
            x_label: "time (s)".into(),
            y_label: "‖Θ̂‖ (Frobenius)".into(),
            series,
            ..Default::default()
        };
        let path = dir.join("fig_adaptation.png");
        plot::line_grid(&path, &format!("{title}: adaptive parameter norm"), &[panel], 1)?;
        written.push(path);
    }
    Ok(written)
}
