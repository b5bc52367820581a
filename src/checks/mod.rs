//! Statistical threshold checks on campaign results, for CI: each check is judged on a confidence
//! bound, never on a point estimate, and ends Pass, Fail or Inconclusive (the interval straddles
//! the bound). Two layers: the `[[check]]` entries as written ([`crate::campaign::spec::check`])
//! are parsed by [`parse`] into a [`Check`], one variant per kind with its own judge:
//!
//! - [`quantile`]: the q-quantile of a metric is below `max` (distribution-free order-statistic
//!   bounds; diverged runs count as +inf unless `diverged = "exclude"`);
//! - [`rate`]: the divergence rate is at most `max`, or the bounded rate at least `min`
//!   (Clopper-Pearson bounds), with the number of samples that would decide it;
//! - [`paired`]: against the baseline, the fraction of samples where the controller is lower is at
//!   least `min` (Clopper-Pearson), or the median paired difference is below `max`
//!   (order-statistic bounds), or (`test = "mcnemar"`) the paired difference of divergence rates
//!   (controller − baseline) is at most `max` (exact conditional bounds; McNemar's p reported);
//! - [`regression`]: a statistic (p50, p90, p95, p99, divergence_rate, bounded_rate) must not grow by
//!   more than `max_increase` (relative for quantiles, absolute for rates) beyond a stored
//!   reference summary (a previous run's `summary.parquet`).
//!
//! Bounds are one-sided at `confidence` (default 0.95): Pass needs the whole one-sided interval on
//! the right side of the bound, Fail needs it on the wrong side. A run that looks once uses the
//! exact fixed-sample bounds above; a run that looks after every chunk (`--until-decided`) uses
//! confidence sequences, valid at every look ([`bounds`]). What a judged check says is a
//! [`result::CheckResult`]. The statistics are [`crate::stats`]'; [`export`] turns results into
//! the JSON, JUnit and Markdown files.

pub mod bounds;
pub mod export;
pub mod paired;
pub mod parse;
pub mod quantile;
pub mod rate;
pub mod regression;
pub mod result;

use serde::{Deserialize, Serialize};

use crate::results::table::SampleTable;
pub use bounds::Looks;
use result::{CheckResult, Verdict};

/// A validated check, ready to judge a samples table.
#[derive(Debug, Clone, PartialEq)]
pub enum Check {
    Quantile(quantile::QuantileCheck),
    Rate(rate::RateCheck),
    Paired(paired::PairedCheck),
    Regression(regression::RegressionCheck),
}

impl Check {
    /// Judges the check on a samples table holding its controllers and metrics, with the bounds
    /// right for how often the run looks; the result carries how long judging took (the JUnit
    /// test case's time).
    pub fn judge(&self, t: &SampleTable, looks: Looks) -> CheckResult {
        let start = std::time::Instant::now();
        let mut result = match self {
            Check::Quantile(c) => c.judge(t, looks),
            Check::Rate(c) => c.judge(t, looks),
            Check::Paired(c) => c.judge(t, looks),
            Check::Regression(c) => c.judge(t, looks),
        };
        result.seconds = start.elapsed().as_secs_f64();
        result
    }
}

/// The metrics a set of checks reads from the samples table.
pub fn metrics_needed(checks: &[Check]) -> Vec<crate::simulation::metrics::Metric> {
    let mut v: Vec<_> = checks
        .iter()
        .filter_map(|c| match c {
            Check::Quantile(q) => Some(q.metric),
            Check::Paired(p) => match p.test {
                paired::PairedTest::FractionBetter { metric, .. }
                | paired::PairedTest::MedianDifference { metric, .. } => Some(metric),
                paired::PairedTest::McNemar { .. } => None,
            },
            Check::Regression(r) => match r.target {
                regression::RegressionTarget::Quantile { metric, .. } => Some(metric),
                regression::RegressionTarget::Rate(_) => None,
            },
            Check::Rate(_) => None,
        })
        .collect();
    v.sort();
    v.dedup();
    v
}

/// Judged checks as `checks.json` holds them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckReport {
    /// "6 checks: 6 passed, 0 failed, 0 inconclusive".
    pub summary: String,
    pub fail_on_inconclusive: bool,
    pub checks: Vec<CheckResult>,
}

impl CheckReport {
    pub fn new(checks: Vec<CheckResult>, fail_on_inconclusive: bool) -> Self {
        let count = |v: Verdict| checks.iter().filter(|r| r.verdict == v).count();
        Self {
            summary: format!(
                "{} checks: {} passed, {} failed, {} inconclusive",
                checks.len(),
                count(Verdict::Pass),
                count(Verdict::Fail),
                count(Verdict::Inconclusive)
            ),
            fail_on_inconclusive,
            checks,
        }
    }

    /// Whether the results fail the job.
    pub fn failed(&self) -> bool {
        self.failing().next().is_some()
    }

    /// The checks that fail the job: failed ones, and inconclusive ones when those fail it.
    pub fn failing(&self) -> impl Iterator<Item = &CheckResult> {
        self.checks
            .iter()
            .filter(|r| r.verdict == Verdict::Fail || (self.fail_on_inconclusive && r.verdict == Verdict::Inconclusive))
    }

    /// Whether every check is decided (none inconclusive).
    pub fn decided(&self) -> bool {
        self.checks.iter().all(|r| r.verdict != Verdict::Inconclusive)
    }
}
