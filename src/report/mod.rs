//! Reports, drawn from result tables only (the reports know nothing of integrators): for one
//! vehicle the [`figures`] of `simulate` and `rerun`; for a campaign the [`data`] of a folder,
//! [`analysis`] (every statistic, computed once), the PNG [`campaign_figures`] drawn with [`plot`],
//! the searches and estimates of its subfolders ([`search`]) and its Sobol' sensitivity study
//! ([`sobol`]), and [`html`] (`index.html`, one
//! self-contained file); [`terminal`]: what the terminal shows of each study's outcome.
//! [`build_campaign_report`] rebuilds everything from a campaign folder.

pub mod analysis;
pub mod campaign_figures;
pub mod data;
pub mod figures;
pub mod html;
pub mod plot;
pub mod search;
pub mod sobol;
pub mod terminal;

use std::path::{Path, PathBuf};

use crate::checks::CheckReport;
use crate::results::files::OutputError;
use campaign_figures::Figure;
use data::ReportData;

/// Draws every figure and writes `index.html` into a campaign folder, with the verdicts of its
/// checks when they were judged; returns the files written.
pub fn build_campaign_report(dir: &Path, checks: Option<&CheckReport>) -> Result<Vec<PathBuf>, OutputError> {
    build_report(dir, &ReportData::load(dir, checks)?)
}

/// [`build_campaign_report`] of data already loaded (a command that tells a damaged input from a
/// failure to write loads first).
pub fn build_report(dir: &Path, data: &ReportData) -> Result<Vec<PathBuf>, OutputError> {
    let sensitivity = write_sensitivity(dir, data)?;
    let verdict = dir.join("verdict.parquet");
    let mut frame = crate::results::verdict::to_frame(&data.verdicts).map_err(|e| OutputError::polars(&verdict, e))?;
    crate::results::parquet::write(&verdict, &mut frame, &data.manifest.provenance.key_values())?;
    let figures = campaign_figures::campaign_figures(dir, data)?;
    let list = serde_json::to_string_pretty(&figures).map_err(|e| OutputError::format(dir, e.to_string()))?;
    crate::results::files::write_bytes_atomic(&dir.join("plots").join("figures.json"), list.as_bytes())?;
    let mut files: Vec<PathBuf> = figures.iter().map(|f| dir.join(&f.file)).collect();
    files.push(sensitivity);
    files.push(verdict);
    files.push(html::write_report(dir, data, &figures)?);
    Ok(files)
}

/// Writes `index.html` again with the figures already drawn (e.g. after checks ran). A figure
/// list that cannot be read, or that names a figure that is gone, is drawn again from the data,
/// with a line saying so.
pub fn rebuild_html(dir: &Path, checks: Option<&CheckReport>) -> Result<PathBuf, OutputError> {
    rewrite_html(dir, &ReportData::load(dir, checks)?)
}

/// [`rebuild_html`] of data already loaded.
pub fn rewrite_html(dir: &Path, data: &ReportData) -> Result<PathBuf, OutputError> {
    let list_path = dir.join("plots").join("figures.json");
    let listed = std::fs::read_to_string(&list_path)
        .map_err(|e| e.to_string())
        .and_then(|list| serde_json::from_str::<Vec<Figure>>(&list).map_err(|e| e.to_string()))
        .and_then(|figures| match figures.iter().find(|f| !dir.join(&f.file).is_file()) {
            Some(gone) => Err(format!("{} is gone", gone.file)),
            None => Ok(figures),
        });
    match listed {
        Ok(figures) => html::write_report(dir, data, &figures),
        Err(why) => {
            log::warn!(
                "{} cannot be used ({why}): drawing the figures again",
                list_path.display()
            );
            let files = build_report(dir, data)?;
            Ok(files.last().expect("index.html").clone())
        }
    }
}

/// `sensitivity.parquet`: the numbers behind the sensitivity figures, one row per controller,
/// response and parameter (PRCC and p null where too few runs allow none).
fn write_sensitivity(dir: &Path, data: &ReportData) -> Result<PathBuf, OutputError> {
    use polars::prelude::*;
    let s = &data.sensitivity;
    let cell = |v: f64| Some(v).filter(|v| !v.is_nan());
    let path = dir.join("sensitivity.parquet");
    let mut df = DataFrame::new_infer_height(vec![
        Column::new(
            "controller".into(),
            s.iter().map(|x| x.controller.as_str()).collect::<Vec<_>>(),
        ),
        Column::new("metric".into(), s.iter().map(|x| x.response.name()).collect::<Vec<_>>()),
        Column::new(
            "parameter".into(),
            s.iter().map(|x| x.parameter.as_str()).collect::<Vec<_>>(),
        ),
        Column::new("prcc".into(), s.iter().map(|x| cell(x.prcc)).collect::<Vec<_>>()),
        Column::new("p_value".into(), s.iter().map(|x| cell(x.p_value)).collect::<Vec<_>>()),
        Column::new("n".into(), s.iter().map(|x| x.n as u64).collect::<Vec<_>>()),
    ])
    .map_err(|e| OutputError::polars(&path, e))?;
    let metadata = data.manifest.provenance.key_values();
    crate::results::parquet::write(&path, &mut df, &metadata)?;
    Ok(path)
}
