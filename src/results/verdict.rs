//! The verdict of a campaign: for each controller against the baseline, what the summary's
//! intervals support, in sentences. Tracking is compared on the paired RMSE of each channel with
//! diverged runs counted as worst (so a controller cannot win by diverging); divergence on the
//! paired outcomes (McNemar). A claim is made only when its interval excludes "no difference":
//! otherwise the sentence says the two are not distinguishable and, for divergence, how many
//! samples would decide at the observed rates.

use serde::Serialize;

use super::format::{bound, sig3};
use super::summary::{CONFIDENCE, McNemarRow, PairedRow, RateEvent, Scope, Summary};
use crate::simulation::metrics::Metric;
use crate::stats;

/// What the intervals support.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Call {
    Better,
    Worse,
    /// The intervals include no difference.
    NotDistinguishable,
}

/// One tracking channel of a controller against the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Channel {
    /// `z`, `φ`, ...
    pub channel: &'static str,
    pub call: Call,
    pub sentence: String,
}

/// Divergence of a controller against the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Divergence {
    pub call: Call,
    /// More samples that would decide at the observed rates, when not distinguishable.
    pub more_samples: Option<u64>,
    pub sentence: String,
}

/// A controller's verdict against the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerVerdict {
    pub controller: String,
    pub baseline: String,
    pub channels: Vec<Channel>,
    pub divergence: Divergence,
    /// The headline: channels better and worse, and divergence.
    pub headline: String,
}

/// Most samples a projection may ask for.
const PROJECTION_CAP: u64 = 100_000_000;

/// The verdict of every controller but the baseline, in campaign order.
pub fn verdicts(summary: &Summary, controllers: &[String], baseline: &str) -> Vec<ControllerVerdict> {
    controllers
        .iter()
        .filter(|c| c.as_str() != baseline)
        .filter_map(|c| verdict(summary, c, baseline))
        .collect()
}

fn verdict(summary: &Summary, controller: &str, baseline: &str) -> Option<ControllerVerdict> {
    let channels: Vec<Channel> = Metric::RMSE
        .iter()
        .filter_map(|(m, channel, unit)| {
            let p = summary.paired(controller, *m, Scope::DivergedAsWorst)?;
            Some(tracking(p, channel, unit))
        })
        .collect();
    let divergence = divergence(summary, summary.mcnemar(controller)?, controller, baseline);
    let names = |call: Call| -> Vec<&str> { channels.iter().filter(|c| c.call == call).map(|c| c.channel).collect() };
    let (better, worse) = (names(Call::Better), names(Call::Worse));
    let mut parts = Vec::new();
    if !better.is_empty() {
        parts.push(format!("tracks {} better", better.join(", ")));
    }
    if !worse.is_empty() {
        parts.push(format!("tracks {} worse", worse.join(", ")));
    }
    let undecided = channels.len() - better.len() - worse.len();
    if undecided > 0 {
        parts.push(format!(
            "{} not distinguishable",
            names(Call::NotDistinguishable).join(", ")
        ));
    }
    parts.push(match divergence.call {
        Call::Better => "diverges less often".to_string(),
        Call::Worse => "diverges more often".to_string(),
        Call::NotDistinguishable => "divergence not distinguishable".to_string(),
    });
    Some(ControllerVerdict {
        controller: controller.into(),
        baseline: baseline.into(),
        headline: format!("{controller} against {baseline}: {}.", parts.join("; ")),
        channels,
        divergence,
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

/// A signed difference for a sentence: `-0.009`, `+0.02`, `+∞` (where diverged runs decide).
fn signed(v: f64) -> String {
    match v {
        f64::INFINITY => "+∞".into(),
        f64::NEG_INFINITY => "−∞".into(),
        v if v > 0.0 => format!("+{}", bound(v)),
        v => bound(v),
    }
}

fn tracking(p: &PairedRow, channel: &'static str, unit: &str) -> Channel {
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let (frac, median) = (nan(p.fraction_better), nan(p.median));
    let (m_lo, m_hi) = (nan(p.median_ci[0]), nan(p.median_ci[1]));
    let call = if p.n == 0 {
        Call::NotDistinguishable
    } else if p.ci_low > 0.5 && m_hi < 0.0 {
        Call::Better
    } else if p.ci_high < 0.5 && m_lo > 0.0 {
        Call::Worse
    } else {
        Call::NotDistinguishable
    };
    let evidence = format!(
        "lower RMSE in {} of {} vehicles, median difference {} {unit} [{}, {}]",
        percent(frac, p.ci_low, p.ci_high),
        p.n,
        signed(median),
        signed(m_lo),
        signed(m_hi)
    );
    let sentence = match call {
        Call::Better => format!(
            "{} tracks {channel} better than {}: {evidence}",
            p.controller, p.baseline
        ),
        Call::Worse => format!(
            "{} tracks {channel} worse than {}: {evidence}",
            p.controller, p.baseline
        ),
        Call::NotDistinguishable if p.n == 0 => format!("{} and {}: no vehicle both flew", p.controller, p.baseline),
        Call::NotDistinguishable => format!(
            "{} and {} track {channel} alike within the intervals: {evidence}",
            p.controller, p.baseline
        ),
    };
    Channel {
        channel,
        call,
        sentence,
    }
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
        Call::NotDistinguishable
            if mine.is_some_and(|r| r.successes == 0) && theirs.is_some_and(|r| r.successes == 0) =>
        {
            format!("neither diverged: {head}")
        }
        Call::NotDistinguishable if only_c == 0 && only_b == 0 => {
            format!("{head}, always in the same vehicles")
        }
        Call::NotDistinguishable => format!(
            "{head}: {controller} diverged alone in {only_c} vehicles, {baseline} alone in {only_b} (McNemar p {p}: not distinguishable at this sample size; {})",
            match more_samples {
                Some(k) => format!("about {} more samples would decide at these rates", group(k)),
                None => "no sample count would decide at these rates".to_string(),
            }
        ),
    };
    Divergence {
        call,
        more_samples,
        sentence,
    }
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
        let v = &verdicts(&s, &names(), "lqr")[0];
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
        let v = &verdicts(&s, &names(), "lqr")[0];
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
