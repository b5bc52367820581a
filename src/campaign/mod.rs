//! Campaign files: the raw spec ([`spec`], serde, exactly the TOML) and the validated [`Campaign`]
//! built from it once, whose invariants hold and which hands out ready-built parts (designed
//! controllers, the uncertainty model, the scenario), so nothing downstream re-checks or re-designs.
//! Every error names the field path (`plant.mass`, `scenario.commands[2].t_s`), the value and what
//! is allowed, with the TOML line and column.
//!
//! [`spec`] -> [`scenario`], [`controllers`] ([`sweep`]), [`uncertainty`] ([`distribution`]),
//! [`environment`] -> [`Campaign`]; [`paths`] resolves field paths (overrides, error locations).

pub mod controllers;
pub mod distribution;
pub mod environment;
pub mod error;
pub mod paths;
pub mod scenario;
pub mod spec;
pub mod sweep;
pub mod uncertainty;

use std::path::Path;

use crate::control::ControllerSettings;
use crate::control::controller::Mixer;
use crate::model::scenario::Scenario;
use crate::model::vehicle::{MOTORS, VehicleParams};
use crate::simulation::margin::Requirement;
use crate::simulation::metrics::{Limit, Metric};
use controllers::NamedController;
use error::{CampaignError, Invalid};
use spec::check::CheckSpec;
use spec::{CampaignSection, CampaignSpec, SOBOL_MAX_SAMPLES, SamplingMethod};
use uncertainty::Uncertainty;

/// A validated campaign: every value checked, every controller designed.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The file as parsed, every default filled in: only for [`Campaign::resolved_toml`].
    spec: CampaignSpec,
    samples: u64,
    /// Size of the sampling design (>= samples): sample i is the same in any campaign of this
    /// design size, whatever `samples` is.
    design_samples: u64,
    trace_samples: Vec<u64>,
    /// Index of the baseline controller of paired comparisons.
    baseline: usize,
    uncertainty: Uncertainty,
    warnings: Vec<String>,
    scenario: Scenario,
    requirement: Requirement,
    controllers: Vec<NamedController>,
    names: Vec<String>,
    mixer: Mixer,
    sensitivity_groups: Vec<CoordinateGroup>,
}

/// A group of sampled coordinates that `quadmc sensitivity` gives one index.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateGroup {
    pub name: String,
    /// Its dimensions of the unit cube, ascending.
    pub coordinates: Vec<usize>,
}

/// Largest input text file (a campaign, a thresholds file) read: campaign files are a few KB, and
/// a bound keeps a device or a huge file from being read into memory.
pub const MAX_INPUT_BYTES: u64 = 4 << 20;

/// Reads an input text file of at most [`MAX_INPUT_BYTES`].
pub fn read_text(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)?;
    // The size first: the cut of a larger file can fall inside a UTF-8 character.
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "larger than {} MiB: not a campaign or thresholds file",
                MAX_INPUT_BYTES >> 20
            ),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (byte {}): not a campaign or thresholds file",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

impl Campaign {
    /// Reads, parses and validates a campaign file.
    pub fn load(path: &Path) -> Result<Self, CampaignError> {
        let text = read_text(path).map_err(|source| CampaignError::Io {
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
        let spec = parse_spec(text, file, overrides)?;
        Self::try_from(spec).map_err(|inv| CampaignError::invalid(file, text, inv))
    }

    /// The index of the controller named `name`, or what is allowed: the controllers there are.
    pub fn controller_index(&self, name: &str) -> Result<usize, String> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| format!("not a controller of the campaign; one of {}", self.names.join(", ")))
    }

    /// The file as parsed, every default filled in.
    pub fn spec(&self) -> &CampaignSpec {
        &self.spec
    }

    /// The campaign as resolved (every default filled in), as TOML: written out as `campaign.toml`,
    /// it reproduces the run.
    pub fn resolved_toml(&self) -> String {
        toml::to_string(&self.spec).expect("a campaign spec always serialises")
    }

