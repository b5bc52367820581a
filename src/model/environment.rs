//! The world a run flies in beyond the vehicle: the wind (steady, a 1-cosine gust, Dryden
//! turbulence) and what the controllers measure (noise, bias, sample rate and delay per channel
//! group). [`Environment`] holds the values as the campaign file writes them (`[scenario.wind]`,
//! `[scenario.gust]`, `[scenario.turbulence]`, `[scenario.sensing.<group>]`; the parameter
//! registry samples them) and [`Parts`] which of them a campaign uses; one run's processes are
//! [`super::surroundings`]. A campaign that uses none of them flies exactly as before, bit for
//! bit.

// Validation is written `!(x >= 0.0)` on purpose: it rejects NaN, which `x < 0.0` lets through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use serde::{Deserialize, Serialize};

use super::sensing::SensorConfig;
use super::wind::WindError;
use super::wind::dryden::{DrydenParams, low_altitude_lengths};

/// `[scenario.wind]`: the steady wind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SteadyWindSpec {
    /// Horizontal speed (m/s).
    pub speed: f64,
    /// Direction it blows from (degrees clockwise from north: 270 is a westerly).
    pub from: f64,
    /// Vertical component (m/s, positive up: an updraft).
    pub vertical: f64,
}

/// `[scenario.gust]`: one 1-cosine gust; an amplitude of 0 is no gust.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GustSpec {
    /// Peak speed V_m (m/s).
    pub amplitude: f64,
    /// Time from onset to the peak, d_m (s); the fall takes as long.
    pub rise_time: f64,
    /// Time the gust starts (s).
    pub onset: f64,
    /// Time it holds its peak (s).
    pub hold: f64,
    /// Direction it blows from (degrees clockwise from north).
    pub from: f64,
    /// Elevation of the gust velocity (degrees, positive up).
    pub elevation: f64,
}

impl Default for GustSpec {
    fn default() -> Self {
        Self {
            amplitude: 0.0,
            rise_time: 1.0,
            onset: 0.0,
            hold: 0.0,
            from: 0.0,
            elevation: 0.0,
        }
    }
}

/// `[scenario.turbulence]`: Dryden turbulence of the low-altitude model (MIL-F-8785C,
/// MIL-HDBK-1797); intensities from `w20` or given directly, scale lengths from the altitude.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TurbulenceSpec {
    /// Wind speed at 6 m (20 ft) that sets the intensities (m/s; 7.7 light, 15.4 moderate, 23.2
    /// severe, i.e. 15, 30, 45 kt). 0: the intensities are `sigma_u`, `sigma_v`, `sigma_w`.
    pub w20: f64,
    /// Intensities given directly (m/s), when `w20` is 0.
    pub sigma_u: f64,
    pub sigma_v: f64,
    pub sigma_w: f64,
    /// Altitude of the scale lengths and intensities (m; the low-altitude model, 3 to 305 m).
    pub altitude: f64,
    /// Speed at which the frozen field passes the vehicle (m/s); 0: the steady wind's speed.
    pub airspeed: f64,
}

impl Default for TurbulenceSpec {
    fn default() -> Self {
        Self {
            w20: 0.0,
            sigma_u: 0.0,
            sigma_v: 0.0,
            sigma_w: 0.0,
            altitude: 10.0,
            airspeed: 0.0,
        }
    }
}

impl TurbulenceSpec {
    /// The filters' parameters, with `steady_speed` the steady wind's speed (m/s).
    pub fn dryden(&self, steady_speed: f64) -> Result<DrydenParams, WindError> {
        let speed = if self.airspeed > 0.0 {
            self.airspeed
        } else {
            steady_speed
        };
        if self.w20 > 0.0 {
            DrydenParams::low_altitude(self.altitude, self.w20, speed)
        } else {
            DrydenParams::new(
                [self.sigma_u, self.sigma_v, self.sigma_w],
                low_altitude_lengths(self.altitude)?,
                speed,
            )
        }
    }
}

/// `[scenario.sensing.<group>]` of a one-component group (altitude, climb rate).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct AxisSensorSpec {
    /// White-noise standard deviation per sample (the group's unit).
    pub noise: f64,
    /// Constant bias (the group's unit).
    pub bias: f64,
    /// Sample rate (Hz); 0: every simulation step. 1/rate must be a whole number of steps.
    pub rate_hz: f64,
    /// Transport delay in simulation steps (0 to 255).
    pub delay_steps: u32,
}

/// `[scenario.sensing.<group>]` of a three-component group.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct VectorSensorSpec {
    /// White-noise standard deviation per component and sample (the group's unit).
    pub noise: f64,
    /// Constant bias per component (the group's unit).
    pub bias: [f64; 3],
    /// Sample rate (Hz); 0: every simulation step. 1/rate must be a whole number of steps.
    pub rate_hz: f64,
    /// Transport delay in simulation steps (0 to 255).
    pub delay_steps: u32,
}

