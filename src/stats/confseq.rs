//! Confidence sequences for a Bernoulli mean: intervals that hold at every sample size at once,
//! so a run may look after every chunk and stop when a check is decided without inflating its
//! error.
//!
//! The construction is Robbins' mixture of likelihood ratios with a conjugate beta prior
//! (Robbins 1970; Howard, Ramdas, McAuliffe & Sekhon 2021, "Time-uniform, nonparametric,
//! nonasymptotic confidence sequences", Ann. Statist. 49(2), section 3.2; it equals the
//! prior-posterior ratio of Waudby-Smith & Ramdas 2020). For S successes in n draws and a
//! candidate mean p,
//!
//! ```text
//! M_n(p) = B(a + S, b + n - S) / (B(a, b) p^S (1 - p)^(n - S))
//! ```
//!
//! is a nonnegative martingale with M_0 = 1 when the draws are independent Bernoulli(p), so by
//! Ville's inequality P(exists n: M_n(p) >= 1/alpha) <= alpha. The confidence sequence is
//! C_n = {p : M_n(p) < 1/alpha}: the true mean leaves it at some n with probability at most
//! alpha, on either side together. `ln M_n(p)` is convex in p with its minimum at S/n, so C_n is
//! an interval around S/n and its ends are found by bisection.
//!
//! The prior does not affect validity, only width. Checks centre it on the bound they compare
//! against, Beta(m b0, m (1 - b0)) with m = 10 prior draws: where the truth is near the bound
//! that is where the evidence is needed (measured in docs/checks.md).

use statrs::function::gamma::ln_gamma;

/// Prior draws of [`BetaMixture::centred`].
pub const PRIOR_DRAWS: f64 = 10.0;

/// The beta prior of the mixture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BetaMixture {
    pub a: f64,
    pub b: f64,
}

fn ln_beta(a: f64, b: f64) -> f64 {
    ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b)
}

impl BetaMixture {
    /// Beta(m b0, m (1 - b0)) with m = [`PRIOR_DRAWS`]: the prior mean at `b0` in (0, 1).
    pub fn centred(b0: f64) -> Self {
        let b0 = b0.clamp(1e-6, 1.0 - 1e-6);
        Self {
            a: PRIOR_DRAWS * b0,
            b: PRIOR_DRAWS * (1.0 - b0),
        }
    }

    /// Jeffreys' Beta(1/2, 1/2), for rates with no bound to centre on.
    pub fn jeffreys() -> Self {
        Self { a: 0.5, b: 0.5 }
    }

    /// ln M_n(p) for `s` successes in `n` draws; +inf where p is impossible (p = 0 with a
    /// success, p = 1 with a failure).
    pub fn ln_martingale(&self, s: u64, n: u64, p: f64) -> f64 {
        self.ln_martingale_fn(s, n)(p)
    }

    /// p -> ln M_n(p), with the beta functions (which do not depend on p) computed once.
    fn ln_martingale_fn(&self, s: u64, n: u64) -> impl Fn(f64) -> f64 {
        let (s, f) = (s as f64, (n - s) as f64);
        let ln_ratio = ln_beta(self.a + s, self.b + f) - ln_beta(self.a, self.b);
        move |p: f64| {
            let ln_lik = |k: f64, x: f64| if k == 0.0 { 0.0 } else { k * x.ln() };
            let lik = ln_lik(s, p) + ln_lik(f, 1.0 - p);
            if lik == f64::NEG_INFINITY {
                return f64::INFINITY;
            }
            ln_ratio - lik
        }
    }

    /// Whether the confidence sequence at level `alpha` excludes `p` after `s` successes in `n`.
    pub fn excludes(&self, s: u64, n: u64, p: f64, alpha: f64) -> bool {
        self.ln_martingale(s, n, p) >= (1.0 / alpha).ln()
    }

    /// The interval C_n = {p : M_n(p) < 1/alpha} after `s` successes in `n` draws: (0, 1) for
    /// n = 0. Holds at every n simultaneously with probability at least 1 - alpha; each side alone
    /// therefore errs with probability at most alpha.
    pub fn interval(&self, s: u64, n: u64, alpha: f64) -> (f64, f64) {
        if n == 0 {
            return (0.0, 1.0);
        }
        let p_hat = s as f64 / n as f64;
        let threshold = (1.0 / alpha).ln();
        let ln_m = self.ln_martingale_fn(s, n);
        // Bisection between a point inside (the minimum, or where M_n < 1/alpha) and the edge.
        let crossing = |inside: f64, edge: f64| {
            if ln_m(edge) < threshold {
                return edge;
            }
            let (mut a, mut b) = (inside, edge);
            for _ in 0..200 {
                let mid = 0.5 * (a + b);
                if mid == a || mid == b {
                    break;
                }
                if ln_m(mid) < threshold { a = mid } else { b = mid }
            }
            a
        };
        if ln_m(p_hat) >= threshold {
            // The prior is so far from the data that no p is plausible: cannot happen for a
            // proper prior (M_n(p_hat) <= max over the prior of the likelihood ratio), kept safe.
            return (p_hat, p_hat);
        }
        (crossing(p_hat, 0.0), crossing(p_hat, 1.0))
    }

    /// One-sided lower bound at confidence `conf`: the lower end of the interval at alpha = 1 - conf.
    pub fn lower(&self, s: u64, n: u64, conf: f64) -> f64 {
        self.interval(s, n, 1.0 - conf).0
    }

    /// One-sided upper bound at confidence `conf`.
    pub fn upper(&self, s: u64, n: u64, conf: f64) -> f64 {
        self.interval(s, n, 1.0 - conf).1
    }

