//! What a worst-case search (`search.parquet`), a rare-event estimate (`estimate.parquet`) or a
//! Sobol' sensitivity study (`sensitivity_indices.parquet`) found, in a few numbers: kept as JSON
//! in the file's metadata (`quadmc_summary`), so the campaign report and the terminal read the
//! same facts the command printed. Each lives in a subfolder of the campaign's folder
//! (`search-<controller>/`, `estimate-<controller>/`, `sobol/`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::files::OutputError;
use super::parquet;
use crate::campaign::Campaign;
use crate::simulation::metrics::Outcome;

/// Metadata key of the summary.
pub const SUMMARY_KEY: &str = "quadmc_summary";

/// SHA-256 of what a flight of the campaign depends on: the resolved campaign without what only
/// says which samples a run draws and how it stores them (`[campaign]` samples, seed, sampling,
/// chunks, traces, description, the minimum relevant difference) and without its checks and sensitivity groups. A search or an estimate belongs in a
/// campaign folder's report when their fingerprints agree (e.g. a report of 2 000 samples and a
/// search over the same model), and not when an override changed the model.
pub fn fingerprint(campaign: &Campaign) -> String {
    let mut spec = campaign.spec().clone();
    let c = &mut spec.campaign;
    (c.description, c.seed, c.samples, c.chunk_size) = (String::new(), 0, 1, 1);
    (c.sampling, c.design_samples, c.trace_samples) = (Default::default(), None, Vec::new());
    c.minimum_relevant_difference = crate::campaign::spec::DEFAULT_MINIMUM_RELEVANT_DIFFERENCE;
    spec.checks = Vec::new();
    spec.sensitivity = Default::default();
    let text = toml::to_string(&spec).expect("a campaign spec always serialises");
    super::provenance::sha256_hex(text.as_bytes())
}

/// A number that may be infinite or NaN (a CoV with no failure), kept as a JSON number when finite
/// and as Rust's text for it ("inf", "NaN") otherwise: JSON has no such numbers, and serde_json
/// would write null and then refuse to read it back.
mod float {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_str(&v.to_string())
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Number {
            Finite(f64),
            Text(String),
        }
        match Number::deserialize(d)? {
            Number::Finite(v) => Ok(v),
            Number::Text(t) => t.parse().map_err(serde::de::Error::custom),
        }
    }
}

/// An optional float with ∞ and NaN as text, like [`float`].
mod optional_float {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(v) => super::float::serialize(v, s),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        #[derive(Deserialize)]
        struct Wrapped(#[serde(with = "super::float")] f64);
        Ok(Option::<Wrapped>::deserialize(d)?.map(|w| w.0))
    }
}

fn estimate_claim() -> String {
    "estimate".into()
}

/// An outcome kept as its words (`completed`, `diverged at 3.214 s (attitude_limit)`,
/// `panicked`, `invalid`), as files of earlier versions hold it: JSON has no NaN for a panic's
/// unknown time, and the words are what the report shows.
mod outcome_text {
    use serde::{Deserialize, Deserializer, Serializer};

    use crate::simulation::metrics::{DivergenceReason, Outcome};

    pub fn serialize<S: Serializer>(o: &Outcome, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(o)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Outcome, D::Error> {
        let text = String::deserialize(d)?;
        parse(&text).ok_or_else(|| serde::de::Error::custom(format!("not an outcome: {text:?}")))
    }

    /// The outcome its words say (the time as written, to the millisecond).
    pub fn parse(text: &str) -> Option<Outcome> {
        match text {
            "completed" => return Some(Outcome::Completed),
            "invalid" => return Some(Outcome::Invalid),
            "panicked" => {
                return Some(Outcome::Diverged {
                    reason: DivergenceReason::Panic,
                    t_s: f64::NAN,
                });
            }
            _ => {}
        }
        let rest = text.strip_prefix("diverged at ")?;
        let (t, reason) = rest.split_once(" s (")?;
        Some(Outcome::Diverged {
            reason: DivergenceReason::from_name(reason.strip_suffix(')')?)?,
            t_s: t.parse().ok()?,
        })
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn every_outcome_reads_back_from_its_words() {
            for o in [
                Outcome::Completed,
                Outcome::Invalid,
                Outcome::Diverged {
                    reason: DivergenceReason::AttitudeLimit,
                    t_s: 3.25,
                },
            ] {
                assert_eq!(parse(&o.to_string()), Some(o));
            }
            let panicked = parse("panicked").unwrap();
            assert_eq!(panicked.reason(), Some(DivergenceReason::Panic));
            assert_eq!(parse("diverged"), None);
        }
    }
}

/// One controller flown at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AtPoint {
    pub controller: String,
    /// None: no margin (invalid vehicle or panic).
    pub margin: Option<f64>,
    #[serde(with = "outcome_text")]
    pub outcome: Outcome,
}

