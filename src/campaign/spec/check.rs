//! `[[check]]` entries as written, in a campaign file or a thresholds file: tagged by `kind`, each
//! kind with the fields it uses (a missing required field or a field of another kind is a parse
//! error naming it). Turning them into checks is the checks stage's ([`crate::checks::parse`]).

use serde::{Deserialize, Serialize, Serializer};

/// A threshold as written (`[[check]]` in a campaign or thresholds file).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CheckSpec {
    Quantile(QuantileSpec),
    Rate(RateSpec),
    Paired(PairedSpec),
    Regression(RegressionSpec),
}

/// `kind = "quantile"`: the `quantile` of `metric` at most `max`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuantileSpec {
    /// Label in the outputs; generated from the other fields when absent.
    #[serde(default)]
    pub name: Option<String>,
    pub controller: String,
    /// Metric column (`rmse_z_m`, ...).
    pub metric: String,
    /// In (0, 1).
    pub quantile: f64,
    pub max: f64,
    #[serde(default = "default_confidence")]
    pub confidence: f64,
    #[serde(default)]
    pub diverged: DivergedRuns,
}

/// `kind = "rate"`: the divergence rate at most `max` (`metric = "divergence_rate"`), or the bounded
/// rate at least `min` (`metric = "bounded_rate"`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateSpec {
    #[serde(default)]
    pub name: Option<String>,
    pub controller: String,
    /// `divergence` or `bounded`.
    pub metric: String,
    #[serde(default)]
    pub max: Option<f64>,
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default = "default_confidence")]
    pub confidence: f64,
    /// A rate counts every flown run, so a diverged run is the event (or not bounded): only
    /// `worst`, which files of earlier versions wrote on every check.
    #[serde(default)]
    pub diverged: DivergedRuns,
}

/// `kind = "paired"`: the controller against a baseline on the same samples.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairedSpec {
    #[serde(default)]
    pub name: Option<String>,
    pub controller: String,
    /// A metric column; `divergence` or `bounded` with `test = "mcnemar"`.
    pub metric: String,
    /// `fraction_better` when absent.
    #[serde(default)]
    pub test: Option<PairedTest>,
    /// Lower bound of the fraction better (`fraction_better`).
    #[serde(default)]
    pub min: Option<f64>,
    /// Upper bound of the median difference or the rate difference.
    #[serde(default)]
    pub max: Option<f64>,
    /// The baseline controller (default the campaign's).
    #[serde(default)]
    pub baseline: Option<String>,
    #[serde(default = "default_confidence")]
    pub confidence: f64,
    #[serde(default)]
    pub diverged: DivergedRuns,
}

/// `kind = "regression"`: a statistic at most `max_increase` beyond a reference summary's.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegressionSpec {
    #[serde(default)]
    pub name: Option<String>,
    pub controller: String,
    /// A metric column, `divergence` or `bounded`.
    pub metric: String,
    /// `p50`, `p90`, `p95` (default) or `p99` for a metric.
    #[serde(default)]
    pub statistic: Option<String>,
    /// Allowed growth (relative for quantiles, absolute for rates).
    pub max_increase: f64,
    /// The reference `summary.parquet` (or `--reference`).
    #[serde(default)]
    pub reference: Option<String>,
    #[serde(default = "default_confidence")]
    pub confidence: f64,
    #[serde(default)]
    pub diverged: DivergedRuns,
}

fn default_confidence() -> f64 {
    0.95
}

/// The kind of a check, as `kind` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckKind {
    Quantile,
    Rate,
    Paired,
    Regression,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PairedTest {
    FractionBetter,
    MedianDifference,
    Mcnemar,
}

/// How a check counts diverged runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DivergedRuns {
    /// As +inf: a controller cannot pass a quantile check by diverging (default).
    #[default]
    Worst,
    /// Left out (the quantile of completed runs; pair with a rate check).
    Exclude,
}

/// What every kind has.
pub struct Shared<'a> {
    pub name: Option<&'a str>,
    pub controller: &'a str,
    pub metric: &'a str,
    pub confidence: f64,
    pub diverged: DivergedRuns,
}

impl CheckSpec {
    pub fn kind(&self) -> CheckKind {
        match self {
            CheckSpec::Quantile(_) => CheckKind::Quantile,
            CheckSpec::Rate(_) => CheckKind::Rate,
            CheckSpec::Paired(_) => CheckKind::Paired,
            CheckSpec::Regression(_) => CheckKind::Regression,
        }
    }