/// `[scenario.sensing]`: what the controllers measure, per channel group, in the file's units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SensingSpec {
    /// Altitude z (m).
    pub altitude: AxisSensorSpec,
    /// Climb rate dz/dt (m/s).
    pub climb_rate: AxisSensorSpec,
    /// Euler angles phi, theta, psi (deg).
    pub attitude: VectorSensorSpec,
    /// Body rates p, q, r (deg/s).
    pub rates: VectorSensorSpec,
    /// Body velocity u, v, w (m/s).
    pub velocity: VectorSensorSpec,
    /// Specific force at the body origin (m/s^2).
    pub specific_force: VectorSensorSpec,
}

/// The channel groups, in the order of [`SensingSpec`]'s fields (and of their random streams).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    Altitude,
    ClimbRate,
    Attitude,
    Rates,
    Velocity,
    SpecificForce,
}

impl Group {
    pub const ALL: [Group; 6] = [
        Group::Altitude,
        Group::ClimbRate,
        Group::Attitude,
        Group::Rates,
        Group::Velocity,
        Group::SpecificForce,
    ];

    /// Key under `[scenario.sensing]`.
    pub fn key(self) -> &'static str {
        match self {
            Group::Altitude => "altitude",
            Group::ClimbRate => "climb_rate",
            Group::Attitude => "attitude",
            Group::Rates => "rates",
            Group::Velocity => "velocity",
            Group::SpecificForce => "specific_force",
        }
    }

    /// What the file's unit is converted by for the model (degrees to radians for angles).
    pub fn to_si(self) -> f64 {
        match self {
            Group::Attitude | Group::Rates => std::f64::consts::PI / 180.0,
            _ => 1.0,
        }
    }

    /// The group's noise, bias, rate and delay, biases padded to three components.
    pub fn spec(self, s: &SensingSpec) -> (f64, [f64; 3], f64, u32) {
        let axis = |a: &AxisSensorSpec| (a.noise, [a.bias, 0.0, 0.0], a.rate_hz, a.delay_steps);
        let vector = |v: &VectorSensorSpec| (v.noise, v.bias, v.rate_hz, v.delay_steps);
        match self {
            Group::Altitude => axis(&s.altitude),
            Group::ClimbRate => axis(&s.climb_rate),
            Group::Attitude => vector(&s.attitude),
            Group::Rates => vector(&s.rates),
            Group::Velocity => vector(&s.velocity),
            Group::SpecificForce => vector(&s.specific_force),
        }
    }
}

/// The environment's values, as the campaign file writes them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Environment {
    pub wind: SteadyWindSpec,
    pub gust: GustSpec,
    pub turbulence: TurbulenceSpec,
    pub sensing: SensingSpec,
}

/// A part of the environment, as the parameter registry addresses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Wind,
    Gust,
    Turbulence,
    Sensing(Group),
}

/// Which parts of the environment a campaign uses (given a value other than the default, or
/// sampled): a part it does not use is not simulated and has no columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Parts {
    pub wind: bool,
    pub gust: bool,
    pub turbulence: bool,
    /// Per [`Group::ALL`].
    pub sensing: [bool; 6],
}

impl Parts {
    /// The parts whose values in `env` differ from the defaults.
    pub fn given(env: &Environment) -> Self {
        let d = Environment::default();
        let s = &env.sensing;
        Self {
            wind: env.wind != d.wind,
            gust: env.gust.amplitude != 0.0,
            turbulence: env.turbulence.w20 != 0.0
                || env.turbulence.sigma_u != 0.0
                || env.turbulence.sigma_v != 0.0
                || env.turbulence.sigma_w != 0.0,
            sensing: Group::ALL.map(|g| g.spec(s) != g.spec(&d.sensing)),
        }
    }

    /// Marks `part` used.
    pub fn set(&mut self, part: Part) {
        match part {
            Part::Wind => self.wind = true,
            Part::Gust => self.gust = true,
            Part::Turbulence => self.turbulence = true,
            Part::Sensing(g) => self.sensing[g as usize] = true,
        }
    }

    /// Whether `part` is used.
    pub fn uses(&self, part: Part) -> bool {
        match part {
            Part::Wind => self.wind,
            Part::Gust => self.gust,
            Part::Turbulence => self.turbulence,
            Part::Sensing(g) => self.sensing[g as usize],
        }
    }

    /// Whether the air moves in any run.
    pub fn any_wind(&self) -> bool {
        self.wind || self.gust || self.turbulence
    }

    /// Whether any measurement differs from the true state.
    pub fn any_sensing(&self) -> bool {
        self.sensing.iter().any(|&s| s)
    }

    /// Whether the campaign flies in anything but still air with exact measurements.
    pub fn any(&self) -> bool {
        self.any_wind() || self.any_sensing()
    }
}

/// The sample period in steps of a sensor at `rate_hz` (0: every step), which must be whole.
pub fn period_steps(rate_hz: f64, dt: f64) -> Result<u32, WindError> {
    if rate_hz == 0.0 {
        return Ok(1);
    }
    Ok(SensorConfig::<1>::from_times([0.0], [0.0], rate_hz, 0.0, dt)?.period_steps)
}
