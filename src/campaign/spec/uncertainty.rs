//! `[uncertainty]` as written: which parameters are sampled and from which distribution, the
//! choice of failing motors and the payload model.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A distribution as the campaign file writes it: `{ dist = "normal", mean = 1.9, sd = 0.1 }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
pub enum DistributionSpec {
    /// Always `value`.
    Fixed { value: f64 },
    /// Uniform on [low, high].
    Uniform { low: f64, high: f64 },
    /// Normal with mean and standard deviation (unbounded: only for parameters that allow any value).
    Normal { mean: f64, sd: f64 },
    /// Normal restricted to [low, high] by true truncation (renormalised density, never clamping).
    TruncatedNormal { mean: f64, sd: f64, low: f64, high: f64 },
    /// exp(N(mu, sigma^2)): mu and sigma are of the logarithm; the median is exp(mu).
    Lognormal { mu: f64, sigma: f64 },
    /// Beta(alpha, beta) scaled to [low, high] (default [0, 1]).
    Beta {
        alpha: f64,
        beta: f64,
        #[serde(default)]
        low: f64,
        #[serde(default = "one")]
        high: f64,
    },
    /// One of `values`, with probabilities proportional to `weights` (default equal).
    Choice {
        values: Vec<f64>,
        #[serde(default)]
        weights: Vec<f64>,
    },
}

fn one() -> f64 {
    1.0
}

/// `[uncertainty.fault_motors]`: which motors fail, as a choice among sets of motor numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultMotorsSpec {
    pub sets: Vec<Vec<usize>>,
    #[serde(default)]
    pub weights: Vec<f64>,
}

/// `[uncertainty.payload]`: a payload of sampled mass and mounting position on the `[plant]`
/// vehicle; mass, centre of gravity and inertia (parallel-axis, products included) are derived.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// Payload mass (kg).
    pub mass: DistributionSpec,
    /// Position of the payload's centre in the body frame (m); default 0.
    #[serde(default = "zero_dist")]
    pub x: DistributionSpec,
    #[serde(default = "zero_dist")]
    pub y: DistributionSpec,
    #[serde(default = "zero_dist")]
    pub z: DistributionSpec,
    /// Dimensions of the payload as a uniform box (m), for its own inertia; default a point mass.
    #[serde(default)]
    pub size: [f64; 3],
}

fn zero_dist() -> DistributionSpec {
    DistributionSpec::Fixed { value: 0.0 }
}

/// `[uncertainty]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct UncertaintySpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault_motors: Option<FaultMotorsSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<PayloadSpec>,
    /// `[uncertainty.wind]`, `[uncertainty.gust]`, `[uncertainty.turbulence]`: the keys of
    /// `[scenario.<table>]` to their distributions.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub wind: BTreeMap<String, DistributionSpec>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub gust: BTreeMap<String, DistributionSpec>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub turbulence: BTreeMap<String, DistributionSpec>,
    /// `[uncertainty.sensing.<group>]`: noise and biases to their distributions.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sensing: BTreeMap<String, BTreeMap<String, DistributionSpec>>,
    /// Parameter key (see [`crate::model::parameters::PARAMETERS`]) to distribution.
    #[serde(flatten)]
    pub parameters: BTreeMap<String, DistributionSpec>,
}

impl UncertaintySpec {
    /// Every distribution under its registry key: the flat keys as written, the nested tables'
    /// as `wind.speed`, `sensing.rates.noise`.
    pub fn keyed(&self) -> BTreeMap<String, &DistributionSpec> {
        let mut all: BTreeMap<String, &DistributionSpec> =
            self.parameters.iter().map(|(k, d)| (k.clone(), d)).collect();
        for (table, map) in [
            ("wind", &self.wind),
            ("gust", &self.gust),
            ("turbulence", &self.turbulence),
        ] {
            all.extend(map.iter().map(|(k, d)| (format!("{table}.{k}"), d)));
        }
        for (group, map) in &self.sensing {
            all.extend(map.iter().map(|(k, d)| (format!("sensing.{group}.{k}"), d)));
        }
        all
    }
}
