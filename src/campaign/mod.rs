//! Campaign files: parsing ([`spec`], serde, exactly the TOML) and validation into a typed
//! [`Campaign`] whose invariants hold, so nothing downstream re-checks input. Every error names the
//! field path (`plant.mass`, `scenario.commands[2].t_s`), the value and what is allowed, with the
//! TOML line and column.

pub mod spec;
pub mod uncertainty;

use std::path::Path;

use nalgebra::{Vector3, Vector4};

use crate::control::ControllerSettings;
use crate::control::mrac::MracSettings;
use crate::model::parameters::{self, Parameter, Target};
use crate::model::scenario::{Boundedness, CommandStep, FaultEvent, InitialConditions, Limits, Scenario};
use crate::model::vehicle::{MOTORS, VehicleParams};
use crate::sampling::{SOBOL_MAX_SAMPLES, SamplingMethod};
use spec::{CampaignSpec, ScenarioSpec};
use uncertainty::{Distribution, UncertaintySpec, check_support};

/// A campaign file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    #[error("cannot read {path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// Syntax, type, unknown or missing keys (the message carries the TOML location).
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    /// A value outside what the model allows.
    #[error("{file}{location}: {path}{}: {allowed}", equals(value))]
    Invalid {
        file: String,
        location: String,
        path: String,
        value: String,
        allowed: String,
    },
}

/// " = value" for an error message, or nothing when the value is part of the explanation.
fn equals(value: &str) -> String {
    if value.is_empty() {
        String::new()
    } else {
        format!(" = {value}")
    }
}

/// A semantic error before it is located in a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    pub path: String,
    pub value: String,
    pub allowed: String,
}

impl Invalid {
    pub(crate) fn new(path: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// One controller of the campaign, by name.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedController {
    pub name: String,
    pub settings: ControllerSettings,
}

/// An uncertain parameter and its validated distribution.
#[derive(Debug, Clone)]
pub struct UncertainParam {
    pub def: &'static Parameter,
    pub distribution: Distribution,
}

/// The validated `[uncertainty]` table.
#[derive(Debug, Clone, Default)]
pub struct Uncertainty {
    /// In the order of [`parameters::PARAMETERS`].
    pub parameters: Vec<UncertainParam>,
    /// Sets of failing motors (1-based) and their cumulative probabilities.
    pub fault_motors: Option<(Vec<Vec<usize>>, Vec<f64>)>,
    /// Payload box size when the payload model is used.
    pub payload_size: Option<[f64; 3]>,
}

impl Uncertainty {
    /// Number of dimensions of a sample's uniform vector.
    pub fn dimensions(&self) -> usize {
        self.parameters.iter().filter(|p| p.distribution.is_random()).count()
            + self.fault_motors.as_ref().is_some_and(|(sets, _)| sets.len() > 1) as usize
    }

    /// Whether the campaign samples a motor fault (which then replaces `[scenario].faults`).
    pub fn samples_fault(&self) -> bool {
        self.fault_motors.is_some()
            || self
                .parameters
                .iter()
                .any(|p| matches!(p.def.target, Target::FaultGamma(_) | Target::FaultTime))
    }
}

/// A validated campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The file as parsed, with every default filled in (written out as `campaign.toml`).
    pub spec: CampaignSpec,
    pub name: String,
    pub seed: u64,
    pub samples: u64,
    pub sampling: SamplingMethod,
    /// Size of the sampling design (>= samples): sample i is the same in any campaign of this
    /// design size, whatever `samples` is.
    pub design_samples: u64,
    pub chunk_size: u64,
    pub checks: Vec<crate::checks::CheckSpec>,
    pub trace_samples: Vec<u64>,
    /// Name of the baseline controller of paired comparisons.
    pub baseline: String,
    pub uncertainty: Uncertainty,
    /// Things worth saying that do not stop the campaign (e.g. a Sobol' count that is not a
    /// power of two).
    pub warnings: Vec<String>,
    pub design: VehicleParams,
    pub plant: VehicleParams,
    pub scenario: Scenario,
    pub record_every: usize,
    pub controllers: Vec<NamedController>,
}

