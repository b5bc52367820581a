//! The campaign file exactly as written: serde types that mirror the TOML, with defaults and
//! `deny_unknown_fields` everywhere: the sections here, `[uncertainty]` in [`uncertainty`] and
//! the `[[check]]` entries (also of a thresholds file) in [`check`]. Semantic checks and unit
//! conversion happen when a [`super::Campaign`] is built from it; nothing here interprets values.

pub mod check;
pub mod uncertainty;

use serde::{Deserialize, Serialize};

use crate::control::ControllerSettings;
use crate::model::environment::{Environment, GustSpec, SensingSpec, SteadyWindSpec, TurbulenceSpec};
use crate::model::vehicle::VehicleParams;
use check::CheckSpec;
use uncertainty::UncertaintySpec;

/// A whole campaign file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSpec {
    pub campaign: CampaignSection,
    /// The nominal model the controllers are designed on (Table 1 "initial values" by default).
    #[serde(default = "VehicleParams::paper_nominal")]
    pub design: VehicleParams,
    /// The vehicle that flies (Table 1 "true values" by default, field by field). Sampled
    /// uncertainties replace its entries sample by sample; `simulate` flies it as given.
    #[serde(
        default = "VehicleParams::paper_true",
        with = "crate::model::parameters::plant_table"
    )]
    pub plant: VehicleParams,
    #[serde(default)]
    pub scenario: ScenarioSpec,
    /// The controllers to compare (`[[controller]]`); every one flies every sample.
    #[serde(rename = "controller")]
    pub controllers: Vec<ControllerSpec>,
    /// Sampled parameters; without it every sample flies the `[plant]` as given.
    #[serde(default)]
    pub uncertainty: UncertaintySpec,
    /// Threshold checks (`[[check]]`), judged by `quadmc check` and `quadmc run --check`.
    #[serde(default, rename = "check", skip_serializing_if = "Vec::is_empty")]
    pub checks: Vec<CheckSpec>,
    /// How `quadmc sensitivity` groups the sampled coordinates (`[sensitivity]`).
    #[serde(default, skip_serializing_if = "SensitivitySpec::is_empty")]
    pub sensitivity: SensitivitySpec,
}

/// `[sensitivity]`
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivitySpec {
    /// Named groups of sampled coordinates (`payload = ["payload.mass", "payload.x"]`), one Sobol'
    /// index per group; a coordinate in no group is a group of its own.
    #[serde(default)]
    pub groups: std::collections::BTreeMap<String, Vec<String>>,
}

impl SensitivitySpec {
    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }
}

/// `[campaign]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSection {
    /// Name; also the output folder `reports/<name>/`. Letters, digits, `-`, `_`, `.`.
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Master seed of the campaign's random streams.
    #[serde(default)]
    pub seed: u64,
    /// Number of uncertainty samples.
    #[serde(default = "one")]
    pub samples: u64,
    /// How the samples' uniforms are laid out: `random`, `latin_hypercube` or `sobol`.
    #[serde(default)]
    pub sampling: SamplingMethod,
    /// The controller the paired comparisons are against; default the first LQR.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<String>,
    /// Samples the design is laid out for (Latin hypercube strata), when more than `samples`:
    /// `samples` are then the first ones of a design of this size (set by `--until-decided`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_samples: Option<u64>,
    /// Samples per chunk: the unit of parallel work, of output files and of `--resume`.
    #[serde(default = "default_chunk_size")]
    pub chunk_size: u64,
    /// Samples whose full time series are kept (`traces.parquet`); any sample can be flown again
    /// with `quadmc rerun`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trace_samples: Vec<u64>,
    /// The smallest difference in tracking that matters, as a share of the baseline's median RMSE:
    /// a verdict calls smaller differences "no practical difference", however certain.
    #[serde(
        default = "default_minimum_relevant_difference",
        skip_serializing_if = "is_default_minimum_relevant_difference"
    )]
    pub minimum_relevant_difference: f64,
}

/// 5% of the baseline's median RMSE.
pub const DEFAULT_MINIMUM_RELEVANT_DIFFERENCE: f64 = 0.05;

fn default_minimum_relevant_difference() -> f64 {
    DEFAULT_MINIMUM_RELEVANT_DIFFERENCE
}

