//! Statistical threshold checks on campaign results, for CI: each check is judged on a confidence
//! bound, never on a point estimate, and ends Pass, Fail or Inconclusive (the interval straddles
//! the bound). Kinds:
//!
//! - `quantile`: the q-quantile of a metric is below `max` (distribution-free order-statistic
//!   bounds; diverged runs count as +inf unless `diverged = "exclude"`);
//! - `rate`: the divergence rate is at most `max`, or the bounded rate at least `min`
//!   (Clopper-Pearson bounds), with the number of samples that would decide it;
//! - `paired`: against the baseline, the fraction of samples where the controller is lower is at
//!   least `min` (Clopper-Pearson), or the median paired difference is below `max`
//!   (order-statistic bounds), or (`test = "mcnemar"`) the paired difference of divergence rates
//!   (controller − baseline) is at most `max` (exact conditional bounds; McNemar's p reported);
//! - `regression`: a statistic (p50, p90, p95, p99, divergence_rate, bounded_rate) must not grow by
//!   more than `max_increase` (relative for quantiles, absolute for rates) beyond a stored
//!   reference summary (a previous run's `summary.parquet`).
//!
//! Bounds are one-sided at `confidence` (default 0.95): Pass needs the whole one-sided interval on
//! the right side of the bound, Fail needs it on the wrong side.

use serde::{Deserialize, Serialize};

use crate::campaign::spec::check::{CheckKind, CheckSpec, DivergedRuns, PairedTest};
use crate::results::table::SampleTable;
use crate::stats;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Pass,
    Fail,
    Inconclusive,
}

impl Verdict {
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "fail",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

/// The outcome of one check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckResult {
    pub name: String,
    pub kind: CheckKind,
    pub controller: String,
    pub metric: String,
    pub verdict: Verdict,
    pub estimate: f64,
    /// One-sided confidence bounds [low, high] at the check's confidence.
    pub low: f64,
    pub high: f64,
    pub bound: f64,
    pub n: u64,
    pub message: String,
    /// Samples that would decide an inconclusive rate check (when it can be projected).
    pub samples_needed: Option<u64>,
    pub estimate_text: String,
    pub interval_text: String,
    pub bound_text: String,
}

/// A check that cannot be evaluated (unknown controller or metric, missing bound ...).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct CheckError {
    pub path: String,
    pub message: String,
}

fn err(i: usize, field: &str, message: impl Into<String>) -> CheckError {
    CheckError {
        path: format!("check[{i}].{field}"),
        message: message.into(),
    }
}

/// Metrics a quantile, paired or regression check can name.
pub fn check_metrics() -> Vec<&'static str> {
    crate::simulation::metrics::METRIC_COLUMNS
        .iter()
        .copied()
        .filter(|m| *m != "bounded")
        .collect()
}