    /// The smallest count u in 0..=n whose lower bound exceeds `q` (None if none does): with the
    /// order statistics X_(1) <= ... <= X_(n), the q-quantile is at most X_(u) at every n with
    /// probability at least `conf` (the count of draws below the quantile has mean at most q).
    pub fn quantile_upper_order(&self, n: u64, q: f64, conf: f64) -> Option<u64> {
        let alpha = 1.0 - conf;
        // Above n q, ln M_n(q) increases with the count: the first count that excludes q.
        let excluded_above = |u: u64| u as f64 > q * n as f64 && self.excludes(u, n, q, alpha);
        if !excluded_above(n) {
            return None;
        }
        let (mut lo, mut hi) = ((q * n as f64).floor() as u64, n);
        while lo + 1 < hi {
            let mid = (lo + hi) / 2;
            if excluded_above(mid) { hi = mid } else { lo = mid }
        }
        Some(if excluded_above(lo) { lo } else { hi }).filter(|&u| u >= 1)
    }

    /// The largest order l in 1..=n with an upper bound below `q` on l - 1 draws at most the
    /// quantile (None if none): the q-quantile is at least X_(l) at every n with probability at
    /// least `conf`.
    pub fn quantile_lower_order(&self, n: u64, q: f64, conf: f64) -> Option<u64> {
        let alpha = 1.0 - conf;
        // Below n q, ln M_n(q) decreases with the count: counts 0..=c exclude q from below.
        let excluded_below = |k: u64| (k as f64) < q * n as f64 && self.excludes(k, n, q, alpha);
        if n == 0 || !excluded_below(0) {
            return None;
        }
        let (mut lo, mut hi) = (0u64, (q * n as f64).ceil() as u64);
        while lo + 1 < hi {
            let mid = (lo + hi) / 2;
            if excluded_below(mid) { lo = mid } else { hi = mid }
        }
        let k = if excluded_below(hi) { hi } else { lo };
        Some(k + 1).filter(|&l| l <= n)
    }
}

/// One-sided bounds at `conf`, valid at every n at once, of the paired difference of event rates
/// (controller − baseline) = (c − b) / n, from `c` pairs where only the controller had the event,
/// `b` where only the baseline did, and `n` pairs in all. Two confidence sequences at level
/// (1 − conf) / 2 each (Bonferroni): on the share c / (b + c) of discordant pairs, over the
/// discordant pairs as they come (prior centred at 1/2, no difference), and on the discordant
/// rate (b + c) / n over all pairs (Jeffreys prior); the difference is bounded by combining them
/// as [`crate::stats::paired_rate_difference_bounds`] does.
pub fn paired_rate_difference(c: u64, b: u64, n: u64, conf: f64) -> (f64, f64) {
    if n == 0 {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let alpha = (1.0 - conf) / 2.0;
    let m = b + c;
    let (pi_lo, pi_hi) = BetaMixture::centred(0.5).interval(c, m, alpha);
    let (d_lo, d_hi) = BetaMixture::jeffreys().interval(m, n, alpha);
    crate::stats::combine_rate_difference(pi_lo, pi_hi, d_lo * n as f64, d_hi * n as f64, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interval_ends_sit_on_the_threshold_and_contain_the_estimate() {
        let m = BetaMixture::centred(0.1);
        for (s, n) in [(0u64, 50u64), (3, 50), (12, 200), (200, 200), (37, 1000)] {
            let (lo, hi) = m.interval(s, n, 0.05);
            let p_hat = s as f64 / n as f64;
            assert!(lo <= p_hat && p_hat <= hi, "{s}/{n}: [{lo}, {hi}]");
            for end in [lo, hi] {
                if end > 0.0 && end < 1.0 {
                    assert!(
                        (m.ln_martingale(s, n, end) - 20f64.ln()).abs() < 1e-9,
                        "{s}/{n} at {end}"
                    );
                }
            }
            // Just outside is excluded, just inside is not.
            if hi < 1.0 {
                assert!(m.excludes(s, n, hi + 1e-9, 0.05) && !m.excludes(s, n, hi - 1e-9, 0.05));
            }
        }
    }

    #[test]
    fn the_martingale_has_mean_one_under_the_null() {
        // E[M_n(p)] = 1 exactly: sum over the binomial distribution of the likelihood ratio.
        let m = BetaMixture::centred(0.3);
        for (n, p) in [(5u64, 0.3), (20, 0.1), (40, 0.7)] {
            let mean: f64 = (0..=n)
                .map(|s| {
                    let ln_pmf = ln_gamma(n as f64 + 1.0) - ln_gamma(s as f64 + 1.0) - ln_gamma((n - s) as f64 + 1.0)
                        + s as f64 * f64::ln(p)
                        + (n - s) as f64 * f64::ln(1.0 - p);
                    (ln_pmf + m.ln_martingale(s, n, p)).exp()
                })
                .sum();
            assert!((mean - 1.0).abs() < 1e-10, "n = {n}, p = {p}: {mean}");
        }
    }

    #[test]
    fn quantile_orders_agree_with_the_count_bounds() {
        let m = BetaMixture::centred(0.9);
        let (n, q, conf) = (400u64, 0.9, 0.95);
        let u = m.quantile_upper_order(n, q, conf).unwrap();
        assert!(m.lower(u, n, conf) > q && m.lower(u - 1, n, conf) <= q, "u = {u}");
        let l = m.quantile_lower_order(n, q, conf).unwrap();
        assert!(m.upper(l - 1, n, conf) < q && m.upper(l, n, conf) >= q, "l = {l}");
        // Too few draws bound nothing.
        assert_eq!(m.quantile_upper_order(10, q, conf), None);
    }
}
