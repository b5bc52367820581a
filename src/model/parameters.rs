//! The parameter registry: one entry per parameter a campaign can set or sample, holding its key
//! in the campaign file, unit, column in `samples.parquet`, the values the model allows and what it
//! sets. Validation, sampling, the `[design]` / `[plant]` tables, the Parquet columns, the payload
//! model's conflict list and the report's labels all read this table; adding a parameter is one
//! entry here plus its physics.
//!
//! The order is the order of sampling dimensions and of the Parquet columns: changing it changes
//! which uniform draws feed which parameter.

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

use super::environment::{Environment, Group, Part};
use super::vehicle::{MOTORS, VehicleParams};

/// Where a parameter's value goes.
#[derive(Debug, Clone, Copy)]
pub enum Target {
    /// A field of [`VehicleParams`].
    Vehicle {
        get: fn(&VehicleParams) -> f64,
        set: fn(&mut VehicleParams, f64),
    },
    /// Effectiveness motor i (0-based) drops to at the sampled fault.
    FaultGamma(usize),
    /// Time of the sampled fault (s).
    FaultTime,
    /// Initial Euler angle i (deg).
    InitialAngle(usize),
    /// Initial body rate i (deg/s).
    InitialRate(usize),
    /// Payload mass (kg), under `[uncertainty.payload]`.
    PayloadMass,
    /// Payload position component i (m), under `[uncertainty.payload]`.
    PayloadPosition(usize),
    /// A value of the wind or the sensing, in the file's units, under `[scenario.<part>]` and
    /// `[uncertainty.<part>]`.
    Environment {
        part: Part,
        get: fn(&Environment) -> f64,
        set: fn(&mut Environment, f64),
    },
}

/// Values a parameter may take: `low <= v <= high` (strict at `low` when `low_open`), always finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub low: f64,
    pub low_open: bool,
    pub high: f64,
}

const INF: f64 = f64::INFINITY;
/// (0, inf)
const POSITIVE: Range = Range {
    low: 0.0,
    low_open: true,
    high: INF,
};
/// [0, inf)
const NON_NEGATIVE: Range = Range {
    low: 0.0,
    low_open: false,
    high: INF,
};
/// (-inf, inf)
const ANY: Range = Range {
    low: -INF,
    low_open: false,
    high: INF,
};

impl Range {
    const fn closed(low: f64, high: f64) -> Self {
        Self {
            low,
            low_open: false,
            high,
        }
    }

    /// Whether a single value is allowed (finite and inside).
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && self.admits(v, v)
    }

    /// Whether values from `lo` to `hi` are all inside.
    pub fn admits(&self, lo: f64, hi: f64) -> bool {
        self.admits_low(lo) && hi <= self.high
    }

    /// Whether `lo` clears the lower end.
    pub fn admits_low(&self, lo: f64) -> bool {
        if self.low_open { lo > self.low } else { lo >= self.low }
    }

    /// What a single value must be, for an error message: "must be a finite number > 0".
    pub fn requirement(&self) -> String {
        match (self.low, self.low_open, self.high) {
            (l, true, h) if l == 0.0 && h == INF => "must be a finite number > 0".into(),
            (l, false, h) if l == 0.0 && h == INF => "must be a finite number >= 0".into(),
            (l, _, h) if l == -INF && h == INF => "must be a finite number".into(),
            _ => format!("must lie in {self}"),
        }
    }
}

impl std::fmt::Display for Range {
    /// `(0, inf]`, `[0, 1]`: the form validation messages quote.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let high = if self.high.is_finite() {
            self.high.to_string()
        } else {
            "inf".into()
        };
        write!(f, "{}{}, {high}]", if self.low_open { "(" } else { "[" }, self.low)
    }
}

