//! `[scenario]` into the [`Scenario`] the simulation consumes: timing, limits and the boundedness
//! test, the command profile, motor faults and initial conditions, each checked against what the
//! model allows and converted from the file's degrees to radians.

use nalgebra::{Vector3, Vector4};

use super::error::{Invalid, finite_positive};
use super::spec::{BoundednessSpec, CommandSpec, FaultSpec, InitialSpec, LimitsSpec, ScenarioSpec};
use crate::model::environment::Parts;
use crate::model::scenario::{Boundedness, CommandStep, FaultEvent, InitialConditions, Limits, Scenario};
use crate::model::vehicle::{MOTORS, VehicleParams};

/// Most RK4 steps a scenario may take (10^7: about 2.8 h at 1 ms); recorded time series are
/// preallocated, so an absurd duration must be an input error, not an allocation failure.
pub const MAX_STEPS: f64 = 1e7;

/// Validates `[scenario]` for a campaign flying `plant` (`tau_sampled`: the motor time constant is
/// sampled, and checked against its distribution instead of the plant's value).
pub fn from_spec(s: &ScenarioSpec, plant: &VehicleParams, tau_sampled: bool) -> Result<Scenario, Invalid> {
    check_timing(s, plant, tau_sampled)?;
    let limits = limits(&s.limits)?;
    let boundedness = boundedness(&s.boundedness, s.duration_s)?;
    let commands = commands(&s.commands, s.duration_s, &s.limits)?;
    let faults = faults(&s.faults, s.duration_s)?;
    let initial = initial(&s.initial, &s.limits)?;
    Ok(Scenario {
        duration_s: s.duration_s,
        dt_s: s.dt_s,
        commands,
        faults,
        initial,
        limits,
        boundedness,
        environment: s.environment(),
        parts: Parts::given(&s.environment()),
        seed: 0,
    })
}

fn check_timing(s: &ScenarioSpec, plant: &VehicleParams, tau_sampled: bool) -> Result<(), Invalid> {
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
    // RK4 is stable on the motor lag for dt < 2.78 tau, but accurate only well inside it.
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
    Ok(())
}

fn limits(lim: &LimitsSpec) -> Result<Limits, Invalid> {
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
    Ok(Limits {
        max_tilt_rad: lim.max_tilt_deg.to_radians(),
        max_altitude_error_m: lim.max_altitude_error_m,
        max_rate_rad_s: lim.max_rate_deg_s.to_radians(),
        max_theta_hat_norm: lim.max_theta_hat_norm,
    })
}

fn boundedness(b: &BoundednessSpec, duration_s: f64) -> Result<Boundedness, Invalid> {
    if !(b.window_s > 0.0 && b.window_s <= duration_s) {
        return Err(Invalid::new(
            "scenario.boundedness.window_s",
            b.window_s,
            format!("must lie in (0, duration_s = {duration_s}] s"),
        ));
    }
    finite_positive("scenario.boundedness.bound", b.bound, "norm of [m, rad, rad, rad]")?;
    Ok(Boundedness {
        window_s: b.window_s,
        bound: b.bound,
    })
}

/// |value| below the tilt limit, for commanded and initial roll and pitch.
fn within_tilt(path: String, field: &str, v: f64, lim: &LimitsSpec) -> Result<(), Invalid> {
    if v.is_finite() && v.abs() < lim.max_tilt_deg {
        Ok(())
    } else {
        Err(Invalid::new(
            path,
            v,
            format!(
                "|{field}| must be below scenario.limits.max_tilt_deg = {}",
                lim.max_tilt_deg
            ),
        ))
    }
}

/// Yaw is read from the attitude in (-180, 180]; values within +/-90 degrees keep the tracked yaw
/// away from the wrap-around.
fn within_yaw(path: String, v: f64) -> Result<(), Invalid> {
    if v.is_finite() && v.abs() < 90.0 {
        Ok(())
    } else {
        Err(Invalid::new(path, v, "must lie in (-90, 90) degrees"))
    }
}

fn commands(specs: &[CommandSpec], duration_s: f64, lim: &LimitsSpec) -> Result<Vec<CommandStep>, Invalid> {
    if specs.is_empty() {
        return Err(Invalid::new(
            "scenario.commands",
            "[]",
            "needs at least one command step (omit the key for the default profile)",
        ));
    }
    let mut last_t = f64::NEG_INFINITY;
    let mut commands = Vec::with_capacity(specs.len());
    for (i, c) in specs.iter().enumerate() {
        let p = format!("scenario.commands[{i}]");
        if !(c.t_s >= 0.0 && c.t_s <= duration_s) {
            return Err(Invalid::new(
                format!("{p}.t_s"),
                c.t_s,
                format!("must lie in [0, duration_s = {duration_s}] s"),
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
        within_tilt(format!("{p}.phi_deg"), "phi_deg", c.phi_deg, lim)?;
        within_tilt(format!("{p}.theta_deg"), "theta_deg", c.theta_deg, lim)?;
        within_yaw(format!("{p}.psi_deg"), c.psi_deg)?;
        if !c.z_m.is_finite() {
            return Err(Invalid::new(format!("{p}.z_m"), c.z_m, "must be finite (m)"));
        }
        // The altitude-error limit is checked against the command, so a bigger step would end
        // every run the moment it is commanded.
        let previous_z = if i == 0 { 0.0 } else { specs[i - 1].z_m };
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
    if specs[0].t_s != 0.0 {
        return Err(Invalid::new(
            "scenario.commands[0].t_s",
            specs[0].t_s,
            "the first command must start at t_s = 0",
        ));
    }
    Ok(commands)
}

fn faults(specs: &[FaultSpec], duration_s: f64) -> Result<Vec<FaultEvent>, Invalid> {
    let mut faults = Vec::with_capacity(specs.len());
    let mut last_t = f64::NEG_INFINITY;
    for (i, f) in specs.iter().enumerate() {
        let p = format!("scenario.faults[{i}]");
        if !(f.t_s >= 0.0 && f.t_s <= duration_s) {
            return Err(Invalid::new(
                format!("{p}.t_s"),
                f.t_s,
                format!("must lie in [0, duration_s = {duration_s}] s"),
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
    Ok(faults)
}

fn initial(init: &InitialSpec, lim: &LimitsSpec) -> Result<InitialConditions, Invalid> {
    within_tilt("scenario.initial.phi_deg".into(), "phi_deg", init.phi_deg, lim)?;
    within_tilt("scenario.initial.theta_deg".into(), "theta_deg", init.theta_deg, lim)?;
    within_yaw("scenario.initial.psi_deg".into(), init.psi_deg)?;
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
    Ok(initial)
}
