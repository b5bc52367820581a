//! Which bounds judge a check. A fixed-size run looks at its samples once, and the exact
//! fixed-sample bounds are right for one look: Clopper-Pearson for a proportion, order statistics
//! for a quantile, exact conditional bounds for a McNemar difference. A run that looks after every
//! chunk and stops once the checks are decided (`--until-decided`) would, with those bounds, err
//! several times more often than its confidence says; it uses confidence sequences instead
//! ([`crate::stats::confseq`]), which hold at every sample size at once.
//!
//! Every check is a proportion underneath, and the sequential bounds are confidence sequences on
//! it: a rate on its events; a quantile on the count of runs at or below a value (a diverged run
//! counting as above every value), read back as order statistics; a fraction better on the pairs;
//! a median difference as the 0.5-quantile of the paired differences; a McNemar difference on the
//! discordant pairs.

use serde::{Deserialize, Serialize};

use crate::stats;
use crate::stats::confseq::BetaMixture;

/// How often a run looks at its samples before it stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Looks {
    /// Once, at a sample count fixed in advance.
    #[default]
    Single,
    /// After every chunk, stopping when every check is decided.
    Sequential,
}

/// The bounds that judged a check (`bounds` in `checks.json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Bounds {
    ClopperPearson,
    OrderStatistics,
    /// Conditional Clopper-Pearson on the discordant pairs, with their count bounded too.
    ExactConditional,
    /// Beta-mixture confidence sequence on the proportion behind the check.
    ConfidenceSequence,
}

impl Bounds {
    /// "Clopper-Pearson", for a table column.
    pub fn short(self) -> &'static str {
        match self {
            Bounds::ClopperPearson => "Clopper-Pearson",
            Bounds::OrderStatistics => "order statistics",
            Bounds::ExactConditional => "exact conditional",
            Bounds::ConfidenceSequence => "confidence sequence",
        }
    }

    /// "one-sided 95% Clopper-Pearson bounds", for a check's message.
    pub fn phrase(self, percent: &str) -> String {
        match self {
            Bounds::ClopperPearson => format!("one-sided {percent} Clopper-Pearson bounds"),
            Bounds::OrderStatistics => format!("one-sided {percent} order-statistic bounds"),
            Bounds::ExactConditional => format!(
                "one-sided {percent} bounds, conditional Clopper-Pearson on the discordant pairs with the discordant count bounded too"
            ),
            Bounds::ConfidenceSequence => format!(
                "one-sided {percent} anytime-valid bounds (beta-mixture confidence sequence: they hold at every look)"
            ),
        }
    }
}

/// Largest sample count a projection looks at.
pub const PROJECTION_CAP: u64 = 10_000_000;

/// One-sided bounds at `conf` of a proportion, `k` of `n`; a confidence sequence has its prior
/// centred on `bound`, the value the check compares against (where the evidence is needed).
pub fn proportion(k: u64, n: u64, conf: f64, looks: Looks, bound: f64) -> (f64, f64, Bounds) {
    match looks {
        Looks::Single => (
            stats::clopper_pearson_lower(k, n, conf),
            stats::clopper_pearson_upper(k, n, conf),
            Bounds::ClopperPearson,
        ),
        Looks::Sequential => {
            let (lo, hi) = BetaMixture::centred(bound).interval(k, n, 1.0 - conf);
            (lo, hi, Bounds::ConfidenceSequence)
        }
    }
}

/// One-sided bounds at `conf` of the `q`-quantile from sorted values: order statistics (−inf or
/// +inf where too few values bound a side).
pub fn quantile(sorted: &[f64], q: f64, conf: f64, looks: Looks) -> (f64, f64, Bounds) {
    match looks {
        Looks::Single => (
            stats::quantile_lower_bound(sorted, q, conf),
            stats::quantile_upper_bound(sorted, q, conf),
            Bounds::OrderStatistics,
        ),
        Looks::Sequential => {
            let m = BetaMixture::centred(q);
            let n = sorted.len() as u64;
            let value = |order: u64| sorted[(order - 1) as usize];
            let lo = m.quantile_lower_order(n, q, conf).map_or(f64::NEG_INFINITY, value);
            let hi = m.quantile_upper_order(n, q, conf).map_or(f64::INFINITY, value);
            (lo, hi, Bounds::ConfidenceSequence)
        }
    }
}