/// One parameter.
#[derive(Debug, Clone, Copy)]
pub struct Parameter {
    /// Key in `[design]`, `[plant]` and `[uncertainty]` (`payload.<name>` for the payload model's).
    pub key: &'static str,
    pub unit: &'static str,
    /// Column of `samples.parquet` (None: not recorded per sample).
    pub column: Option<&'static str>,
    pub range: Range,
    pub target: Target,
    /// Whether `[uncertainty]` may sample it.
    pub sampled: bool,
    /// Whether the payload model derives it (so a campaign samples either the payload or it).
    pub payload_derived: bool,
}

impl Parameter {
    /// Axis and table label: `mass (kg)`.
    pub fn label(&self) -> String {
        format!("{} ({})", self.key, self.unit.replace("^2", "²"))
    }

    /// Whether its column may be null (the fault time without a fault, the payload without the
    /// payload model).
    pub fn nullable(&self) -> bool {
        matches!(
            self.target,
            Target::FaultTime | Target::PayloadMass | Target::PayloadPosition(_)
        )
    }
}

/// A vehicle field: key = field name, with its accessors.
macro_rules! vehicle {
    ($field:ident, $unit:literal, $column:literal, $range:expr) => {
        vehicle!($field, $unit, Some($column), $range, true, false)
    };
    ($field:ident, $unit:literal, $column:expr, $range:expr, $sampled:expr, $payload:expr) => {
        Parameter {
            key: stringify!($field),
            unit: $unit,
            column: $column,
            range: $range,
            target: Target::Vehicle {
                get: |p| p.$field,
                set: |p, v| p.$field = v,
            },
            sampled: $sampled,
            payload_derived: $payload,
        }
    };
}

/// A vehicle field the payload model derives.
macro_rules! payload_derived {
    ($field:ident, $unit:literal, $column:literal, $range:expr) => {
        vehicle!($field, $unit, Some($column), $range, true, true)
    };
}

/// A parameter of the sampled scenario or payload.
macro_rules! scenario {
    ($key:literal, $unit:literal, $column:literal, $target:expr, $range:expr) => {
        Parameter {
            key: $key,
            unit: $unit,
            column: Some($column),
            range: $range,
            target: $target,
            sampled: true,
            payload_derived: false,
        }
    };
}

/// A value of the environment: `[path]` is its field in [`Environment`].
macro_rules! environment {
    ($key:literal, $unit:literal, $column:literal, $part:expr, [$($path:tt)+], $range:expr) => {
        Parameter {
            key: $key,
            unit: $unit,
            column: Some($column),
            range: $range,
            target: Target::Environment {
                part: $part,
                get: |e| e.$($path)+,
                set: |e, v| e.$($path)+ = v,
            },
            sampled: true,
            payload_derived: false,
        }
    };
}

