//! The verdict of a campaign: for each controller against the baseline, what the summary's
//! intervals support, in sentences. Tracking is compared on the paired RMSE of each channel with
//! diverged runs counted as worst (so a controller cannot win by diverging); divergence on the
//! paired outcomes (McNemar). A claim is made only when its interval excludes "no difference":
//! otherwise the sentence says the two are not distinguishable and, for divergence, how many
//! samples would decide at the observed rates.

use serde::Serialize;

use super::format::{bound, sig3};
use super::summary::{CONFIDENCE, McNemarRow, PairedRow, RateEvent, Scope, Summary};
use super::table::SampleTable;
use crate::model::parameters;
use crate::simulation::metrics::Metric;
use crate::stats;

/// What the intervals support.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Call {
    Better,
    Worse,
    /// A difference smaller than the minimum relevant difference (certain or not), or an
    /// interval that lies within it.
    NoPracticalDifference,
    /// The intervals include no difference and reach beyond the minimum relevant difference.
    NotDistinguishable,
}

impl Call {
    pub fn as_str(self) -> &'static str {
        match self {
            Call::Better => "better",
            Call::Worse => "worse",
            Call::NoPracticalDifference => "no_practical_difference",
            Call::NotDistinguishable => "not_distinguishable",
        }
    }
}

/// The 95th percentiles of a channel's RMSE when they rank the two the other way from the median
/// difference, each with its distribution-free interval (diverged runs count as +inf).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tail {
    pub p95: f64,
    pub p95_ci: (f64, f64),
    pub p95_baseline: f64,
    pub p95_baseline_ci: (f64, f64),
    pub sentence: String,
}

/// Which side of a threshold a group of vehicles lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    AtLeast,
    AtMost,
}

impl Side {
    pub fn as_str(self) -> &'static str {
        match self {
            Side::AtLeast => "at_least",
            Side::AtMost => "at_most",
        }
    }

    fn symbol(self) -> &'static str {
        match self {
            Side::AtLeast => "≥",
            Side::AtMost => "≤",
        }
    }
}

/// A group of vehicles (one sampled parameter on one side of a threshold) where the paired
/// comparison goes the other way from the whole campaign's median, significantly after a
/// Bonferroni correction over every group tried.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reversal {
    /// The parameter's column in `samples.parquet`.
    pub column: String,
    /// Its key in the campaign file and unit.
    pub key: String,
    pub unit: String,
    pub side: Side,
    pub threshold: f64,
    /// Vehicles in the group, and their share of the campaign's.
    pub n: u64,
    pub share: f64,
    /// Share of the group's decided pairs that go the other way, with its interval.
    pub fraction: f64,
    pub fraction_ci: (f64, f64),
    /// The controller's divergences in the group, and in the campaign.
    pub diverged_here: u64,
    pub diverged: u64,
    pub sentence: String,
}

/// One tracking channel of a controller against the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Channel {
    /// `z`, `φ`, ...
    pub channel: &'static str,
    #[serde(skip)]
    pub metric: Metric,
    pub call: Call,
    /// Samples both flew.
    pub n: u64,
    pub fraction_better: Option<f64>,
    pub fraction_ci: (f64, f64),
    /// Median of controller − baseline (diverged runs as worst) with its interval.
    pub median: Option<f64>,
    pub median_ci: [Option<f64>; 2],
    /// The median difference and its interval as a share of the baseline's median RMSE (none where
    /// that median is 0 or infinite).
    pub relative: Option<f64>,
    pub relative_ci: [Option<f64>; 2],
    pub tail: Option<Tail>,
    pub reversal: Option<Reversal>,
    pub sentence: String,
}

/// Divergence of a controller against the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Divergence {
    pub call: Call,
    pub rate: Option<f64>,
    pub rate_baseline: Option<f64>,
    pub pairs: u64,
    pub p_value: f64,
    /// More samples that would decide at the observed rates, when not distinguishable.
    pub more_samples: Option<u64>,
    pub sentence: String,
}

/// What the controller's tracking costs: how busy its motor commands are and how often they
/// saturate, over the completed runs of each.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cost {
    /// Median thrust command variation (N/s) of the controller and of the baseline.
    pub variation: f64,
    pub variation_baseline: f64,
    /// Mean share of the time any motor command was clipped.
    pub saturation: f64,
    pub saturation_baseline: f64,
    /// Completed runs of each.
    pub n: u64,
    pub n_baseline: u64,
    pub sentence: String,
}

/// A controller's verdict against the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerVerdict {
    pub controller: String,
    pub baseline: String,
    pub minimum_relevant_difference: f64,
    pub channels: Vec<Channel>,
    pub divergence: Divergence,
    pub cost: Option<Cost>,
    /// The headline: channels better and worse, divergence and cost.
    pub headline: String,
}

impl ControllerVerdict {
    /// Every sentence in reading order (the headline first).
    pub fn sentences(&self) -> Vec<String> {
        let mut out = vec![self.headline.clone()];
        for c in &self.channels {
            out.push(c.sentence.clone());
            out.extend(c.tail.iter().map(|t| t.sentence.clone()));
            out.extend(c.reversal.iter().map(|r| r.sentence.clone()));
        }
        out.push(self.divergence.sentence.clone());
        out.extend(self.cost.iter().map(|c| c.sentence.clone()));
        out
    }
}

/// Most samples a projection may ask for.
const PROJECTION_CAP: u64 = 100_000_000;

/// Fewest decided pairs a group must hold to be tried for a reversal.
const MIN_GROUP: u64 = 20;

/// The quantiles of a parameter that bound the groups tried: its lowest and highest 10%, 25%
/// and 50%.
const GROUPS: [(Side, f64); 6] = [
    (Side::AtMost, 0.1),
    (Side::AtMost, 0.25),
    (Side::AtMost, 0.5),
    (Side::AtLeast, 0.5),
    (Side::AtLeast, 0.75),
    (Side::AtLeast, 0.9),
];