/// Validates checks against a campaign's controllers before anything runs.
/// `baseline` is the campaign's baseline controller (the default of paired checks).
pub fn validate(checks: &[CheckSpec], controllers: &[String], baseline: &str) -> Result<(), CheckError> {
    let metrics = check_metrics();
    for (i, c) in checks.iter().enumerate() {
        if !controllers.contains(&c.controller) {
            return Err(err(
                i,
                "controller",
                format!(
                    "{:?} is not a controller of the campaign ({})",
                    c.controller,
                    controllers.join(", ")
                ),
            ));
        }
        if let Some(b) = &c.baseline
            && !controllers.contains(b)
        {
            return Err(err(
                i,
                "baseline",
                format!("{b:?} is not a controller of the campaign ({})", controllers.join(", ")),
            ));
        }
        if c.kind == CheckKind::Paired && c.baseline.as_deref().unwrap_or(baseline) == c.controller {
            return Err(err(
                i,
                "baseline",
                format!(
                    "{:?} is the checked controller itself: a paired check compares two controllers",
                    c.controller
                ),
            ));
        }
        if !(c.confidence > 0.5 && c.confidence < 1.0) {
            return Err(err(i, "confidence", format!("{} must lie in (0.5, 1)", c.confidence)));
        }
        let metric_ok = match (c.kind, c.test) {
            (CheckKind::Rate, _) | (CheckKind::Paired, Some(PairedTest::Mcnemar)) => {
                ["divergence", "bounded"].contains(&c.metric.as_str())
            }
            (CheckKind::Regression, _) => {
                metrics.contains(&c.metric.as_str()) || ["divergence", "bounded"].contains(&c.metric.as_str())
            }
            _ => metrics.contains(&c.metric.as_str()),
        };
        if !metric_ok {
            let allowed = match c.kind {
                CheckKind::Rate => "divergence or bounded".to_string(),
                _ => metrics.join(", "),
            };
            return Err(err(
                i,
                "metric",
                format!("{:?} is not a metric this check can use ({allowed})", c.metric),
            ));
        }
        let need = |field: &str, v: Option<f64>| {
            v.ok_or_else(|| err(i, field, format!("a {:?} check needs `{field}`", c.kind)))
        };
        // A probability bound at 0 or 1 cannot fail (or cannot pass): it is a mistake.
        let probability = |field: &str, v: Option<f64>| -> Result<(), CheckError> {
            let v = need(field, v)?;
            if v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(err(i, field, format!("{v} must lie in (0, 1) for a rate")))
            }
        };
        match c.kind {
            CheckKind::Quantile => {
                let q = need("quantile", c.quantile)?;
                if !(q > 0.0 && q < 1.0) {
                    return Err(err(i, "quantile", format!("{q} must lie in (0, 1)")));
                }
                need("max", c.max)?;
            }
            CheckKind::Rate => {
                if c.metric == "divergence" {
                    probability("max", c.max)?;
                } else {
                    probability("min", c.min)?;
                }
            }
            CheckKind::Paired => match c.test.unwrap_or(PairedTest::FractionBetter) {
                PairedTest::FractionBetter => {
                    probability("min", c.min)?;
                }
                PairedTest::MedianDifference => {
                    need("max", c.max)?;
                }
                PairedTest::Mcnemar => {
                    need("max", c.max)?;
                }
            },
            CheckKind::Regression => {
                need("max_increase", c.max_increase)?;
                let stat = c.statistic.as_deref().unwrap_or("p95");
                if !["p50", "p90", "p95", "p99"].contains(&stat)
                    && !["divergence", "bounded"].contains(&c.metric.as_str())
                {
                    return Err(err(i, "statistic", format!("{stat:?}: use p50, p90, p95 or p99")));
                }
            }
        }
    }
    Ok(())
}

pub fn default_name(c: &CheckSpec) -> String {
    match c.kind {
        CheckKind::Quantile => format!(
            "{}: p{} of {} <= {}",
            c.controller,
            c.quantile.unwrap_or(0.0) * 100.0,
            c.metric,
            c.max.unwrap_or(f64::NAN)
        ),
        CheckKind::Rate if c.metric == "divergence" => {
            format!("{}: divergence rate <= {}", c.controller, c.max.unwrap_or(f64::NAN))
        }
        CheckKind::Rate => format!("{}: bounded rate >= {}", c.controller, c.min.unwrap_or(f64::NAN)),
        CheckKind::Paired => match c.test.unwrap_or(PairedTest::FractionBetter) {
            PairedTest::FractionBetter => format!(
                "{} beats the baseline on {} in >= {} of samples",
                c.controller,
                c.metric,
                c.min.unwrap_or(f64::NAN)
            ),
            PairedTest::MedianDifference => format!(
                "{}: median paired difference of {} <= {}",
                c.controller,
                c.metric,
                c.max.unwrap_or(0.0)
            ),
            PairedTest::Mcnemar => format!(
                "{}: divergence rate at most {} above the baseline's",
                c.controller,
                c.max.unwrap_or(f64::NAN)
            ),
        },
        CheckKind::Regression => format!(
            "{}: {} of {} within +{} of the reference",
            c.controller,
            c.statistic.as_deref().unwrap_or("p95"),
            c.metric,
            c.max_increase.unwrap_or(f64::NAN)
        ),
    }
}

/// Verdict of "value <= bound" given one-sided bounds [low, high] of the value.
fn at_most(low: f64, high: f64, bound: f64) -> Verdict {
    if high <= bound {
        Verdict::Pass
    } else if low > bound {
        Verdict::Fail
    } else {
        Verdict::Inconclusive
    }
}

/// Verdict of "value >= bound".
fn at_least(low: f64, high: f64, bound: f64) -> Verdict {
    if low >= bound {
        Verdict::Pass
    } else if high < bound {
        Verdict::Fail
    } else {
        Verdict::Inconclusive
    }
}