/// Every parameter, in the order of sampling dimensions and Parquet columns. The vehicle fields come
/// first, in the field order of [`VehicleParams`] (the order `[design]` and `[plant]` are written).
pub const PARAMETERS: &[Parameter] = &[
    payload_derived!(mass, "kg", "mass_kg", POSITIVE),
    payload_derived!(ixx, "kg m^2", "ixx_kg_m2", POSITIVE),
    payload_derived!(iyy, "kg m^2", "iyy_kg_m2", POSITIVE),
    payload_derived!(izz, "kg m^2", "izz_kg_m2", POSITIVE),
    payload_derived!(ixy, "kg m^2", "ixy_kg_m2", ANY),
    payload_derived!(ixz, "kg m^2", "ixz_kg_m2", ANY),
    payload_derived!(iyz, "kg m^2", "iyz_kg_m2", ANY),
    payload_derived!(x_g, "m", "x_g_m", ANY),
    payload_derived!(y_g, "m", "y_g_m", ANY),
    payload_derived!(z_g, "m", "z_g_m", ANY),
    vehicle!(k_f_u, "N s^2/m^2", "k_f_u_n_s2_per_m2", NON_NEGATIVE),
    vehicle!(k_f_v, "N s^2/m^2", "k_f_v_n_s2_per_m2", NON_NEGATIVE),
    vehicle!(k_f_w, "N s^2/m^2", "k_f_w_n_s2_per_m2", NON_NEGATIVE),
    vehicle!(k_m_p, "N m s^2/rad^2", "k_m_p_n_m_s2_per_rad2", NON_NEGATIVE),
    vehicle!(k_m_q, "N m s^2/rad^2", "k_m_q_n_m_s2_per_rad2", NON_NEGATIVE),
    vehicle!(k_m_r, "N m s^2/rad^2", "k_m_r_n_m_s2_per_rad2", NON_NEGATIVE),
    vehicle!(arm_length, "m", "arm_length_m", POSITIVE),
    vehicle!(k_t, "N s^2/rad^2", "k_t_n_s2_per_rad2", POSITIVE),
    vehicle!(k_q, "N m s^2/rad^2", "k_q_n_m_s2_per_rad2", POSITIVE),
    vehicle!(tau_motor, "s", "tau_motor_s", POSITIVE),
    vehicle!(max_rotor_speed, "rad/s", "max_rotor_speed_rad_s", POSITIVE),
    // The same on every sample of a planet: set in [design] / [plant] only.
    vehicle!(gravity, "m/s^2", None, POSITIVE, false, false),
    scenario!(
        "gamma_1",
        "effectiveness after the fault",
        "gamma_1",
        Target::FaultGamma(0),
        Range::closed(0.0, 1.0)
    ),
    scenario!(
        "gamma_2",
        "effectiveness after the fault",
        "gamma_2",
        Target::FaultGamma(1),
        Range::closed(0.0, 1.0)
    ),
    scenario!(
        "gamma_3",
        "effectiveness after the fault",
        "gamma_3",
        Target::FaultGamma(2),
        Range::closed(0.0, 1.0)
    ),
    scenario!(
        "gamma_4",
        "effectiveness after the fault",
        "gamma_4",
        Target::FaultGamma(3),
        Range::closed(0.0, 1.0)
    ),
    scenario!("fault_time", "s", "fault_time_s", Target::FaultTime, NON_NEGATIVE),
    scenario!(
        "phi0",
        "deg",
        "initial_phi_deg",
        Target::InitialAngle(0),
        Range::closed(-89.0, 89.0)
    ),
    scenario!(
        "theta0",
        "deg",
        "initial_theta_deg",
        Target::InitialAngle(1),
        Range::closed(-89.0, 89.0)
    ),
    scenario!(
        "psi0",
        "deg",
        "initial_psi_deg",
        Target::InitialAngle(2),
        Range {
            low: -90.0,
            low_open: true,
            high: 90.0
        }
    ),
    scenario!("p0", "deg/s", "initial_p_deg_s", Target::InitialRate(0), ANY),
    scenario!("q0", "deg/s", "initial_q_deg_s", Target::InitialRate(1), ANY),
    scenario!("r0", "deg/s", "initial_r_deg_s", Target::InitialRate(2), ANY),
    scenario!(
        "payload.mass",
        "kg",
        "payload_mass_kg",
        Target::PayloadMass,
        NON_NEGATIVE
    ),
    scenario!("payload.x", "m", "payload_x_m", Target::PayloadPosition(0), ANY),
    scenario!("payload.y", "m", "payload_y_m", Target::PayloadPosition(1), ANY),
    scenario!("payload.z", "m", "payload_z_m", Target::PayloadPosition(2), ANY),
    // The environment (docs/model.md §3.5 and §3.6), after every earlier parameter so that the
    // sampling dimensions of campaigns without it keep their order.
    environment!(
        "wind.speed",
        "m/s",
        "wind_speed_m_s",
        Part::Wind,
        [wind.speed],
        NON_NEGATIVE
    ),
    environment!("wind.from", "deg", "wind_from_deg", Part::Wind, [wind.from], ANY),
    environment!(
        "wind.vertical",
        "m/s",
        "wind_vertical_m_s",
        Part::Wind,
        [wind.vertical],
        ANY
    ),
    environment!(
        "gust.amplitude",
        "m/s",
        "gust_amplitude_m_s",
        Part::Gust,
        [gust.amplitude],
        NON_NEGATIVE
    ),
    environment!(
        "gust.rise_time",
        "s",
        "gust_rise_time_s",
        Part::Gust,
        [gust.rise_time],
        POSITIVE
    ),
    environment!(
        "gust.onset",
        "s",
        "gust_onset_s",
        Part::Gust,
        [gust.onset],
        NON_NEGATIVE
    ),
    environment!("gust.hold", "s", "gust_hold_s", Part::Gust, [gust.hold], NON_NEGATIVE),
    environment!("gust.from", "deg", "gust_from_deg", Part::Gust, [gust.from], ANY),
    environment!(
        "gust.elevation",
        "deg",
        "gust_elevation_deg",
        Part::Gust,
        [gust.elevation],
        Range::closed(-90.0, 90.0)
    ),
    environment!(
        "turbulence.w20",
        "m/s",
        "turbulence_w20_m_s",
        Part::Turbulence,
        [turbulence.w20],
        NON_NEGATIVE
    ),
    environment!(
        "turbulence.sigma_u",
        "m/s",
        "turbulence_sigma_u_m_s",
        Part::Turbulence,
        [turbulence.sigma_u],
        NON_NEGATIVE
    ),
    environment!(
        "turbulence.sigma_v",
        "m/s",
        "turbulence_sigma_v_m_s",
        Part::Turbulence,
        [turbulence.sigma_v],
        NON_NEGATIVE
    ),
    environment!(
        "turbulence.sigma_w",
        "m/s",
        "turbulence_sigma_w_m_s",
        Part::Turbulence,
        [turbulence.sigma_w],
        NON_NEGATIVE
    ),
    environment!(
        "turbulence.altitude",
        "m",
        "turbulence_altitude_m",
        Part::Turbulence,
        [turbulence.altitude],
        Range::closed(0.0, 304.8)
    ),
    environment!(
        "turbulence.airspeed",
        "m/s",
        "turbulence_airspeed_m_s",
        Part::Turbulence,
        [turbulence.airspeed],
        NON_NEGATIVE
    ),
    environment!(
        "sensing.altitude.noise",
        "m",
        "sensing_altitude_noise_m",
        Part::Sensing(Group::Altitude),
        [sensing.altitude.noise],
        NON_NEGATIVE
    ),
    environment!(
        "sensing.altitude.bias",
        "m",
        "sensing_altitude_bias_m",
        Part::Sensing(Group::Altitude),
        [sensing.altitude.bias],
        ANY
    ),
    environment!(
        "sensing.climb_rate.noise",
        "m/s",
        "sensing_climb_rate_noise_m_s",
        Part::Sensing(Group::ClimbRate),
        [sensing.climb_rate.noise],
        NON_NEGATIVE
    ),
    environment!(
        "sensing.climb_rate.bias",
        "m/s",
        "sensing_climb_rate_bias_m_s",
        Part::Sensing(Group::ClimbRate),
        [sensing.climb_rate.bias],
        ANY
    ),
    environment!(
        "sensing.attitude.noise",
        "deg",
        "sensing_attitude_noise_deg",
        Part::Sensing(Group::Attitude),
        [sensing.attitude.noise],
        NON_NEGATIVE
    ),
    environment!(
        "sensing.attitude.bias_phi",
        "deg",
        "sensing_attitude_bias_phi_deg",
        Part::Sensing(Group::Attitude),
        [sensing.attitude.bias[0]],
        ANY
    ),
    environment!(
        "sensing.attitude.bias_theta",
        "deg",
        "sensing_attitude_bias_theta_deg",
        Part::Sensing(Group::Attitude),
        [sensing.attitude.bias[1]],
        ANY
    ),
    environment!(
        "sensing.attitude.bias_psi",
        "deg",
        "sensing_attitude_bias_psi_deg",
        Part::Sensing(Group::Attitude),
        [sensing.attitude.bias[2]],
        ANY
    ),
    environment!(
        "sensing.rates.noise",
        "deg/s",
        "sensing_rates_noise_deg_s",
        Part::Sensing(Group::Rates),
        [sensing.rates.noise],
        NON_NEGATIVE
    ),
    environment!(
        "sensing.rates.bias_p",
        "deg/s",
        "sensing_rates_bias_p_deg_s",
        Part::Sensing(Group::Rates),
        [sensing.rates.bias[0]],
        ANY
    ),
    environment!(
        "sensing.rates.bias_q",
        "deg/s",
        "sensing_rates_bias_q_deg_s",
        Part::Sensing(Group::Rates),
        [sensing.rates.bias[1]],
        ANY
    ),
    environment!(
        "sensing.rates.bias_r",
        "deg/s",
        "sensing_rates_bias_r_deg_s",
        Part::Sensing(Group::Rates),
        [sensing.rates.bias[2]],
        ANY
    ),
    environment!(
        "sensing.velocity.noise",
        "m/s",
        "sensing_velocity_noise_m_s",
        Part::Sensing(Group::Velocity),
        [sensing.velocity.noise],
        NON_NEGATIVE
    ),
    environment!(
        "sensing.velocity.bias_u",
        "m/s",
        "sensing_velocity_bias_u_m_s",
        Part::Sensing(Group::Velocity),
        [sensing.velocity.bias[0]],
        ANY
    ),
    environment!(
        "sensing.velocity.bias_v",
        "m/s",
        "sensing_velocity_bias_v_m_s",
        Part::Sensing(Group::Velocity),
        [sensing.velocity.bias[1]],
        ANY
    ),
    environment!(
        "sensing.velocity.bias_w",
        "m/s",
        "sensing_velocity_bias_w_m_s",
        Part::Sensing(Group::Velocity),
        [sensing.velocity.bias[2]],
        ANY
    ),
    environment!(
        "sensing.specific_force.noise",
        "m/s^2",
        "sensing_specific_force_noise_m_s2",
        Part::Sensing(Group::SpecificForce),
        [sensing.specific_force.noise],
        NON_NEGATIVE
    ),
    environment!(
        "sensing.specific_force.bias_x",
        "m/s^2",
        "sensing_specific_force_bias_x_m_s2",
        Part::Sensing(Group::SpecificForce),
        [sensing.specific_force.bias[0]],
        ANY
    ),
    environment!(
        "sensing.specific_force.bias_y",
        "m/s^2",
        "sensing_specific_force_bias_y_m_s2",
        Part::Sensing(Group::SpecificForce),
        [sensing.specific_force.bias[1]],
        ANY
    ),
    environment!(
        "sensing.specific_force.bias_z",
        "m/s^2",
        "sensing_specific_force_bias_z_m_s2",
        Part::Sensing(Group::SpecificForce),
        [sensing.specific_force.bias[2]],
        ANY
    ),
];

