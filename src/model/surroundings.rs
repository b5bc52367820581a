//! One run's wind and measurement processes ([`Surroundings`]), built from the sample's
//! [`Environment`] and seed: the wind on the grid (steady + gust + turbulence) and what the
//! controllers measure of the true state, each process drawing from its own random stream.

use nalgebra::Vector3;

use super::environment::{Environment, Group, Parts, period_steps};
use super::plant::Measurement;
use super::sensing::{Sensor, SensorConfig, SensorLanes};
use super::wind::WindError;
use super::wind::dryden::{Dryden, TurbulenceFrame};
use super::wind::gust::{Gust, GustSteps};
use super::wind::steady::SteadyWind;
use crate::numerics::gauss::NormalStream;
use crate::numerics::real::Real;

/// Random-stream ids (the `process` of [`crate::numerics::gauss::stream`]): the turbulence,
/// then each channel group in [`Group::ALL`] order.
const TURBULENCE_STREAM: u64 = 0x7475_7262; // "turb"
const SENSOR_STREAM: u64 = 0x7365_6e73; // "sens" + group index

/// A sensor of one or three components (boxed: each holds a 256-step ring buffer).
#[derive(Clone)]
enum Probe {
    One(Box<Sensor<1>>),
    Three(Box<Sensor<3>>),
}

/// One channel group's sensor over a run and its noise stream.
#[derive(Clone)]
struct Channel {
    group: Group,
    probe: Probe,
    normals: NormalStream,
}

impl Channel {
    #[inline]
    fn one(&mut self, v: f64) -> f64 {
        match &mut self.probe {
            Probe::One(s) => s.step_drawing(&[v], &mut self.normals)[0],
            Probe::Three(_) => unreachable!("a one-component group has a one-component sensor"),
        }
    }

    #[inline]
    fn three(&mut self, v: &Vector3<f64>) -> Vector3<f64> {
        match &mut self.probe {
            Probe::Three(s) => Vector3::from(s.step_drawing(&[v.x, v.y, v.z], &mut self.normals)),
            Probe::One(_) => unreachable!("a three-component group has a three-component sensor"),
        }
    }
}

/// One run's wind and measurement processes: created at the run's start from the sample's
/// environment and seed, then stepped once per grid point, in order.
#[derive(Clone)]
pub struct Surroundings {
    /// The steady wind (NED, m/s).
    steady: Vector3<f64>,
    gust: Option<GustSteps>,
    turbulence: Option<(Dryden, TurbulenceFrame, NormalStream)>,
    /// Whether the wind can differ from zero (and so enters the plant).
    moves: bool,
    channels: Vec<Channel>,
}

impl Surroundings {
    /// The processes of a run of the sample with seed `seed`, at step `dt` (s). Only what the
    /// values make non-trivial is simulated (a calm wind, a gust of amplitude 0, turbulence of
    /// intensity 0 and ideal sensors are left out), so a run's bits follow from its own values
    /// alone. Turbulence starts in its stationary distribution.
    pub fn new(env: &Environment, seed: u64, dt: f64) -> Result<Self, WindError> {
        let w = &env.wind;
        let steady = SteadyWind::new(w.speed, w.from, w.vertical)?.ned();
        let g = &env.gust;
        let gust = if g.amplitude != 0.0 {
            Some(Gust::from_angles(g.amplitude, g.rise_time, g.onset, g.hold, g.from, g.elevation)?.steps(dt)?)
        } else {
            None
        };
        let t = &env.turbulence;
        let turbulence = if t.w20 != 0.0 || [t.sigma_u, t.sigma_v, t.sigma_w] != [0.0; 3] {
            let mut normals = NormalStream::for_process(seed, TURBULENCE_STREAM);
            let dryden = Dryden::stationary(t.dryden(w.speed)?, dt, &mut normals)?;
            Some((dryden, TurbulenceFrame::from_wind_direction(w.from), normals))
        } else {
            None
        };
        let mut channels = Vec::new();
        for group in Group::ALL {
            let Some(probe) = sensor_of(env, group, dt)? else {
                continue;
            };
            let probe = match probe {
                SensorOf::One(cfg) => Probe::One(Box::new(Sensor::new(cfg))),
                SensorOf::Three(cfg) => Probe::Three(Box::new(Sensor::new(cfg))),
            };
            channels.push(Channel {
                group,
                probe,
                normals: sensor_stream(seed, group),
            });
        }
        Ok(Self {
            moves: steady != [0.0; 3] || gust.is_some() || turbulence.is_some(),
            steady: Vector3::from(steady),
            gust,
            turbulence,
            channels,
        })
    }