    /// The fields every kind has.
    pub fn shared(&self) -> Shared<'_> {
        macro_rules! shared {
            ($s:expr) => {
                Shared {
                    name: $s.name.as_deref(),
                    controller: &$s.controller,
                    metric: &$s.metric,
                    confidence: $s.confidence,
                    diverged: $s.diverged,
                }
            };
        }
        match self {
            CheckSpec::Quantile(s) => shared!(s),
            CheckSpec::Rate(s) => shared!(s),
            CheckSpec::Paired(s) => shared!(s),
            CheckSpec::Regression(s) => shared!(s),
        }
    }
}

/// A check as one flat table, in the order the resolved `campaign.toml` has always written them
/// (`name`, `kind`, `controller`, `metric`, the kind's fields, `confidence`, `diverged`), so a
/// campaign's provenance file reads the same whatever the in-memory shape.
#[derive(Serialize)]
struct Flat<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    name: Option<&'a str>,
    kind: CheckKind,
    controller: &'a str,
    metric: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    quantile: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    statistic: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    test: Option<PairedTest>,
    #[serde(skip_serializing_if = "Option::is_none")]
    baseline: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_increase: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reference: Option<&'a str>,
    confidence: f64,
    diverged: DivergedRuns,
}

impl Serialize for CheckSpec {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let s = self.shared();
        let mut flat = Flat {
            name: s.name,
            kind: self.kind(),
            controller: s.controller,
            metric: s.metric,
            quantile: None,
            statistic: None,
            max: None,
            min: None,
            test: None,
            baseline: None,
            max_increase: None,
            reference: None,
            confidence: s.confidence,
            diverged: s.diverged,
        };
        match self {
            CheckSpec::Quantile(q) => (flat.quantile, flat.max) = (Some(q.quantile), Some(q.max)),
            CheckSpec::Rate(r) => (flat.max, flat.min) = (r.max, r.min),
            CheckSpec::Paired(p) => {
                (flat.max, flat.min, flat.test) = (p.max, p.min, p.test);
                flat.baseline = p.baseline.as_deref();
            }
            CheckSpec::Regression(r) => {
                (flat.statistic, flat.max_increase) = (r.statistic.as_deref(), Some(r.max_increase));
                flat.reference = r.reference.as_deref();
            }
        }
        flat.serialize(serializer)
    }
}

/// A thresholds file: `[[check]]` entries only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdsFile {
    #[serde(rename = "check")]
    pub checks: Vec<CheckSpec>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<CheckSpec, String> {
        toml::from_str::<ThresholdsFile>(&format!("[[check]]\n{text}"))
            .map(|mut f| f.checks.remove(0))
            .map_err(|e| e.to_string())
    }

    #[test]
    fn each_kind_takes_its_own_fields() {
        let q = parse("kind = \"quantile\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nquantile = 0.9\nmax = 1.0")
            .unwrap();
        assert_eq!(q.kind(), CheckKind::Quantile);
        let e = parse("kind = \"quantile\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nquantile = 0.9").unwrap_err();
        assert!(e.contains("missing field `max`"), "{e}");
        let e =
            parse("kind = \"rate\"\ncontroller = \"mrac\"\nmetric = \"divergence_rate\"\nmax = 0.1\nquantile = 0.5")
                .unwrap_err();
        assert!(e.contains("unknown field `quantile`"), "{e}");
        let e = parse("kind = \"median\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"").unwrap_err();
        assert!(e.contains("unknown variant `median`"), "{e}");
    }

    #[test]
    fn a_check_serialises_flat_in_the_order_of_its_fields() {
        let p = parse(
            "metric = \"rmse_z_m\"\nkind = \"paired\"\ncontroller = \"mrac\"\nmin = 0.9\nname = \"x\"\nbaseline = \"lqr\"",
        )
        .unwrap();
        let text = toml::to_string(&ThresholdsFile {
            checks: vec![p.clone()],
        })
        .unwrap();
        assert_eq!(
            text,
            "[[check]]\nname = \"x\"\nkind = \"paired\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nmin = 0.9\nbaseline = \"lqr\"\nconfidence = 0.95\ndiverged = \"worst\"\n"
        );
        assert_eq!(
            parse(text.trim_start_matches("[[check]]\n")).unwrap(),
            p,
            "it reads back"
        );
    }
}
