//! A scenario as the simulation consumes it: duration and step, the piecewise-constant command
//! profile, motor fault events, initial conditions, divergence limits, the boundedness test and
//! the environment (wind, sensing).
//! All quantities SI with angles in radians; the campaign layer converts from the file's degrees.

use nalgebra::{Vector3, Vector4};

use super::environment::{Environment, Parts};

/// From `t_s` on, the command is `y_c` = [z (m, altitude up), phi, theta, psi (rad)].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandStep {
    pub t_s: f64,
    pub y_c: Vector4<f64>,
}

/// From `t_s` on, motor `motor` (0-based) has effectiveness `gamma`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultEvent {
    pub t_s: f64,
    pub motor: usize,
    pub gamma: f64,
}

/// Initial state of the vehicle at the origin of NED.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InitialConditions {
    /// [phi, theta, psi] (rad).
    pub euler: Vector3<f64>,
    /// [p, q, r] (rad/s).
    pub rates: Vector3<f64>,
    /// [u, v, w] (m/s).
    pub velocity: Vector3<f64>,
}

/// Limits past which a run ends as diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// |phi| or |theta| above this (rad); below 90 degrees so the Euler angles stay defined.
    pub max_tilt_rad: f64,
    /// |z - z_c| above this (m).
    pub max_altitude_error_m: f64,
    /// |[p, q, r]| above this (rad/s).
    pub max_rate_rad_s: f64,
    /// Frobenius norm of Theta_hat above this.
    pub max_theta_hat_norm: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_tilt_rad: 60f64.to_radians(),
            max_altitude_error_m: 10.0,
            max_rate_rad_s: 2000f64.to_radians(),
            max_theta_hat_norm: 1e4,
        }
    }
}

/// Boundedness test: the largest tracking-error norm |[e_z (m), e_phi, e_theta, e_psi (rad)]| over
/// the last `window_s` seconds must stay at or below `bound`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boundedness {
    pub window_s: f64,
    pub bound: f64,
}

impl Default for Boundedness {
    fn default() -> Self {
        Self {
            window_s: 3.0,
            bound: 0.1,
        }
    }
}

/// A complete scenario. An event (command step or fault) takes effect at the first grid point at or
/// after its time (with a 1e-9-step tolerance for rounding), and commands and motor effectiveness
/// are held constant across each RK4 step.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub duration_s: f64,
    pub dt_s: f64,
    /// Sorted by time; the first one must start at t = 0.
    pub commands: Vec<CommandStep>,
    /// Sorted by time.
    pub faults: Vec<FaultEvent>,
    pub initial: InitialConditions,
    pub limits: Limits,
    pub boundedness: Boundedness,
    /// The wind and the sensing (of this sample: sampled values applied).
    pub environment: Environment,
    /// Which parts of the environment the campaign uses (the same for all its samples).
    pub parts: Parts,
    /// Seed of the run's random processes (turbulence, sensor noise): the sample's seed, 0 for
    /// a vehicle that is not a campaign sample.
    pub seed: u64,
}

impl Scenario {
    /// Number of RK4 steps.
    pub fn steps(&self) -> usize {
        (self.duration_s / self.dt_s).round() as usize
    }

    /// Grid index at which an event at `t_s` takes effect.
    pub fn step_of(&self, t_s: f64) -> usize {
        (t_s / self.dt_s - 1e-9).ceil().max(0.0) as usize
    }

    /// Time of the first fault, if any.
    pub fn first_fault_s(&self) -> Option<f64> {
        self.faults.iter().map(|f| f.t_s).reduce(f64::min)
    }

    /// The command in effect at grid index `k` (for plots and tests; the simulation walks a cursor).
    pub fn command_at(&self, k: usize) -> Vector4<f64> {
        let mut y = Vector4::zeros();
        for c in &self.commands {
            if self.step_of(c.t_s) <= k {
                y = c.y_c;
            }
        }
        y
    }
}

/// The command profile of the paper's scenarios, which the paper does not give (erratum E20): a
/// hover, then altitude, roll, pitch and yaw steps before and after t = 10 s, when scenario 2's fault
/// strikes, then 4 s of hold so the boundedness window (last 3 s) sees no command change.
pub fn default_command_profile() -> Vec<CommandStep> {
    let step = |t_s: f64, z: f64, phi: f64, theta: f64, psi: f64| CommandStep {
        t_s,
        y_c: Vector4::new(z, phi.to_radians(), theta.to_radians(), psi.to_radians()),
    };
    vec![
        step(0.0, 0.0, 0.0, 0.0, 0.0),
        step(1.0, 1.0, 0.0, 0.0, 0.0),
        step(3.0, 1.0, 10.0, 0.0, 0.0),
        step(5.0, 1.0, 0.0, 10.0, 0.0),
        step(7.0, 1.0, 0.0, 0.0, 15.0),
        step(9.0, 1.0, 0.0, 0.0, 0.0),
        step(11.0, 2.0, 0.0, 0.0, 0.0),
        step(12.0, 2.0, -10.0, 0.0, 0.0),
        step(13.5, 2.0, 0.0, -10.0, 0.0),
        step(15.0, 2.0, 0.0, 0.0, -15.0),
        step(16.0, 2.0, 0.0, 0.0, 0.0),
    ]
}
