//! Small-sample statistics for Monte Carlo verdicts: exact binomial (Clopper-Pearson) intervals,
//! distribution-free quantile intervals from order statistics, the exact McNemar test and bounds
//! on a paired rate difference, the sample counts that would decide a bound, and the
//! linear-interpolation sample quantile (Hyndman-Fan type 7, the default of NumPy and polars).
//! Distribution functions come from statrs. [`confseq`] holds the anytime-valid bounds of the
//! sequential mode, [`search`] the worst-case optimisers (CMA-ES, cross-entropy), [`subset`]
//! subset simulation and [`importance`] cross-entropy importance sampling for rare failure
//! probabilities, and [`sobol`] variance-based sensitivity indices.

pub mod confseq;
pub mod importance;
pub mod search;
pub mod sobol;
pub mod subset;

use statrs::distribution::{Beta, Binomial, ContinuousCDF, DiscreteCDF};

/// A setting of a method outside what it allows: the setting's name (`budget`,
/// `samples_per_level`), its value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{setting} = {value}: {allowed}")]
pub struct SettingError {
    pub setting: &'static str,
    pub value: String,
    pub allowed: String,
}

impl SettingError {
    pub fn new(setting: &'static str, value: impl ToString, allowed: impl Into<String>) -> Self {
        Self {
            setting,
            value: crate::numerics::shown(value),
            allowed: allowed.into(),
        }
    }
}

/// A function of one point as a function of a set of points, evaluated in parallel on the
/// current rayon pool: what [`subset::subset_simulation`] and [`search::minimise`] take.
pub fn pointwise<T: Send>(f: impl Fn(&[f64]) -> T + Sync) -> impl Fn(&[Vec<f64>]) -> Vec<T> {
    use rayon::prelude::*;
    move |points: &[Vec<f64>]| points.par_iter().map(|x| f(x)).collect()
}

/// The standard normal quantile function Phi^-1(p).
pub fn normal_quantile(p: f64) -> f64 {
    use statrs::distribution::Normal;
    Normal::standard().inverse_cdf(p)
}

/// The standard normal distribution function Phi(x).
pub fn normal_cdf(x: f64) -> f64 {
    use statrs::distribution::Normal;
    Normal::standard().cdf(x)
}

/// Two-sided Clopper-Pearson interval for a binomial proportion with `k` successes in `n` trials at
/// confidence `conf` (e.g. 0.95). `n = 0` gives (0, 1).
pub fn clopper_pearson(k: u64, n: u64, conf: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let alpha = 1.0 - conf;
    let lo = if k == 0 {
        0.0
    } else {
        beta_quantile(k as f64, (n - k + 1) as f64, alpha / 2.0)
    };
    let hi = if k == n {
        1.0
    } else {
        beta_quantile((k + 1) as f64, (n - k) as f64, 1.0 - alpha / 2.0)
    };
    (lo, hi)
}

/// One-sided Clopper-Pearson upper bound: the rate is below it with confidence `conf`.
pub fn clopper_pearson_upper(k: u64, n: u64, conf: f64) -> f64 {
    if n == 0 || k == n {
        return 1.0;
    }
    beta_quantile((k + 1) as f64, (n - k) as f64, conf)
}

/// One-sided Clopper-Pearson lower bound: the rate is above it with confidence `conf`.
pub fn clopper_pearson_lower(k: u64, n: u64, conf: f64) -> f64 {
    if n == 0 || k == 0 {
        return 0.0;
    }
    beta_quantile(k as f64, (n - k + 1) as f64, 1.0 - conf)
}

fn beta_quantile(a: f64, b: f64, p: f64) -> f64 {
    Beta::new(a, b).expect("shape parameters are positive").inverse_cdf(p)
}

/// P(X <= x) for X ~ Binomial(n, p).
pub fn binomial_cdf(x: u64, n: u64, p: f64) -> f64 {
    if x >= n {
        return 1.0;
    }
    Binomial::new(p, n).expect("p in [0, 1]").cdf(x)
}

