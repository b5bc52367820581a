//! Everything a campaign report shows, loaded and computed from a campaign folder: the campaign,
//! its summary and samples, the analysis, envelopes, worst samples and the judged checks.

use std::path::{Path, PathBuf};

use polars::prelude::*;

use super::analysis::{self, Convergence, Sensitivity, WorstSample};
use crate::campaign::Campaign;
use crate::checks::CheckReport;
use crate::results::analyses::{self, EstimateSummary, SearchSummary, SensitivitySummary};
use crate::results::columns;
use crate::results::files::OutputError;
use crate::results::manifest::Manifest;
use crate::results::parquet;
use crate::results::summary::{Scope, Summary};
use crate::results::table::SampleTable;
use crate::results::verdict::{self, ControllerVerdict};
use crate::simulation::envelope::Envelope;
use crate::simulation::metrics::Metric;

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
    pub summary: Summary,
    pub table: SampleTable,
    /// Each controller against the baseline, in sentences and numbers (`verdict.parquet`).
    pub verdicts: Vec<ControllerVerdict>,
    pub sensitivity: Vec<Sensitivity>,
    pub envelopes: Option<EnvelopeData>,
    /// Worst samples per controller (over all samples).
    pub worst: Vec<Vec<WorstSample>>,
    pub worst_traces: Option<DataFrame>,
    pub convergence: Vec<Convergence>,
    /// Threshold verdicts, when checks ran.
    pub checks: Option<CheckReport>,
    /// Worst-case searches (`search-*/`) and rare-event estimates (`estimate-*/`) of the campaign.
    pub searches: Vec<(PathBuf, SearchSummary)>,
    pub estimates: Vec<(PathBuf, EstimateSummary)>,
    /// Sobol' sensitivity studies (`sobol*/`) of the campaign.
    pub sobol: Vec<(PathBuf, SensitivitySummary)>,
}

/// The rows the analyses and the verdict read: every metric and sampled parameter of the first
/// [`analysis::ANALYSIS_SAMPLE_CAP`] samples.
pub fn analysis_table(samples: &Path, campaign: &Campaign) -> Result<SampleTable, OutputError> {
    SampleTable::read(
        samples,
        campaign.controller_names(),
        analysis::ANALYSIS_SAMPLE_CAP,
        &Metric::ALL,
        &crate::results::samples::sampled_columns(campaign),
    )
}

/// [`verdict::verdicts`] of a campaign's summary and analysis table.
pub fn campaign_verdicts(campaign: &Campaign, summary: &Summary, table: &SampleTable) -> Vec<ControllerVerdict> {
    verdict::verdicts(
        summary,
        table,
        campaign.baseline(),
        campaign.minimum_relevant_difference(),
    )
}