    /// The same campaign with `samples` samples drawn from a design of `design_samples` (the first
    /// samples of a bigger campaign, as `--until-decided` flies them). Nothing is re-validated or
    /// re-designed but the sample counts.
    pub fn with_samples(&self, samples: u64, design_samples: u64) -> Result<Self, Invalid> {
        let mut c = self.clone();
        let section = &mut c.spec.campaign;
        section.samples = samples;
        section.trace_samples.retain(|&i| i < samples);
        section.design_samples = (design_samples != samples).then_some(design_samples);
        (c.design_samples, c.warnings) = check_sample_counts(section)?;
        c.samples = samples;
        c.trace_samples.retain(|&i| i < samples);
        Ok(c)
    }

    pub fn name(&self) -> &str {
        &self.spec.campaign.name
    }

    pub fn description(&self) -> &str {
        &self.spec.campaign.description
    }

    /// Master seed of the campaign's random streams.
    pub fn seed(&self) -> u64 {
        self.spec.campaign.seed
    }

    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Size of the sampling design the samples are the first ones of (>= [`Campaign::samples`]).
    pub fn design_samples(&self) -> u64 {
        self.design_samples
    }

    pub fn sampling(&self) -> SamplingMethod {
        self.spec.campaign.sampling
    }

    /// Samples per chunk: the unit of parallel work, of output files and of `--resume`.
    pub fn chunk_size(&self) -> u64 {
        self.spec.campaign.chunk_size
    }

    /// The smallest relative difference in tracking a verdict calls practical.
    pub fn minimum_relevant_difference(&self) -> f64 {
        self.spec.campaign.minimum_relevant_difference
    }

    /// Samples whose full time series are kept (`traces.parquet`).
    pub fn trace_samples(&self) -> &[u64] {
        &self.trace_samples
    }

    /// Things worth saying that do not stop the campaign (e.g. a Sobol' count that is not a
    /// power of two).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The model the controllers are designed on.
    pub fn design(&self) -> &VehicleParams {
        &self.spec.design
    }

    /// The vehicle that flies (before sampling).
    pub fn plant(&self) -> &VehicleParams {
        &self.spec.plant
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// What a run must do for a positive robustness margin.
    pub fn requirement(&self) -> &Requirement {
        &self.requirement
    }

    /// Keep every n-th grid point in recorded time series.
    pub fn record_every(&self) -> usize {
        self.spec.scenario.record_every
    }

    pub fn uncertainty(&self) -> &Uncertainty {
        &self.uncertainty
    }

    /// The controllers, designed, in campaign order (sweeps expanded).
    pub fn controllers(&self) -> &[NamedController] {
        &self.controllers
    }

    /// The controllers' names, in campaign order.
    pub fn controller_names(&self) -> &[String] {
        &self.names
    }

    /// The mixer of the design model, shared by every controller.
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// Name of the baseline controller of paired comparisons.
    pub fn baseline(&self) -> &str {
        &self.names[self.baseline]
    }

    /// Index of the baseline among [`Campaign::controllers`].
    pub fn baseline_index(&self) -> usize {
        self.baseline
    }

    /// The groups of sampled coordinates a Sobol' sensitivity study gives one index each.
    pub fn sensitivity_groups(&self) -> &[CoordinateGroup] {
        &self.sensitivity_groups
    }

    /// The `[[check]]` entries as written; the checks stage validates and judges them.
    pub fn check_specs(&self) -> &[CheckSpec] {
        &self.spec.checks
    }
}

/// Most samples a campaign may have, checked before anything is allocated: a run's samples table
/// (one row per sample and controller) is read whole when the run is finalized.
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Largest chunk: its rows are held in memory while it flies.
pub const MAX_CHUNK_SIZE: u64 = 100_000;

/// Validates a parsed spec, designing every controller once.
impl TryFrom<CampaignSpec> for Campaign {
    type Error = Invalid;

