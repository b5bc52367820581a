//! Reports, drawn from result tables only (the reports know nothing of integrators):
//! [`figures`] for one vehicle (`simulate`, `rerun`), and for a campaign [`analysis`] (every
//! statistic, computed once), [`campaign_figures`] (PNG) and [`html`] (`index.html`, one
//! self-contained file). [`build_campaign_report`] rebuilds everything from a campaign folder.

pub mod analysis;
pub mod campaign_figures;
pub mod figures;
pub mod html;
pub mod plot;

use std::path::{Path, PathBuf};

use polars::prelude::*;

use crate::campaign::Campaign;
use crate::results::manifest::Manifest;
use crate::results::{OutputError, parquet};
use crate::simulation::envelope::Envelope;
use analysis::{Convergence, SampleTable, Sensitivity, WorstSample};

/// A point of a trajectory: time (s) and [z (m), phi, theta, psi (deg)].
pub type TracePoint = (f64, [f64; 4]);

/// Envelopes read back with their grid and commands.
pub struct EnvelopeData {
    pub envelopes: Vec<Envelope>,
    pub times: Vec<f64>,
    pub commands: Vec<[f64; 4]>,
}

/// Everything a campaign report shows, loaded and computed from a campaign folder.
pub struct ReportData {
    pub dir: PathBuf,
    pub campaign: Campaign,
    /// `campaign.toml` as resolved.
    pub campaign_toml: String,
    pub manifest: Manifest,
    pub summary: DataFrame,
    pub table: SampleTable,
    pub sensitivity: Vec<Sensitivity>,
    pub envelopes: Option<EnvelopeData>,
    /// Worst samples per controller (over all samples).
    pub worst: Vec<Vec<WorstSample>>,
    pub worst_traces: Option<DataFrame>,
    pub convergence: Vec<Convergence>,
    /// Threshold verdicts, when checks ran (`checks.json`).
    pub checks: Option<serde_json::Value>,
}

impl ReportData {
    /// Loads a campaign folder written by `quadmc run` or `quadmc merge`.
    pub fn load(dir: &Path) -> Result<Self, OutputError> {
        let toml_path = dir.join("campaign.toml");
        let campaign_toml = std::fs::read_to_string(&toml_path).map_err(|e| OutputError::io(&toml_path, e))?;
        let campaign = Campaign::parse(&campaign_toml, &toml_path.display().to_string())
            .map_err(|e| OutputError::format(&toml_path, e.to_string()))?;
        let manifest = Manifest::read(dir)?;
        let summary = parquet::read(&dir.join("summary.parquet"))?;
        let names = campaign.controller_names().to_vec();
        let samples = dir.join("samples.parquet");
        let table = SampleTable::read(
            &samples,
            &names,
            analysis::ANALYSIS_SAMPLE_CAP,
            &crate::results::samples::sampled_columns(&campaign),
        )?;
        let sensitivity = analysis::sensitivity(&table);
        let envelopes = match parquet::read(&dir.join("envelopes.parquet")) {
            Ok(df) => {
                let (envelopes, times) =
                    crate::simulation::envelope::from_frame(&df, &names).map_err(|e| OutputError::polars(dir, e))?;
                Some(EnvelopeData {
                    envelopes,
                    times,
                    commands: analysis::envelope_commands(campaign.scenario()),
                })
            }
            Err(_) => None,
        };
        let worst = worst_over_all(&samples, &names, 5)?;
        let worst_traces = parquet::read(&dir.join("worst.parquet")).ok();
        let convergence = (0..names.len())
            .map(|c| analysis::convergence(&table, c, "rmse_z_m", 40))
            .collect();
        let checks = std::fs::read_to_string(dir.join("checks.json"))
            .ok()
            .and_then(|s| serde_json::from_str(&s).ok());
        Ok(Self {
            dir: dir.to_path_buf(),
            campaign,
            campaign_toml,
            manifest,
            summary,
            table,
            sensitivity,
            envelopes,
            worst,
            worst_traces,
            convergence,
            checks,
        })
    }