/// Linear-interpolation quantile (type 7) of sorted values; NaN for an empty slice.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            let frac = h - lo as f64;
            // Infinite order statistics (diverged runs counted as +inf, or -inf in a paired
            // difference) must not give inf - inf: any weight on an infinity is that infinity.
            if frac == 0.0 || !sorted[lo].is_finite() {
                return sorted[lo];
            }
            if !sorted[hi].is_finite() {
                return sorted[hi];
            }
            sorted[lo] + frac * (sorted[hi] - sorted[lo])
        }
    }
}

/// Mean of values (+inf when one is +inf, -inf when one is -inf; NaN for none or both).
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Sample standard deviation (n - 1), two-pass; NaN for fewer than two values or an infinite one.
pub fn sample_sd(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 2 || values.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let m = mean(values);
    (values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64).sqrt()
}

/// Distribution-free two-sided confidence interval for the `p`-quantile from the order statistics
/// of `sorted` (ascending): [X_(l), X_(u)] with P(X_(l) <= xi_p <= X_(u)) >= conf. A side that the
/// sample is too small to bound is -inf or +inf.
pub fn quantile_interval(sorted: &[f64], p: f64, conf: f64) -> (f64, f64) {
    let alpha = 1.0 - conf;
    let lo = quantile_lower_bound(sorted, p, 1.0 - alpha / 2.0);
    let hi = quantile_upper_bound(sorted, p, 1.0 - alpha / 2.0);
    (lo, hi)
}

/// One-sided upper confidence bound X_(u) for the `p`-quantile: P(xi_p <= X_(u)) >= conf, with u the
/// smallest order (1-based) such that P(Binomial(n, p) <= u - 1) >= conf; +inf if none exists.
pub fn quantile_upper_bound(sorted: &[f64], p: f64, conf: f64) -> f64 {
    let n = sorted.len() as u64;
    (1..=n)
        .find(|&u| binomial_cdf(u - 1, n, p) >= conf)
        .map(|u| sorted[(u - 1) as usize])
        .unwrap_or(f64::INFINITY)
}

/// One-sided lower confidence bound X_(l) for the `p`-quantile: P(X_(l) <= xi_p) >= conf, with l the
/// largest order such that P(Binomial(n, p) <= l - 1) <= 1 - conf; -inf if none exists.
pub fn quantile_lower_bound(sorted: &[f64], p: f64, conf: f64) -> f64 {
    let n = sorted.len() as u64;
    (1..=n)
        .rev()
        .find(|&l| binomial_cdf(l - 1, n, p) <= 1.0 - conf)
        .map(|l| sorted[(l - 1) as usize])
        .unwrap_or(f64::NEG_INFINITY)
}

/// Exact two-sided McNemar test on the discordant pairs: `b` pairs where only the first member
/// failed, `c` where only the second did. Returns the p-value of H0: both fail equally often.
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    (2.0 * binomial_cdf(b.min(c), n, 0.5)).min(1.0)
}

/// Samples needed for zero failures to bound a rate below `rate` with confidence `conf`:
/// the smallest n with (1 - rate)^n <= 1 - conf (the "rule of three" generalised).
pub fn samples_for_zero_failures(rate: f64, conf: f64) -> u64 {
    ((1.0 - conf).ln() / (1.0 - rate).ln()).ceil() as u64
}

/// The smallest x in [lo, hi] where `pred` holds, for a predicate that is false and then true
/// (bisection); None when it does not hold at `hi`.
pub fn first_true(lo: u64, hi: u64, pred: impl Fn(u64) -> bool) -> Option<u64> {
    if lo > hi || !pred(hi) {
        return None;
    }
    let (mut a, mut b) = (lo, hi);
    while a < b {
        let mid = a + (b - a) / 2;
        if pred(mid) { b = mid } else { a = mid + 1 }
    }
    Some(a)
}

