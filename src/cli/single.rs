//! Flying one vehicle under every controller of a campaign with full time series, and writing the
//! single-run outputs (shared by `simulate` and `rerun`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use comfy_table::{Table, presets};

use super::{CliError, runtime};
use crate::campaign::Campaign;
use crate::model::scenario::Scenario;
use crate::model::vehicle::VehicleParams;
use crate::report::figures;
use crate::results::{self, frames, provenance::Provenance};
use crate::simulation::flight::{RunResult, TraceRow};

pub use crate::runner::traced::Flight;

/// Flies `plant_params` through `scenario` under every controller of the campaign.
pub fn fly_all(
    campaign: &Campaign,
    plant_params: &VehicleParams,
    scenario: &Scenario,
) -> Result<Vec<Flight>, CliError> {
    crate::runner::traced::fly_all(campaign, plant_params, scenario)
        .map_err(|e| super::input(anyhow::anyhow!("plant.{e}")))
}

/// Renders the per-controller metrics as a table (terminal or Markdown).
pub fn metrics_table(flights: &[Flight], markdown: bool) -> String {
    let mut t = Table::new();
    t.load_style(if markdown {
        presets::ASCII_MARKDOWN
    } else {
        presets::UTF8_FULL_CONDENSED
    });
    t.set_header(vec![
        "controller",
        "outcome",
        "RMSE z (m)",
        "RMSE φ (deg)",
        "RMSE θ (deg)",
        "RMSE ψ (deg)",
        "saturated",
        "max ‖Θ̂‖",
        "bounded",
    ]);
    for f in flights {
        let m = &f.result.metrics;
        let outcome = match f.result.outcome {
            crate::simulation::metrics::Outcome::Completed => "completed".to_string(),
            crate::simulation::metrics::Outcome::Diverged { reason, t_s } => {
                format!("diverged: {} at {t_s:.3} s", reason.as_str())
            }
        };
        t.add_row(vec![
            f.controller.clone(),
            outcome,
            format!("{:.4}", m.rmse[0]),
            format!("{:.3}", m.rmse[1]),
            format!("{:.3}", m.rmse[2]),
            format!("{:.3}", m.rmse[3]),
            format!("{:.1}%", 100.0 * m.saturation_fraction),
            format!("{:.3}", m.theta_hat_norm_max),
            if m.bounded { "yes" } else { "no" }.to_string(),
        ]);
    }
    t.to_string()
}

/// Writes `timeseries.parquet`, `metrics.parquet`, `metrics.md` and the figures into `dir`.
pub fn write_outputs(
    dir: &Path,
    title: &str,
    flights: &[Flight],
    provenance: &Provenance,
    plots: bool,
) -> Result<Vec<PathBuf>, CliError> {
    let mut files = Vec::new();
    let runs: Vec<(&str, &[TraceRow])> = flights
        .iter()
        .map(|f| (f.controller.as_str(), f.trace.as_slice()))
        .collect();
    let mut ts = frames::timeseries(&runs)
        .context("building the time-series table")
        .map_err(runtime)?;
    let rows: Vec<(&str, &str, &RunResult)> = flights
        .iter()
        .map(|f| (f.controller.as_str(), f.kind, &f.result))
        .collect();
    let mut metrics = frames::metrics(&rows)
        .context("building the metrics table")
        .map_err(runtime)?;
    let kv = provenance.key_values();
    let path = dir.join("timeseries.parquet");
    results::parquet::write(&path, &mut ts, &kv).map_err(runtime)?;
    files.push(path);
    let path = dir.join("metrics.parquet");
    results::parquet::write(&path, &mut metrics, &kv).map_err(runtime)?;
    files.push(path);
    let path = dir.join("metrics.md");
    let md = format!("# {title}\n\n{}\n", metrics_table(flights, true));
    results::write_bytes_atomic(&path, md.as_bytes()).map_err(runtime)?;
    files.push(path);
    if plots {
        files.extend(figures::single_run_figures(dir, title, &ts, &metrics).map_err(runtime)?);
    }
    Ok(files)
}