impl Campaign {
    /// Reads, parses and validates a campaign file.
    pub fn load(path: &Path) -> Result<Self, CampaignError> {
        let text = std::fs::read_to_string(path).map_err(|source| CampaignError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses and validates campaign text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, CampaignError> {
        Self::parse_with_overrides(text, file, &[])
    }

    /// Like [`Campaign::parse`], with `path = value` overrides applied on top of the file (as
    /// `--set` gives them). Errors in overridden values carry no line number.
    pub fn parse_with_overrides(
        text: &str,
        file: &str,
        overrides: &[(String, toml::Value)],
    ) -> Result<Self, CampaignError> {
        let parse_error = |e: toml::de::Error| CampaignError::Parse {
            file: file.into(),
            message: e.to_string().trim_end().to_string(),
        };
        let spec: CampaignSpec = if overrides.is_empty() {
            toml::from_str(text).map_err(parse_error)?
        } else {
            let mut doc = toml::Value::Table(text.parse::<toml::Table>().map_err(parse_error)?);
            for (path, value) in overrides {
                set_path(&mut doc, path, value.clone()).map_err(|e| CampaignError::Invalid {
                    file: file.into(),
                    location: String::new(),
                    path: path.clone(),
                    value: value.to_string(),
                    allowed: format!("cannot override: {e}"),
                })?;
            }
            doc.try_into().map_err(|e: toml::de::Error| CampaignError::Parse {
                file: format!("{file} (with --set overrides)"),
                message: e.message().to_string(),
            })?
        };
        Self::from_spec(spec).map_err(|inv| CampaignError::Invalid {
            file: file.into(),
            location: locate(text, &inv.path)
                .map(|(l, c)| format!(":{l}:{c}"))
                .unwrap_or_default(),
            path: inv.path,
            value: inv.value,
            allowed: inv.allowed,
        })
    }

    /// Validates a parsed spec.
    pub fn from_spec(spec: CampaignSpec) -> Result<Self, Invalid> {
        let c = &spec.campaign;
        if c.name.is_empty()
            || !c
                .name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch))
        {
            return Err(Invalid::new(
                "campaign.name",
                format!("{:?}", c.name),
                "must be non-empty and use only letters, digits, '-', '_', '.'",
            ));
        }
        if c.samples == 0 {
            return Err(Invalid::new("campaign.samples", 0, "must be at least 1"));
        }
        validate_vehicle("design", &spec.design)?;
        validate_vehicle("plant", &spec.plant)?;
        if spec.design.gamma != [1.0; MOTORS] {
            return Err(Invalid::new(
                "design.gamma",
                format!("{:?}", spec.design.gamma),
                "the design model has healthy motors: all 1",
            ));
        }
        let scenario = scenario_from_spec(
            &spec.scenario,
            &spec.plant,
            spec.uncertainty.parameters.contains_key("tau_motor"),
        )?;
        let controllers = controllers_from_spec(&spec)?;
        let uncertainty = uncertainty_from_spec(&spec.uncertainty, &scenario, &spec.plant)?;
        let mut warnings = Vec::new();
        if c.sampling == SamplingMethod::Sobol {
            if c.samples > SOBOL_MAX_SAMPLES {
                return Err(Invalid::new(
                    "campaign.samples",
                    c.samples,
                    format!(
                        "the Sobol' design supports at most {SOBOL_MAX_SAMPLES} samples; use latin_hypercube or random"
                    ),
                ));
            }
            if !c.samples.is_power_of_two() {
                warnings.push(format!(
                    "campaign.samples = {} is not a power of two: a Sobol' design is balanced only for powers of two (e.g. {})",
                    c.samples,
                    c.samples.next_power_of_two()
                ));
            }
        }
        if c.chunk_size == 0 {
            return Err(Invalid::new("campaign.chunk_size", 0, "must be at least 1"));
        }
        if let Some(&s) = c.trace_samples.iter().find(|s| **s >= c.samples) {
            return Err(Invalid::new(
                "campaign.trace_samples",
                s,
                format!("sample indices run from 0 to {}", c.samples - 1),
            ));
        }
        let baseline = match &c.baseline {
            Some(b) => {
                if !controllers.iter().any(|n| &n.name == b) {
                    return Err(Invalid::new(
                        "campaign.baseline",
                        format!("{b:?}"),
                        format!(
                            "must name a controller: {}",
                            controllers
                                .iter()
                                .map(|n| n.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                }
                b.clone()
            }
            None => controllers
                .iter()
                .find(|n| matches!(n.settings, ControllerSettings::Lqr(_)))
                .unwrap_or(&controllers[0])
                .name
                .clone(),
        };
        let design_samples = c.design_samples.unwrap_or(c.samples);
        if design_samples < c.samples {
            return Err(Invalid::new(
                "campaign.design_samples",
                design_samples,
                format!("must be at least campaign.samples = {}", c.samples),
            ));
        }
        if c.sampling == SamplingMethod::Sobol && design_samples > SOBOL_MAX_SAMPLES {
            return Err(Invalid::new(
                "campaign.design_samples",
                design_samples,
                format!("the Sobol' design supports at most {SOBOL_MAX_SAMPLES} samples"),
            ));
        }
        let names: Vec<String> = controllers.iter().map(|c| c.name.clone()).collect();
        crate::checks::validate(&spec.checks, &names, &baseline)
            .map_err(|e| Invalid::new(e.path.clone(), "", e.message.clone()))?;
        Ok(Self {
            name: c.name.clone(),
            seed: c.seed,
            samples: c.samples,
            design_samples,
            checks: spec.checks.clone(),
            sampling: c.sampling,
            chunk_size: c.chunk_size,
            trace_samples: c.trace_samples.clone(),
            baseline,
            uncertainty,
            warnings,
            design: spec.design,
            plant: spec.plant,
            record_every: spec.scenario.record_every,
            scenario,
            controllers,
            spec,
        })
    }

    /// The campaign as resolved (every default filled in), as TOML.
    pub fn resolved_toml(&self) -> String {
        toml::to_string(&self.spec).expect("a campaign spec always serialises")
    }
}

fn validate_vehicle(table: &str, p: &VehicleParams) -> Result<(), Invalid> {
    p.validate()
        .map_err(|e| Invalid::new(format!("{table}.{}", e.field), e.value, e.allowed))
}

fn finite_positive(path: &str, v: f64, unit: &str) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(path, v, format!("must be a finite number > 0 ({unit})")))
    }
}

/// Most RK4 steps a scenario may take (10^7: about 2.8 h at 1 ms); recorded time series are
/// preallocated, so an absurd duration must be an input error, not an allocation failure.
pub const MAX_STEPS: f64 = 1e7;

fn scenario_from_spec(s: &ScenarioSpec, plant: &VehicleParams, tau_sampled: bool) -> Result<Scenario, Invalid> {
    finite_positive("scenario.duration_s", s.duration_s, "s")?;
    finite_positive("scenario.dt_s", s.dt_s, "s")?;
    if s.dt_s > s.duration_s {
        return Err(Invalid::new(
            "scenario.dt_s",
            s.dt_s,
            format!("must not exceed scenario.duration_s = {} s", s.duration_s),
        ));
    }
    if s.duration_s / s.dt_s > MAX_STEPS {
        return Err(Invalid::new(
            "scenario.duration_s",
            s.duration_s,
            format!("at dt_s = {} s this is more than {MAX_STEPS:e} steps", s.dt_s),
        ));
    }
    // RK4 is stable on the motor lag for dt < 2.78 tau, but accurate only well inside it. (A sampled
    // time constant is checked against its distribution instead.)
    let dt_max = plant.tau_motor / 10.0;
    if !tau_sampled && s.dt_s > dt_max {
        return Err(Invalid::new(
            "scenario.dt_s",
            s.dt_s,
            format!(
                "must be at most a tenth of the motor time constant (plant.tau_motor = {} s), i.e. <= {dt_max} s",
                plant.tau_motor
            ),
        ));
    }
    if s.record_every == 0 {
        return Err(Invalid::new("scenario.record_every", 0, "must be at least 1"));
    }
    let lim = &s.limits;
    if !(lim.max_tilt_deg > 0.0 && lim.max_tilt_deg < 89.0) {
        return Err(Invalid::new(
            "scenario.limits.max_tilt_deg",
            lim.max_tilt_deg,
            "must lie in (0, 89) degrees so the Euler angles stay defined",
        ));
    }
    finite_positive("scenario.limits.max_altitude_error_m", lim.max_altitude_error_m, "m")?;
    finite_positive("scenario.limits.max_rate_deg_s", lim.max_rate_deg_s, "deg/s")?;
    finite_positive(
        "scenario.limits.max_theta_hat_norm",
        lim.max_theta_hat_norm,
        "dimensionless",
    )?;
    let b = &s.boundedness;
    if !(b.window_s > 0.0 && b.window_s <= s.duration_s) {
        return Err(Invalid::new(
            "scenario.boundedness.window_s",
            b.window_s,
            format!("must lie in (0, duration_s = {}] s", s.duration_s),
        ));
    }
    finite_positive("scenario.boundedness.bound", b.bound, "norm of [m, rad, rad, rad]")?;

    if s.commands.is_empty() {
        return Err(Invalid::new(
            "scenario.commands",
            "[]",
            "needs at least one command step (omit the key for the default profile)",
        ));
    }
    let mut last_t = f64::NEG_INFINITY;
    let mut commands = Vec::with_capacity(s.commands.len());
    for (i, c) in s.commands.iter().enumerate() {
        let p = format!("scenario.commands[{i}]");
        if !(c.t_s >= 0.0 && c.t_s <= s.duration_s) {
            return Err(Invalid::new(
                format!("{p}.t_s"),
                c.t_s,
                format!("must lie in [0, duration_s = {}] s", s.duration_s),
            ));
        }
        if c.t_s <= last_t {
            return Err(Invalid::new(
                format!("{p}.t_s"),
                c.t_s,
                "command times must increase strictly",
            ));
        }
        last_t = c.t_s;
        for (field, v) in [("phi_deg", c.phi_deg), ("theta_deg", c.theta_deg)] {
            if !(v.is_finite() && v.abs() < lim.max_tilt_deg) {
                return Err(Invalid::new(
                    format!("{p}.{field}"),
                    v,
                    format!(
                        "|{field}| must be below scenario.limits.max_tilt_deg = {}",
                        lim.max_tilt_deg
                    ),
                ));
            }
        }
        // Yaw is read from the attitude in (-180, 180]; commands within +/-90 degrees keep the
        // tracked yaw away from the wrap-around.
        if !(c.psi_deg.is_finite() && c.psi_deg.abs() < 90.0) {
            return Err(Invalid::new(
                format!("{p}.psi_deg"),
                c.psi_deg,
                "must lie in (-90, 90) degrees",
            ));
        }
        if !c.z_m.is_finite() {
            return Err(Invalid::new(format!("{p}.z_m"), c.z_m, "must be finite (m)"));
        }
        // The altitude-error limit is checked against the command, so a bigger step would end
        // every run the moment it is commanded.
        let previous_z = if i == 0 { 0.0 } else { s.commands[i - 1].z_m };
        if (c.z_m - previous_z).abs() >= lim.max_altitude_error_m {
            return Err(Invalid::new(
                format!("{p}.z_m"),
                c.z_m,
                format!(
                    "an altitude step of {} m from {previous_z} m is at least scenario.limits.max_altitude_error_m = {} m: every run would end at the step",
                    (c.z_m - previous_z).abs(),
                    lim.max_altitude_error_m
                ),
            ));
        }
        commands.push(CommandStep {
            t_s: c.t_s,
            y_c: Vector4::new(
                c.z_m,
                c.phi_deg.to_radians(),
                c.theta_deg.to_radians(),
                c.psi_deg.to_radians(),
            ),
        });
    }
    if s.commands[0].t_s != 0.0 {
        return Err(Invalid::new(
            "scenario.commands[0].t_s",
            s.commands[0].t_s,
            "the first command must start at t_s = 0",
        ));
    }
    let mut faults = Vec::with_capacity(s.faults.len());
    let mut last_t = f64::NEG_INFINITY;
    for (i, f) in s.faults.iter().enumerate() {
        let p = format!("scenario.faults[{i}]");
        if !(f.t_s >= 0.0 && f.t_s <= s.duration_s) {
            return Err(Invalid::new(
                format!("{p}.t_s"),
                f.t_s,
                format!("must lie in [0, duration_s = {}] s", s.duration_s),
            ));
        }
        if f.t_s < last_t {
            return Err(Invalid::new(format!("{p}.t_s"), f.t_s, "fault times must not decrease"));
        }
        last_t = f.t_s;
        if !(1..=MOTORS).contains(&f.motor) {
            return Err(Invalid::new(
                format!("{p}.motor"),
                f.motor,
                "must be a motor number 1-4 (1 front-right, 2 front-left, 3 rear-left, 4 rear-right)",
            ));
        }
        if !(0.0..=1.0).contains(&f.gamma) {
            return Err(Invalid::new(
                format!("{p}.gamma"),
                f.gamma,
                "motor effectiveness must lie in [0, 1]",
            ));
        }
        faults.push(FaultEvent {
            t_s: f.t_s,
            motor: f.motor - 1,
            gamma: f.gamma,
        });
    }
    let init = &s.initial;
    for (field, v) in [("phi_deg", init.phi_deg), ("theta_deg", init.theta_deg)] {
        if !(v.is_finite() && v.abs() < lim.max_tilt_deg) {
            return Err(Invalid::new(
                format!("scenario.initial.{field}"),
                v,
                format!(
                    "|{field}| must be below scenario.limits.max_tilt_deg = {}",
                    lim.max_tilt_deg
                ),
            ));
        }
    }
    if !(init.psi_deg.is_finite() && init.psi_deg.abs() < 90.0) {
        return Err(Invalid::new(
            "scenario.initial.psi_deg",
            init.psi_deg,
            "must lie in (-90, 90) degrees",
        ));
    }
    let initial = InitialConditions {
        euler: Vector3::new(init.phi_deg, init.theta_deg, init.psi_deg).map(f64::to_radians),
        rates: Vector3::new(init.p_deg_s, init.q_deg_s, init.r_deg_s).map(f64::to_radians),
        velocity: Vector3::new(init.u_m_s, init.v_m_s, init.w_m_s),
    };
    if !(initial
        .euler
        .iter()
        .chain(initial.rates.iter())
        .chain(initial.velocity.iter())
        .all(|v| v.is_finite()))
    {
        return Err(Invalid::new(
            "scenario.initial",
            "non-finite",
            "initial conditions must be finite",
        ));
    }
    Ok(Scenario {
        duration_s: s.duration_s,
        dt_s: s.dt_s,
        commands,
        faults,
        initial,
        limits: Limits {
            max_tilt_rad: lim.max_tilt_deg.to_radians(),
            max_altitude_error_m: lim.max_altitude_error_m,
            max_rate_rad_s: lim.max_rate_deg_s.to_radians(),
            max_theta_hat_norm: lim.max_theta_hat_norm,
        },
        boundedness: Boundedness {
            window_s: b.window_s,
            bound: b.bound,
        },
    })
}

fn controllers_from_spec(spec: &CampaignSpec) -> Result<Vec<NamedController>, Invalid> {
    if spec.controllers.is_empty() {
        return Err(Invalid::new(
            "controller",
            "[]",
            "at least one [[controller]] is needed",
        ));
    }
    let mut out: Vec<NamedController> = Vec::new();
    for (i, c) in spec.controllers.iter().enumerate() {
        let p = format!("controller[{i}]");
        if c.name.is_empty()
            || !c
                .name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "-_.=".contains(ch))
        {
            return Err(Invalid::new(
                format!("{p}.name"),
                format!("{:?}", c.name),
                "must be non-empty and use only letters, digits, '-', '_', '.', '='",
            ));
        }
        for (name, settings) in expand_sweep(&p, c)? {
            if out.iter().any(|o| o.name == name) {
                return Err(Invalid::new(
                    format!("{p}.name"),
                    format!("{name:?}"),
                    "controller names must be unique",
                ));
            }
            validate_controller(&p, &settings)?;
            // A controller that cannot be designed (no stabilising Riccati solution) is an input error.
            settings.build(&spec.design).map_err(|e| {
                Invalid::new(
                    format!("{p}.type"),
                    &name,
                    format!("cannot be designed on the design model: {e}"),
                )
            })?;
            out.push(NamedController { name, settings });
        }
    }
    Ok(out)
}

