//! `kind = "paired"`: a controller against a baseline on the same samples. The fraction of samples
//! where it is lower is at least `min` (Clopper-Pearson), or the median paired difference is at
//! most `max` (order statistics), or (McNemar) its rate of an event minus the baseline's is at most
//! `max` (exact conditional bounds on the discordant pairs); for many looks, confidence sequences
//! on the same proportions ([`super::bounds`]).

use super::bounds::{self, Looks, Side};
use super::result::{CheckResult, Common, Verdict, at_least, at_most};
use crate::campaign::spec::check::{CheckKind, DivergedRuns};
use crate::results::format;
use crate::results::table::SampleTable;
use crate::simulation::metrics::Metric;
use crate::stats;

/// The event a McNemar check compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairedEvent {
    /// The run diverged (`metric = "divergence_rate"`).
    Divergence,
    /// The run did not end bounded (`metric = "bounded_rate"`).
    Unbounded,
}

impl PairedEvent {
    fn name(self) -> &'static str {
        match self {
            PairedEvent::Divergence => "divergence",
            PairedEvent::Unbounded => "unbounded",
        }
    }

    fn happened(self, t: &SampleTable, row: usize) -> bool {
        match self {
            PairedEvent::Divergence => t.outcome[row].is_diverged(),
            PairedEvent::Unbounded => !t.bounded[row],
        }
    }
}