/// The parameter with this key.
pub fn by_key(key: &str) -> Option<&'static Parameter> {
    PARAMETERS.iter().find(|p| p.key == key)
}

/// The parameter recorded in this column.
pub fn by_column(column: &str) -> Option<&'static Parameter> {
    PARAMETERS.iter().find(|p| p.column == Some(column))
}

/// The vehicle fields with their accessors, in field order.
pub fn vehicle_fields() -> impl Iterator<Item = (&'static Parameter, VehicleAccess)> {
    PARAMETERS.iter().filter_map(|p| match p.target {
        Target::Vehicle { get, set } => Some((p, VehicleAccess { get, set })),
        _ => None,
    })
}

/// Reads and writes one field of [`VehicleParams`].
#[derive(Debug, Clone, Copy)]
pub struct VehicleAccess {
    pub get: fn(&VehicleParams) -> f64,
    pub set: fn(&mut VehicleParams, f64),
}

/// Keys `[uncertainty]` may hold directly (the payload's go under `[uncertainty.payload]`).
pub fn uncertainty_keys() -> impl Iterator<Item = &'static Parameter> {
    PARAMETERS
        .iter()
        .filter(|p| p.sampled && !matches!(p.target, Target::PayloadMass | Target::PayloadPosition(_)))
}