/// The verdict of every controller but the baseline, in campaign order: from the summary (all
/// samples) and the table (tails, reversals and cost, over the samples it holds).
pub fn verdicts(
    summary: &Summary,
    table: &SampleTable,
    baseline: &str,
    minimum_relevant_difference: f64,
) -> Vec<ControllerVerdict> {
    table
        .controllers
        .iter()
        .filter(|c| c.as_str() != baseline)
        .filter_map(|c| verdict(summary, table, c, baseline, minimum_relevant_difference))
        .collect()
}

fn verdict(
    summary: &Summary,
    table: &SampleTable,
    controller: &str,
    baseline: &str,
    mrd: f64,
) -> Option<ControllerVerdict> {
    let pair = table.controller_index(controller).zip(table.controller_index(baseline));
    // Bonferroni over every group of every channel.
    let tries = (GROUPS.len() * table.parameters.len() * Metric::RMSE.len()).max(1);
    let channels: Vec<Channel> = Metric::RMSE
        .iter()
        .filter_map(|(m, channel, unit)| {
            let p = summary.paired(controller, *m, Scope::DivergedAsWorst)?;
            let base_median = summary
                .distribution(baseline, *m, Scope::DivergedAsWorst)
                .and_then(|d| d.stats.p50);
            let mut ch = tracking(p, channel, unit, base_median, mrd);
            if let Some((c, b)) = pair {
                ch.tail = tail(table, c, b, &ch, mrd);
                ch.reversal = reversal(table, c, b, &ch, tries);
            }
            Some(ch)
        })
        .collect();
    let divergence = divergence(summary, summary.mcnemar(controller)?, controller, baseline);
    let cost = pair.and_then(|(c, b)| cost(table, c, b));
    let names = |call: Call| -> Vec<String> {
        channels
            .iter()
            .filter(|c| c.call == call)
            .map(|c| match (call, c.relative) {
                (Call::Better | Call::Worse, Some(r)) => format!("{} ({})", c.channel, signed_percent(r)),
                _ => c.channel.to_string(),
            })
            .collect()
    };
    let mut parts = Vec::new();
    for (call, text) in [
        (Call::Better, "tracks {} better"),
        (Call::Worse, "tracks {} worse"),
        (Call::NoPracticalDifference, "no practical difference in {}"),
        (Call::NotDistinguishable, "{} not distinguishable"),
    ] {
        let n = names(call);
        if !n.is_empty() {
            parts.push(text.replace("{}", &n.join(", ")));
        }
    }
    let tails: Vec<&str> = channels
        .iter()
        .filter(|c| c.tail.is_some())
        .map(|c| c.channel)
        .collect();
    if !tails.is_empty() {
        parts.push(format!("its p95 ranks the other way in {}", tails.join(", ")));
    }
    parts.push(match divergence.call {
        Call::Better => "diverges less often".to_string(),
        Call::Worse => "diverges more often".to_string(),
        _ => "divergence not distinguishable".to_string(),
    });
    if let Some(c) = &cost {
        parts.push(format!(
            "motor commands {}",
            ratio_words(c.variation, c.variation_baseline)
        ));
    }
    Some(ControllerVerdict {
        controller: controller.into(),
        baseline: baseline.into(),
        minimum_relevant_difference: mrd,
        headline: format!("{controller} against {baseline}: {}.", parts.join("; ")),
        channels,
        divergence,
        cost,
    })
}

/// A percentage with its interval: `89% [88, 91]`.
fn percent(est: f64, lo: f64, hi: f64) -> String {
    let digits = if (lo - hi).abs() < 0.02 || !(0.02..=0.98).contains(&est) {
        1
    } else {
        0
    };
    format!(
        "{:.d$}% [{:.d$}, {:.d$}]",
        100.0 * est,
        100.0 * lo,
        100.0 * hi,
        d = digits
    )
}

/// A signed share as a percentage with two significant digits: `−11%`, `+2.9%`, `+0.012%`.
fn signed_percent(v: f64) -> String {
    if !v.is_finite() {
        return signed(v);
    }
    let p = 100.0 * v;
    let digits = if p.abs() >= 10.0 || p == 0.0 {
        0
    } else {
        (1 - p.abs().log10().floor() as i32).max(0) as usize
    };
    let text = format!("{:.digits$}%", p.abs());
    if p > 0.0 {
        format!("+{text}")
    } else if p < 0.0 {
        format!("−{text}")
    } else {
        text
    }
}

/// A signed difference for a sentence: `-0.009`, `+0.02`, `+∞` (where diverged runs decide).
fn signed(v: f64) -> String {
    match v {
        f64::INFINITY => "+∞".into(),
        f64::NEG_INFINITY => "−∞".into(),
        v if v > 0.0 => format!("+{}", bound(v)),
        v => bound(v),
    }
}

/// A value for a sentence, `∞` for an infinite one.
fn value(v: f64) -> String {
    if v == f64::INFINITY { "∞".into() } else { sig3(v) }
}

/// `8.0 times as busy`, `as busy`, `0.50 times as busy`.
fn ratio_words(mine: f64, theirs: f64) -> String {
    let r = mine / theirs;
    if !r.is_finite() {
        "vary without a finite ratio to the baseline's".into()
    } else if (r - 1.0).abs() < 0.05 {
        "as busy as the baseline's".into()
    } else {
        format!("{} times as busy", sig2(r))
    }
}

