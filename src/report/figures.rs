//! The single-vehicle figures of `simulate` and `rerun`, like the paper's Figs 3-7: altitude and
//! Euler angles against the command, RMSE bars, PWM per motor, the adaptive-parameter norm, and
//! with an environment the wind and the measured signals beside the true ones.
//! Input is the time-series and metrics tables (as written to Parquet), so the figures can be
//! rebuilt from files alone.

use std::path::{Path, PathBuf};

use polars::prelude::*;

use super::plot::{self, BarPanel, LinePanel, LineStyle, Series};
use crate::results::columns;
use crate::results::files::OutputError;
use crate::simulation::metrics::Metric;

/// Controllers in order of first appearance.
pub fn controllers_in(df: &DataFrame) -> PolarsResult<Vec<String>> {
    let mut out: Vec<String> = Vec::new();
    for c in columns::strs(df, "controller")? {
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
        let names = columns::strs(ts, "controller")?;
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
            t: columns::f64s(ts, "t_s")?,
        })
    }

    fn series(&self, ts: &DataFrame, column: &str, ctrl: usize) -> PolarsResult<Vec<(f64, f64)>> {
        let v = columns::f64s(ts, column)?;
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
    let run = Run::new(ts, metrics).map_err(polars_err(dir))?;
    let mut written = vec![
        tracking(dir, title, &run)?,
        rmse_bars(dir, title, &run)?,
        pwm(dir, title, &run)?,
    ];
    written.extend(adaptation(dir, title, &run)?);
    written.extend(environment(dir, title, &run)?);
    Ok(written)
}

/// One flight of every controller, as the figures read it.
struct Run<'a> {
    ts: &'a DataFrame,
    traces: Traces,
    names: Vec<String>,
    metrics: &'a DataFrame,
    diverged_at: Vec<f64>,
}

impl<'a> Run<'a> {
    fn new(ts: &'a DataFrame, metrics: &'a DataFrame) -> PolarsResult<Self> {
        Ok(Self {
            ts,
            traces: Traces::new(ts)?,
            names: columns::strs(metrics, "controller")?,
            metrics,
            diverged_at: columns::f64s(metrics, "divergence_time_s")?,
        })
    }

    /// Legend label of a controller, with its divergence time when it diverged.
    fn label(&self, c: &str) -> String {
        match self.names.iter().position(|n| n == c).map(|i| self.diverged_at[i]) {
            Some(t) if t.is_finite() => format!("{c} (diverged at {t:.2} s)"),
            _ => c.to_string(),
        }
    }

    /// One solid line per controller of a time-series column.
    fn lines(&self, column: &str) -> PolarsResult<Vec<Series>> {
        self.traces
            .controllers
            .iter()
            .enumerate()
            .map(|(i, c)| {
                Ok(Series {
                    label: self.label(c),
                    color: plot::color(i),
                    style: LineStyle::Solid,
                    width: 2,
                    points: self.traces.series(self.ts, column, i)?,
                })
            })
            .collect()
    }
}