/// The lowest-margin point a search evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorstPoint {
    /// Which found it: the search's method, or `random` (the baseline went lower).
    #[serde(default)]
    pub source: String,
    /// 1-based: the simulations its source had spent when it evaluated the point.
    pub evaluation: usize,
    pub margin: f64,
    #[serde(with = "outcome_text")]
    pub outcome: Outcome,
    /// The category of the categorical uncertainties it was searched in.
    pub category: Option<String>,
    /// Each random parameter's value at the point (key, value in the parameter's unit).
    pub parameters: Vec<(String, f64)>,
    /// Every controller of the campaign at the point.
    pub controllers: Vec<AtPoint>,
}

/// The best of plain random sampling with the same number of simulations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomBaseline {
    pub simulations: usize,
    pub best_margin: Option<f64>,
    pub failures: usize,
    /// 1-based index of the first failing sample.
    pub first_failure: Option<usize>,
}

/// What a worst-case search found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchSummary {
    pub campaign: String,
    /// [`fingerprint`] of the campaign searched.
    pub fingerprint: String,
    pub controller: String,
    pub method: String,
    pub budget: usize,
    pub radius: f64,
    pub sigma0: f64,
    pub seed: u64,
    /// The categories searched one after another (empty: no categorical uncertainty).
    pub categories: Vec<String>,
    pub restarts: u32,
    pub simulations: usize,
    pub failures: usize,
    /// 1-based index of the first failing evaluation.
    pub first_failure: Option<usize>,
    /// The search's own lowest margin.
    #[serde(default)]
    pub best_margin: Option<f64>,
    /// The lowest margin of the search and of the baseline together.
    pub worst: Option<WorstPoint>,
    pub random: Option<RandomBaseline>,
    /// What happened, in words: restarts from the baseline's best point, and which went lowest.
    #[serde(default)]
    pub notes: Vec<String>,
    /// The kernel that flew the simulations and its lanes, as in [`EstimateSummary`].
    #[serde(default)]
    pub kernel: String,
    #[serde(default)]
    pub lanes: usize,
}

/// What a rare-event estimate found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimateSummary {
    pub campaign: String,
    /// [`fingerprint`] of the campaign estimated.
    pub fingerprint: String,
    pub controller: String,
    pub method: String,
    #[serde(with = "float")]
    pub probability: f64,
    #[serde(with = "float")]
    pub interval_low: f64,
    #[serde(with = "float")]
    pub interval_high: f64,
    pub confidence: f64,
    #[serde(with = "float")]
    pub cov: f64,
    #[serde(with = "float")]
    pub cov_upper: f64,
    pub levels: usize,
    pub samples_per_level: usize,
    /// Subset simulation's p0, or importance sampling's rho (the share of a level kept).
    pub p0: f64,
    pub simulations: usize,
    /// False when the last level allowed still had too few failures.
    pub converged: bool,
    /// What the result claims: `estimate` (probability and interval), `upper_bound` (no
    /// failure reached: only the one-sided bound holds; probability and interval NaN), or
    /// `not_estimated` (no failure reached and nothing to bound it with).
    #[serde(default = "estimate_claim")]
    pub claim: String,
    /// The one-sided upper bound at `confidence` when the claim is `upper_bound`.
    #[serde(default, with = "optional_float")]
    pub upper_bound: Option<f64>,
    /// The independent draws of the standard-normal distribution the bound comes from, and how
    /// many of them failed.
    #[serde(default)]
    pub bound_draws: usize,
    #[serde(default)]
    pub bound_failures: usize,
    /// Whether the levels stalled (the margin reached a floor above 0).
    #[serde(default)]
    pub stalled: bool,
    /// The CoV of the interval (subset: sqrt(cov x cov_upper); importance sampling: cov).
    #[serde(default, with = "optional_float")]
    pub cov_interval: Option<f64>,
    /// Importance sampling: independent points of the final stage, how many failed, the Kish
    /// effective sample size of the failing points' weights and the CoV of those weights.
    #[serde(default)]
    pub final_samples: Option<usize>,
    #[serde(default)]
    pub final_failures: Option<usize>,
    #[serde(default, with = "optional_float")]
    pub ess: Option<f64>,
    #[serde(default, with = "optional_float")]
    pub weight_cov: Option<f64>,
    pub seed: u64,
    /// The kernel that flew the simulations (`simulation::kernel::Kernel::name`; every kernel
    /// gives the same bits) and its lanes; empty and 0 in files written before it was recorded.
    #[serde(default)]
    pub kernel: String,
    #[serde(default)]
    pub lanes: usize,
}

