//! From `[[check]]` entries as written to typed [`Check`]s: every field validated against the
//! campaign's controllers and metrics before anything runs, regression references resolved to the
//! value they compare against.

use super::Check;
use super::paired::{PairedCheck, PairedEvent, PairedTest as Test};
use super::quantile::QuantileCheck;
use super::rate::RateCheck;
use super::regression::{RegressionCheck, RegressionTarget};
use super::result::Common;
use crate::campaign::spec::check::{CheckKind, CheckSpec, PairedTest};
use crate::results::summary::{Quantile, RateEvent, Summary};
use crate::simulation::metrics::Metric;

/// A check that cannot be judged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// A field of a check (unknown controller or metric, missing or impossible bound ...).
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    /// A regression check's reference summary is missing, unreadable or lacks the statistic.
    #[error("{0}")]
    Reference(String),
}

fn err(i: usize, field: &str, message: impl Into<String>) -> CheckError {
    CheckError::Invalid {
        path: format!("check[{i}].{field}"),
        message: message.into(),
    }
}

/// A regression check's reference summary, and where it came from (for messages).
pub struct Reference {
    pub source: String,
    pub summary: Summary,
}

/// Validates checks against a campaign's controllers before anything runs.
/// `baseline` is the campaign's baseline controller (the default of paired checks).
pub fn validate(checks: &[CheckSpec], controllers: &[String], baseline: &str) -> Result<(), CheckError> {
    for (i, c) in checks.iter().enumerate() {
        check_name(i, c, &checks[..i])?;
        check_controllers(i, c, controllers, baseline)?;
        if !(c.confidence > 0.5 && c.confidence < 1.0) {
            return Err(err(i, "confidence", format!("{} must lie in (0.5, 1)", c.confidence)));
        }
        check_metric(i, c)?;
        check_bounds(i, c)?;
    }
    Ok(())
}

/// Longest check name: it heads a JUnit test case, a Markdown row and a report row.
pub const MAX_NAME_CHARS: usize = 200;

/// A check's name (given or default) is printable, of reasonable length and unique: it is the
/// test-case name CI shows, and XML cannot carry most control characters at all.
fn check_name(i: usize, c: &CheckSpec, earlier: &[CheckSpec]) -> Result<(), CheckError> {
    let name = c.name.clone().unwrap_or_else(|| default_name(c));
    let chars = name.chars().count();
    if name.trim().is_empty() || chars > MAX_NAME_CHARS || name.chars().any(char::is_control) {
        return Err(err(
            i,
            "name",
            format!(
                "{name:?} must have 1 to {MAX_NAME_CHARS} characters, not all blank, and no control characters (newline, tab ...)"
            ),
        ));
    }
    if let Some(j) = earlier
        .iter()
        .position(|e| e.name.clone().unwrap_or_else(|| default_name(e)) == name)
    {
        return Err(err(
            i,
            "name",
            format!("{name:?} is also the name of check[{j}]; give each check its own name"),
        ));
    }
    Ok(())
}

/// The controller and baseline are the campaign's, and a paired check compares two.
fn check_controllers(i: usize, c: &CheckSpec, controllers: &[String], baseline: &str) -> Result<(), CheckError> {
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
    Ok(())
}

/// The metric is one the kind of check can judge.
fn check_metric(i: usize, c: &CheckSpec) -> Result<(), CheckError> {
    let metrics: Vec<&str> = Metric::ALL.iter().map(|m| m.column()).collect();
    let event = ["divergence", "bounded"].contains(&c.metric.as_str());
    let metric_ok = match (c.kind, c.test) {
        (CheckKind::Rate, _) | (CheckKind::Paired, Some(PairedTest::Mcnemar)) => event,
        (CheckKind::Regression, _) => metrics.contains(&c.metric.as_str()) || event,
        _ => metrics.contains(&c.metric.as_str()),
    };
    if metric_ok {
        return Ok(());
    }
    let allowed = match c.kind {
        CheckKind::Rate => "divergence or bounded".to_string(),
        _ => metrics.join(", "),
    };
    Err(err(
        i,
        "metric",
        format!("{:?} is not a metric this check can use ({allowed})", c.metric),
    ))
}

