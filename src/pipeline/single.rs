//! One vehicle under every controller (`simulate`: the campaign's `[plant]`; `rerun`: one sample
//! drawn as the campaign draws it) and the outputs of its flights: `timeseries.parquet`,
//! `metrics.parquet`, `metrics.md` and the figures of the paper.

use std::path::{Path, PathBuf};

use super::PipelineError;
use crate::campaign::Campaign;
use crate::report::figures;
use crate::report::terminal::{TableStyle, metrics_table};
use crate::results::files::{OutputError, write_bytes_atomic};
use crate::results::provenance::Provenance;
use crate::results::{frames, parquet};
use crate::runner::traced::{TracedFlight, fly_all};
use crate::sampling::{SampledCase, draw_case};
use crate::simulation::flight::{RunResult, TraceRow};

/// The campaign's nominal vehicle (its `[plant]`, nothing sampled) flown under every controller.
pub fn fly_nominal(campaign: &Campaign) -> Result<Vec<TracedFlight>, PipelineError> {
    let flights = fly_all(campaign, campaign.plant(), campaign.scenario())
        .map_err(|e| PipelineError::Input(format!("plant.{e}")))?;
    for f in flights.iter().filter(|f| f.panic.is_some()) {
        log::warn!(
            "controller {} panicked: {}",
            f.controller,
            f.panic.as_deref().unwrap_or("")
        );
    }
    Ok(flights)
}

/// Sample `index` of the campaign, drawn as the campaign draws it, flown under every controller.
pub fn fly_sample(campaign: &Campaign, index: u64) -> Result<(SampledCase, Vec<TracedFlight>), PipelineError> {
    if index >= campaign.samples() {
        return Err(PipelineError::setting(
            "sample",
            index,
            format!("the campaign has samples 0 to {}", campaign.samples() - 1),
        ));
    }
    let case = draw_case(campaign, index);
    // Such a sample is an `invalid` row of the campaign: say so rather than fail obscurely.
    let flights = fly_all(campaign, &case.plant, &case.scenario).map_err(|e| {
        PipelineError::Input(format!(
            "sample {index} is `invalid` in the campaign: its sampled plant is not a physical vehicle ({e}), so there is nothing to fly"
        ))
    })?;
    Ok((case, flights))
}

/// Writes the flights' outputs into `dir` (figures when `plots`); returns the files written.
pub fn write_outputs(
    dir: &Path,
    title: &str,
    flights: &[TracedFlight],
    provenance: &Provenance,
    plots: bool,
) -> Result<Vec<PathBuf>, PipelineError> {
    // Taken so the folder is quadmc's (and no two commands write it at once).
    let _lock = crate::results::lock::FolderLock::acquire(dir)?;
    let runs: Vec<(&str, &[TraceRow])> = flights
        .iter()
        .map(|f| (f.controller.as_str(), f.trace.as_slice()))
        .collect();
    let ts_path = dir.join("timeseries.parquet");
    let mut ts = frames::timeseries(&runs).map_err(|e| OutputError::polars(&ts_path, e))?;
    let rows: Vec<(&str, &str, &RunResult, f64)> = flights
        .iter()
        .map(|f| (f.controller.as_str(), f.kind, &f.result, f.margin))
        .collect();
    let metrics_path = dir.join("metrics.parquet");
    let mut metrics = frames::metrics(&rows).map_err(|e| OutputError::polars(&metrics_path, e))?;
    let kv = provenance.key_values();
    parquet::write(&ts_path, &mut ts, &kv)?;
    parquet::write(&metrics_path, &mut metrics, &kv)?;
    let md_path = dir.join("metrics.md");
    let md = format!("# {title}\n\n{}\n", metrics_table(flights, TableStyle::Markdown));
    write_bytes_atomic(&md_path, md.as_bytes())?;
    let mut files = vec![ts_path, metrics_path, md_path];
    if plots {
        files.extend(figures::single_run_figures(dir, title, &ts, &metrics)?);
    }
    Ok(files)
}