/// Expands a controller's `sweep` table into the cartesian product of its values, in key order of
/// the file, the last key varying fastest.
fn expand_sweep(p: &str, c: &spec::ControllerSpec) -> Result<Vec<(String, ControllerSettings)>, Invalid> {
    if c.sweep.is_empty() {
        return Ok(vec![(c.name.clone(), c.settings.clone())]);
    }
    let base = toml::Value::try_from(&c.settings).expect("controller settings serialise");
    let mut combos: Vec<(Vec<String>, toml::Value)> = vec![(Vec::new(), base)];
    for (key, values) in &c.sweep {
        let kp = format!("{p}.sweep.{key}");
        if key == "type" {
            return Err(Invalid::new(
                kp,
                key,
                "the controller type cannot be swept; use another [[controller]]",
            ));
        }
        let list = values.as_array().filter(|a| !a.is_empty()).ok_or_else(|| {
            Invalid::new(
                &kp,
                values.to_string(),
                "a sweep value must be a non-empty list, e.g. [0.1, 1.0, 10.0]",
            )
        })?;
        let mut next = Vec::with_capacity(combos.len() * list.len());
        for (labels, table) in &combos {
            for v in list {
                let mut t = table.clone();
                set_path(&mut t, key, v.clone()).map_err(|e| Invalid::new(&kp, v.to_string(), e))?;
                let mut labels = labels.clone();
                labels.push(format!("{key}={}", sweep_label(v)));
                next.push((labels, t));
            }
        }
        combos = next;
    }
    combos
        .into_iter()
        .map(|(labels, table)| {
            let settings: ControllerSettings = table.try_into().map_err(|e: toml::de::Error| {
                Invalid::new(
                    format!("{p}.sweep"),
                    labels.join(","),
                    format!("gives invalid settings: {}", e.message()),
                )
            })?;
            Ok((format!("{}[{}]", c.name, labels.join(",")), settings))
        })
        .collect()
}