    /// Whether the wind enters the plant.
    pub fn moves(&self) -> bool {
        self.moves
    }

    /// Whether the controllers see measured (held, noisy) signals instead of the true state.
    pub fn senses(&self) -> bool {
        !self.channels.is_empty()
    }

    /// The wind at the current grid point (NED, m/s: steady + gust + turbulence, in that order),
    /// advancing the gust and the turbulence to the next.
    #[inline]
    pub fn wind(&mut self) -> Vector3<f64> {
        let mut w = self.steady;
        if let Some(g) = &mut self.gust {
            w += Vector3::from(g.next_step());
        }
        if let Some((dryden, frame, normals)) = &mut self.turbulence {
            let n = normals.array();
            w += Vector3::from(frame.to_ned(dryden.step(&n)));
        }
        w
    }

    /// What the controllers measure at the current grid point of the true `truth`, advancing
    /// the sensors to the next. Groups without a sensor pass their true values through.
    #[inline]
    pub fn measure(&mut self, truth: &Measurement) -> Measurement {
        let mut m = *truth;
        for c in &mut self.channels {
            match c.group {
                Group::Altitude => m.z = c.one(truth.z),
                Group::ClimbRate => m.z_dot = c.one(truth.z_dot),
                Group::Attitude => m.euler = c.three(&truth.euler),
                Group::Rates => m.rates = c.three(&truth.rates),
                Group::Velocity => m.velocity = c.three(&truth.velocity),
                Group::SpecificForce => m.specific_force = c.three(&truth.specific_force),
            }
        }
        m
    }
}

/// A channel group's sensor configuration, of one or three components.
enum SensorOf {
    One(SensorConfig<1>),
    Three(SensorConfig<3>),
}

impl SensorOf {
    fn one(self) -> SensorConfig<1> {
        match self {
            SensorOf::One(c) => c,
            SensorOf::Three(_) => unreachable!("a one-component group"),
        }
    }

    fn three(self) -> SensorConfig<3> {
        match self {
            SensorOf::Three(c) => c,
            SensorOf::One(_) => unreachable!("a three-component group"),
        }
    }
}

/// The sensor of `group` in `env` at step `dt` (s), in SI units; None when it measures the true
/// signal (no noise, bias, sample rate or delay).
fn sensor_of(env: &Environment, group: Group, dt: f64) -> Result<Option<SensorOf>, WindError> {
    let (noise, bias, rate_hz, delay_steps) = group.spec(&env.sensing);
    if noise == 0.0 && bias == [0.0; 3] && rate_hz == 0.0 && delay_steps == 0 {
        return Ok(None);
    }
    let k = group.to_si();
    let period_steps = period_steps(rate_hz, dt)?;
    Ok(Some(match group {
        Group::Altitude | Group::ClimbRate => SensorOf::One(SensorConfig::new(
            [bias[0] * k],
            [noise * k],
            period_steps,
            delay_steps,
        )?),
        _ => SensorOf::Three(SensorConfig::new(
            bias.map(|b| b * k),
            [noise * k; 3],
            period_steps,
            delay_steps,
        )?),
    }))
}