    fn try_from(spec: CampaignSpec) -> Result<Self, Invalid> {
        let c = &spec.campaign;
        check_name(&c.name)?;
        if c.samples == 0 || c.samples > MAX_SAMPLES {
            return Err(Invalid::new(
                "campaign.samples",
                c.samples,
                format!("1 to {MAX_SAMPLES} (the samples table is read whole when a run is finalized)"),
            ));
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
        // The LQR is designed at hover: rotors that cannot hold it leave no trim to linearise at.
        let (lift, weight) = (
            MOTORS as f64 * spec.design.max_thrust(),
            spec.design.mass * spec.design.gravity,
        );
        if lift <= weight || lift.is_nan() {
            return Err(Invalid::new(
                "design.max_rotor_speed",
                spec.design.max_rotor_speed,
                format!(
                    "the design's rotors cannot hover: 4 k_t w_max^2 = {lift:.4} N must exceed m g = {weight:.4} N (raise max_rotor_speed or k_t, or lower the mass)",
                ),
            ));
        }
        let mut scenario = scenario::from_spec(
            &spec.scenario,
            &spec.plant,
            spec.uncertainty.parameters.contains_key("tau_motor"),
        )?;
        let requirement = requirement(&spec.scenario.requirement)?;
        let controllers = controllers::from_spec(&spec)?;
        let uncertainty = Uncertainty::from_spec(&spec.uncertainty, &scenario, &spec.plant)?;
        scenario.parts = environment::validate(&scenario, &uncertainty)?;
        let (design_samples, mut warnings) = check_sample_counts(c)?;
        let plant_lift = spec.plant.max_thrust() * spec.plant.gamma.iter().sum::<f64>();
        if plant_lift <= spec.plant.mass * spec.plant.gravity || plant_lift.is_nan() {
            warnings.push(format!(
                "the plant's rotors cannot hover (sum of gamma_i k_t w_max^2 = {plant_lift:.4} N against m g = {:.4} N): every run will saturate and fall",
                spec.plant.mass * spec.plant.gravity
            ));
        }
        let trace_samples = check_traces(c, &spec.scenario, &scenario, controllers.len())?;
        let names: Vec<String> = controllers.iter().map(|n| n.name.clone()).collect();
        let baseline = baseline_of(c, &controllers)?;
        let sensitivity_groups = sensitivity_groups(&spec.sensitivity, &uncertainty.coordinate_names())?;
        Ok(Self {
            sensitivity_groups,
            samples: c.samples,
            design_samples,
            trace_samples,
            baseline,
            uncertainty,
            warnings,
            scenario,
            requirement,
            controllers,
            names,
            mixer: Mixer::new(&spec.design),
            spec,
        })
    }
}

/// The spec of campaign text, with overrides applied on top.
fn parse_spec(text: &str, file: &str, overrides: &[(String, toml::Value)]) -> Result<CampaignSpec, CampaignError> {
    let parse_error = |e: toml::de::Error| CampaignError::Parse {
        file: file.into(),
        message: e.to_string().trim_end().to_string(),
    };
    // A syntax error: where, and the field being written there (toml names only the line).
    let syntax_error = |e: toml::de::Error| {
        let (file, message) = error::located(file, text, &e);
        CampaignError::Parse { file, message }
    };
    let original = toml::Value::Table(text.parse::<toml::Table>().map_err(syntax_error)?);
    if overrides.is_empty() {
        return toml::from_str(text).map_err(|e| field_error(file, text, &original, &[]).unwrap_or(parse_error(e)));
    }
    let mut doc = original.clone();
    for (path, value) in overrides {
        paths::set_path(&mut doc, path, value.clone()).map_err(|e| CampaignError::Invalid {
            file: file.into(),
            location: String::new(),
            path: path.clone(),
            value: value.to_string(),
            allowed: format!("cannot override: {e}"),
        })?;
    }
    doc.clone().try_into().map_err(|e: toml::de::Error| {
        field_error(file, text, &doc, overrides).unwrap_or_else(|| CampaignError::Parse {
            file: format!("{file} (with --set overrides)"),
            message: e.message().to_string(),
        })
    })
}

/// A type, unknown-key or missing-key error of `doc` (the file with `overrides` applied) as the
/// field path it is about, located in the file or attributed to the `--set` that wrote it.
fn field_error(
    file: &str,
    text: &str,
    doc: &toml::Value,
    overrides: &[(String, toml::Value)],
) -> Option<CampaignError> {
    let error_of = |v: &toml::Value| {
        v.clone()
            .try_into::<CampaignSpec>()
            .err()
            .map(|e| e.message().to_string())
    };
    let message = error_of(doc)?;
    let path = paths::culprit(doc, error_of)?;
    let within = |outer: &str, inner: &str| {
        inner == outer || inner.starts_with(&format!("{outer}.")) || inner.starts_with(&format!("{outer}["))
    };
    let set = overrides
        .iter()
        .rev()
        .find(|(p, _)| within(p, &path) || within(&path, p));
    Some(match set {
        Some((p, value)) => CampaignError::Invalid {
            file: file.into(),
            location: String::new(),
            path,
            value: String::new(),
            allowed: format!("--set {p}={value}: {}", error::plain(&message)),
        },
        None => CampaignError::Invalid {
            file: file.into(),
            location: paths::locate(text, &path)
                .map(|(l, c)| format!(":{l}:{c}"))
                .unwrap_or_default(),
            path,
            value: String::new(),
            allowed: error::plain(&message),
        },
    })
}

/// `[scenario.requirement]` validated: known metrics, thresholds finite and > 0.
fn requirement(spec: &spec::RequirementSpec) -> Result<Requirement, Invalid> {
    let mut max = Vec::new();
    for (column, &value) in &spec.max {
        let path = format!("scenario.requirement.max.{column}");
        let metric = Metric::from_column(column).ok_or_else(|| {
            let known: Vec<&str> = Metric::ALL.iter().map(|m| m.column()).collect();
            Invalid::new(&path, value, format!("not a metric; one of {}", known.join(", ")))
        })?;
        error::finite_positive(&path, value, "the metric's unit")?;
        max.push((metric, value));
    }
    let limits = match &spec.limits {
        spec::LimitSelection::All(true) => Limit::ALL.to_vec(),
        spec::LimitSelection::All(false) => Vec::new(),
        spec::LimitSelection::Some(names) if names.is_empty() => {
            return Err(Invalid::new(
                "scenario.requirement.limits",
                "[]",
                "an empty list grades by no limit: write limits = false",
            ));
        }
        spec::LimitSelection::Some(names) => {
            let mut limits = Vec::new();
            for (i, name) in names.iter().enumerate() {
                let path = format!("scenario.requirement.limits[{i}]");
                let known: Vec<&str> = Limit::ALL.iter().map(|l| l.name()).collect();
                let limit = Limit::from_name(name)
                    .ok_or_else(|| Invalid::new(&path, name, format!("not a limit; one of {}", known.join(", "))))?;
                if limits.contains(&limit) {
                    return Err(Invalid::new(&path, name, "listed twice"));
                }
                limits.push(limit);
            }
            limits
        }
    };
    if !(0.0..1.0).contains(&spec.saturation) {
        return Err(Invalid::new(
            "scenario.requirement.saturation",
            spec.saturation,
            "must lie in [0, 1): saturation lowers the margin but cannot break the requirement",
        ));
    }
    Ok(Requirement {
        limits,
        bounded: spec.bounded,
        max,
        saturation: spec.saturation,
    })
}

/// Longest name of a sensitivity group.
pub const MAX_GROUP_CHARS: usize = 64;

/// `[sensitivity]` groups as dimensions: the named groups in name order, each listing sampled
/// coordinates at most once over all groups, then every coordinate in no group as a group of its
/// own (named by its key), in dimension order.
fn sensitivity_groups(spec: &spec::SensitivitySpec, names: &[String]) -> Result<Vec<CoordinateGroup>, Invalid> {
    let mut taken: Vec<Option<String>> = vec![None; names.len()];
    let mut groups = Vec::new();
    for (name, members) in &spec.groups {
        let path = format!("sensitivity.groups.{name}");
        let safe = name.chars().all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch));
        if name.is_empty() || name.len() > MAX_GROUP_CHARS || !safe {
            return Err(Invalid::new(
                &path,
                format!("{name:?}"),
                format!("a group name is 1 to {MAX_GROUP_CHARS} letters, digits, '-', '_' or '.'"),
            ));
        }
        if names.iter().any(|n| n == name) && members.as_slice() != [name.clone()] {
            return Err(Invalid::new(
                &path,
                format!("{name:?}"),
                "a group cannot take the name of a sampled coordinate",
            ));
        }
        if members.is_empty() {
            return Err(Invalid::new(
                &path,
                "[]",
                "a group lists at least one sampled coordinate",
            ));
        }
        let mut coordinates = Vec::new();
        for (i, member) in members.iter().enumerate() {
            let path = format!("{path}[{i}]");
            let Some(d) = names.iter().position(|n| n == member) else {
                return Err(Invalid::new(
                    &path,
                    format!("{member:?}"),
                    if names.is_empty() {
                        "the campaign samples no coordinate: [uncertainty] has no random parameter".to_string()
                    } else {
                        format!("a sampled coordinate: one of {}", names.join(", "))
                    },
                ));
            };
            if let Some(other) = &taken[d] {
                return Err(Invalid::new(
                    &path,
                    format!("{member:?}"),
                    format!("already in group {other}: a coordinate belongs to one group"),
                ));
            }
            taken[d] = Some(name.clone());
            coordinates.push(d);
        }
        coordinates.sort_unstable();
        groups.push(CoordinateGroup {
            name: name.clone(),
            coordinates,
        });
    }
    for (d, name) in names.iter().enumerate() {
        if taken[d].is_none() {
            groups.push(CoordinateGroup {
                name: name.clone(),
                coordinates: vec![d],
            });
        }
    }
    Ok(groups)
}

