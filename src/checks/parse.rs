//! From `[[check]]` entries as written to typed [`Check`]s in one pass: every field checked
//! against the campaign's controllers and metrics, controller names resolved to indices and each
//! regression check's reference read to the value it compares against, before anything runs.
//! Errors name the field path (`check[2].max`) and what is allowed.

use std::path::{Path, PathBuf};

use super::Check;
use super::bounds::Looks;
use super::paired::{PairedCheck, PairedEvent, PairedTest as Test};
use super::quantile::QuantileCheck;
use super::rate::RateCheck;
use super::regression::{RegressionCheck, RegressionTarget};
use super::result::CheckResult;
use super::result::Common;
use crate::campaign::spec::check::{
    CheckSpec, DivergedRuns, PairedSpec, PairedTest, QuantileSpec, RateSpec, RegressionSpec,
};
use crate::results::parquet;
use crate::results::summary::{Quantile, RateEvent, Summary};
use crate::results::table::SampleTable;
use crate::simulation::metrics::Metric;

/// A check that cannot be judged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// A field of a check (unknown controller or metric, impossible bound ...).
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    /// A regression check's reference summary is missing, unreadable or lacks the statistic.
    #[error("{0}")]
    Reference(String),
}

/// The controllers checks may name: the campaign's, in order, and the default baseline of paired
/// checks.
#[derive(Debug, Clone, Copy)]
pub struct Controllers<'a> {
    pub names: &'a [String],
    pub baseline: usize,
}

/// Longest check name: it heads a JUnit test case, a Markdown row and a report row.
pub const MAX_NAME_CHARS: usize = 200;

/// Parses checks, reading each regression check's reference summary (its own `reference`, else
/// `default_reference`).
pub fn parse(
    specs: &[CheckSpec],
    controllers: Controllers,
    default_reference: Option<&Path>,
) -> Result<Vec<Check>, CheckError> {
    parse_with(specs, controllers, &mut |spec, name, target, controller| {
        let path = spec.reference.as_ref().map(PathBuf::from);
        let Some(path) = path.as_deref().or(default_reference) else {
            return Err(CheckError::Reference(format!(
                "regression check {name:?} needs a reference summary: `reference = \"...\"` in the check, or a default reference for the checks"
            )));
        };
        let df = parquet::read(path).map_err(|e| CheckError::Reference(format!("reference of check {name:?}: {e}")))?;
        // A file that is not a summary holds no statistic: the check then says what it lacks.
        let summary = Summary::from_frame(&df).unwrap_or_default();
        reference_value(&summary, &path.display().to_string(), spec, name, target, controller)
    })
}

/// Parses checks whose regression checks all compare against `reference` (library use and tests).
pub fn parse_against(
    specs: &[CheckSpec],
    controllers: Controllers,
    reference: &Summary,
) -> Result<Vec<Check>, CheckError> {
    parse_with(specs, controllers, &mut |spec, name, target, controller| {
        reference_value(reference, "reference", spec, name, target, controller)
    })
}

/// Parses specs against the controllers of `table` and judges them on it in one look, with one
/// reference summary for regression checks (for library use and tests; campaigns go through
/// [`parse`] and the pipeline's check plan).
pub fn judge_specs(
    specs: &[CheckSpec],
    table: &SampleTable,
    baseline: usize,
    reference: &Summary,
) -> Result<Vec<CheckResult>, CheckError> {
    let controllers = Controllers {
        names: &table.controllers,
        baseline,
    };
    Ok(parse_against(specs, controllers, reference)?
        .iter()
        .map(|c| c.judge(table, Looks::Single))
        .collect())
}

/// Checks every field of every check without reading references: what a campaign's own checks
/// must pass before any command runs (references may come with `check --reference` later).
pub fn validate(specs: &[CheckSpec], controllers: Controllers) -> Result<(), CheckError> {
    parse_with(specs, controllers, &mut |_, _, _, _| Ok(f64::NAN)).map(drop)
}