/// The noise stream of `group`'s sensor in the sample with seed `seed`.
fn sensor_stream(seed: u64, group: Group) -> NormalStream {
    NormalStream::for_process(seed, SENSOR_STREAM ^ ((group as u64) << 32))
}

/// What the controllers measure, in every lane of the batched kernel: each lane's run's sensors
/// ([`SensorLanes`]), with the bits [`Surroundings::measure`] gives that run. Only the groups
/// the campaign uses are kept.
pub struct SensingLanes<T: Real> {
    altitude: Option<SensorLanes<T, 1>>,
    climb_rate: Option<SensorLanes<T, 1>>,
    attitude: Option<SensorLanes<T, 3>>,
    rates: Option<SensorLanes<T, 3>>,
    velocity: Option<SensorLanes<T, 3>>,
    specific_force: Option<SensorLanes<T, 3>>,
}

impl<T: Real> SensingLanes<T> {
    /// Lanes for a campaign using the sensing groups `parts.sensing` (every lane measuring the
    /// true signals until a run is loaded).
    pub fn new(parts: &Parts) -> Self {
        let used = |g: Group| parts.sensing[g as usize];
        Self {
            altitude: used(Group::Altitude).then(SensorLanes::default),
            climb_rate: used(Group::ClimbRate).then(SensorLanes::default),
            attitude: used(Group::Attitude).then(SensorLanes::default),
            rates: used(Group::Rates).then(SensorLanes::default),
            velocity: used(Group::Velocity).then(SensorLanes::default),
            specific_force: used(Group::SpecificForce).then(SensorLanes::default),
        }
    }

    /// Puts the sensors of a run of the sample with seed `seed` (environment `env`, step `dt`)
    /// into lane `i`.
    pub fn load(&mut self, i: usize, env: &Environment, seed: u64, dt: f64) -> Result<(), WindError> {
        fn put<T: Real, const K: usize>(
            l: &mut Option<SensorLanes<T, K>>,
            i: usize,
            cfg: Option<SensorConfig<K>>,
            n: NormalStream,
        ) {
            if let Some(l) = l {
                l.load(i, cfg.map(|c| (c, n)));
            }
        }
        for group in Group::ALL {
            let s = sensor_of(env, group, dt)?;
            let n = sensor_stream(seed, group);
            match group {
                Group::Altitude => put(&mut self.altitude, i, s.map(SensorOf::one), n),
                Group::ClimbRate => put(&mut self.climb_rate, i, s.map(SensorOf::one), n),
                Group::Attitude => put(&mut self.attitude, i, s.map(SensorOf::three), n),
                Group::Rates => put(&mut self.rates, i, s.map(SensorOf::three), n),
                Group::Velocity => put(&mut self.velocity, i, s.map(SensorOf::three), n),
                Group::SpecificForce => put(&mut self.specific_force, i, s.map(SensorOf::three), n),
            }
        }
        Ok(())
    }

    /// What every lane measures of `truth` at this step, advancing the sensors to the next.
    #[inline(always)]
    pub fn measure(&mut self, truth: &Measurement<T>) -> Measurement<T> {
        let v3 = |v: &Vector3<T>| [v.x, v.y, v.z];
        let mut m = *truth;
        if let Some(s) = &mut self.altitude {
            m.z = s.step(&[truth.z])[0];
        }
        if let Some(s) = &mut self.climb_rate {
            m.z_dot = s.step(&[truth.z_dot])[0];
        }
        if let Some(s) = &mut self.attitude {
            m.euler = Vector3::from(s.step(&v3(&truth.euler)));
        }
        if let Some(s) = &mut self.rates {
            m.rates = Vector3::from(s.step(&v3(&truth.rates)));
        }
        if let Some(s) = &mut self.velocity {
            m.velocity = Vector3::from(s.step(&v3(&truth.velocity)));
        }
        if let Some(s) = &mut self.specific_force {
            m.specific_force = Vector3::from(s.step(&v3(&truth.specific_force)));
        }
        m
    }
}