/// One Sobol' index row: a controller's response and one input (a group of sampled coordinates).
/// The numbers are None when the response has no indices, and `status` says why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SobolIndex {
    pub controller: String,
    /// `margin`, `failure`, or a metric's column.
    pub response: String,
    /// The group's name.
    pub input: String,
    pub s1: Option<f64>,
    pub s1_low: Option<f64>,
    pub s1_high: Option<f64>,
    pub st: Option<f64>,
    pub st_low: Option<f64>,
    pub st_high: Option<f64>,
    /// The sum of the response's first-order indices, and its interval.
    pub s1_sum: Option<f64>,
    pub s1_sum_low: Option<f64>,
    pub s1_sum_high: Option<f64>,
    /// Mean and variance of the response over A and B.
    pub mean: Option<f64>,
    pub variance: Option<f64>,
    /// Why there are no indices (None: they were computed).
    pub status: Option<String>,
    /// Why computed indices should be read with care (few failures carrying the variance).
    #[serde(default)]
    pub caution: Option<String>,
}

/// How one controller's flights of a sensitivity study ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyFlights {
    pub controller: String,
    pub flights: usize,
    pub diverged: usize,
    /// Margin <= 0: diverged or the requirement broken.
    pub failed: usize,
    /// No margin: an invalid vehicle or a panic.
    pub no_margin: usize,
}

/// What a Sobol' sensitivity study found (`sensitivity_indices.parquet`): its design and the
/// indices of margin and failure (every response's are in the file's rows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivitySummary {
    pub campaign: String,
    /// [`fingerprint`] of the campaign.
    pub fingerprint: String,
    /// Rows N of the base matrices.
    pub rows: usize,
    /// Each input: its name and its coordinates.
    pub groups: Vec<(String, Vec<String>)>,
    pub seed: u64,
    pub bootstrap: usize,
    pub confidence: f64,
    /// Flights in all, N (d + 2) per controller.
    pub simulations: usize,
    pub flights: Vec<StudyFlights>,
    pub kernel: String,
    pub lanes: usize,
    /// The rows of `margin` and `failure`.
    pub indices: Vec<SobolIndex>,
}

/// Reads the summary kept in a file's metadata.
pub fn read_summary<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, OutputError> {
    let kv = parquet::read_metadata(path)?;
    let text = kv
        .iter()
        .find(|(k, _)| k == SUMMARY_KEY)
        .map(|(_, v)| v)
        .ok_or_else(|| OutputError::format(path, format!("no {SUMMARY_KEY} metadata: not written by quadmc")))?;
    serde_json::from_str(text).map_err(|e| OutputError::format(path, format!("{SUMMARY_KEY}: {e}")))
}

/// The summaries found in a campaign folder's `<prefix>*/<file>` subfolders, in name order; a
/// subfolder whose file is missing or unreadable is skipped (an interrupted search writes
/// nothing there).
pub fn find<T: for<'de> Deserialize<'de>>(dir: &Path, prefix: &str, file: &str) -> Vec<(PathBuf, T)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut found: Vec<(PathBuf, T)> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix) && e.path().is_dir())
        .filter_map(|e| {
            let path = e.path().join(file);
            read_summary(&path).ok().map(|s| (e.path(), s))
        })
        .collect();
    found.sort_by(|a, b| a.0.cmp(&b.0));
    found
}