/// A sample count at which a rate with the observed frequency would be decided against `bound`
/// (doubling then bisection, up to 10^7); None if the observed rate sits on the bound. Not always
/// the smallest: with the projected count rounded, "decided" is not monotone in the sample count.
pub fn samples_to_decide(k: u64, n: u64, bound: f64, conf: f64, upper: bool) -> Option<u64> {
    let rate = if n > 0 { k as f64 / n as f64 } else { 0.0 };
    if (rate - bound).abs() < 1e-12 && k > 0 {
        return None;
    }
    let mut m = n.max(1);
    while m <= 10_000_000 {
        let kk = (rate * m as f64).round() as u64;
        let decided = if upper {
            stats::clopper_pearson_upper(kk, m, conf) <= bound || stats::clopper_pearson_lower(kk, m, conf) > bound
        } else {
            stats::clopper_pearson_lower(kk, m, conf) >= bound || stats::clopper_pearson_upper(kk, m, conf) < bound
        };
        if decided {
            // refine between m/2 and m
            let (mut lo, mut hi) = (m / 2, m);
            while lo + 1 < hi {
                let mid = (lo + hi) / 2;
                let kk = (rate * mid as f64).round() as u64;
                let ok = if upper {
                    stats::clopper_pearson_upper(kk, mid, conf) <= bound
                        || stats::clopper_pearson_lower(kk, mid, conf) > bound
                } else {
                    stats::clopper_pearson_lower(kk, mid, conf) >= bound
                        || stats::clopper_pearson_upper(kk, mid, conf) < bound
                };
                if ok { hi = mid } else { lo = mid }
            }
            return Some(hi);
        }
        m *= 2;
    }
    None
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
        (
            stats::clopper_pearson_lower(c, m, half),
            stats::clopper_pearson_upper(c, m, half),
        )
    } else {
        (0.0, 1.0)
    };
    let m_lo = stats::clopper_pearson_lower(m, n, half) * n as f64;
    let m_hi = stats::clopper_pearson_upper(m, n, half) * n as f64;
    let scale = |a: f64, large: f64, small: f64| if a > 0.0 { a * large } else { a * small };
    let hi = scale(2.0 * pi_hi - 1.0, m_hi, m_lo) / n as f64;
    let lo = scale(2.0 * pi_lo - 1.0, m_lo, m_hi) / n as f64;
    (lo, hi)
}

/// Reference statistics from a previous summary: (kind, controller, metric) -> (estimate, p-values...).
pub type Reference = polars::prelude::DataFrame;

/// The statistic a regression check compares against, when the reference summary holds it.
pub fn reference_value(reference: &Reference, controller: &str, metric: &str, statistic: &str) -> Option<f64> {
    use crate::report::figures::{f64_column, str_column};
    let kind = str_column(reference, "kind").ok()?;
    let ctrl = str_column(reference, "controller").ok()?;
    let m = str_column(reference, "metric").ok()?;
    let (k, name, col) = match metric {
        "divergence" => ("rate", "divergence_rate", "estimate"),
        "bounded" => ("rate", "bounded_rate", "estimate"),
        other => ("distribution", other, statistic),
    };
    let i = (0..kind.len()).find(|&i| kind[i] == k && ctrl[i] == controller && m[i] == name)?;
    f64_column(reference, col).ok()?.get(i).copied()
}

fn fmt(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 { "+inf".into() } else { "-inf".into() }
    } else if v.is_nan() {
        "–".into()
    } else {
        crate::report::plot::format_value(v)
    }
}

/// Evaluates checks on a samples table (all controllers, every metric the checks need).
/// `reference` is the summary regression checks compare against.
pub fn evaluate(
    checks: &[CheckSpec],
    table: &SampleTable,
    baseline: &str,
    reference: Option<&Reference>,
) -> Vec<CheckResult> {
    checks
        .iter()
        .map(|c| evaluate_one(c, table, baseline, reference))
        .collect()
}