/// What a regression check's reference value is read by: (spec, check name, target, controller
/// name) to the value.
type ReadReference<'r> = dyn FnMut(&RegressionSpec, &str, &RegressionTarget, &str) -> Result<f64, CheckError> + 'r;

fn parse_with(
    specs: &[CheckSpec],
    controllers: Controllers,
    reference: &mut ReadReference,
) -> Result<Vec<Check>, CheckError> {
    // Name to index: a hash look-up keeps 32 000 checks linear.
    let mut names: std::collections::HashMap<String, usize> = std::collections::HashMap::with_capacity(specs.len());
    let mut checks = Vec::with_capacity(specs.len());
    for (i, spec) in specs.iter().enumerate() {
        let s = spec.shared();
        let field = |name: &str, message: String| CheckError::Invalid {
            path: format!("check[{i}].{name}"),
            message,
        };
        let name = s.name.map(str::to_string).unwrap_or_else(|| default_name(spec));
        check_name(&name, &names).map_err(|m| field("name", m))?;
        let index = controller_index(controllers, s.controller).map_err(|m| field("controller", m))?;
        if !(s.confidence > 0.5 && s.confidence < 1.0) {
            return Err(field("confidence", format!("{} must lie in (0.5, 1)", s.confidence)));
        }
        let common = Common {
            name: name.clone(),
            controller: s.controller.to_string(),
            index,
            // The summary's spelling in every output, whichever the file used.
            metric: match s.metric {
                "divergence" => "divergence_rate".to_string(),
                "bounded" => "bounded_rate".to_string(),
                m => m.to_string(),
            },
            confidence: s.confidence,
        };
        let check = match spec {
            CheckSpec::Quantile(q) => quantile(q, common),
            CheckSpec::Rate(r) => rate(r, common),
            CheckSpec::Paired(p) => paired(p, common, controllers),
            CheckSpec::Regression(r) => regression(r, common, reference),
        }
        .map_err(|(f, m)| match m {
            Problem::Field(m) => field(f, m),
            Problem::Reference(e) => e,
        })?;
        names.insert(name, i);
        checks.push(check);
    }
    Ok(checks)
}

/// Why one check cannot be parsed: a field's problem, or its reference's.
enum Problem {
    Field(String),
    Reference(CheckError),
}