/// The payload model's parameters: mass, then position x, y, z.
pub fn payload_parameters() -> impl Iterator<Item = &'static Parameter> {
    PARAMETERS
        .iter()
        .filter(|p| matches!(p.target, Target::PayloadMass | Target::PayloadPosition(_)))
}

/// A parameter outside the range the model is defined for.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {allowed}")]
pub struct ParamError {
    /// Field name as it appears in the TOML table (e.g. `mass`).
    pub field: String,
    pub value: f64,
    /// What is allowed, with units.
    pub allowed: String,
}

impl VehicleParams {
    /// Checks every parameter against its registry range, then what the fields must satisfy
    /// together (a CoG inside the arms, a physical inertia). Errors name the field as the TOML table
    /// spells it and say what is allowed.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (def, access) in vehicle_fields() {
            let value = (access.get)(self);
            if !def.range.contains(value) {
                return Err(ParamError {
                    field: def.key.into(),
                    value,
                    allowed: format!("{} ({})", def.range.requirement(), def.unit),
                });
            }
        }
        for (field, value) in [("x_g", self.x_g), ("y_g", self.y_g), ("z_g", self.z_g)] {
            if value.abs() >= self.arm_length {
                return Err(ParamError {
                    field: field.into(),
                    value,
                    allowed: format!("|{field}| must be below the arm length {} m", self.arm_length),
                });
            }
        }
        for (i, &g) in self.gamma.iter().enumerate() {
            if !(0.0..=1.0).contains(&g) {
                return Err(ParamError {
                    field: format!("gamma[{i}]"),
                    value: g,
                    allowed: "motor effectiveness must lie in [0, 1]".into(),
                });
            }
        }
        // The generalized mass matrix is positive definite exactly when the inertia about the centre
        // of gravity is; an inertia about the origin too small for the CoG offset is unphysical.
        let i_g = self.inertia_about_cog();
        if i_g.cholesky().is_none() {
            return Err(ParamError {
                field: "ixx/iyy/izz".into(),
                value: self.ixx.min(self.iyy).min(self.izz),
                allowed: format!(
                    "the inertia about the centre of gravity, I_O - m(|r_G|^2 I - r_G r_G^T), must be positive definite; \
                     with mass {} kg and r_G = ({}, {}, {}) m it is not",
                    self.mass, self.x_g, self.y_g, self.z_g
                ),
            });
        }
        // Triangle inequalities of a physical inertia tensor (about the CoG). The symmetric QR
        // iteration with Wilkinson shifts converges for every symmetric matrix (a few sweeps for
        // a 3 x 3), so this needs no iteration cap.
        let ev = i_g.symmetric_eigenvalues();
        let (a, b, c) = (ev[0], ev[1], ev[2]);
        if a + b < c * (1.0 - 1e-12) || a + c < b * (1.0 - 1e-12) || b + c < a * (1.0 - 1e-12) {
            return Err(ParamError {
                field: "ixx/iyy/izz".into(),
                value: c.max(a).max(b),
                allowed: "principal moments of inertia must satisfy the triangle inequality (I1 + I2 >= I3)".into(),
            });
        }
        Ok(())
    }
}

