//! `kind = "rate"`: the divergence rate is at most `max`, or the bounded rate at least `min`, judged
//! on one-sided Clopper-Pearson bounds, with the sample count that would decide an inconclusive one.

use super::result::{CheckResult, Common, Verdict, at_least, at_most};
use crate::campaign::spec::check::CheckKind;
use crate::results::format;
use crate::results::summary::RateEvent;
use crate::results::table::{Outcome, SampleTable};
use crate::stats;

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
        RateEvent::Divergence => flown.iter().filter(|&&i| t.outcome[i] == Outcome::Diverged).count(),
        RateEvent::Bounded => flown.iter().filter(|&&i| t.bounded[i]).count(),
    };
    (k as u64, flown.len() as u64)
}

/// Sets estimate and one-sided Clopper-Pearson bounds of k in n.
pub fn rate_bounds(r: &mut CheckResult, k: u64, n: u64, conf: f64) {
    r.n = n;
    r.estimate = if n > 0 { k as f64 / n as f64 } else { f64::NAN };
    r.low = stats::clopper_pearson_lower(k, n, conf);
    r.high = stats::clopper_pearson_upper(k, n, conf);
}

impl RateCheck {
    pub fn judge(&self, t: &SampleTable) -> CheckResult {
        let conf = self.common.confidence;
        let c = t
            .controller_index(&self.common.controller)
            .expect("validated controller");
        let (k, n) = count_events(t, c, self.event);
        let mut r = self.common.result(CheckKind::Rate);
        rate_bounds(&mut r, k, n, conf);
        let bound = self.bound;
        r.bound = bound;
        match self.event {
            RateEvent::Divergence => {
                r.verdict = at_most(r.low, r.high, bound);
                r.bound_text = format!("<= {}", format::bound(bound));
                r.message = format!(
                    "{k} of {n} runs diverged; one-sided {} Clopper-Pearson bounds",
                    self.common.percent()
                );
                if r.verdict == Verdict::Inconclusive {
                    r.samples_needed = stats::samples_to_decide(k, n, bound, conf, true);
                    r.message.push_str(&format!(
                        "; zero divergences in {} runs would bound the rate below {}",
                        stats::samples_for_zero_failures(bound, conf),
                        format::bound(bound)
                    ));
                    if let Some(m) = r.samples_needed {
                        r.message
                            .push_str(&format!("; at the observed rate about {m} runs would decide"));
                    }
                }
            }
            RateEvent::Bounded => {
                r.verdict = at_least(r.low, r.high, bound);
                r.bound_text = format!(">= {}", format::bound(bound));
                r.message = format!(
                    "{k} of {n} runs bounded; one-sided {} Clopper-Pearson bounds",
                    self.common.percent()
                );
                if r.verdict == Verdict::Inconclusive {
                    r.samples_needed = stats::samples_to_decide(k, n, bound, conf, false);
                    if let Some(m) = r.samples_needed {
                        r.message
                            .push_str(&format!("; at the observed rate about {m} runs would decide"));
                    }
                }
            }
        }
        r.finish()
    }
}