impl ReportData {
    /// Loads a campaign folder written by `quadmc run` or `quadmc merge`, with the verdicts of
    /// its checks when they were judged.
    pub fn load(dir: &Path, checks: Option<&CheckReport>) -> Result<Self, OutputError> {
        let toml_path = dir.join("campaign.toml");
        let campaign_toml = std::fs::read_to_string(&toml_path).map_err(|e| OutputError::io(&toml_path, e))?;
        let campaign = Campaign::parse(&campaign_toml, &toml_path.display().to_string())
            .map_err(|e| OutputError::format(&toml_path, e.to_string()))?;
        let manifest = Manifest::read(dir)?;
        let summary_path = dir.join("summary.parquet");
        let summary =
            Summary::from_frame(&parquet::read(&summary_path)?).map_err(|e| OutputError::polars(&summary_path, e))?;
        let names = campaign.controller_names().to_vec();
        let samples = dir.join("samples.parquet");
        let table = analysis_table(&samples, &campaign)?;
        let sensitivity = analysis::sensitivity(&table);
        let verdicts = campaign_verdicts(&campaign, &summary, &table);
        // Optional outputs of the run (a campaign may record neither): absent is none, but one
        // that is there must be what it says, or the report would drop its part silently.
        let envelopes_path = dir.join("envelopes.parquet");
        let envelopes = match envelopes_path.is_file() {
            true => {
                let df = parquet::read(&envelopes_path)?;
                let (envelopes, times) = crate::results::envelopes::from_frame(&df, &names)
                    .map_err(|e| OutputError::polars(&envelopes_path, e))?;
                Some(EnvelopeData {
                    envelopes,
                    times,
                    commands: analysis::envelope_commands(campaign.scenario()),
                })
            }
            false => None,
        };
        let worst = analysis::worst_over_all(&samples, &names, 5)?;
        let worst_path = dir.join("worst.parquet");
        let worst_traces = match worst_path.is_file() {
            true => {
                let df = parquet::read(&worst_path)?;
                let columns = ["sample", "controller", "t_s", "z_m", "phi_deg", "theta_deg", "psi_deg"];
                if let Some(c) = columns.iter().find(|c| df.column(c).is_err()) {
                    return Err(OutputError::format(
                        &worst_path,
                        format!("not a table of traced samples: no column {c}"),
                    ));
                }
                Some(df)
            }
            false => None,
        };
        let convergence = (0..names.len())
            .map(|c| analysis::convergence(&table, c, Metric::RmseZ, 40))
            .collect();
        let checks = checks.cloned();
        // Only what was computed on this folder's model (not, say, a search with overrides).
        let own = analyses::fingerprint(&campaign);
        let searches: Vec<(PathBuf, SearchSummary)> = analyses::find::<SearchSummary>(dir, "search-", "search.parquet")
            .into_iter()
            .filter(|(_, s)| s.fingerprint == own)
            .collect();
        let estimates: Vec<(PathBuf, EstimateSummary)> =
            analyses::find::<EstimateSummary>(dir, "estimate-", "estimate.parquet")
                .into_iter()
                .filter(|(_, e)| e.fingerprint == own)
                .collect();
        let sobol: Vec<(PathBuf, SensitivitySummary)> =
            analyses::find::<SensitivitySummary>(dir, "sobol", "sensitivity_indices.parquet")
                .into_iter()
                .filter(|(_, e)| e.fingerprint == own)
                .collect();
        Ok(Self {
            searches,
            estimates,
            sobol,
            dir: dir.to_path_buf(),
            campaign,
            campaign_toml,
            manifest,
            summary,
            table,
            verdicts,
            sensitivity,
            envelopes,
            worst,
            worst_traces,
            convergence,
            checks,
        })
    }

    /// [p5, p25, p50, p75, p95] of a metric for a controller, from the summary, diverged runs
    /// counting as worst (+inf).
    pub fn quantiles(&self, controller: &str, metric: Metric) -> Option<[f64; 5]> {
        self.summary
            .distribution(controller, metric, Scope::DivergedAsWorst)?
            .stats
            .box_quantiles()
    }

    /// The worst sample's trajectory of a controller: (sample, [(t, [z m, phi, theta, psi deg])]).
    pub fn worst_trace(&self, controller: &str) -> Option<(u64, Vec<TracePoint>)> {
        let c = self.campaign.controller_names().iter().position(|n| n == controller)?;
        let sample = self.worst.get(c)?.first()?.sample;
        let df = self.worst_traces.as_ref()?;
        let samples = columns::u64s(df, "sample", u64::MAX).ok()?;
        let ctrl = columns::strs(df, "controller").ok()?;
        let cols: Vec<Vec<f64>> = ["t_s", "z_m", "phi_deg", "theta_deg", "psi_deg"]
            .iter()
            .map(|n| columns::f64s(df, n))
            .collect::<Result<_, _>>()
            .ok()?;
        let rows: Vec<(f64, [f64; 4])> = (0..samples.len())
            .filter(|&i| samples[i] == sample && ctrl[i] == controller)
            .map(|i| (cols[0][i], [cols[1][i], cols[2][i], cols[3][i], cols[4][i]]))
            .collect();
        (!rows.is_empty()).then_some((sample, rows))
    }
}