/// Longest campaign name: it becomes a folder name.
pub const MAX_NAME_CHARS: usize = 100;

/// The name becomes the output folder under `--reports`: one safe path component, never `.`,
/// `..` or a hidden name, so a run cannot write beside or above its folder.
fn check_name(name: &str) -> Result<(), Invalid> {
    let safe = name.chars().all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch));
    let starts_safe = name.chars().next().is_some_and(|ch| ch.is_ascii_alphanumeric());
    if !safe || !starts_safe || name.len() > MAX_NAME_CHARS {
        return Err(Invalid::new(
            "campaign.name",
            format!("{name:?}"),
            format!(
                "1 to {MAX_NAME_CHARS} letters, digits, '-', '_' or '.', starting with a letter or digit (it names the output folder)"
            ),
        ));
    }
    Ok(())
}

fn validate_vehicle(table: &str, p: &VehicleParams) -> Result<(), Invalid> {
    p.validate()
        .map_err(|e| Invalid::new(format!("{table}.{}", e.field), e.value, e.allowed))
}

/// The sample counts of `[campaign]` against the design: the design size and the warnings.
fn check_sample_counts(c: &CampaignSection) -> Result<(u64, Vec<String>), Invalid> {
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
    if c.chunk_size == 0 || c.chunk_size > MAX_CHUNK_SIZE {
        return Err(Invalid::new(
            "campaign.chunk_size",
            c.chunk_size,
            format!("1 to {MAX_CHUNK_SIZE} (a chunk is held in memory while it flies)"),
        ));
    }
    let mrd = c.minimum_relevant_difference;
    if !(0.0..1.0).contains(&mrd) {
        return Err(Invalid::new(
            "campaign.minimum_relevant_difference",
            mrd,
            "0 to 1, excluding 1 (a share of the baseline's median RMSE: 0.05 is 5%)".to_string(),
        ));
    }
    if let Some(&s) = c.trace_samples.iter().find(|s| **s >= c.samples) {
        return Err(Invalid::new(
            "campaign.trace_samples",
            s,
            format!("sample indices run from 0 to {}", c.samples - 1),
        ));
    }
    let design_samples = c.design_samples.unwrap_or(c.samples);
    if design_samples < c.samples || design_samples > MAX_SAMPLES {
        return Err(Invalid::new(
            "campaign.design_samples",
            design_samples,
            format!("campaign.samples = {} to {MAX_SAMPLES}", c.samples),
        ));
    }
    if c.sampling == SamplingMethod::Sobol && design_samples > SOBOL_MAX_SAMPLES {
        return Err(Invalid::new(
            "campaign.design_samples",
            design_samples,
            format!("the Sobol' design supports at most {SOBOL_MAX_SAMPLES} samples"),
        ));
    }
    Ok((design_samples, warnings))
}

