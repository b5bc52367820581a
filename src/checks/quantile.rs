//! `kind = "quantile"`: the q-quantile of a metric is at most `max`, judged on distribution-free
//! order-statistic bounds (for many looks, the orders a confidence sequence on the count of runs
//! below gives); diverged runs count as +inf unless the check excludes them.

use super::bounds::{self, Looks};
use super::result::{CheckResult, Common, Verdict, at_most};
use crate::campaign::spec::check::{CheckKind, DivergedRuns};
use crate::results::format;
use crate::results::table::SampleTable;
use crate::simulation::metrics::Metric;
use crate::stats;

#[derive(Debug, Clone, PartialEq)]
pub struct QuantileCheck {
    pub common: Common,
    pub metric: Metric,
    /// In (0, 1).
    pub q: f64,
    pub max: f64,
    pub diverged: DivergedRuns,
}

impl QuantileCheck {
    pub fn judge(&self, t: &SampleTable, looks: Looks) -> CheckResult {
        let (q, conf, bound) = (self.q, self.common.confidence, self.max);
        let mut r = self.common.result(CheckKind::Quantile);
        let c = self.common.index;
        let v = quantile_values(t, c, self.metric, self.diverged);
        r.n = v.len() as u64;
        r.estimate = stats::quantile_sorted(&v, q);
        let (low, high, kind) = bounds::quantile(&v, q, conf, looks);
        (r.low, r.high, r.bounds) = (low, high, Some(kind));
        r.bound = bound;
        r.verdict = if v.is_empty() {
            Verdict::Inconclusive
        } else {
            at_most(r.low, r.high, bound)
        };
        r.bound_text = format!("<= {}", format::bound(bound));
        let diverged = t.flown_rows(c).filter(|&i| t.outcome[i].is_diverged()).count();
        r.message = format!(
            "p{} of {} over {} runs ({} diverged, counted as {}); {}",
            q * 100.0,
            self.common.metric,
            r.n,
            diverged,
            diverged_text(self.diverged),
            kind.phrase(&self.common.percent())
        );
        if r.verdict == Verdict::Inconclusive && r.high.is_infinite() {
            let needed = bounds::runs_to_bound_quantile(q, conf, looks);
            if needed.is_none_or(|m| r.n < m) {
                let needed = needed.map_or(format!("more than {}", bounds::PROJECTION_CAP), |m| m.to_string());
                r.message.push_str(&format!(
                    "; at least {needed} runs are needed to bound p{} from above",
                    q * 100.0
                ));
            } else {
                r.message.push_str(&format!(
                    "; the order statistic that bounds p{} from above is a diverged run (∞)",
                    q * 100.0
                ));
            }
        }
        r.finish()
    }
}

/// Values of `metric` for a quantile statistic of controller `c`: completed runs, and diverged runs
/// as worst (+inf; for `flown_s` the time flown) unless excluded; sorted.
pub fn quantile_values(t: &SampleTable, c: usize, metric: Metric, diverged: DivergedRuns) -> Vec<f64> {
    let mut v: Vec<f64> = t
        .rows(c)
        .filter_map(|i| match diverged {
            DivergedRuns::Worst => t.value_or_worst(metric, i),
            DivergedRuns::Exclude => t.completed_value(metric, i),
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v
}

/// How diverged runs count, in words.
pub fn diverged_text(d: DivergedRuns) -> &'static str {
    match d {
        DivergedRuns::Worst => "∞",
        DivergedRuns::Exclude => "excluded",
    }
}