type Parsed = Result<Check, (&'static str, Problem)>;

fn bad(field: &'static str, message: String) -> (&'static str, Problem) {
    (field, Problem::Field(message))
}

fn quantile(q: &QuantileSpec, common: Common) -> Parsed {
    let metric = metric(&q.metric, false)?;
    if !(q.quantile > 0.0 && q.quantile < 1.0) {
        return Err(bad("quantile", format!("{} must lie in (0, 1)", q.quantile)));
    }
    Ok(Check::Quantile(QuantileCheck {
        common,
        metric,
        q: q.quantile,
        max: finite("max", q.max)?,
        diverged: q.diverged,
    }))
}

/// The rate a check's `metric` names: the summary's names (`divergence_rate`, `bounded_rate`), or
/// the short ones of earlier versions (`divergence`, `bounded`), with a warning.
fn rate_event(metric: &str) -> Option<RateEvent> {
    let event = match metric {
        "divergence_rate" | "divergence" => RateEvent::Divergence,
        "bounded_rate" | "bounded" => RateEvent::Bounded,
        _ => return None,
    };
    if metric != event.column() {
        log::warn!(
            "metric = {metric:?} is spelt {:?} (as in summary.parquet); the short name will go",
            event.column()
        );
    }
    Some(event)
}

fn rate(r: &RateSpec, common: Common) -> Parsed {
    let (event, field, bound) = match rate_event(&r.metric) {
        Some(RateEvent::Divergence) => (RateEvent::Divergence, "max", r.max),
        Some(RateEvent::Bounded) => (RateEvent::Bounded, "min", r.min),
        None => {
            return Err(bad(
                "metric",
                format!(
                    "{:?} is not a metric this check can use (divergence_rate or bounded_rate)",
                    r.metric
                ),
            ));
        }
    };
    let bound = needed(field, "rate", bound)?;
    let unused = if field == "max" { ("min", r.min) } else { ("max", r.max) };
    if unused.1.is_some() {
        return Err(bad(
            unused.0,
            format!("a {} rate check takes `{field}`, not `{}`", r.metric, unused.0),
        ));
    }
    if r.diverged != DivergedRuns::Worst {
        return Err(bad(
            "diverged",
            "a rate counts every flown run, so diverged runs cannot be excluded: only \"worst\"".into(),
        ));
    }
    Ok(Check::Rate(RateCheck {
        common,
        event,
        bound: probability(field, bound)?,
    }))
}

fn paired(p: &PairedSpec, common: Common, controllers: Controllers) -> Parsed {
    let baseline = match &p.baseline {
        Some(b) => controller_index(controllers, b).map_err(|m| bad("baseline", m))?,
        None => controllers.baseline,
    };
    if baseline == common.index {
        return Err(bad(
            "baseline",
            format!(
                "{:?} is the checked controller itself: a paired check compares two controllers",
                common.controller
            ),
        ));
    }
    let test = match p.test.unwrap_or(PairedTest::FractionBetter) {
        PairedTest::FractionBetter => Test::FractionBetter {
            metric: metric(&p.metric, false)?,
            min: probability("min", needed("min", "fraction_better", p.min)?)?,
        },
        PairedTest::MedianDifference => Test::MedianDifference {
            metric: metric(&p.metric, false)?,
            max: finite("max", needed("max", "median_difference", p.max)?)?,
        },
        PairedTest::Mcnemar => Test::McNemar {
            event: match rate_event(&p.metric) {
                Some(RateEvent::Divergence) => PairedEvent::Divergence,
                Some(RateEvent::Bounded) => PairedEvent::Unbounded,
                None => {
                    return Err(bad(
                        "metric",
                        format!(
                            "{:?} is not a metric this check can use (divergence_rate or bounded_rate)",
                            p.metric
                        ),
                    ));
                }
            },
            max: finite("max", needed("max", "mcnemar", p.max)?)?,
        },
    };
    Ok(Check::Paired(PairedCheck {
        common,
        baseline,
        baseline_name: controllers.names[baseline].clone(),
        test,
        diverged: p.diverged,
    }))
}

fn regression(r: &RegressionSpec, common: Common, reference: &mut ReadReference) -> Parsed {
    let stat = r.statistic.as_deref().unwrap_or("p95");
    let target = match rate_event(&r.metric) {
        Some(event) => RegressionTarget::Rate(event),
        None => RegressionTarget::Quantile {
            metric: metric(&r.metric, true)?,
            quantile: Quantile::from_name(stat)
                .ok_or_else(|| bad("statistic", format!("{stat:?}: use p50, p90, p95 or p99")))?,
            diverged: r.diverged,
        },
    };
    let max_increase = finite("max_increase", r.max_increase)?;
    let value =
        reference(r, &common.name, &target, &common.controller).map_err(|e| ("reference", Problem::Reference(e)))?;
    Ok(Check::Regression(RegressionCheck {
        common,
        target,
        reference: value,
        max_increase,
    }))
}

/// The value of `target` in a reference summary, or why it has none.
fn reference_value(
    summary: &Summary,
    source: &str,
    spec: &RegressionSpec,
    name: &str,
    target: &RegressionTarget,
    controller: &str,
) -> Result<f64, CheckError> {
    target.reference_value(summary, controller).ok_or_else(|| {
        CheckError::Reference(format!(
            "reference {source} has no {} of {} for controller {controller:?} (check {name:?}); it must be the summary.parquet of a campaign with that controller",
            spec.statistic.as_deref().unwrap_or("p95"),
            spec.metric
        ))
    })
}

/// A metric column (or, where `events`, also `divergence_rate` / `bounded_rate` handled by the caller).
fn metric(column: &str, events: bool) -> Result<Metric, (&'static str, Problem)> {
    Metric::from_column(column).ok_or_else(|| {
        let mut allowed: Vec<&str> = Metric::ALL.iter().map(|m| m.column()).collect();
        if events {
            allowed.extend(["divergence_rate", "bounded_rate"]);
        }
        bad(
            "metric",
            format!("{column:?} is not a metric this check can use ({})", allowed.join(", ")),
        )
    })
}

fn needed(field: &'static str, kind: &str, v: Option<f64>) -> Result<f64, (&'static str, Problem)> {
    v.ok_or_else(|| bad(field, format!("a {kind} check needs `{field}`")))
}

/// A bound that can be met: a finite number (NaN or infinity could never fail, or never pass).
fn finite(field: &'static str, v: f64) -> Result<f64, (&'static str, Problem)> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(field, format!("{v} must be a finite number")))
    }
}