fn is_default_minimum_relevant_difference(v: &f64) -> bool {
    *v == DEFAULT_MINIMUM_RELEVANT_DIFFERENCE
}

/// How the uniform vectors of the samples are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SamplingMethod {
    /// Independent uniforms from each sample's stream.
    #[default]
    Random,
    /// Latin hypercube: in every dimension each of the N strata holds exactly one sample; the
    /// strata are assigned by a keyed permutation of the sample index, the position inside the
    /// stratum by the sample's stream.
    LatinHypercube,
    /// Owen-scrambled Sobol' points (Burley 2020, `sobol_burley`), point i for sample i; at most
    /// 65 536 samples, balanced for powers of two.
    Sobol,
}

impl SamplingMethod {
    /// Its name in the campaign file, the manifest and the Parquet metadata.
    pub fn as_str(self) -> &'static str {
        match self {
            SamplingMethod::Random => "random",
            SamplingMethod::LatinHypercube => "latin_hypercube",
            SamplingMethod::Sobol => "sobol",
        }
    }
}

/// Largest sample count the Sobol' design supports (the points of `sobol_burley`).
pub const SOBOL_MAX_SAMPLES: u64 = 1 << 16;

fn default_chunk_size() -> u64 {
    256
}

fn one() -> u64 {
    1
}

/// `[scenario]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioSpec {
    /// Simulated time (s).
    pub duration_s: f64,
    /// RK4 step (s).
    pub dt_s: f64,
    /// Keep every n-th grid point in recorded time series.
    pub record_every: usize,
    /// Piecewise-constant command profile; defaults to the profile of `docs/model.md` §5.
    pub commands: Vec<CommandSpec>,
    /// Motor faults.
    pub faults: Vec<FaultSpec>,
    pub initial: InitialSpec,
    pub limits: LimitsSpec,
    pub boundedness: BoundednessSpec,
    /// What a run must do for a positive robustness margin (docs/analysis.md).
    #[serde(skip_serializing_if = "RequirementSpec::is_default")]
    pub requirement: RequirementSpec,
    /// The steady wind (none by default).
    #[serde(skip_serializing_if = "is_default")]
    pub wind: SteadyWindSpec,
    /// A 1-cosine gust (none by default).
    #[serde(skip_serializing_if = "is_default")]
    pub gust: GustSpec,
    /// Dryden turbulence (none by default).
    #[serde(skip_serializing_if = "is_default")]
    pub turbulence: TurbulenceSpec,
    /// What the controllers measure (the true state by default).
    #[serde(skip_serializing_if = "is_default")]
    pub sensing: SensingSpec,
}

/// Whether a value is its type's default (tables left out of a written campaign).
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

impl ScenarioSpec {
    /// The environment's values as `[scenario]` gives them.
    pub fn environment(&self) -> Environment {
        Environment {
            wind: self.wind,
            gust: self.gust,
            turbulence: self.turbulence,
            sensing: self.sensing,
        }
    }

    /// Writes the environment's values back into `[scenario]`.
    pub fn set_environment(&mut self, env: &Environment) {
        self.wind = env.wind;
        self.gust = env.gust;
        self.turbulence = env.turbulence;
        self.sensing = env.sensing;
    }
}

/// `[scenario.requirement]`: the terms of the robustness margin of a completed run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RequirementSpec {
    /// Which `[scenario.limits]` grade a completed run by its closest approach: `true` (all),
    /// `false` (none) or a list of `tilt`, `altitude_error`, `rate`, `theta_hat`.
    pub limits: LimitSelection,
    /// End bounded (`[scenario.boundedness]`).
    pub bounded: bool,
    /// Metric thresholds, metric column to its largest allowed value (e.g. `rmse_z_m = 0.35`).
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub max: std::collections::BTreeMap<String, f64>,
    /// Weight w of motor saturation in the margin, 1 - w x the saturated share, in [0, 1).
    pub saturation: f64,
}

impl Default for RequirementSpec {
    fn default() -> Self {
        Self {
            limits: LimitSelection::All(true),
            bounded: true,
            max: Default::default(),
            saturation: crate::simulation::margin::DEFAULT_SATURATION_WEIGHT,
        }
    }
}

/// `[scenario.requirement].limits`: all or none of the limits, or a list of their names.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum LimitSelection {
    All(bool),
    Some(Vec<String>),
}