fn sweep_label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Sets a dotted path (`a.b`, `controller[1].gamma`) in a TOML value, creating intermediate tables.
/// Fails when an index is out of range or a segment is not a table.
fn set_path(root: &mut toml::Value, path: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = root;
    for (i, part) in parts.iter().enumerate() {
        let (key, index) = match part.split_once('[') {
            Some((k, rest)) => {
                let idx = rest
                    .trim_end_matches(']')
                    .parse::<usize>()
                    .map_err(|_| format!("bad index in `{part}`"))?;
                (k, Some(idx))
            }
            None => (*part, None),
        };
        let toml::Value::Table(table) = cur else {
            return Err(format!("`{key}` is not inside a table"));
        };
        let last = i + 1 == parts.len();
        if last && index.is_none() {
            table.insert(key.to_string(), value);
            return Ok(());
        }
        let entry = table
            .entry(key.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match index {
            Some(idx) => {
                let arr = entry.as_array_mut().ok_or_else(|| format!("`{key}` is not a list"))?;
                let len = arr.len();
                let item = arr
                    .get_mut(idx)
                    .ok_or_else(|| format!("`{key}` has {len} entries, no index {idx}"))?;
                if last {
                    *item = value;
                    return Ok(());
                }
                item
            }
            None => entry,
        };
    }
    Ok(())
}

/// Parses a command-line override `path=value`; the value is read as a TOML value (number, string,
/// list, inline table), and as a bare string when it is not one.
pub fn parse_override(s: &str) -> Result<(String, toml::Value), String> {
    let (path, raw) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: an override is KEY=VALUE, e.g. scenario.dt_s=0.0005"))?;
    let value = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    Ok((path.trim().to_string(), value))
}

fn uncertainty_from_spec(
    spec: &UncertaintySpec,
    scenario: &Scenario,
    plant: &VehicleParams,
) -> Result<Uncertainty, Invalid> {
    for key in spec.parameters.keys() {
        if !parameters::uncertainty_keys().any(|p| p.key == key) {
            let allowed: Vec<&str> = parameters::uncertainty_keys().map(|p| p.key).collect();
            return Err(Invalid::new(
                format!("uncertainty.{key}"),
                key,
                format!(
                    "unknown parameter; the parameters that can be sampled are {}, and the tables fault_motors and payload",
                    allowed.join(", ")
                ),
            ));
        }
    }
    let mut params = Vec::new();
    for def in parameters::uncertainty_keys() {
        let Some(dspec) = spec.parameters.get(def.key) else {
            continue;
        };
        let path = format!("uncertainty.{}", def.key);
        let distribution = Distribution::from_spec(dspec, &path, def.unit)?;
        check_support(def, &path, &distribution, dspec)?;
        let (lo, hi) = distribution.support();
        if matches!(def.target, Target::FaultTime) && hi > scenario.duration_s {
            return Err(Invalid::new(
                format!("{path}.high"),
                hi,
                format!(
                    "a fault must strike within the run, [0, duration_s = {}] s",
                    scenario.duration_s
                ),
            ));
        }
        if def.key == "tau_motor" && lo <= 0.0 {
            return Err(Invalid::new(
                path.clone(),
                "",
                "a motor time constant that can come arbitrarily close to 0 s cannot keep scenario.dt_s at a tenth of it: bound it below (truncated_normal, uniform or beta)",
            ));
        }
        if def.key == "tau_motor" && scenario.dt_s > lo / 10.0 {
            return Err(Invalid::new(
                format!("{path}.low"),
                lo,
                format!(
                    "scenario.dt_s = {} s must be at most a tenth of the smallest motor time constant the distribution allows",
                    scenario.dt_s
                ),
            ));
        }
        if matches!(def.target, Target::InitialAngle(2)) && (lo <= -90.0 || hi >= 90.0) {
            return Err(Invalid::new(
                path.clone(),
                format!("[{lo}, {hi}]"),
                "the initial yaw must stay within (-90, 90) degrees, like the commands",
            ));
        }
        if let Target::InitialAngle(i) = def.target {
            let max_tilt = scenario.limits.max_tilt_rad.to_degrees();
            if i < 2 && (lo <= -max_tilt || hi >= max_tilt) {
                return Err(Invalid::new(
                    path.to_string(),
                    format!("[{lo}, {hi}]"),
                    format!("initial roll and pitch must stay below scenario.limits.max_tilt_deg = {max_tilt}"),
                ));
            }
        }
        params.push(UncertainParam { def, distribution });
    }
    let mut payload_size = None;
    if let Some(payload) = &spec.payload {
        for key in parameters::PARAMETERS
            .iter()
            .filter(|p| p.payload_derived)
            .map(|p| p.key)
        {
            if spec.parameters.contains_key(key) {
                return Err(Invalid::new(
                    format!("uncertainty.{key}"),
                    key,
                    "the payload model derives mass, inertia and centre of gravity: sample either the payload or these parameters, not both",
                ));
            }
        }
        for (i, s) in payload.size.iter().enumerate() {
            if !(s.is_finite() && *s >= 0.0) {
                return Err(Invalid::new(
                    format!("uncertainty.payload.size[{i}]"),
                    s,
                    "box dimensions must be finite and >= 0 (m)",
                ));
            }
        }
        for (def, dspec) in parameters::payload_parameters().zip([&payload.mass, &payload.x, &payload.y, &payload.z]) {
            let path = format!("uncertainty.{}", def.key);
            let distribution = Distribution::from_spec(dspec, &path, def.unit)?;
            check_support(def, &path, &distribution, dspec)?;
            if let Target::PayloadPosition(_) = def.target {
                let (lo, hi) = distribution.support();
                if lo.abs().max(hi.abs()) > 2.0 * plant.arm_length {
                    return Err(Invalid::new(
                        path,
                        format!("[{lo}, {hi}]"),
                        format!(
                            "the payload must be mounted within two arm lengths ({} m) of the origin",
                            2.0 * plant.arm_length
                        ),
                    ));
                }
            }
            params.push(UncertainParam { def, distribution });
        }
        payload_size = Some(payload.size);
    }
    let gamma_motor = |m: usize| spec.parameters.contains_key(&format!("gamma_{m}"));
    let fault_motors = match &spec.fault_motors {
        Some(fm) => {
            if fm.sets.is_empty() {
                return Err(Invalid::new(
                    "uncertainty.fault_motors.sets",
                    "[]",
                    "needs at least one set of motors (an empty set [] means no motor fails)",
                ));
            }
            for (i, set) in fm.sets.iter().enumerate() {
                for (j, &m) in set.iter().enumerate() {
                    if !(1..=MOTORS).contains(&m) {
                        return Err(Invalid::new(
                            format!("uncertainty.fault_motors.sets[{i}][{j}]"),
                            m,
                            "motor numbers are 1-4",
                        ));
                    }
                    if set[..j].contains(&m) {
                        return Err(Invalid::new(
                            format!("uncertainty.fault_motors.sets[{i}]"),
                            format!("{set:?}"),
                            "lists a motor twice",
                        ));
                    }
                    if !gamma_motor(m) {
                        return Err(Invalid::new(
                            format!("uncertainty.fault_motors.sets[{i}][{j}]"),
                            m,
                            format!(
                                "motor {m} can fail but uncertainty.gamma_{m} (its effectiveness after the fault) is not given"
                            ),
                        ));
                    }
                }
            }
            let cumulative = uncertainty::choice_cumulative("uncertainty.fault_motors", fm.sets.len(), &fm.weights)?;
            Some((fm.sets.clone(), cumulative))
        }
        None => None,
    };
    if spec.parameters.contains_key("fault_time") && !(1..=MOTORS).any(gamma_motor) {
        return Err(Invalid::new(
            "uncertainty.fault_time",
            "given",
            "a fault time needs at least one uncertainty.gamma_i (the effectiveness after the fault)",
        ));
    }
    Ok(Uncertainty {
        parameters: params,
        fault_motors,
        payload_size,
    })
}

fn validate_controller(p: &str, s: &ControllerSettings) -> Result<(), Invalid> {
    let weights = match s {
        ControllerSettings::Lqr(l) => &l.weights,
        ControllerSettings::Mrac(m) => {
            validate_mrac(p, m)?;
            &m.baseline.weights
        }
    };
    let wp = if matches!(s, ControllerSettings::Mrac(_)) {
        format!("{p}.baseline.weights")
    } else {
        format!("{p}.weights")
    };
    for (name, vals) in [
        ("q_integral", &weights.q_integral),
        ("q_position", &weights.q_position),
        ("q_rate", &weights.q_rate),
    ] {
        if let Some(v) = vals.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(Invalid::new(
                format!("{wp}.{name}"),
                v,
                "LQR state weights must be finite and >= 0",
            ));
        }
    }
    if let Some(v) = weights.r.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(Invalid::new(
            format!("{wp}.r"),
            v,
            "LQR input weights must be finite and > 0",
        ));
    }
    Ok(())
}