/// Most points (grid points recorded, times controllers) the time series of one traced vehicle
/// may hold: `simulate`, `rerun` and each traced or worst sample of a run keep a vehicle's full
/// time series in memory (416 bytes a point), so about 0.8 GB.
pub const MAX_TRACE_POINTS: u64 = 2_000_000;

/// Most points the time series of all of `campaign.trace_samples` may hold together (they are
/// written as one table): about 3.3 GB.
pub const MAX_TRACE_POINTS_TOTAL: u64 = 8_000_000;

/// The campaign's trace samples, each once and in the order given, with the memory their time
/// series take checked against [`MAX_TRACE_POINTS`] and [`MAX_TRACE_POINTS_TOTAL`] before anything
/// flies.
fn check_traces(
    c: &CampaignSection,
    spec: &spec::ScenarioSpec,
    scenario: &Scenario,
    controllers: usize,
) -> Result<Vec<u64>, Invalid> {
    let rows = (scenario.steps() / spec.record_every + 1) as u64;
    let points = rows.saturating_mul(controllers as u64);
    if points > MAX_TRACE_POINTS {
        // The smallest stride whose rows (steps / stride + 1 each) fit.
        let per_controller = (MAX_TRACE_POINTS / controllers.max(1) as u64).saturating_sub(1).max(1);
        let every = (scenario.steps() as u64).div_ceil(per_controller);
        return Err(Invalid::new(
            "scenario.record_every",
            spec.record_every,
            format!(
                "a traced vehicle records {rows} points for each of {controllers} controllers, more than {MAX_TRACE_POINTS} in all (its time series are held in memory): record every {every}th point or more, shorten scenario.duration_s or fly fewer controllers"
            ),
        ));
    }
    let mut unique: Vec<u64> = Vec::with_capacity(c.trace_samples.len().min(1024));
    let mut seen = std::collections::BTreeSet::new();
    for &s in &c.trace_samples {
        if seen.insert(s) {
            unique.push(s);
        }
    }
    if (unique.len() as u64).saturating_mul(points) > MAX_TRACE_POINTS_TOTAL {
        return Err(Invalid::new(
            "campaign.trace_samples",
            format!("{} samples", unique.len()),
            format!(
                "at most {} distinct samples at {points} recorded points each ({MAX_TRACE_POINTS_TOTAL} in all, held in memory together): list fewer or raise scenario.record_every",
                MAX_TRACE_POINTS_TOTAL / points.max(1)
            ),
        ));
    }
    Ok(unique)
}

/// The baseline controller: the one named, or the first LQR, or the first controller.
fn baseline_of(c: &CampaignSection, controllers: &[NamedController]) -> Result<usize, Invalid> {
    match &c.baseline {
        Some(b) => controllers.iter().position(|n| &n.name == b).ok_or_else(|| {
            Invalid::new(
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
            )
        }),
        None => Ok(controllers
            .iter()
            .position(|n| matches!(n.settings, ControllerSettings::Lqr(_)))
            .unwrap_or(0)),
    }
}
