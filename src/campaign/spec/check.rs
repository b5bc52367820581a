//! `[[check]]` entries as written, in a campaign file or a thresholds file. Validation and
//! judging are the checks stage's ([`crate::checks`]).

use serde::{Deserialize, Serialize};

/// A threshold as written (`[[check]]` in a campaign or thresholds file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckSpec {
    /// Label in the outputs; generated from the other fields when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub kind: CheckKind,
    pub controller: String,
    /// Metric column (`rmse_z_m`, ...). For `rate` checks: `divergence` or `bounded`; for
    /// `paired` with `test = "mcnemar"`: `divergence`.
    pub metric: String,
    /// Quantile in (0, 1) for `quantile` checks; the statistic for `regression` (`p50` ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantile: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub statistic: Option<String>,
    /// Upper bound (quantile, divergence rate, median difference).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Lower bound (bounded rate, fraction better).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// `paired` checks: `fraction_better`, `median_difference` or `mcnemar`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test: Option<PairedTest>,
    /// `paired` checks: the baseline controller (default the campaign's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<String>,
    /// `regression` checks: allowed growth (relative for quantiles, absolute for rates).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_increase: Option<f64>,
    /// `regression` checks: the reference `summary.parquet` (or `--reference`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    #[serde(default = "default_confidence")]
    pub confidence: f64,
    /// `quantile` checks: how diverged runs count.
    #[serde(default)]
    pub diverged: DivergedRuns,
}

fn default_confidence() -> f64 {
    0.95
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckKind {
    Quantile,
    Rate,
    Paired,
    Regression,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PairedTest {
    FractionBetter,
    MedianDifference,
    Mcnemar,
}

/// How a quantile check counts diverged runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DivergedRuns {
    /// As +inf: a controller cannot pass a quantile check by diverging (default).
    #[default]
    Worst,
    /// Left out (the quantile of completed runs; pair with a rate check).
    Exclude,
}

/// A thresholds file: `[[check]]` entries only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdsFile {
    #[serde(rename = "check")]
    pub checks: Vec<CheckSpec>,
}