/// Read by hand for an error that says what is allowed (serde's untagged enums say only that no
/// variant matched).
impl<'de> Deserialize<'de> for LimitSelection {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Selection;
        impl<'de> serde::de::Visitor<'de> for Selection {
            type Value = LimitSelection;

            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("true, false or a list of limits (tilt, altitude_error, rate, theta_hat)")
            }

            fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<LimitSelection, E> {
                Ok(LimitSelection::All(v))
            }

            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<LimitSelection, A::Error> {
                let mut names = Vec::new();
                while let Some(name) = seq.next_element::<String>()? {
                    names.push(name);
                }
                Ok(LimitSelection::Some(names))
            }
        }
        deserializer.deserialize_any(Selection)
    }
}

impl RequirementSpec {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

impl Default for ScenarioSpec {
    fn default() -> Self {
        Self {
            duration_s: 20.0,
            dt_s: 0.001,
            record_every: 10,
            commands: crate::model::scenario::default_command_profile()
                .iter()
                .map(|c| CommandSpec {
                    t_s: c.t_s,
                    z_m: c.y_c[0],
                    phi_deg: round9(c.y_c[1].to_degrees()),
                    theta_deg: round9(c.y_c[2].to_degrees()),
                    psi_deg: round9(c.y_c[3].to_degrees()),
                })
                .collect(),
            faults: Vec::new(),
            initial: InitialSpec::default(),
            limits: LimitsSpec::default(),
            boundedness: BoundednessSpec::default(),
            requirement: RequirementSpec::default(),
            wind: Default::default(),
            gust: Default::default(),
            turbulence: Default::default(),
            sensing: Default::default(),
        }
    }
}

fn round9(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

/// One step of the command profile: from `t_s` on, track these values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandSpec {
    pub t_s: f64,
    /// Altitude above the start point, positive up (m).
    #[serde(default)]
    pub z_m: f64,
    #[serde(default)]
    pub phi_deg: f64,
    #[serde(default)]
    pub theta_deg: f64,
    #[serde(default)]
    pub psi_deg: f64,
}

/// A loss of effectiveness: from `t_s` on, motor `motor` (1-4) produces `gamma` of its thrust.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    pub t_s: f64,
    pub motor: usize,
    pub gamma: f64,
}

/// `[scenario.initial]`: the vehicle starts at the origin with these attitude, rates and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSpec {
    pub phi_deg: f64,
    pub theta_deg: f64,
    pub psi_deg: f64,
    pub p_deg_s: f64,
    pub q_deg_s: f64,
    pub r_deg_s: f64,
    pub u_m_s: f64,
    pub v_m_s: f64,
    pub w_m_s: f64,
}

/// `[scenario.limits]`: a run that crosses one ends as diverged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsSpec {
    pub max_tilt_deg: f64,
    pub max_altitude_error_m: f64,
    pub max_rate_deg_s: f64,
    pub max_theta_hat_norm: f64,
}

impl Default for LimitsSpec {
    fn default() -> Self {
        let l = crate::model::scenario::Limits::default();
        Self {
            max_tilt_deg: round9(l.max_tilt_rad.to_degrees()),
            max_altitude_error_m: l.max_altitude_error_m,
            max_rate_deg_s: round9(l.max_rate_rad_s.to_degrees()),
            max_theta_hat_norm: l.max_theta_hat_norm,
        }
    }
}

/// `[scenario.boundedness]`
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoundednessSpec {
    /// Final window (s).
    pub window_s: f64,
    /// Bound on |[e_z (m), e_phi, e_theta, e_psi (rad)]| over the window.
    pub bound: f64,
}

impl Default for BoundednessSpec {
    fn default() -> Self {
        let b = crate::model::scenario::Boundedness::default();
        Self {
            window_s: b.window_s,
            bound: b.bound,
        }
    }
}

/// `[[controller]]`: a name, `type = "lqr" | "mrac"` and that controller's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSpec {
    /// Unique label used in outputs. Letters, digits, `-`, `_`, `.`, `=`.
    pub name: String,
    /// Settings to sweep: each key is a settings field (dotted for nested ones, e.g.
    /// `projection.theta_max`), each value a list. The controller expands into the cartesian
    /// product, named `name[key=value,...]`, all flying the same samples.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub sweep: toml::Table,
    #[serde(flatten)]
    pub settings: ControllerSettings,
}