/// Key of the four motors' effectiveness at t = 0 in `[design]` and `[plant]` (a list, not a
/// sampled parameter: sampled faults are the `gamma_i` of `[uncertainty]`).
const GAMMA_KEY: &str = "gamma";

/// The keys a `[design]` or `[plant]` table may hold, for "expected one of" messages.
fn table_keys() -> &'static [&'static str] {
    static KEYS: std::sync::LazyLock<Vec<&'static str>> = std::sync::LazyLock::new(|| {
        vehicle_fields()
            .map(|(p, _)| p.key)
            .chain(std::iter::once(GAMMA_KEY))
            .collect()
    });
    &KEYS
}

/// `[design]` and `[plant]` as written: parameter keys in registry order, then `gamma`.
impl Serialize for VehicleParams {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(table_keys().len()))?;
        for (def, access) in vehicle_fields() {
            map.serialize_entry(def.key, &(access.get)(self))?;
        }
        map.serialize_entry(GAMMA_KEY, &self.gamma)?;
        map.end()
    }
}

/// A `[design]` table: keys not given keep Table 1's initial values.
impl<'de> Deserialize<'de> for VehicleParams {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserialize_onto(deserializer, VehicleParams::paper_nominal())
    }
}

/// Reads a vehicle table strictly (unknown keys and non-numbers are errors at their location);
/// every key not given keeps its value in `base`.
pub fn deserialize_onto<'de, D: Deserializer<'de>>(
    deserializer: D,
    base: VehicleParams,
) -> Result<VehicleParams, D::Error> {
    deserializer.deserialize_map(TableVisitor(base))
}