/// The kind's bound (and quantile or statistic) is given and can be decided.
fn check_bounds(i: usize, c: &CheckSpec) -> Result<(), CheckError> {
    let need =
        |field: &str, v: Option<f64>| v.ok_or_else(|| err(i, field, format!("a {:?} check needs `{field}`", c.kind)));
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
        CheckKind::Rate if c.metric == "divergence" => probability("max", c.max)?,
        CheckKind::Rate => probability("min", c.min)?,
        CheckKind::Paired => match c.test.unwrap_or(PairedTest::FractionBetter) {
            PairedTest::FractionBetter => probability("min", c.min)?,
            PairedTest::MedianDifference | PairedTest::Mcnemar => {
                need("max", c.max)?;
            }
        },
        CheckKind::Regression => {
            need("max_increase", c.max_increase)?;
            let stat = c.statistic.as_deref().unwrap_or("p95");
            if Quantile::from_name(stat).is_none() && !["divergence", "bounded"].contains(&c.metric.as_str()) {
                return Err(err(i, "statistic", format!("{stat:?}: use p50, p90, p95 or p99")));
            }
        }
    }
    Ok(())
}

/// The name a check gets when its spec gives none.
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
                "{}: {} rate at most {} above the baseline's",
                c.controller,
                if c.metric == "bounded" {
                    "not-bounded"
                } else {
                    "divergence"
                },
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

/// A validated spec (see [`validate`]) as a typed check. `reference` is the summary a regression
/// check compares against (its own `reference`, or the default the caller supplies).
pub fn build(spec: &CheckSpec, campaign_baseline: &str, reference: Option<&Reference>) -> Result<Check, CheckError> {
    let c = spec;
    let common = Common {
        name: c.name.clone().unwrap_or_else(|| default_name(c)),
        controller: c.controller.clone(),
        metric: c.metric.clone(),
        confidence: c.confidence,
    };
    let metric = || Metric::from_column(&c.metric).expect("validated metric");
    let event = || match c.metric.as_str() {
        "divergence" => RateEvent::Divergence,
        _ => RateEvent::Bounded,
    };
    Ok(match c.kind {
        CheckKind::Quantile => Check::Quantile(QuantileCheck {
            common,
            metric: metric(),
            q: c.quantile.expect("validated"),
            max: c.max.expect("validated"),
            diverged: c.diverged,
        }),
        CheckKind::Rate => Check::Rate(RateCheck {
            common,
            event: event(),
            bound: match event() {
                RateEvent::Divergence => c.max,
                RateEvent::Bounded => c.min,
            }
            .expect("validated"),
        }),
        CheckKind::Paired => Check::Paired(PairedCheck {
            common,
            baseline: c.baseline.clone().unwrap_or_else(|| campaign_baseline.to_string()),
            test: match c.test.unwrap_or(PairedTest::FractionBetter) {
                PairedTest::FractionBetter => Test::FractionBetter {
                    metric: metric(),
                    min: c.min.expect("validated"),
                },
                PairedTest::MedianDifference => Test::MedianDifference {
                    metric: metric(),
                    max: c.max.expect("validated"),
                },
                PairedTest::Mcnemar => Test::McNemar {
                    event: match event() {
                        RateEvent::Divergence => PairedEvent::Divergence,
                        RateEvent::Bounded => PairedEvent::Unbounded,
                    },
                    max: c.max.expect("validated"),
                },
            },
            diverged: c.diverged,
        }),
        CheckKind::Regression => {
            let stat = c.statistic.as_deref().unwrap_or("p95");
            let target = match c.metric.as_str() {
                "divergence" | "bounded" => RegressionTarget::Rate(event()),
                _ => RegressionTarget::Quantile {
                    metric: metric(),
                    quantile: Quantile::from_name(stat).expect("validated statistic"),
                    diverged: c.diverged,
                },
            };
            let Some(reference) = reference else {
                return Err(CheckError::Reference(format!(
                    "regression check {:?} needs a reference summary: `reference = \"...\"` or --reference",
                    common.name
                )));
            };
            let value = target.reference_value(&reference.summary, &c.controller).ok_or_else(|| {
                CheckError::Reference(format!(
                    "reference {} has no {stat} of {} for controller {:?} (check {:?}); it must be the summary.parquet of a campaign with that controller",
                    reference.source, c.metric, c.controller, common.name
                ))
            })?;
            Check::Regression(RegressionCheck {
                common,
                target,
                reference: value,
                max_increase: c.max_increase.expect("validated"),
            })
        }
    })
}