/// The smallest sample count n in [n0, cap] at which a projected count decides a check: the
/// count of the projected outcome is round(rate n), and the check is decided when `pass(k, n)` or
/// `fail(k, n)` holds. None when no n up to `cap` decides (or the search gives up after a few
/// thousand steps, which happens only when the rate sits within a hair of the bound).
///
/// Exact for decisions shaped like a one-sided bound on a proportion of the projected outcome:
/// `pass` holds for fewer outcomes (monotone down in k) and, at a fixed count, more draws (up in
/// n); `fail` the other way round (up in k, down in n). Clopper-Pearson bounds and the
/// beta-mixture confidence sequences both are. Each search keeps an n at or below the answer:
/// for a pass, from n to the fewest draws at which the count at n passes (the count only grows,
/// so no smaller n passes); for a fail, to the first n whose projected count reaches the
/// smallest failing count at n.
pub fn smallest_deciding_n(
    rate: f64,
    n0: u64,
    cap: u64,
    pass: impl Fn(u64, u64) -> bool,
    fail: impl Fn(u64, u64) -> bool,
) -> Option<u64> {
    const STEPS: usize = 5_000;
    let count = |n: u64| (rate * n as f64).round() as u64;
    let n0 = n0.max(1);
    if n0 > cap {
        return None;
    }
    // Fewest draws in [lo, cap] at which k outcomes pass (pass is a suffix in n).
    let fewest_passing = |k: u64, lo: u64| first_true(lo, cap, |n| pass(k, n));
    // Fewest outcomes in [lo, n] that fail at n (fail is a suffix in k).
    let fewest_failing = |n: u64, lo: u64| first_true(lo, n, |k| fail(k, n));
    // The first n whose projected count reaches k (None when the rate never gets there).
    let first_reaching = |k: u64, after: u64| {
        if rate <= 0.0 {
            return None;
        }
        let mut n = (((k as f64 - 0.5) / rate).ceil().max(1.0) as u64).max(after + 1);
        while n > after + 1 && count(n - 1) >= k {
            n -= 1;
        }
        while count(n) < k {
            n += 1;
        }
        Some(n)
    };
    let passing = {
        let mut n = n0;
        let mut found = None;
        for _ in 0..STEPS {
            let k = count(n);
            if pass(k, n) {
                found = Some(n);
                break;
            }
            match fewest_passing(k, n + 1) {
                Some(next) if next <= cap => n = next,
                _ => break,
            }
        }
        found
    };
    let failing = {
        let mut n = n0;
        let mut found = None;
        for _ in 0..STEPS {
            let k = count(n);
            if fail(k, n) {
                found = Some(n);
                break;
            }
            // No count fails at n: with every draw an outcome, the next n may.
            let next = match fewest_failing(n, k + 1) {
                Some(kf) => first_reaching(kf, n),
                None => (rate > 0.0).then_some(n + 1),
            };
            match next {
                Some(next) if next <= cap => n = next,
                _ => break,
            }
        }
        found
    };
    match (passing, failing) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// One-sided bounds at `conf` of the paired difference of divergence rates (controller −
/// baseline) = (c − b) / n, from `c` pairs where only the controller diverged, `b` where only the
/// baseline did, and `n` pairs in all. Exact and conservative: the share c / (b + c) of discordant
/// pairs and the discordant count b + c each get a Clopper-Pearson bound at (1 + conf) / 2
/// (Bonferroni), and the difference is bounded by combining them.
pub fn paired_rate_difference_bounds(c: u64, b: u64, n: u64, conf: f64) -> (f64, f64) {
    if n == 0 {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let half = (1.0 + conf) / 2.0;
    let m = b + c;
    let (pi_lo, pi_hi) = if m > 0 {
        (clopper_pearson_lower(c, m, half), clopper_pearson_upper(c, m, half))
    } else {
        (0.0, 1.0)
    };
    let m_lo = clopper_pearson_lower(m, n, half) * n as f64;
    let m_hi = clopper_pearson_upper(m, n, half) * n as f64;
    combine_rate_difference(pi_lo, pi_hi, m_lo, m_hi, n)
}

/// Bounds of (c − b) / n = (2 pi − 1) m / n from bounds [pi_lo, pi_hi] of the discordant share
/// pi = c / m and [m_lo, m_hi] of the discordant count m: each side takes the count that makes it
/// widest.
pub fn combine_rate_difference(pi_lo: f64, pi_hi: f64, m_lo: f64, m_hi: f64, n: u64) -> (f64, f64) {
    let scale = |a: f64, large: f64, small: f64| if a > 0.0 { a * large } else { a * small };
    let hi = scale(2.0 * pi_hi - 1.0, m_hi, m_lo) / n as f64;
    let lo = scale(2.0 * pi_lo - 1.0, m_lo, m_hi) / n as f64;
    (lo, hi)
}

/// The smallest number of runs whose largest order statistic bounds the q-quantile from above at
/// confidence `conf` (0 when none up to 10^7 does): fewer runs cannot bound it however they fall.
pub fn samples_to_bound_quantile(q: f64, conf: f64) -> u64 {
    (1..=10_000_000u64)
        .find(|&n| binomial_cdf(n - 1, n, q) >= conf)
        .unwrap_or(0)
}

/// The smallest sample count n in [n0, cap] at which counts projected from observed rates,
/// round(rate * n) each, satisfy `decided`; None when none does. Exact for decisions that depend on
/// the counts alone (the projected counts change only where one of them steps, and every such n is
/// visited).
pub fn smallest_projected_n(rates: &[f64], n0: u64, cap: u64, decided: impl Fn(&[u64]) -> bool) -> Option<u64> {
    let mut n = n0.max(1);
    while n <= cap {
        let counts: Vec<u64> = rates.iter().map(|r| (r * n as f64).round() as u64).collect();
        if decided(&counts) {
            return Some(n);
        }
        // round(r n) reaches k + 1 at n = (k + 0.5) / r: jump to just below the nearest such step
        // (float rounding may put it one early; the loop then advances by one).
        let next = rates
            .iter()
            .zip(&counts)
            .filter(|(r, _)| **r > 0.0)
            .map(|(r, &k)| ((k as f64 + 0.5) / r).floor() as u64)
            .min()?;
        n = next.max(n + 1);
    }
    None
}

/// Paired samples at which McNemar's exact test would reject equal failure rates at level `alpha`,
/// projecting the observed discordant rates: `b` pairs where only the first member failed and `c`
/// where only the second did, out of `n` pairs. None when the rates are equal (no sample count
/// decides) or none up to `cap` does.
pub fn samples_to_decide_mcnemar(b: u64, c: u64, n: u64, alpha: f64, cap: u64) -> Option<u64> {
    if b == c || n == 0 {
        return None;
    }
    let rates = [b as f64 / n as f64, c as f64 / n as f64];
    smallest_projected_n(&rates, n, cap, |k| mcnemar_exact(k[0], k[1]) < alpha)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smallest_projected_count_that_decides_mcnemar() {
        // 3 only-second failures in 2000 pairs, none the other way: p = 0.25. Six against none
        // give p = 2^-5 = 0.031 < 0.05; round(0.0015 n) = 6 first at n = 3667.
        assert!((mcnemar_exact(0, 3) - 0.25).abs() < 1e-12);
        assert_eq!(samples_to_decide_mcnemar(0, 3, 2000, 0.05, 10_000_000), Some(3667));
        assert!(mcnemar_exact(0, 5) > 0.05 && mcnemar_exact(0, 6) < 0.05);
        // Brute force over every n agrees on an uneven case.
        let (b, c, n) = (7u64, 19u64, 1000u64);
        let brute = (n..20_000).find(|&m| {
            let k = |x: u64| (x as f64 / n as f64 * m as f64).round() as u64;
            mcnemar_exact(k(b), k(c)) < 0.01
        });
        assert_eq!(samples_to_decide_mcnemar(b, c, n, 0.01, 20_000), brute);
        assert_eq!(samples_to_decide_mcnemar(4, 4, 100, 0.05, 1_000_000), None);
    }

    #[test]
    fn samples_needed_for_a_rate() {
        // zero failures: 299 runs bound the rate below 1% at 95%
        let pass = |k: u64, n: u64| clopper_pearson_upper(k, n, 0.95) <= 0.01;
        let fail = |k: u64, n: u64| clopper_pearson_lower(k, n, 0.95) > 0.01;
        assert_eq!(smallest_deciding_n(0.0, 10, 100_000, pass, fail), Some(299));
    }

    #[test]
    fn the_smallest_deciding_n_is_the_first_of_a_brute_force_scan() {
        // Every n from n0 on, by brute force, for rates either side of the bound; both bounds.
        let conf = 0.95;
        let mixture = confseq::BetaMixture::centred(0.1);
        type Decide = Box<dyn Fn(u64, u64) -> bool>;
        let bounds: [(Decide, Decide); 2] = [
            (
                Box::new(move |k, n| clopper_pearson_upper(k, n, conf) <= 0.1),
                Box::new(move |k, n| clopper_pearson_lower(k, n, conf) > 0.1),
            ),
            (
                Box::new(move |k, n| mixture.upper(k, n, conf) <= 0.1),
                Box::new(move |k, n| mixture.lower(k, n, conf) > 0.1),
            ),
        ];
        for (pass, fail) in &bounds {
            for (rate, n0) in [
                (0.0, 1),
                (0.02, 16),
                (0.05, 30),
                (0.0713, 64),
                (0.14, 16),
                (0.2, 40),
                (0.31, 5),
                (1.0, 1),
            ] {
                let cap = 4_000;
                let count = |n: u64| (rate * n as f64).round() as u64;
                let brute = (n0..=cap).find(|&n| pass(count(n), n) || fail(count(n), n));
                let fast = smallest_deciding_n(rate, n0, cap, pass, fail);
                assert_eq!(fast, brute, "rate {rate} from {n0}");
                assert!(brute.is_some(), "rate {rate}");
            }
            // On the bound nothing decides.
            assert_eq!(smallest_deciding_n(0.1, 10, 4_000, pass, fail), None);
        }
    }

    #[test]
    fn runs_needed_to_bound_a_quantile() {
        // the maximum of n runs bounds p95 at 95% once 1 - 0.95^n >= 0.95: n = 59
        assert_eq!(samples_to_bound_quantile(0.95, 0.95), 59);
    }

    #[test]
    fn clopper_pearson_matches_reference_values() {
        // Zero failures: the bounds have closed forms.
        let (lo, hi) = clopper_pearson(0, 299, 0.95);
        assert_eq!(lo, 0.0);
        assert!((hi - (1.0 - 0.025f64.powf(1.0 / 299.0))).abs() < 1e-12, "{hi}");
        assert!((clopper_pearson_upper(0, 299, 0.95) - (1.0 - 0.05f64.powf(1.0 / 299.0))).abs() < 1e-12);
        assert!(clopper_pearson_upper(0, 299, 0.95) < 0.01);
        assert!(clopper_pearson_upper(0, 298, 0.95) > 0.01);
        // SciPy 1.17: beta.ppf(0.025, 7, 44), beta.ppf(0.975, 8, 43)
        let (lo, hi) = clopper_pearson(7, 50, 0.95);
        assert!(
            (lo - 0.05819170034037209).abs() < 1e-12 && (hi - 0.2673960024970084).abs() < 1e-12,
            "{lo} {hi}"
        );
        // all successes
        let (lo, hi) = clopper_pearson(20, 20, 0.95);
        assert!((lo - 0.025f64.powf(1.0 / 20.0)).abs() < 1e-12 && hi == 1.0);
    }

    #[test]
    fn rule_of_three_count() {
        assert_eq!(samples_for_zero_failures(0.01, 0.95), 299);
        assert_eq!(samples_for_zero_failures(0.001, 0.95), 2995);
    }

    #[test]
    fn type7_quantiles() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&v, 0.5), 2.5);
        assert_eq!(quantile_sorted(&v, 0.0), 1.0);
        assert_eq!(quantile_sorted(&v, 1.0), 4.0);
        assert!((quantile_sorted(&v, 0.9) - 3.7).abs() < 1e-15);
    }

    #[test]
    fn order_statistic_bounds() {
        // n = 59, p = 0.95: the sample maximum bounds the 95th percentile with 95% confidence
        // (1 - 0.95^59 = 0.9515), and 58 samples are not enough.
        let v: Vec<f64> = (1..=59).map(|i| i as f64).collect();
        assert_eq!(quantile_upper_bound(&v, 0.95, 0.95), 59.0);
        assert_eq!(quantile_upper_bound(&v[..58], 0.95, 0.95), f64::INFINITY);
        // Median of 100: two-sided 95% interval [X_(40), X_(61)] (binomial quantiles).
        let v: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        assert_eq!(quantile_interval(&v, 0.5, 0.95), (40.0, 61.0));
    }

    #[test]
    fn mcnemar_reference() {
        // b = 10, c = 2: 2 * P(Bin(12, .5) <= 2) = 2 * 79/4096
        assert!((mcnemar_exact(10, 2) - 2.0 * 79.0 / 4096.0).abs() < 1e-12);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert_eq!(mcnemar_exact(5, 5), 1.0);
    }
}
