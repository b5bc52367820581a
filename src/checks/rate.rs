//! `kind = "rate"`: the divergence rate is at most `max`, or the bounded rate at least `min`, judged
//! on one-sided bounds of a proportion (Clopper-Pearson for one look, a confidence sequence for
//! many), with the sample count that would decide an inconclusive one.

use super::bounds::{self, Bounds, Looks, Side};
use super::result::{CheckResult, Common, Verdict, at_least, at_most};
use crate::campaign::spec::check::CheckKind;
use crate::results::format;
use crate::results::summary::RateEvent;
use crate::results::table::SampleTable;

#[derive(Debug, Clone, PartialEq)]
pub struct RateCheck {
    pub common: Common,
    pub event: RateEvent,
    /// Upper bound on the divergence rate, lower bound on the bounded rate.
    pub bound: f64,
}

/// Events among controller `c`'s flown runs: (count, flown).
pub fn count_events(t: &SampleTable, c: usize, event: RateEvent) -> (u64, u64) {
    let flown: Vec<usize> = t.flown_rows(c).collect();
    let k = match event {
        RateEvent::Divergence => flown.iter().filter(|&&i| t.outcome[i].is_diverged()).count(),
        RateEvent::Bounded => flown.iter().filter(|&&i| t.bounded[i]).count(),
    };
    (k as u64, flown.len() as u64)
}

/// Sets estimate and one-sided bounds of k in n (a confidence sequence centred on `bound`);
/// returns which bounds they are.
pub fn rate_bounds(r: &mut CheckResult, k: u64, n: u64, conf: f64, looks: Looks, bound: f64) -> Bounds {
    r.n = n;
    r.estimate = if n > 0 { k as f64 / n as f64 } else { f64::NAN };
    let (low, high, kind) = bounds::proportion(k, n, conf, looks, bound);
    (r.low, r.high, r.bounds) = (low, high, Some(kind));
    kind
}

impl RateCheck {
    pub fn judge(&self, t: &SampleTable, looks: Looks) -> CheckResult {
        let conf = self.common.confidence;
        let c = self.common.index;
        let (k, n) = count_events(t, c, self.event);
        let mut r = self.common.result(CheckKind::Rate);
        let bound = self.bound;
        let kind = rate_bounds(&mut r, k, n, conf, looks, bound);
        r.bound = bound;
        let phrase = kind.phrase(&self.common.percent());
        let side = match self.event {
            RateEvent::Divergence => {
                r.verdict = at_most(r.low, r.high, bound);
                r.bound_text = format!("<= {}", format::bound(bound));
                r.message = format!("{k} of {n} runs diverged; {phrase}");
                if r.verdict == Verdict::Inconclusive
                    && let Some(m) = bounds::event_free_runs(bound, conf, looks)
                {
                    r.message.push_str(&format!(
                        "; zero divergences in {m} runs would bound the rate below {}",
                        format::bound(bound)
                    ));
                }
                Side::AtMost
            }
            RateEvent::Bounded => {
                r.verdict = at_least(r.low, r.high, bound);
                r.bound_text = format!(">= {}", format::bound(bound));
                r.message = format!("{k} of {n} runs bounded; {phrase}");
                Side::AtLeast
            }
        };
        if r.verdict == Verdict::Inconclusive {
            r.samples_needed = bounds::samples_needed(k, n, bound, side, conf, looks);
            if let Some(m) = r.samples_needed {
                r.message
                    .push_str(&format!("; at the observed rate {m} runs would decide"));
            }
        }
        r.finish()
    }
}