/// Two significant digits.
fn sig2(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return value(v);
    }
    let mag = v.abs().log10().floor() as i32;
    let decimals = (1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

fn tracking(p: &PairedRow, channel: &'static str, unit: &str, base_median: Option<f64>, mrd: f64) -> Channel {
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let (frac, median) = (nan(p.fraction_better), nan(p.median));
    let (m_lo, m_hi) = (nan(p.median_ci[0]), nan(p.median_ci[1]));
    let scale = base_median.filter(|b| b.is_finite() && *b > 0.0);
    // An infinite difference (diverged runs decide the median) has no share to state.
    let rel = |v: Option<f64>| scale.zip(v).map(|(b, v)| v / b).filter(|r| r.is_finite());
    let (relative, relative_ci) = (rel(p.median), [rel(p.median_ci[0]), rel(p.median_ci[1])]);
    // Without a finite scale (the baseline's median diverged) any certain difference matters.
    let practical = relative.is_none_or(|r| r.abs() >= mrd);
    let within = matches!(relative_ci, [Some(lo), Some(hi)] if lo > -mrd && hi < mrd);
    let better = p.ci_low > 0.5 && m_hi < 0.0;
    let worse = p.ci_high < 0.5 && m_lo > 0.0;
    let call = if p.n == 0 {
        Call::NotDistinguishable
    } else if better && practical {
        Call::Better
    } else if worse && practical {
        Call::Worse
    } else if better || worse || within {
        Call::NoPracticalDifference
    } else {
        Call::NotDistinguishable
    };
    let share = match (relative, relative_ci) {
        (Some(r), [Some(lo), Some(hi)]) => format!(
            ", {} [{}, {}] of {}'s median",
            signed_percent(r),
            signed_percent(lo),
            signed_percent(hi),
            p.baseline
        ),
        _ => String::new(),
    };
    let evidence = format!(
        "lower RMSE in {} of {} vehicles, median difference {} {unit} [{}, {}]{share}",
        percent(frac, p.ci_low, p.ci_high),
        p.n,
        signed(median),
        signed(m_lo),
        signed(m_hi)
    );
    let threshold = format!("{}%", round2(100.0 * mrd));
    let (c, b) = (&p.controller, &p.baseline);
    let sentence = match call {
        Call::Better => format!("{c} tracks {channel} better than {b}: {evidence}"),
        Call::Worse => format!("{c} tracks {channel} worse than {b}: {evidence}"),
        Call::NotDistinguishable if p.n == 0 => format!("{c} and {b}: no vehicle both flew"),
        Call::NoPracticalDifference if better || worse => format!(
            "no practical difference in {channel}: {c} tracks it {} than {b}, but by less than the minimum relevant difference ({threshold} of {b}'s median); {evidence}",
            if better { "better" } else { "worse" }
        ),
        Call::NoPracticalDifference => format!(
            "no practical difference in {channel}: the interval lies within the minimum relevant difference ({threshold} of {b}'s median); {evidence}"
        ),
        Call::NotDistinguishable => format!("{c} and {b} track {channel} alike within the intervals: {evidence}"),
    };
    Channel {
        channel,
        metric: p.metric,
        call,
        n: p.n,
        fraction_better: p.fraction_better,
        fraction_ci: (p.ci_low, p.ci_high),
        median: p.median,
        median_ci: p.median_ci,
        relative,
        relative_ci,
        tail: None,
        reversal: None,
        sentence,
    }
}

/// The sorted values of a channel of controller `c` over its flown runs (diverged as +inf).
fn sorted_values(t: &SampleTable, c: usize, m: Metric) -> Vec<f64> {
    let mut v: Vec<f64> = t.flown_rows(c).filter_map(|i| t.value_or_worst(m, i)).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// The tail sentence, when the p95s rank the two the other way from the median difference by at
/// least the minimum relevant difference.
fn tail(t: &SampleTable, c: usize, b: usize, ch: &Channel, mrd: f64) -> Option<Tail> {
    let (mine, theirs) = (sorted_values(t, c, ch.metric), sorted_values(t, b, ch.metric));
    if mine.is_empty() || theirs.is_empty() {
        return None;
    }
    let q = |v: &[f64]| stats::quantile_sorted(v, 0.95);
    let (p95, p95_baseline) = (q(&mine), q(&theirs));
    if p95 == p95_baseline {
        return None;
    }
    let tail_sign = if p95 > p95_baseline { 1.0 } else { -1.0 };
    let median_sign = ch
        .median
        .map(f64::signum)
        .filter(|s| *s != 0.0 && ch.median != Some(0.0));
    if median_sign == Some(tail_sign) {
        return None;
    }
    let relative = (p95 - p95_baseline) / p95_baseline;
    if relative.is_finite() && relative.abs() < mrd.max(f64::MIN_POSITIVE) {
        return None;
    }
    let (ci, ci_baseline) = (
        stats::quantile_interval(&mine, 0.95, CONFIDENCE),
        stats::quantile_interval(&theirs, 0.95, CONFIDENCE),
    );
    let unit = ch.metric.def().unit;
    let (cn, bn) = (&t.controllers[c], &t.controllers[b]);
    let lead = match median_sign {
        Some(_) => "but its tail ranks the other way",
        None => "its tail differs",
    };
    let change = if relative.is_finite() {
        format!(" ({})", signed_percent(relative))
    } else {
        String::new()
    };
    let sentence = format!(
        "{lead}: {cn}'s p95 {} RMSE is {} {unit} [{}, {}] against {bn}'s {} [{}, {}]{change}: {cn} is {} in the worst 5% of vehicles",
        ch.channel,
        value(p95),
        value(ci.0),
        value(ci.1),
        value(p95_baseline),
        value(ci_baseline.0),
        value(ci_baseline.1),
        if tail_sign > 0.0 { "worse" } else { "better" }
    );
    Some(Tail {
        p95,
        p95_ci: ci,
        p95_baseline,
        p95_baseline_ci: ci_baseline,
        sentence,
    })
}

/// `v` rounded to two significant digits.
fn round2(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(1 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}

/// The widest group of vehicles where the comparison reverses significantly at the verdict's
/// confidence over `tries` groups (Bonferroni), if any.
fn reversal(t: &SampleTable, c: usize, b: usize, ch: &Channel, tries: usize) -> Option<Reversal> {
    let overall = ch.median.filter(|m| *m != 0.0 && !m.is_nan())?.signum();
    let (rows_c, rows_b) = (t.row_by_sample(c), t.row_by_sample(b));
    // Per sample: +1 where the pair goes the other way from the whole, -1 where it agrees, 0 tie.
    let against: Vec<i8> = rows_c
        .iter()
        .zip(&rows_b)
        .map(|(rc, rb)| {
            let v = |r: &Option<usize>| r.and_then(|i| t.value_or_worst(ch.metric, i));
            match (v(rc), v(rb)) {
                (Some(x), Some(y)) if x != y => {
                    let d = if x > y { 1.0 } else { -1.0 };
                    if d == overall { -1 } else { 1 }
                }
                _ => 0,
            }
        })
        .collect();
    let diverged: Vec<bool> = rows_c
        .iter()
        .map(|r| r.is_some_and(|i| t.outcome[i].is_diverged()))
        .collect();
    let total_diverged = diverged.iter().filter(|d| **d).count() as u64;
    let vehicles = rows_c
        .iter()
        .zip(&rows_b)
        .filter(|(x, y)| x.is_some() && y.is_some())
        .count() as u64;
    let alpha = (1.0 - CONFIDENCE) / tries as f64;
    let mut best: Option<(f64, Reversal)> = None;
    for (column, values) in &t.parameters {
        let x = t.parameter_by_sample(values);
        let mut sorted: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
        sorted.sort_by(f64::total_cmp);
        if sorted.is_empty() {
            continue;
        }
        for (side, q) in GROUPS {
            let threshold = round2(stats::quantile_sorted(&sorted, q));
            let inside = |v: f64| match side {
                Side::AtLeast => v >= threshold,
                Side::AtMost => v <= threshold,
            };
            let (mut n, mut k, mut m, mut here) = (0u64, 0u64, 0u64, 0u64);
            for s in 0..x.len() {
                if !x[s].is_finite() || !inside(x[s]) || rows_c[s].is_none() || rows_b[s].is_none() {
                    continue;
                }
                n += 1;
                here += diverged[s] as u64;
                match against[s] {
                    1 => (k, m) = (k + 1, m + 1),
                    -1 => m += 1,
                    _ => {}
                }
            }
            if m < MIN_GROUP || n == vehicles || 2 * k <= m {
                continue;
            }
            // P(X >= k) for X ~ Binomial(m, 1/2), by symmetry without cancellation.
            let p = stats::binomial_cdf(m - k, m, 0.5);
            // The widest group that reverses says how far the reversal reaches.
            if p >= alpha || best.as_ref().is_some_and(|(bp, r)| n < r.n || (n == r.n && p >= *bp)) {
                continue;
            }
            let def = parameters::by_column(column);
            let (lo, hi) = stats::clopper_pearson(k, m, CONFIDENCE);
            let r = Reversal {
                column: column.clone(),
                key: def.map(|d| d.key).unwrap_or(column).to_string(),
                unit: def.map(|d| d.unit).unwrap_or("").to_string(),
                side,
                threshold,
                n,
                share: n as f64 / vehicles as f64,
                fraction: k as f64 / m as f64,
                fraction_ci: (lo, hi),
                diverged_here: here,
                diverged: total_diverged,
                sentence: String::new(),
            };
            best = Some((p, r));
        }
    }
    let (_, mut r) = best?;
    let (cn, bn) = (&t.controllers[c], &t.controllers[b]);
    let unit = if r.unit.is_empty() || r.unit == "1" {
        String::new()
    } else {
        format!(" {}", r.unit)
    };
    r.sentence = format!(
        "where it reverses: with {} {} {}{unit} ({} vehicles, {:.0}% of them), {cn} tracks {} {} than {bn} in {} of the decided pairs{}",
        r.key,
        r.side.symbol(),
        r.threshold,
        r.n,
        100.0 * r.share,
        ch.channel,
        if overall < 0.0 { "worse" } else { "better" },
        percent(r.fraction, r.fraction_ci.0, r.fraction_ci.1),
        match r.diverged {
            0 => String::new(),
            d => format!("; {} of its {d} divergences are there", r.diverged_here),
        }
    );
    Some(r)
}

/// Busy commands and saturation over the completed runs of each, when both completed any.
fn cost(t: &SampleTable, c: usize, b: usize) -> Option<Cost> {
    let completed = |k: usize, m: Metric| -> Vec<f64> {
        let mut v: Vec<f64> = t.rows(k).filter_map(|i| t.completed_value(m, i)).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    if !t.metrics.iter().any(|(m, _)| *m == Metric::ThrustCmdVariation)
        || !t.metrics.iter().any(|(m, _)| *m == Metric::SaturationFraction)
    {
        return None;
    }
    let (var_c, var_b) = (
        completed(c, Metric::ThrustCmdVariation),
        completed(b, Metric::ThrustCmdVariation),
    );
    let (sat_c, sat_b) = (
        completed(c, Metric::SaturationFraction),
        completed(b, Metric::SaturationFraction),
    );
    if var_c.is_empty() || var_b.is_empty() {
        return None;
    }
    let median = |v: &[f64]| stats::quantile_sorted(v, 0.5);
    let (variation, variation_baseline) = (median(&var_c), median(&var_b));
    let (saturation, saturation_baseline) = (stats::mean(&sat_c), stats::mean(&sat_b));
    let (cn, bn) = (&t.controllers[c], &t.controllers[b]);
    let sentence = format!(
        "cost: {cn}'s motor commands are {} (median thrust command variation {} against {} N/s), and saturate {:.2}% of the time against {:.2}% (mean), over {} and {} completed runs",
        ratio_words(variation, variation_baseline).replace("the baseline's", &format!("{bn}'s")),
        sig3(variation),
        sig3(variation_baseline),
        100.0 * saturation,
        100.0 * saturation_baseline,
        var_c.len(),
        var_b.len()
    );
    Some(Cost {
        variation,
        variation_baseline,
        saturation,
        saturation_baseline,
        n: var_c.len() as u64,
        n_baseline: var_b.len() as u64,
        sentence,
    })
}

fn divergence(summary: &Summary, m: &McNemarRow, controller: &str, baseline: &str) -> Divergence {
    let rate = |c: &str| summary.rate(c, RateEvent::Divergence);
    let (mine, theirs) = (rate(controller), rate(baseline));
    let describe = |r: Option<&super::summary::RateRow>| {
        r.map(|r| {
            format!(
                "{} of {} ({})",
                r.successes,
                r.n,
                percent(r.estimate, r.ci_low, r.ci_high)
            )
        })
        .unwrap_or_else(|| "–".into())
    };
    let (only_c, only_b) = (m.only_controller(), m.only_baseline);
    let alpha = 1.0 - CONFIDENCE;
    let significant = m.p_value < alpha;
    let call = match (significant, only_c > only_b) {
        (true, true) => Call::Worse,
        (true, false) => Call::Better,
        (false, _) => Call::NotDistinguishable,
    };
    let p = match format_p(m.p_value) {
        p if p.starts_with('<') => p,
        p => format!("= {p}"),
    };
    let more_samples = (call == Call::NotDistinguishable)
        .then(|| stats::samples_to_decide_mcnemar(only_b, only_c, m.pairs, alpha, PROJECTION_CAP))
        .flatten()
        .map(|n| n - m.pairs);
    let head = format!(
        "{controller} diverged in {}, {baseline} in {}",
        describe(mine),
        describe(theirs)
    );
    let sentence = match call {
        Call::Worse => format!(
            "{head}: {controller} diverged alone in {only_c} vehicles, {baseline} alone in {only_b} (McNemar p {p}): {controller} diverges more often"
        ),
        Call::Better => format!(
            "{head}: {controller} diverged alone in {only_c} vehicles, {baseline} alone in {only_b} (McNemar p {p}): {controller} diverges less often"
        ),
        _ if mine.is_some_and(|r| r.successes == 0) && theirs.is_some_and(|r| r.successes == 0) => {
            format!("neither diverged: {head}")
        }
        _ if only_c == 0 && only_b == 0 => {
            format!("{head}, always in the same vehicles")
        }
        _ => format!(
            "{head}: {controller} diverged alone in {only_c} vehicles, {baseline} alone in {only_b} (McNemar p {p}: not distinguishable at this sample size; {})",
            match more_samples {
                Some(k) => format!("about {} more samples would decide at these rates", group(k)),
                None => "no sample count would decide at these rates".to_string(),
            }
        ),
    };
    Divergence {
        call,
        rate: mine.map(|r| r.estimate),
        rate_baseline: theirs.map(|r| r.estimate),
        pairs: m.pairs,
        p_value: m.p_value,
        more_samples,
        sentence,
    }
}

/// `verdict.parquet`: one row per claim of each controller against the baseline: each tracking
/// channel (`claim` the RMSE column), divergence (`divergence_rate`) and cost
/// (`thrust_cmd_variation_n_per_s`, `saturation_fraction`); columns that do not apply are null.
pub fn to_frame(verdicts: &[ControllerVerdict]) -> polars::prelude::PolarsResult<polars::prelude::DataFrame> {
    use polars::prelude::*;
    #[derive(Default)]
    struct Rows {
        controller: Vec<String>,
        baseline: Vec<String>,
        claim: Vec<&'static str>,
        call: Vec<Option<&'static str>>,
        n: Vec<Option<u64>>,
        fraction_better: Vec<Option<f64>>,
        fraction_better_ci: [Vec<Option<f64>>; 2],
        median_difference: Vec<Option<f64>>,
        median_difference_ci: [Vec<Option<f64>>; 2],
        relative_difference: Vec<Option<f64>>,
        relative_difference_ci: [Vec<Option<f64>>; 2],
        mrd: Vec<f64>,
        value: Vec<Option<f64>>,
        value_baseline: Vec<Option<f64>>,
        p_value: Vec<Option<f64>>,
        tail_reverses: Vec<Option<bool>>,
        p95_ci: [Vec<Option<f64>>; 2],
        p95_baseline_ci: [Vec<Option<f64>>; 2],
        reversal_parameter: Vec<Option<String>>,
        reversal_side: Vec<Option<&'static str>>,
        reversal_threshold: Vec<Option<f64>>,
        reversal_unit: Vec<Option<String>>,
        reversal_n: Vec<Option<u64>>,
        reversal_share: Vec<Option<f64>>,
        reversal_fraction: Vec<Option<f64>>,
        reversal_fraction_ci: [Vec<Option<f64>>; 2],
        reversal_diverged: Vec<Option<u64>>,
        sentence: Vec<String>,
    }
    let mut r = Rows::default();
    let finite = |v: f64| Some(v).filter(|v| !v.is_nan());
    // One row with everything null but the claim, its values and its sentence.
    let push = |r: &mut Rows, v: &ControllerVerdict, claim: &'static str, call: Option<Call>, sentence: &str| {
        r.controller.push(v.controller.clone());
        r.baseline.push(v.baseline.clone());
        r.claim.push(claim);
        r.call.push(call.map(Call::as_str));
        r.mrd.push(v.minimum_relevant_difference);
        r.sentence.push(sentence.to_string());
        for col in [
            &mut r.fraction_better,
            &mut r.median_difference,
            &mut r.relative_difference,
            &mut r.value,
            &mut r.value_baseline,
            &mut r.p_value,
            &mut r.reversal_threshold,
            &mut r.reversal_share,
            &mut r.reversal_fraction,
        ] {
            col.push(None);
        }
        for pair in [
            &mut r.fraction_better_ci,
            &mut r.median_difference_ci,
            &mut r.relative_difference_ci,
            &mut r.p95_ci,
            &mut r.p95_baseline_ci,
            &mut r.reversal_fraction_ci,
        ] {
            pair[0].push(None);
            pair[1].push(None);
        }
        r.n.push(None);
        r.tail_reverses.push(None);
        r.reversal_parameter.push(None);
        r.reversal_side.push(None);
        r.reversal_unit.push(None);
        r.reversal_n.push(None);
        r.reversal_diverged.push(None);
    };
    fn set<T>(col: &mut [Option<T>], v: Option<T>) {
        *col.last_mut().expect("a row") = v;
    }
    for v in verdicts {
        for c in &v.channels {
            push(&mut r, v, c.metric.column(), Some(c.call), &c.sentence);
            set(&mut r.n, Some(c.n));
            set(&mut r.fraction_better, c.fraction_better);
            set(&mut r.fraction_better_ci[0], finite(c.fraction_ci.0));
            set(&mut r.fraction_better_ci[1], finite(c.fraction_ci.1));
            set(&mut r.median_difference, c.median);
            set(&mut r.median_difference_ci[0], c.median_ci[0]);
            set(&mut r.median_difference_ci[1], c.median_ci[1]);
            set(&mut r.relative_difference, c.relative);
            set(&mut r.relative_difference_ci[0], c.relative_ci[0]);
            set(&mut r.relative_difference_ci[1], c.relative_ci[1]);
            set(&mut r.tail_reverses, Some(c.tail.is_some()));
            if let Some(t) = &c.tail {
                set(&mut r.value, Some(t.p95));
                set(&mut r.value_baseline, Some(t.p95_baseline));
                set(&mut r.p95_ci[0], Some(t.p95_ci.0));
                set(&mut r.p95_ci[1], Some(t.p95_ci.1));
                set(&mut r.p95_baseline_ci[0], Some(t.p95_baseline_ci.0));
                set(&mut r.p95_baseline_ci[1], Some(t.p95_baseline_ci.1));
                let s = r.sentence.last_mut().expect("a row");
                s.push_str("; ");
                s.push_str(&t.sentence);
            }
            if let Some(x) = &c.reversal {
                set(&mut r.reversal_parameter, Some(x.column.clone()));
                set(&mut r.reversal_side, Some(x.side.as_str()));
                set(&mut r.reversal_threshold, Some(x.threshold));
                set(&mut r.reversal_unit, Some(x.unit.clone()));
                set(&mut r.reversal_n, Some(x.n));
                set(&mut r.reversal_share, Some(x.share));
                set(&mut r.reversal_fraction, Some(x.fraction));
                set(&mut r.reversal_fraction_ci[0], Some(x.fraction_ci.0));
                set(&mut r.reversal_fraction_ci[1], Some(x.fraction_ci.1));
                set(&mut r.reversal_diverged, Some(x.diverged_here));
                let s = r.sentence.last_mut().expect("a row");
                s.push_str("; ");
                s.push_str(&x.sentence);
            }
        }
        let d = &v.divergence;
        push(&mut r, v, "divergence_rate", Some(d.call), &d.sentence);
        set(&mut r.n, Some(d.pairs));
        set(&mut r.value, d.rate);
        set(&mut r.value_baseline, d.rate_baseline);
        set(&mut r.p_value, Some(d.p_value));
        if let Some(c) = &v.cost {
            for (claim, mine, theirs) in [
                (Metric::ThrustCmdVariation.column(), c.variation, c.variation_baseline),
                (Metric::SaturationFraction.column(), c.saturation, c.saturation_baseline),
            ] {
                push(&mut r, v, claim, None, &c.sentence);
                set(&mut r.n, Some(c.n));
                set(&mut r.value, finite(mine));
                set(&mut r.value_baseline, finite(theirs));
            }
        }
    }
    let [fb_lo, fb_hi] = r.fraction_better_ci;
    let [md_lo, md_hi] = r.median_difference_ci;
    let [rd_lo, rd_hi] = r.relative_difference_ci;
    let [p95_lo, p95_hi] = r.p95_ci;
    let [p95b_lo, p95b_hi] = r.p95_baseline_ci;
    let [rf_lo, rf_hi] = r.reversal_fraction_ci;
    DataFrame::new_infer_height(vec![
        Column::new("controller".into(), r.controller),
        Column::new("baseline".into(), r.baseline),
        Column::new("claim".into(), r.claim),
        Column::new("call".into(), r.call),
        Column::new("n".into(), r.n),
        Column::new("fraction_better".into(), r.fraction_better),
        Column::new("fraction_better_ci_low".into(), fb_lo),
        Column::new("fraction_better_ci_high".into(), fb_hi),
        Column::new("median_difference".into(), r.median_difference),
        Column::new("median_difference_ci_low".into(), md_lo),
        Column::new("median_difference_ci_high".into(), md_hi),
        Column::new("relative_difference".into(), r.relative_difference),
        Column::new("relative_difference_ci_low".into(), rd_lo),
        Column::new("relative_difference_ci_high".into(), rd_hi),
        Column::new("minimum_relevant_difference".into(), r.mrd),
        Column::new("value".into(), r.value),
        Column::new("value_baseline".into(), r.value_baseline),
        Column::new("p_value".into(), r.p_value),
        Column::new("tail_reverses".into(), r.tail_reverses),
        Column::new("p95_ci_low".into(), p95_lo),
        Column::new("p95_ci_high".into(), p95_hi),
        Column::new("p95_baseline_ci_low".into(), p95b_lo),
        Column::new("p95_baseline_ci_high".into(), p95b_hi),
        Column::new("reversal_parameter".into(), r.reversal_parameter),
        Column::new("reversal_side".into(), r.reversal_side),
        Column::new("reversal_threshold".into(), r.reversal_threshold),
        Column::new("reversal_unit".into(), r.reversal_unit),
        Column::new("reversal_n".into(), r.reversal_n),
        Column::new("reversal_share".into(), r.reversal_share),
        Column::new("reversal_fraction".into(), r.reversal_fraction),
        Column::new("reversal_fraction_ci_low".into(), rf_lo),
        Column::new("reversal_fraction_ci_high".into(), rf_hi),
        Column::new("reversal_diverged".into(), r.reversal_diverged),
        Column::new("sentence".into(), r.sentence),
    ])
}

/// A p-value: three significant digits, scientific below 1e-3.
pub fn format_p(p: f64) -> String {
    if p == 0.0 {
        // Below the smallest double: the exact tail underflowed.
        "< 1e-300".into()
    } else if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        sig3(p)
    }
}

/// A count with thin spaces between thousands: `1 500`.
fn group(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push('\u{2009}');
        }
        out.push(ch);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::summary::{RateRow, SummaryRow};
    use crate::simulation::metrics::Outcome;

    fn rate(c: &str, k: u64, n: u64) -> SummaryRow {
        let (lo, hi) = stats::clopper_pearson(k, n, CONFIDENCE);
        SummaryRow::Rate(RateRow {
            controller: c.into(),
            event: RateEvent::Divergence,
            n,
            diverged: k,
            successes: k,
            estimate: k as f64 / n as f64,
            ci_low: lo,
            ci_high: hi,
        })
    }

    fn paired(frac: f64, ci: (f64, f64), median: f64, mci: (f64, f64)) -> SummaryRow {
        SummaryRow::Paired(PairedRow {
            controller: "mrac".into(),
            baseline: "lqr".into(),
            metric: Metric::RmseZ,
            scope: Scope::DivergedAsWorst,
            n: 2000,
            diverged: 3,
            better: (frac * 2000.0) as u64,
            fraction_better: Some(frac),
            ci_low: ci.0,
            ci_high: ci.1,
            median: Some(median),
            median_ci: [Some(mci.0), Some(mci.1)],
        })
    }

    fn mcnemar(only_c: u64, only_b: u64) -> SummaryRow {
        SummaryRow::McNemar(McNemarRow {
            controller: "mrac".into(),
            baseline: "lqr".into(),
            pairs: 2000,
            diverged: only_c,
            discordant: only_c + only_b,
            only_baseline: only_b,
            p_value: stats::mcnemar_exact(only_b, only_c),
        })
    }

    fn names() -> Vec<String> {
        vec!["lqr".into(), "mrac".into()]
    }

    /// A table without rows: the verdict from the summary alone.
    fn empty() -> SampleTable {
        synthetic(&[], &[])
    }

    /// A table of samples: per sample the RMSE z of lqr and mrac (+inf: diverged) and its
    /// parameter values (columns `payload_mass_kg`, `k_m_p_n_m_s2_per_rad2`, `z_g_m`).
    fn synthetic(rmse: &[(f64, f64)], params: &[[f64; 3]]) -> SampleTable {
        let n = rmse.len();
        let mut t = SampleTable {
            controllers: names(),
            n_samples: n,
            sample: Vec::new(),
            controller: Vec::new(),
            outcome: Vec::new(),
            bounded: Vec::new(),
            fault: Vec::new(),
            margin: Vec::new(),
            metrics: vec![(Metric::RmseZ, Vec::new())],
            parameters: ["payload_mass_kg", "k_m_p_n_m_s2_per_rad2", "z_g_m"]
                .iter()
                .map(|c| (c.to_string(), Vec::new()))
                .collect(),
        };
        for (s, &(b, c)) in rmse.iter().enumerate() {
            for (k, v) in [b, c].into_iter().enumerate() {
                t.sample.push(s as u32);
                t.controller.push(k as u32);
                t.outcome.push(if v.is_finite() {
                    Outcome::Completed
                } else {
                    Outcome::Diverged {
                        reason: crate::simulation::metrics::DivergenceReason::AttitudeLimit,
                        t_s: 1.0,
                    }
                });
                t.bounded.push(v.is_finite());
                t.fault.push(false);
                t.margin.push(if v.is_finite() { 1.0 / v } else { -1.0 });
                t.metrics[0].1.push(if v.is_finite() { v } else { f64::NAN });
                for (j, p) in t.parameters.iter_mut().enumerate() {
                    p.1.push(params[s][j]);
                }
            }
        }
        t
    }

    fn of(t: &SampleTable, mrd: f64) -> ControllerVerdict {
        let s = crate::results::summary::summarize_table(t, 0);
        verdicts(&s, t, "lqr", mrd).remove(0)
    }

    /// A small deterministic generator (splitmix64) for synthetic campaigns.
    struct Rng(u64);
    impl Rng {
        fn unit(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn a_certain_difference_below_the_minimum_relevant_one_is_no_practical_difference() {
        // mrac lower on every vehicle by 1% of lqr's RMSE: certain, and below 5%.
        let rmse: Vec<(f64, f64)> = (0..200)
            .map(|i| (1.0 + i as f64 * 1e-3, (1.0 + i as f64 * 1e-3) * 0.99))
            .collect();
        let params = vec![[0.5, 0.0, 0.0]; 200];
        let t = synthetic(&rmse, &params);
        let v = of(&t, 0.05);
        assert_eq!(
            v.channels[0].call,
            Call::NoPracticalDifference,
            "{}",
            v.channels[0].sentence
        );
        assert!(
            v.channels[0]
                .sentence
                .starts_with("no practical difference in z: mrac tracks it better"),
            "{}",
            v.channels[0].sentence
        );
        assert!(
            v.channels[0].sentence.contains("−1.0% [−1.0%, −0.99%] of lqr's median"),
            "{}",
            v.channels[0].sentence
        );
        assert!(v.headline.contains("no practical difference in z"), "{}", v.headline);
        // With a threshold of 0.5% the same data is a claim, with its size in the headline.
        let v = of(&t, 0.005);
        assert_eq!(v.channels[0].call, Call::Better);
        assert!(v.headline.contains("tracks z (−1.0%) better"), "{}", v.headline);
    }

    #[test]
    fn a_worse_tail_under_a_better_median_is_said_with_both_p95() {
        // mrac 10% lower on 90% of vehicles, 50% higher on the other 10% (the highest lqr RMSEs).
        let rmse: Vec<(f64, f64)> = (0..400)
            .map(|i| {
                let b = 1.0 + i as f64 / 400.0;
                (b, if i >= 360 { b * 1.5 } else { b * 0.9 })
            })
            .collect();
        let params: Vec<[f64; 3]> = (0..400).map(|i| [i as f64 / 400.0, 0.0, 0.0]).collect();
        let v = of(&synthetic(&rmse, &params), 0.05);
        let ch = &v.channels[0];
        assert_eq!(ch.call, Call::Better);
        let tail = ch.tail.as_ref().expect("a tail sentence");
        assert!(tail.p95 > tail.p95_baseline && tail.p95_ci.0 <= tail.p95 && tail.p95 <= tail.p95_ci.1);
        assert!(
            tail.sentence
                .starts_with("but its tail ranks the other way: mrac's p95 z RMSE is"),
            "{}",
            tail.sentence
        );
        assert!(
            v.headline.contains("its p95 ranks the other way in z"),
            "{}",
            v.headline
        );
        // ... and where it reverses: the heaviest payloads, where every pair goes the other way.
        let r = ch.reversal.as_ref().expect("a reversal");
        assert_eq!((r.column.as_str(), r.side), ("payload_mass_kg", Side::AtLeast));
        assert!(r.threshold >= 0.75 && r.fraction > 0.99, "{r:?}");
        assert!(
            r.sentence
                .contains("with payload.mass ≥ 0.9 kg (40 vehicles, 10% of them), mrac tracks z worse than lqr in 100"),
            "{}",
            r.sentence
        );
    }

    #[test]
    fn divergences_in_the_reversed_group_are_counted() {
        // mrac better except above payload 0.8, where it loses and diverges 5 times.
        let rmse: Vec<(f64, f64)> = (0..300)
            .map(|i| {
                let x = i as f64 / 300.0;
                let b = 1.0 + x;
                let c = if x < 0.8 {
                    b * 0.8
                } else if i % 12 == 0 {
                    f64::INFINITY
                } else {
                    b * 1.2
                };
                (b, c)
            })
            .collect();
        let params: Vec<[f64; 3]> = (0..300)
            .map(|i| [i as f64 / 300.0, (i * 7 % 300) as f64, 0.1])
            .collect();
        let v = of(&synthetic(&rmse, &params), 0.05);
        let r = v.channels[0].reversal.as_ref().expect("a reversal");
        assert_eq!(r.diverged, 5, "{r:?}");
        assert_eq!(r.diverged_here, 5, "{r:?}");
        assert!(
            r.sentence.ends_with("5 of its 5 divergences are there"),
            "{}",
            r.sentence
        );
    }

    #[test]
    fn reversals_are_said_in_at_most_5_percent_of_campaigns_without_one() {
        // 400 campaigns of 300 vehicles where mrac is better on 70% of vehicles whatever the
        // parameters (three independent uniforms): any reversal named is noise. Bonferroni over the
        // 18 groups keeps the share of campaigns with one at most 5% (measured: see the count).
        let mut rng = Rng(7);
        let (mut named, trials) = (0, 400);
        for _ in 0..trials {
            let mut rmse = Vec::new();
            let mut params = Vec::new();
            for _ in 0..300 {
                let b = 1.0 + rng.unit();
                rmse.push((b, if rng.unit() < 0.7 { b * 0.8 } else { b * 1.2 }));
                params.push([rng.unit(), rng.unit(), rng.unit()]);
            }
            let v = of(&synthetic(&rmse, &params), 0.05);
            assert_eq!(v.channels[0].call, Call::Better);
            named += v.channels[0].reversal.is_some() as u32;
        }
        eprintln!("{named} of {trials} campaigns without a reversal named one");
        assert!(
            named as f64 <= 0.05 * trials as f64,
            "{named} of {trials} campaigns named a reversal"
        );
    }

    #[test]
    fn better_tracking_and_undecided_divergence_say_so() {
        let s = Summary {
            rows: vec![
                rate("lqr", 0, 2000),
                rate("mrac", 3, 2000),
                mcnemar(3, 0),
                paired(0.89, (0.875, 0.905), -0.009, (-0.0092, -0.0084)),
            ],
        };
        let v = &verdicts(&s, &empty(), "lqr", 0.05)[0];
        assert_eq!(v.channels[0].call, Call::Better);
        assert!(
            v.channels[0].sentence.contains("mrac tracks z better than lqr: lower RMSE in 89% [88, 90] of 2000 vehicles, median difference -0.00900 m [-0.00920, -0.00840]"),
            "{}",
            v.channels[0].sentence
        );
        assert_eq!(v.divergence.call, Call::NotDistinguishable);
        assert_eq!(v.divergence.more_samples, Some(3667 - 2000));
        assert!(
            v.divergence.sentence.contains("McNemar p = 0.250: not distinguishable"),
            "{}",
            v.divergence.sentence
        );
        assert!(
            v.divergence.sentence.contains("about 1\u{2009}667 more samples"),
            "{}",
            v.divergence.sentence
        );
        assert_eq!(
            v.headline,
            "mrac against lqr: tracks z better; divergence not distinguishable."
        );
    }

    #[test]
    fn intervals_that_straddle_claim_nothing_and_divergence_can_be_worse() {
        // Better in more vehicles, but the median difference interval includes 0: no claim.
        let s = Summary {
            rows: vec![
                rate("lqr", 0, 2000),
                rate("mrac", 40, 2000),
                mcnemar(40, 0),
                paired(0.6, (0.58, 0.62), -0.001, (-0.002, 0.0005)),
            ],
        };
        let v = &verdicts(&s, &empty(), "lqr", 0.05)[0];
        assert_eq!(v.channels[0].call, Call::NotDistinguishable);
        assert!(v.channels[0].sentence.contains("alike within the intervals"));
        assert_eq!(v.divergence.call, Call::Worse);
        assert!(
            v.divergence.sentence.contains("McNemar p = 1.8e-12"),
            "{}",
            v.divergence.sentence
        );
        assert!(v.headline.ends_with("diverges more often."), "{}", v.headline);
    }

    #[test]
    fn p_values_below_a_thousandth_are_scientific() {
        assert_eq!(format_p(0.25), "0.250");
        assert_eq!(format_p(4.8828125e-4), "4.9e-4");
        assert_eq!(format_p(0.0), "< 1e-300");
        assert_eq!(signed(f64::INFINITY), "+∞");
        assert_eq!(group(1500), "1\u{2009}500");
        assert_eq!(group(999), "999");
    }
}