    /// [p5, p25, p50, p75, p95] of a metric for a controller, from the summary.
    pub fn quantiles(&self, controller: &str, metric: &str) -> Option<[f64; 5]> {
        let s = &self.summary;
        let kind = figures::str_column(s, "kind").ok()?;
        let ctrl = figures::str_column(s, "controller").ok()?;
        let m = figures::str_column(s, "metric").ok()?;
        let i = (0..kind.len()).find(|&i| kind[i] == "distribution" && ctrl[i] == controller && m[i] == metric)?;
        let get = |c: &str| figures::f64_column(s, c).ok().map(|v| v[i]);
        Some([get("p5")?, get("p25")?, get("p50")?, get("p75")?, get("p95")?])
    }

    /// The worst sample's trajectory of a controller: (sample, [(t, [z m, phi, theta, psi deg])]).
    pub fn worst_trace(&self, controller: &str) -> Option<(u64, Vec<TracePoint>)> {
        let c = self.campaign.controllers().iter().position(|n| n.name == controller)?;
        let sample = self.worst.get(c)?.first()?.sample;
        let df = self.worst_traces.as_ref()?;
        let samples: Vec<u64> = df
            .column("sample")
            .ok()?
            .u64()
            .ok()?
            .iter()
            .map(|v| v.unwrap_or(u64::MAX))
            .collect();
        let ctrl = figures::str_column(df, "controller").ok()?;
        let cols: Vec<Vec<f64>> = ["t_s", "z_m", "phi_deg", "theta_deg", "psi_deg"]
            .iter()
            .map(|n| figures::f64_column(df, n))
            .collect::<Result<_, _>>()
            .ok()?;
        let rows: Vec<(f64, [f64; 4])> = (0..samples.len())
            .filter(|&i| samples[i] == sample && ctrl[i] == controller)
            .map(|i| (cols[0][i], [cols[1][i], cols[2][i], cols[3][i], cols[4][i]]))
            .collect();
        (!rows.is_empty()).then_some((sample, rows))
    }
}

/// The `k` worst samples of every controller over the whole campaign (reads five columns).
pub fn worst_over_all(samples: &Path, controllers: &[String], k: usize) -> Result<Vec<Vec<WorstSample>>, OutputError> {
    let table = SampleTable::read_selected(
        samples,
        controllers,
        usize::MAX / 8,
        &["final_window_error_max", "rmse_z_m", "rmse_phi_deg"],
        &[],
    )?;
    Ok((0..controllers.len())
        .map(|c| analysis::worst_samples(&table, c, k))
        .collect())
}

/// Draws every figure and writes `index.html` into a campaign folder; returns the files written.
pub fn build_campaign_report(dir: &Path) -> Result<Vec<PathBuf>, OutputError> {
    let data = ReportData::load(dir)?;
    let figures = campaign_figures::campaign_figures(dir, &data)?;
    let list = serde_json::to_string_pretty(&figures).map_err(|e| OutputError::format(dir, e.to_string()))?;
    crate::results::write_bytes_atomic(&dir.join("plots").join("figures.json"), list.as_bytes())?;
    let mut files: Vec<PathBuf> = figures.iter().map(|f| dir.join(&f.file)).collect();
    files.push(html::write_report(dir, &data, &figures)?);
    Ok(files)
}

/// Writes `index.html` again with the figures already drawn (e.g. after checks ran).
pub fn rebuild_html(dir: &Path) -> Result<PathBuf, OutputError> {
    let list_path = dir.join("plots").join("figures.json");
    let list = std::fs::read_to_string(&list_path).map_err(|e| OutputError::io(&list_path, e))?;
    let figures: Vec<campaign_figures::Figure> =
        serde_json::from_str(&list).map_err(|e| OutputError::format(&list_path, e.to_string()))?;
    let data = ReportData::load(dir)?;
    html::write_report(dir, &data, &figures)
}