/// One-sided bounds at `conf` of a paired difference of event rates (controller − baseline), from
/// `c` pairs where only the controller had the event, `b` where only the baseline did, of `n`.
pub fn rate_difference(c: u64, b: u64, n: u64, conf: f64, looks: Looks) -> (f64, f64, Bounds) {
    match looks {
        Looks::Single => {
            let (lo, hi) = stats::paired_rate_difference_bounds(c, b, n, conf);
            (lo, hi, Bounds::ExactConditional)
        }
        Looks::Sequential => {
            let (lo, hi) = stats::confseq::paired_rate_difference(c, b, n, conf);
            (lo, hi, Bounds::ConfidenceSequence)
        }
    }
}

/// Whether a check is "at most" or "at least" its bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    AtMost,
    AtLeast,
}

/// The smallest sample count from `n` on at which a proportion at the observed `k / n` would be
/// decided against `bound` by the bounds of `looks`, projecting the count of the rarer outcome
/// (the events of an "at most" check, the non-events of an "at least" one) as round(rate n).
/// None when the observed rate sits on the bound or no count up to [`PROJECTION_CAP`] decides.
pub fn samples_needed(k: u64, n: u64, bound: f64, side: Side, conf: f64, looks: Looks) -> Option<u64> {
    let rate = if n > 0 { k as f64 / n as f64 } else { 0.0 };
    if n > 0 && rate == bound {
        return None;
    }
    let sides = BoundSides { bound, conf, looks };
    match side {
        Side::AtMost => stats::smallest_deciding_n(
            rate,
            n,
            PROJECTION_CAP,
            |k, n| sides.upper_at_most(k, n),
            |k, n| sides.lower_above(k, n),
        ),
        // Count the non-events: j of n, the events n − j.
        Side::AtLeast => stats::smallest_deciding_n(
            1.0 - rate,
            n,
            PROJECTION_CAP,
            |j, n| sides.lower_at_least(n - j, n),
            |j, n| sides.upper_below(n - j, n),
        ),
    }
}

/// Where the bounds of k in n fall against a bound: what [`proportion`] gives, compared. For one
/// look through the binomial tails the Clopper-Pearson bounds invert (the upper bound is at most
/// b exactly when P(Bin(n, b) <= k) <= alpha), which stays exact and fast at sample counts where
/// inverting the beta distribution does not.
struct BoundSides {
    bound: f64,
    conf: f64,
    looks: Looks,
}

impl BoundSides {
    fn alpha(&self) -> f64 {
        1.0 - self.conf
    }

    /// P(Bin(n, bound) >= k).
    fn upper_tail(&self, k: u64, n: u64) -> f64 {
        if k == 0 {
            1.0
        } else {
            1.0 - stats::binomial_cdf(k - 1, n, self.bound)
        }
    }

    fn sequence(&self, k: u64, n: u64) -> (f64, f64) {
        BetaMixture::centred(self.bound).interval(k, n, self.alpha())
    }

    /// high <= bound.
    fn upper_at_most(&self, k: u64, n: u64) -> bool {
        match self.looks {
            Looks::Single => stats::binomial_cdf(k, n, self.bound) <= self.alpha(),
            Looks::Sequential => self.sequence(k, n).1 <= self.bound,
        }
    }

    /// high < bound.
    fn upper_below(&self, k: u64, n: u64) -> bool {
        match self.looks {
            Looks::Single => stats::binomial_cdf(k, n, self.bound) < self.alpha(),
            Looks::Sequential => self.sequence(k, n).1 < self.bound,
        }
    }