/// Values of `c.metric` for a quantile statistic: completed runs, and diverged runs as +inf unless
/// the check excludes them; sorted.
fn quantile_values(c: &CheckSpec, t: &SampleTable, flown: &[usize]) -> Vec<f64> {
    let values = t.metric(&c.metric);
    let mut v: Vec<f64> = flown
        .iter()
        .filter_map(|&i| match (t.outcome[i], c.diverged) {
            (0, _) => Some(values[i]).filter(|x| !x.is_nan()),
            (1, DivergedRuns::Worst) => Some(f64::INFINITY),
            _ => None,
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v
}

fn diverged_text(c: &CheckSpec) -> &'static str {
    if c.diverged == DivergedRuns::Worst {
        "+inf"
    } else {
        "excluded"
    }
}

fn evaluate_one(c: &CheckSpec, t: &SampleTable, campaign_baseline: &str, reference: Option<&Reference>) -> CheckResult {
    let conf = c.confidence;
    let ci = t
        .controllers
        .iter()
        .position(|x| *x == c.controller)
        .expect("validated controller");
    let name = c.name.clone().unwrap_or_else(|| default_name(c));
    let mut r = CheckResult {
        name,
        kind: c.kind,
        controller: c.controller.clone(),
        metric: c.metric.clone(),
        verdict: Verdict::Inconclusive,
        estimate: f64::NAN,
        low: f64::NAN,
        high: f64::NAN,
        bound: f64::NAN,
        n: 0,
        message: String::new(),
        samples_needed: None,
        estimate_text: String::new(),
        interval_text: String::new(),
        bound_text: String::new(),
    };
    let flown: Vec<usize> = t.rows(ci).filter(|&i| t.outcome[i] != 2).collect();
    match c.kind {
        CheckKind::Quantile => {
            let q = c.quantile.expect("validated");
            let bound = c.max.expect("validated");
            let v = quantile_values(c, t, &flown);
            r.n = v.len() as u64;
            r.estimate = stats::quantile_sorted(&v, q);
            r.low = stats::quantile_lower_bound(&v, q, conf);
            r.high = stats::quantile_upper_bound(&v, q, conf);
            r.bound = bound;
            r.verdict = if v.is_empty() {
                Verdict::Inconclusive
            } else {
                at_most(r.low, r.high, bound)
            };
            r.bound_text = format!("<= {}", fmt(bound));
            let diverged = flown.iter().filter(|&&i| t.outcome[i] == 1).count();
            r.message = format!(
                "p{} of {} over {} runs ({} diverged, counted as {}); one-sided {:.0}% order-statistic bounds",
                q * 100.0,
                c.metric,
                r.n,
                diverged,
                diverged_text(c),
                conf * 100.0
            );
            if r.verdict == Verdict::Inconclusive && r.high.is_infinite() {
                let needed = (1..=10_000_000u64)
                    .find(|&n| stats::binomial_cdf(n - 1, n, q) >= conf)
                    .unwrap_or(0);
                if r.n < needed {
                    r.message.push_str(&format!(
                        "; at least {needed} runs are needed to bound p{} from above",
                        q * 100.0
                    ));
                } else {
                    r.message.push_str(&format!(
                        "; the order statistic that bounds p{} from above is a diverged run (+inf)",
                        q * 100.0
                    ));
                }
            }
        }
        CheckKind::Rate => {
            let n = flown.len() as u64;
            let k = if c.metric == "divergence" {
                flown.iter().filter(|&&i| t.outcome[i] == 1).count() as u64
            } else {
                flown.iter().filter(|&&i| t.bounded[i]).count() as u64
            };
            r.n = n;
            r.estimate = if n > 0 { k as f64 / n as f64 } else { f64::NAN };
            r.low = stats::clopper_pearson_lower(k, n, conf);
            r.high = stats::clopper_pearson_upper(k, n, conf);
            if c.metric == "divergence" {
                let bound = c.max.expect("validated");
                r.bound = bound;
                r.verdict = at_most(r.low, r.high, bound);
                r.bound_text = format!("<= {}", fmt(bound));
                r.message = format!(
                    "{k} of {n} runs diverged; one-sided {:.0}% Clopper-Pearson bounds",
                    conf * 100.0
                );
                if r.verdict == Verdict::Inconclusive {
                    r.samples_needed = samples_to_decide(k, n, bound, conf, true);
                    r.message.push_str(&format!(
                        "; zero divergences in {} runs would bound the rate below {}",
                        stats::samples_for_zero_failures(bound, conf),
                        fmt(bound)
                    ));
                    if let Some(m) = r.samples_needed {
                        r.message
                            .push_str(&format!("; at the observed rate about {m} runs would decide"));
                    }
                }
            } else {
                let bound = c.min.expect("validated");
                r.bound = bound;
                r.verdict = at_least(r.low, r.high, bound);
                r.bound_text = format!(">= {}", fmt(bound));
                r.message = format!(
                    "{k} of {n} runs bounded; one-sided {:.0}% Clopper-Pearson bounds",
                    conf * 100.0
                );
                if r.verdict == Verdict::Inconclusive {
                    r.samples_needed = samples_to_decide(k, n, bound, conf, false);
                    if let Some(m) = r.samples_needed {
                        r.message
                            .push_str(&format!("; at the observed rate about {m} runs would decide"));
                    }
                }
            }
        }
        CheckKind::Paired => {
            let base = c.baseline.as_deref().unwrap_or(campaign_baseline);
            let bi = t
                .controllers
                .iter()
                .position(|x| x == base)
                .expect("validated baseline");
            let rows_c = t.row_by_sample(ci);
            let rows_b = t.row_by_sample(bi);
            match c.test.unwrap_or(PairedTest::FractionBetter) {
                PairedTest::Mcnemar => {
                    // The event compared: divergence, or (metric = "bounded") not ending bounded.
                    let event = |i: usize| {
                        if c.metric == "divergence" {
                            t.outcome[i] == 1
                        } else {
                            !t.bounded[i]
                        }
                    };
                    let event_name = if c.metric == "divergence" {
                        "divergence"
                    } else {
                        "unbounded"
                    };
                    let (mut only_base, mut only_ctrl, mut pairs) = (0u64, 0u64, 0u64);
                    for (x, b) in rows_c.iter().zip(&rows_b) {
                        if let (Some(x), Some(b)) = (x, b) {
                            if t.outcome[*x] == 2 || t.outcome[*b] == 2 {
                                continue;
                            }
                            pairs += 1;
                            match (event(*b), event(*x)) {
                                (true, false) => only_base += 1,
                                (false, true) => only_ctrl += 1,
                                _ => {}
                            }
                        }
                    }
                    let bound = c.max.expect("validated");
                    let (lo, hi) = paired_rate_difference_bounds(only_ctrl, only_base, pairs, conf);
                    r.n = pairs;
                    r.estimate = if pairs > 0 {
                        (only_ctrl as f64 - only_base as f64) / pairs as f64
                    } else {
                        f64::NAN
                    };
                    r.low = lo;
                    r.high = hi;
                    r.bound = bound;
                    r.verdict = if pairs == 0 {
                        Verdict::Inconclusive
                    } else {
                        at_most(lo, hi, bound)
                    };
                    r.bound_text = format!("<= {}", fmt(bound));
                    r.message = format!(
                        "{event_name}-rate difference {} − {base} over {pairs} paired runs: only {base} {event_name} {only_base}, only {} {event_name} {only_ctrl} (two-sided exact McNemar p = {}); one-sided {:.0}% bounds, conditional Clopper-Pearson on the discordant pairs with the discordant count bounded too",
                        c.controller,
                        c.controller,
                        fmt(stats::mcnemar_exact(only_base, only_ctrl)),
                        conf * 100.0
                    );
                }
                test => {
                    let values = t.metric(&c.metric);
                    let mut diffs: Vec<f64> = rows_c
                        .iter()
                        .zip(&rows_b)
                        .filter_map(|(x, b)| match (x, b) {
                            (Some(x), Some(b)) if t.outcome[*x] == 0 && t.outcome[*b] == 0 => {
                                Some(values[*x] - values[*b]).filter(|d| d.is_finite())
                            }
                            _ => None,
                        })
                        .collect();
                    diffs.sort_by(f64::total_cmp);
                    let n = diffs.len() as u64;
                    r.n = n;
                    if test == PairedTest::FractionBetter {
                        let k = diffs.iter().filter(|d| **d < 0.0).count() as u64;
                        let bound = c.min.expect("validated");
                        r.estimate = if n > 0 { k as f64 / n as f64 } else { f64::NAN };
                        r.low = stats::clopper_pearson_lower(k, n, conf);
                        r.high = stats::clopper_pearson_upper(k, n, conf);
                        r.bound = bound;
                        r.verdict = at_least(r.low, r.high, bound);
                        r.bound_text = format!(">= {}", fmt(bound));
                        r.message = format!(
                            "{} lower than {base} in {k} of {n} samples both completed; one-sided {:.0}% Clopper-Pearson bounds",
                            c.controller,
                            conf * 100.0
                        );
                        if r.verdict == Verdict::Inconclusive {
                            r.samples_needed = samples_to_decide(k, n, bound, conf, false);
                        }
                    } else {
                        let bound = c.max.expect("validated");
                        r.estimate = stats::quantile_sorted(&diffs, 0.5);
                        r.low = stats::quantile_lower_bound(&diffs, 0.5, conf);
                        r.high = stats::quantile_upper_bound(&diffs, 0.5, conf);
                        r.bound = bound;
                        r.verdict = if n == 0 {
                            Verdict::Inconclusive
                        } else {
                            at_most(r.low, r.high, bound)
                        };
                        r.bound_text = format!("<= {}", fmt(bound));
                        r.message = format!(
                            "median of {} − {base} over {n} samples both completed; one-sided {:.0}% order-statistic bounds",
                            c.controller,
                            conf * 100.0
                        );
                    }
                }
            }
        }
        CheckKind::Regression => {
            let stat = c.statistic.clone().unwrap_or_else(|| "p95".into());
            let inc = c.max_increase.expect("validated");
            let Some(old) = reference.and_then(|rf| reference_value(rf, &c.controller, &c.metric, &stat)) else {
                r.verdict = Verdict::Inconclusive;
                r.message = format!(
                    "the reference summary has no {stat} of {} for {}",
                    c.metric, c.controller
                );
                return r;
            };
            if c.metric == "divergence" || c.metric == "bounded" {
                let n = flown.len() as u64;
                let k = if c.metric == "divergence" {
                    flown.iter().filter(|&&i| t.outcome[i] == 1).count() as u64
                } else {
                    flown.iter().filter(|&&i| t.bounded[i]).count() as u64
                };
                r.n = n;
                r.estimate = if n > 0 { k as f64 / n as f64 } else { f64::NAN };
                r.low = stats::clopper_pearson_lower(k, n, conf);
                r.high = stats::clopper_pearson_upper(k, n, conf);
                if c.metric == "divergence" {
                    r.bound = old + inc;
                    r.verdict = at_most(r.low, r.high, r.bound);
                    r.bound_text = format!("<= {} (reference {} + {})", fmt(r.bound), fmt(old), fmt(inc));
                } else {
                    r.bound = old - inc;
                    r.verdict = at_least(r.low, r.high, r.bound);
                    r.bound_text = format!(">= {} (reference {} - {})", fmt(r.bound), fmt(old), fmt(inc));
                }
                r.message = format!(
                    "{} rate now {k} of {n}; one-sided {:.0}% Clopper-Pearson bounds",
                    c.metric,
                    conf * 100.0
                );
            } else {
                let q = stat.trim_start_matches('p').parse::<f64>().unwrap_or(95.0) / 100.0;
                let v = quantile_values(c, t, &flown);
                r.n = v.len() as u64;
                r.estimate = stats::quantile_sorted(&v, q);
                r.low = stats::quantile_lower_bound(&v, q, conf);
                r.high = stats::quantile_upper_bound(&v, q, conf);
                r.bound = old * (1.0 + inc);
                r.verdict = if v.is_empty() {
                    Verdict::Inconclusive
                } else {
                    at_most(r.low, r.high, r.bound)
                };
                r.bound_text = format!("<= {} (reference {} + {}%)", fmt(r.bound), fmt(old), inc * 100.0);
                r.message = format!(
                    "{stat} of {} over {} runs (diverged {}) against the reference; one-sided {:.0}% order-statistic bounds",
                    c.metric,
                    r.n,
                    diverged_text(c),
                    conf * 100.0
                );
            }
        }
    }
    if r.estimate_text.is_empty() {
        r.estimate_text = fmt(r.estimate);
    }
    if r.interval_text.is_empty() {
        r.interval_text = format!("[{}, {}]", fmt(r.low), fmt(r.high));
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_from_bounds() {
        assert_eq!(at_most(0.1, 0.2, 0.3), Verdict::Pass);
        assert_eq!(at_most(0.31, 0.5, 0.3), Verdict::Fail);
        assert_eq!(at_most(0.2, 0.4, 0.3), Verdict::Inconclusive);
        assert_eq!(at_least(0.91, 0.99, 0.9), Verdict::Pass);
        assert_eq!(at_least(0.5, 0.89, 0.9), Verdict::Fail);
    }

    #[test]
    fn samples_needed_for_a_rate() {
        // zero failures: 299 runs bound the rate below 1% at 95%
        assert_eq!(samples_to_decide(0, 10, 0.01, 0.95, true), Some(299));
    }
}