/// What a paired check tests.
#[derive(Debug, Clone, PartialEq)]
pub enum PairedTest {
    FractionBetter { metric: Metric, min: f64 },
    MedianDifference { metric: Metric, max: f64 },
    McNemar { event: PairedEvent, max: f64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct PairedCheck {
    pub common: Common,
    /// The baseline's index among the campaign's controllers, and its name.
    pub baseline: usize,
    pub baseline_name: String,
    pub test: PairedTest,
    /// For the fraction better and the median difference: whether a diverged run counts as worse
    /// than any completed run (a sample both diverged on is a tie) or the sample is left out.
    pub diverged: DivergedRuns,
}

impl PairedCheck {
    pub fn judge(&self, t: &SampleTable, looks: Looks) -> CheckResult {
        let (ci, bi) = (self.common.index, self.baseline);
        let pairs: Vec<(usize, usize)> = t
            .row_by_sample(ci)
            .into_iter()
            .zip(t.row_by_sample(bi))
            .filter_map(|(x, b)| Some((x?, b?)))
            .collect();
        let r = self.common.result(CheckKind::Paired);
        match self.test {
            PairedTest::McNemar { event, max } => self.mcnemar(r, t, &pairs, event, max, looks),
            PairedTest::FractionBetter { metric, min } => {
                self.fraction_better(r, &differences(t, &pairs, metric, self.diverged), min, looks)
            }
            PairedTest::MedianDifference { metric, max } => {
                self.median_difference(r, &differences(t, &pairs, metric, self.diverged), max, looks)
            }
        }
        .finish()
    }

    fn mcnemar(
        &self,
        mut r: CheckResult,
        t: &SampleTable,
        pairs: &[(usize, usize)],
        event: PairedEvent,
        bound: f64,
        looks: Looks,
    ) -> CheckResult {
        let (c, base) = (&self.common.controller, &self.baseline_name);
        let (mut only_base, mut only_ctrl, mut n) = (0u64, 0u64, 0u64);
        for &(x, b) in pairs {
            if !(t.outcome[x].flown() && t.outcome[b].flown()) {
                continue;
            }
            n += 1;
            match (event.happened(t, b), event.happened(t, x)) {
                (true, false) => only_base += 1,
                (false, true) => only_ctrl += 1,
                _ => {}
            }
        }
        let (lo, hi, kind) = bounds::rate_difference(only_ctrl, only_base, n, self.common.confidence, looks);
        r.bounds = Some(kind);
        r.n = n;
        r.estimate = if n > 0 {
            (only_ctrl as f64 - only_base as f64) / n as f64
        } else {
            f64::NAN
        };
        r.low = lo;
        r.high = hi;
        r.bound = bound;
        r.verdict = if n == 0 {
            Verdict::Inconclusive
        } else {
            at_most(lo, hi, bound)
        };
        r.bound_text = format!("<= {}", format::bound(bound));
        let e = event.name();
        r.message = format!(
            "{e}-rate difference {c} − {base} over {n} paired runs: only {base} {e} {only_base}, only {c} {e} {only_ctrl} (two-sided exact McNemar p = {}); {}",
            format::bound(stats::mcnemar_exact(only_base, only_ctrl)),
            kind.phrase(&self.common.percent())
        );
        r
    }

    fn fraction_better(&self, mut r: CheckResult, diffs: &[f64], bound: f64, looks: Looks) -> CheckResult {
        let conf = self.common.confidence;
        let n = diffs.len() as u64;
        let k = diffs.iter().filter(|d| **d < 0.0).count() as u64;
        r.n = n;
        r.estimate = if n > 0 { k as f64 / n as f64 } else { f64::NAN };
        let (low, high, kind) = bounds::proportion(k, n, conf, looks, bound);
        (r.low, r.high, r.bounds) = (low, high, Some(kind));
        r.bound = bound;
        r.verdict = at_least(r.low, r.high, bound);
        r.bound_text = format!(">= {}", format::bound(bound));
        r.message = format!(
            "{} lower than {} in {k} of {n} samples {}; {}",
            self.common.controller,
            self.baseline_name,
            over(self.diverged),
            kind.phrase(&self.common.percent())
        );
        if r.verdict == Verdict::Inconclusive {
            r.samples_needed = bounds::samples_needed(k, n, bound, Side::AtLeast, conf, looks);
        }
        r
    }

    fn median_difference(&self, mut r: CheckResult, diffs: &[f64], bound: f64, looks: Looks) -> CheckResult {
        let conf = self.common.confidence;
        let n = diffs.len() as u64;
        r.n = n;
        r.estimate = stats::quantile_sorted(diffs, 0.5);
        let (low, high, kind) = bounds::quantile(diffs, 0.5, conf, looks);
        (r.low, r.high, r.bounds) = (low, high, Some(kind));
        r.bound = bound;
        r.verdict = if n == 0 {
            Verdict::Inconclusive
        } else {
            at_most(r.low, r.high, bound)
        };
        r.bound_text = format!("<= {}", format::bound(bound));
        r.message = format!(
            "median of {} − {} over {n} samples {}; {}",
            self.common.controller,
            self.baseline_name,
            over(self.diverged),
            kind.phrase(&self.common.percent())
        );
        r
    }
}

/// Which samples a paired statistic is over, in words.
fn over(diverged: DivergedRuns) -> &'static str {
    match diverged {
        DivergedRuns::Worst => "both flew (a diverged run counts as worst)",
        DivergedRuns::Exclude => "both completed",
    }
}

/// Controller minus baseline of a metric, sorted. With diverged runs as worst: over the pairs both
/// flew, a diverged run worse than any completed one (±inf), both diverged a tie (0); otherwise
/// over the pairs both completed. Pairs where the metric does not apply are left out.
fn differences(t: &SampleTable, pairs: &[(usize, usize)], metric: Metric, diverged: DivergedRuns) -> Vec<f64> {
    let value = |i: usize| match diverged {
        DivergedRuns::Worst => t.value_or_worst(metric, i),
        DivergedRuns::Exclude => t.completed_value(metric, i),
    };
    let mut diffs: Vec<f64> = pairs
        .iter()
        .filter_map(|&(x, b)| {
            let (vx, vb) = (value(x)?, value(b)?);
            let both_diverged = t.outcome[x].is_diverged() && t.outcome[b].is_diverged();
            Some(if both_diverged { 0.0 } else { vx - vb })
        })
        .filter(|d| !d.is_nan())
        .collect();
    diffs.sort_by(f64::total_cmp);
    diffs
}