    /// low > bound.
    fn lower_above(&self, k: u64, n: u64) -> bool {
        match self.looks {
            Looks::Single => k > 0 && self.upper_tail(k, n) < self.alpha(),
            Looks::Sequential => self.sequence(k, n).0 > self.bound,
        }
    }

    /// low >= bound.
    fn lower_at_least(&self, k: u64, n: u64) -> bool {
        match self.looks {
            Looks::Single => (k > 0 || self.bound <= 0.0) && self.upper_tail(k, n) <= self.alpha(),
            Looks::Sequential => self.sequence(k, n).0 >= self.bound,
        }
    }
}

/// Runs without a single event that bound a rate below `bound`.
pub fn event_free_runs(bound: f64, conf: f64, looks: Looks) -> Option<u64> {
    samples_needed(0, 0, bound, Side::AtMost, conf, looks)
}

/// The fewest runs whose largest value can bound the `q`-quantile from above (fewer cannot,
/// however they fall).
pub fn runs_to_bound_quantile(q: f64, conf: f64, looks: Looks) -> Option<u64> {
    // Every run at or below the largest: the bound exists once n of n exclude q from below,
    // which gets easier with every run.
    let sides = BoundSides { bound: q, conf, looks };
    stats::first_true(1, PROJECTION_CAP, |n| sides.lower_above(n, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_looks_keep_the_fixed_sample_counts() {
        // 299 event-free runs bound a rate below 1% at 95%; the maximum of 59 bounds p95.
        assert_eq!(event_free_runs(0.01, 0.95, Looks::Single), Some(299));
        assert_eq!(runs_to_bound_quantile(0.95, 0.95, Looks::Single), Some(59));
        assert_eq!(
            runs_to_bound_quantile(0.95, 0.95, Looks::Single),
            Some(stats::samples_to_bound_quantile(0.95, 0.95))
        );
    }

    #[test]
    fn sequential_counts_decide_exactly_where_the_sequence_does() {
        let conf = 0.95;
        let m = BetaMixture::centred(0.01);
        let n = event_free_runs(0.01, conf, Looks::Sequential).unwrap();
        assert!(m.upper(0, n, conf) <= 0.01 && m.upper(0, n - 1, conf) > 0.01, "{n}");
        // Always more than one look needs, never wildly more.
        assert!(n > 299 && n < 2 * 299, "{n}");
        let q = runs_to_bound_quantile(0.95, conf, Looks::Sequential).unwrap();
        let m = BetaMixture::centred(0.95);
        assert!(
            m.quantile_upper_order(q, 0.95, conf) == Some(q) && m.quantile_upper_order(q - 1, 0.95, conf).is_none()
        );
    }

    #[test]
    fn samples_needed_is_the_first_deciding_count_for_both_sides() {
        for looks in [Looks::Single, Looks::Sequential] {
            for (k, n, bound, side) in [
                (3u64, 64u64, 0.1, Side::AtMost),
                (12, 64, 0.1, Side::AtMost),
                (58, 64, 0.8, Side::AtLeast),
                (45, 64, 0.8, Side::AtLeast),
            ] {
                let found = samples_needed(k, n, bound, side, 0.95, looks).unwrap();
                let decided = |m: u64| {
                    let rate = k as f64 / n as f64;
                    let events = match side {
                        Side::AtMost => (rate * m as f64).round() as u64,
                        Side::AtLeast => m - ((1.0 - rate) * m as f64).round() as u64,
                    };
                    let (lo, hi, _) = proportion(events, m, 0.95, looks, bound);
                    match side {
                        Side::AtMost => hi <= bound || lo > bound,
                        Side::AtLeast => lo >= bound || hi < bound,
                    }
                };
                assert!(decided(found), "{looks:?} {k}/{n}");
                assert!(
                    (n..found).all(|m| !decided(m)),
                    "{looks:?} {k}/{n}: {found} is not the first"
                );
            }
        }
    }
}