/// `#[serde(with)]` form of a `[plant]` table, whose omitted keys keep Table 1's true values.
pub mod plant_table {
    use super::*;

    pub fn serialize<S: Serializer>(p: &VehicleParams, serializer: S) -> Result<S::Ok, S::Error> {
        p.serialize(serializer)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<VehicleParams, D::Error> {
        deserialize_onto(deserializer, VehicleParams::paper_true())
    }
}

struct TableVisitor(VehicleParams);

impl<'de> Visitor<'de> for TableVisitor {
    type Value = VehicleParams;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a table of vehicle parameters")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<VehicleParams, A::Error> {
        let mut p = self.0;
        while let Some(key) = map.next_key_seed(KeySeed)? {
            match key {
                Some(access) => (access.set)(&mut p, map.next_value()?),
                None => p.gamma = map.next_value::<[f64; MOTORS]>()?,
            }
        }
        Ok(p)
    }
}

/// A table key: a vehicle field (`Some`) or `gamma` (`None`); anything else is an unknown field,
/// reported while the key is read so the error points at it.
struct KeySeed;

impl<'de> DeserializeSeed<'de> for KeySeed {
    type Value = Option<VehicleAccess>;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_str(self)
    }
}

impl Visitor<'_> for KeySeed {
    type Value = Option<VehicleAccess>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a vehicle parameter")
    }

    fn visit_str<E: de::Error>(self, key: &str) -> Result<Self::Value, E> {
        if key == GAMMA_KEY {
            return Ok(None);
        }
        vehicle_fields()
            .find(|(p, _)| p.key == key)
            .map(|(_, access)| Some(access))
            .ok_or_else(|| E::unknown_field(key, table_keys()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_columns_are_unique() {
        for (i, a) in PARAMETERS.iter().enumerate() {
            for b in &PARAMETERS[i + 1..] {
                assert_ne!(a.key, b.key);
                assert!(a.column.is_none() || a.column != b.column, "{}", a.key);
            }
        }
    }

    #[test]
    fn accessors_reach_the_named_field() {
        let mut p = VehicleParams::paper_nominal();
        for (i, (def, access)) in vehicle_fields().enumerate() {
            let v = 100.0 + i as f64;
            (access.set)(&mut p, v);
            assert_eq!((access.get)(&p), v, "{}", def.key);
        }
        // Every scalar field was reached once: all values distinct and none left at its default.
        let values: Vec<f64> = vehicle_fields().map(|(_, a)| (a.get)(&p)).collect();
        assert_eq!(values, (0..values.len()).map(|i| 100.0 + i as f64).collect::<Vec<_>>());
        assert_eq!(p.mass, 100.0);
        assert_eq!(p.gravity, 100.0 + 21.0);
    }

    #[test]
    fn requirements_read_as_the_range() {
        assert_eq!(POSITIVE.requirement(), "must be a finite number > 0");
        assert_eq!(NON_NEGATIVE.requirement(), "must be a finite number >= 0");
        assert_eq!(ANY.requirement(), "must be a finite number");
        assert_eq!(Range::closed(0.0, 1.0).to_string(), "[0, 1]");
        assert_eq!(POSITIVE.to_string(), "(0, inf]");
        assert!(!POSITIVE.contains(f64::INFINITY) && !POSITIVE.contains(0.0) && POSITIVE.contains(1e-300));
    }
}