/// A probability bound strictly inside (0, 1): at 0 or 1 it cannot fail (or cannot pass).
fn probability(field: &'static str, v: f64) -> Result<f64, (&'static str, Problem)> {
    if v > 0.0 && v < 1.0 {
        Ok(v)
    } else {
        Err(bad(field, format!("{v} must lie in (0, 1) for a rate")))
    }
}

fn controller_index(controllers: Controllers, name: &str) -> Result<usize, String> {
    controllers.names.iter().position(|c| c == name).ok_or_else(|| {
        format!(
            "{name:?} is not a controller of the campaign ({})",
            controllers.names.join(", ")
        )
    })
}

/// A check's name is printable, of reasonable length and unique: it is the test-case name CI
/// shows, and XML cannot carry most control characters at all.
fn check_name(name: &str, earlier: &std::collections::HashMap<String, usize>) -> Result<(), String> {
    let chars = name.chars().count();
    if name.trim().is_empty() || chars > MAX_NAME_CHARS || name.chars().any(char::is_control) {
        return Err(format!(
            "{name:?} must have 1 to {MAX_NAME_CHARS} characters, not all blank, and no control characters (newline, tab ...)"
        ));
    }
    if let Some(j) = earlier.get(name) {
        return Err(format!(
            "{name:?} is also the name of check[{j}]; give each check its own name"
        ));
    }
    Ok(())
}

/// The name a check gets when its spec gives none.
pub fn default_name(spec: &CheckSpec) -> String {
    match spec {
        CheckSpec::Quantile(q) => format!("{}: p{} of {} <= {}", q.controller, q.quantile * 100.0, q.metric, q.max),
        CheckSpec::Rate(r) if rate_event(&r.metric) == Some(RateEvent::Divergence) => {
            format!("{}: divergence rate <= {}", r.controller, r.max.unwrap_or(f64::NAN))
        }
        CheckSpec::Rate(r) => format!("{}: bounded rate >= {}", r.controller, r.min.unwrap_or(f64::NAN)),
        CheckSpec::Paired(p) => match p.test.unwrap_or(PairedTest::FractionBetter) {
            PairedTest::FractionBetter => format!(
                "{} beats the baseline on {} in >= {} of samples",
                p.controller,
                p.metric,
                p.min.unwrap_or(f64::NAN)
            ),
            PairedTest::MedianDifference => format!(
                "{}: median paired difference of {} <= {}",
                p.controller,
                p.metric,
                p.max.unwrap_or(0.0)
            ),
            PairedTest::Mcnemar => format!(
                "{}: {} rate at most {} above the baseline's",
                p.controller,
                if rate_event(&p.metric) == Some(RateEvent::Bounded) {
                    "not-bounded"
                } else {
                    "divergence"
                },
                p.max.unwrap_or(f64::NAN)
            ),
        },
        CheckSpec::Regression(r) => format!(
            "{}: {} of {} within +{} of the reference",
            r.controller,
            r.statistic.as_deref().unwrap_or("p95"),
            r.metric,
            r.max_increase
        ),
    }
}
