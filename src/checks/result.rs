//! What a judged check says ([`CheckResult`]: the verdict, the estimate and its one-sided bounds,
//! in numbers and in words), and the two verdict rules every check uses.

use serde::{Deserialize, Serialize};

use super::bounds::Bounds;
use crate::campaign::spec::check::CheckKind;
use crate::results::format;

/// Pass and Fail are read off a one-sided confidence interval, never off a point estimate;
/// Inconclusive when the interval straddles the bound.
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
    /// JSON has no NaN or infinity: they are written as null and read back as NaN (the texts keep
    /// which infinity it was).
    #[serde(deserialize_with = "nan_if_null")]
    pub estimate: f64,
    /// One-sided confidence bounds [low, high] at the check's confidence.
    #[serde(deserialize_with = "nan_if_null")]
    pub low: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub high: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub bound: f64,
    pub n: u64,
    pub message: String,
    /// Samples that would decide an inconclusive rate check (when it can be projected).
    pub samples_needed: Option<u64>,
    /// The bounds that judged it (absent in files of earlier versions).
    #[serde(default)]
    pub bounds: Option<Bounds>,
    pub estimate_text: String,
    pub interval_text: String,
    pub bound_text: String,
    /// Wall time of judging, for JUnit; not a result, so not in checks.json (which stays the
    /// same for the same samples).
    #[serde(skip)]
    pub seconds: f64,
}

fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// What every check has: its name, the controller it judges (name and index), the metric as
/// written, and the confidence of its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Common {
    pub name: String,
    pub controller: String,
    /// The controller's index among the campaign's (and the samples table's).
    pub index: usize,
    pub metric: String,
    pub confidence: f64,
}

impl Common {
    /// A result with nothing judged yet (inconclusive, no estimate).
    pub fn result(&self, kind: CheckKind) -> CheckResult {
        CheckResult {
            name: self.name.clone(),
            kind,
            controller: self.controller.clone(),
            metric: self.metric.clone(),
            verdict: Verdict::Inconclusive,
            estimate: f64::NAN,
            low: f64::NAN,
            high: f64::NAN,
            bound: f64::NAN,
            n: 0,
            message: String::new(),
            samples_needed: None,
            bounds: None,
            estimate_text: String::new(),
            interval_text: String::new(),
            bound_text: String::new(),
            seconds: 0.0,
        }
    }

    /// The confidence as a percentage for messages: `95%`.
    pub fn percent(&self) -> String {
        format!("{:.0}%", self.confidence * 100.0)
    }
}

impl CheckResult {
    /// Fills the estimate and interval texts from the numbers.
    pub fn finish(mut self) -> Self {
        if self.estimate_text.is_empty() {
            self.estimate_text = format::bound(self.estimate);
        }
        if self.interval_text.is_empty() {
            self.interval_text = format!("[{}, {}]", format::bound(self.low), format::bound(self.high));
        }
        self
    }

    /// Why the verdict is what it is, in one line: the estimate, its bounds, the bound and how
    /// they were judged (JUnit, Markdown and the quiet terminal line all say this).
    pub fn reason(&self) -> String {
        format!(
            "estimate {}, bounds {}, bound {}. {}",
            self.estimate_text, self.interval_text, self.bound_text, self.message
        )
    }
}

/// Verdict of "value <= bound" given one-sided bounds [low, high] of the value.
pub fn at_most(low: f64, high: f64, bound: f64) -> Verdict {
    if high <= bound {
        Verdict::Pass
    } else if low > bound {
        Verdict::Fail
    } else {
        Verdict::Inconclusive
    }
}

/// Verdict of "value >= bound".
pub fn at_least(low: f64, high: f64, bound: f64) -> Verdict {
    if low >= bound {
        Verdict::Pass
    } else if high < bound {
        Verdict::Fail
    } else {
        Verdict::Inconclusive
    }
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
}