/// Figs 3 and 5: altitude and Euler angles against the command.
fn tracking(dir: &Path, title: &str, run: &Run) -> Result<PathBuf, OutputError> {
    let perr = polars_err(dir);
    let channels = [
        ("z_m", "z_cmd_m", "Altitude z", "z (m, up)"),
        ("phi_deg", "phi_cmd_deg", "Roll angle φ", "φ (deg)"),
        ("theta_deg", "theta_cmd_deg", "Pitch angle θ", "θ (deg)"),
        ("psi_deg", "psi_cmd_deg", "Yaw angle ψ", "ψ (deg)"),
    ];
    let mut panels = Vec::new();
    for (col, cmd, name, unit) in channels {
        let mut series = run.lines(col).map_err(&perr)?;
        series.push(Series {
            label: "command".into(),
            color: plotters::style::BLACK,
            style: LineStyle::Dashed,
            width: 2,
            points: run.traces.series(run.ts, cmd, 0).map_err(&perr)?,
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
    Ok(path)
}

/// Figs 4 and 7: RMSE per channel and controller (over the flown part for a diverged run).
fn rmse_bars(dir: &Path, title: &str, run: &Run) -> Result<PathBuf, OutputError> {
    let mut bar_panels = Vec::new();
    for (metric, channel, unit) in Metric::RMSE {
        let values = columns::f64s(run.metrics, metric.column()).map_err(polars_err(dir))?;
        let bars = run
            .names
            .iter()
            .zip(values)
            .enumerate()
            .map(|(i, (n, v))| {
                (
                    if run.diverged_at[i].is_finite() {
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
            title: format!("RMSE of {channel}"),
            y_label: format!("RMSE ({unit})"),
            bars,
            note: None,
        });
    }
    let path = dir.join("fig_rmse.png");
    plot::bar_grid(&path, &format!("{title}: RMSE against the command"), &bar_panels, 2)?;
    Ok(path)
}

/// Fig 6: PWM of each motor.
fn pwm(dir: &Path, title: &str, run: &Run) -> Result<PathBuf, OutputError> {
    let mut panels = Vec::new();
    for m in 1..=4 {
        let position = ["front-right", "front-left", "rear-left", "rear-right"][m - 1];
        panels.push(LinePanel {
            title: format!("Motor {m} ({position})"),
            x_label: "time (s)".into(),
            y_label: "PWM (µs)".into(),
            series: run.lines(&format!("pwm_{m}_us")).map_err(polars_err(dir))?,
            ..Default::default()
        });
    }
    let path = dir.join("fig_pwm.png");
    plot::line_grid(&path, &format!("{title}: motor PWM commands"), &panels, 2)?;
    Ok(path)
}

/// The adaptive-parameter norm, when any controller adapts.
fn adaptation(dir: &Path, title: &str, run: &Run) -> Result<Option<PathBuf>, OutputError> {
    let series: Vec<Series> = run
        .lines("theta_hat_norm")
        .map_err(polars_err(dir))?
        .into_iter()
        .filter(|s| s.points.iter().any(|p| p.1 != 0.0))
        .collect();
    if series.is_empty() {
        return Ok(None);
    }
    let panel = LinePanel {
        title: "Adaptive parameters".into(),
        x_label: "time (s)".into(),
        y_label: "‖Θ̂‖ (Frobenius)".into(),
        series,
        ..Default::default()
    };
    let path = dir.join("fig_adaptation.png");
    plot::line_grid(&path, &format!("{title}: adaptive parameter norm"), &[panel], 1)?;
    Ok(Some(path))
}

/// The wind and what the first controller measured against the true values, when the run has an
/// environment (the wind is the same for every controller of a sample: it depends on the sample
/// and the time alone).
fn environment(dir: &Path, title: &str, run: &Run) -> Result<Option<PathBuf>, OutputError> {
    if run.ts.column("wind_n_m_s").is_err() {
        return Ok(None);
    }
    let perr = polars_err(dir);
    let first = &run.traces.controllers[0];
    let line = |label: &str, i: usize, style: LineStyle, column: &str| -> Result<Series, OutputError> {
        Ok(Series {
            label: label.into(),
            color: plot::color(i),
            style,
            width: if style == LineStyle::Solid { 1 } else { 2 },
            points: run.traces.series(run.ts, column, 0).map_err(&perr)?,
        })
    };
    let mut panels = vec![LinePanel {
        title: "Wind (NED)".into(),
        x_label: "time (s)".into(),
        y_label: "wind (m/s)".into(),
        series: vec![
            line("north", 0, LineStyle::Solid, "wind_n_m_s")?,
            line("east", 1, LineStyle::Solid, "wind_e_m_s")?,
            line("down", 2, LineStyle::Solid, "wind_d_m_s")?,
        ],
        ..Default::default()
    }];
    for (true_col, meas_col, name, unit) in [
        ("p_deg_s", "p_meas_deg_s", "Roll rate p", "p (deg/s)"),
        ("phi_deg", "phi_meas_deg", "Roll angle φ", "φ (deg)"),
        ("z_m", "z_meas_m", "Altitude z", "z (m, up)"),
    ] {
        panels.push(LinePanel {
            title: format!("{name}, {first}: measured and true"),
            x_label: "time (s)".into(),
            y_label: unit.into(),
            series: vec![
                line("measured", 3, LineStyle::Solid, meas_col)?,
                line("true", 0, LineStyle::Dashed, true_col)?,
            ],
            ..Default::default()
        });
    }
    let path = dir.join("fig_environment.png");
    plot::line_grid(&path, &format!("{title}: wind and measurements"), &panels, 2)?;
    Ok(Some(path))
}