fn validate_mrac(p: &str, m: &MracSettings) -> Result<(), Invalid> {
    if !(m.gamma.is_finite() && m.gamma >= 0.0) {
        return Err(Invalid::new(
            format!("{p}.gamma"),
            m.gamma,
            "the adaptation gain must be finite and >= 0",
        ));
    }
    finite_positive(&format!("{p}.nu"), m.nu, "dimensionless")?;
    for (name, v) in [("q0", m.q0), ("r0", m.r0)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Invalid::new(format!("{p}.{name}"), v, "must be finite and >= 0"));
        }
    }
    if let Some(proj) = &m.projection {
        finite_positive(
            &format!("{p}.projection.theta_max"),
            proj.theta_max,
            "norm of a column of Theta_hat",
        )?;
        if !(proj.epsilon > 0.0 && proj.epsilon <= 1.0) {
            return Err(Invalid::new(
                format!("{p}.projection.epsilon"),
                proj.epsilon,
                "must lie in (0, 1]",
            ));
        }
    }
    Ok(())
}

/// Line and column (1-based) of the value at a field path such as `controller[1].gamma` in TOML
/// text, falling back to the nearest enclosing item that exists.
pub fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut span = None;
    let mut table: Option<&DeTable> = Some(doc.get_ref());
    let mut value: Option<&DeValue> = None;
    for segment in path.split('.') {
        let (key, index) = match segment.split_once('[') {
            Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (segment, None),
        };
        let t = table.or_else(|| value.and_then(|v| v.as_table()))?;
        let Some((_, v)) = t.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
            break;
        };
        span = Some(v.span());
        value = Some(v.get_ref());
        table = None;
        if let Some(i) = index {
            let Some(item) = v.get_ref().as_array().and_then(|a| a.get(i)) else {
                break;
            };
            span = Some(item.span());
            value = Some(item.get_ref());
        }
    }
    let offset = span?.start;
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    Some((line, col))
}
