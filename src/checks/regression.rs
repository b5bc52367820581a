//! `kind = "regression"`: a statistic must not grow by more than `max_increase` (relative for a
//! quantile, absolute for a rate) beyond its value in a reference summary (a previous run's
//! `summary.parquet`), judged on the same one-sided bounds as the quantile and rate checks.

use super::bounds::{self, Looks};
use super::quantile::{diverged_text, quantile_values};
use super::rate::{count_events, rate_bounds};
use super::result::{CheckResult, Common, Verdict, at_least, at_most};
use crate::campaign::spec::check::{CheckKind, DivergedRuns};
use crate::results::format;
use crate::results::summary::{Quantile, RateEvent, Scope, Summary};
use crate::results::table::SampleTable;
use crate::simulation::metrics::Metric;
use crate::stats;

/// The statistic compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RegressionTarget {
    Quantile {
        metric: Metric,
        quantile: Quantile,
        diverged: DivergedRuns,
    },
    Rate(RateEvent),
}

impl RegressionTarget {
    /// Its value for `controller` in a reference summary, when the summary has the row (NaN when
    /// the row holds no value: the check is then inconclusive).
    pub fn reference_value(&self, reference: &Summary, controller: &str) -> Option<f64> {
        match *self {
            RegressionTarget::Quantile {
                metric,
                quantile,
                diverged,
            } => reference
                .distribution(controller, metric, Scope::of(diverged))
                .map(|d| d.stats.quantile(quantile).unwrap_or(f64::NAN)),
            RegressionTarget::Rate(event) => reference.rate(controller, event).map(|r| r.estimate),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct RegressionCheck {
    pub common: Common,
    pub target: RegressionTarget,
    /// The statistic in the reference summary.
    pub reference: f64,
    pub max_increase: f64,
}

impl RegressionCheck {
    pub fn judge(&self, t: &SampleTable, looks: Looks) -> CheckResult {
        let conf = self.common.confidence;
        let (old, inc) = (self.reference, self.max_increase);
        let c = self.common.index;
        let mut r = self.common.result(CheckKind::Regression);
        match self.target {
            RegressionTarget::Rate(event) => {
                let (k, n) = count_events(t, c, event);
                let bound = match event {
                    RateEvent::Divergence => old + inc,
                    RateEvent::Bounded => old - inc,
                };
                let kind = rate_bounds(&mut r, k, n, conf, looks, bound);
                match event {
                    RateEvent::Divergence => {
                        r.bound = old + inc;
                        r.verdict = at_most(r.low, r.high, r.bound);
                        r.bound_text = format!(
                            "<= {} (reference {} + {})",
                            format::bound(r.bound),
                            format::bound(old),
                            format::bound(inc)
                        );
                    }
                    RateEvent::Bounded => {
                        r.bound = old - inc;
                        r.verdict = at_least(r.low, r.high, r.bound);
                        r.bound_text = format!(
                            ">= {} (reference {} - {})",
                            format::bound(r.bound),
                            format::bound(old),
                            format::bound(inc)
                        );
                    }
                }
                r.message = format!(
                    "{} rate now {k} of {n}; {}",
                    self.common.metric,
                    kind.phrase(&self.common.percent())
                );
            }
            RegressionTarget::Quantile {
                metric,
                quantile,
                diverged,
            } => {
                let q = quantile.probability();
                let v = quantile_values(t, c, metric, diverged);
                r.n = v.len() as u64;
                r.estimate = stats::quantile_sorted(&v, q);
                let (low, high, kind) = bounds::quantile(&v, q, conf, looks);
                (r.low, r.high, r.bounds) = (low, high, Some(kind));
                r.bound = old * (1.0 + inc);
                // An infinite reference (its quantile fell on diverged runs) admits any value:
                // nothing can be measured against it, so the check cannot pass.
                r.verdict = if v.is_empty() || old.is_infinite() {
                    Verdict::Inconclusive
                } else {
                    at_most(r.low, r.high, r.bound)
                };
                r.bound_text = format!(
                    "<= {} (reference {} + {}%)",
                    format::bound(r.bound),
                    format::bound(old),
                    inc * 100.0
                );
                r.message = if old.is_infinite() {
                    format!(
                        "the reference's {} of {} is ∞ (it fell on diverged runs, which count as ∞), so no increase can be measured against it: check the divergence rate instead (kind = \"regression\", metric = \"divergence_rate\", or kind = \"rate\")",
                        quantile.name(),
                        self.common.metric,
                    )
                } else {
                    format!(
                        "{} of {} over {} runs (diverged {}) against the reference; {}",
                        quantile.name(),
                        self.common.metric,
                        r.n,
                        diverged_text(diverged),
                        kind.phrase(&self.common.percent())
                    )
                };
            }
        }
        r.finish()
    }
}
