//! `[uncertainty]` into the campaign's uncertainty model: each sampled parameter of the registry
//! with its validated distribution (in registry order, which is the order of sampling dimensions),
//! the payload model and the choice of failing motors.

use super::distribution::{Distribution, check_support, choice_cumulative};
use super::error::Invalid;
use super::spec::uncertainty::{DistributionSpec, FaultMotorsSpec, PayloadSpec, UncertaintySpec};
use crate::model::parameters::{self, Parameter, Target};
use crate::model::scenario::Scenario;
use crate::model::vehicle::{MOTORS, VehicleParams};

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
    /// Validates `[uncertainty]` for a campaign flying `plant` through `scenario`.
    pub fn from_spec(spec: &UncertaintySpec, scenario: &Scenario, plant: &VehicleParams) -> Result<Self, Invalid> {
        let mut params = sampled_parameters(spec, scenario)?;
        let mut payload_size = None;
        if let Some(payload) = &spec.payload {
            params.extend(payload_parameters(spec, payload, plant)?);
            payload_size = Some(payload.size);
        }
        check_cog_within_arms(&params, plant)?;
        let fault_motors = match &spec.fault_motors {
            Some(fm) => Some(fault_motor_sets(spec, fm)?),
            None => None,
        };
        if spec.parameters.contains_key("fault_time") && !(1..=MOTORS).any(|m| has_gamma(spec, m)) {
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

    /// Number of dimensions of a sample's uniform vector.
    pub fn dimensions(&self) -> usize {
        self.parameters.iter().filter(|p| p.distribution.is_random()).count()
            + self.fault_motors.as_ref().is_some_and(|(sets, _)| sets.len() > 1) as usize
    }

    /// The name of each dimension, in order: each random parameter's key, then `fault_motors`
    /// when the failing motors are chosen.
    pub fn coordinate_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .parameters
            .iter()
            .filter(|p| p.distribution.is_random())
            .map(|p| p.def.key.to_string())
            .collect();
        if self.fault_motors.as_ref().is_some_and(|(sets, _)| sets.len() > 1) {
            names.push("fault_motors".into());
        }
        names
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

/// Whether motor `m` (1-based) has a sampled effectiveness after the fault.
fn has_gamma(spec: &UncertaintySpec, m: usize) -> bool {
    spec.parameters.contains_key(&format!("gamma_{m}"))
}

/// The parameters sampled directly under `[uncertainty]`, in registry order.
fn sampled_parameters(spec: &UncertaintySpec, scenario: &Scenario) -> Result<Vec<UncertainParam>, Invalid> {
    let keyed = spec.keyed();
    if let Some(key) = keyed
        .keys()
        .find(|k| !parameters::uncertainty_keys().any(|p| p.key == k.as_str()))
    {
        let allowed: Vec<&str> = parameters::uncertainty_keys().map(|p| p.key).collect();
        return Err(Invalid::new(
            format!("uncertainty.{key}"),
            key,
            format!(
                "unknown parameter; the parameters that can be sampled are {}, and the tables fault_motors and payload (wind, gust, turbulence and sensing.<group> hold the keys after their prefix)",
                allowed.join(", ")
            ),
        ));
    }
    let mut params = Vec::new();
    for def in parameters::uncertainty_keys() {
        let Some(dspec) = keyed.get(def.key) else {
            continue;
        };
        let path = format!("uncertainty.{}", def.key);
        let distribution = validated(def, &path, dspec)?;
        check_against_scenario(def, &path, &distribution, scenario)?;
        params.push(UncertainParam { def, distribution });
    }
    Ok(params)
}

/// A distribution valid in itself and within the parameter's range.
fn validated(def: &Parameter, path: &str, dspec: &DistributionSpec) -> Result<Distribution, Invalid> {
    let distribution = Distribution::from_spec(dspec, path, def.unit)?;
    check_support(def, path, &distribution, dspec)?;
    Ok(distribution)
}

/// What a parameter's distribution must satisfy given the scenario: faults within the run, a motor
/// time constant the step resolves, initial angles inside the limits.
fn check_against_scenario(def: &Parameter, path: &str, d: &Distribution, scenario: &Scenario) -> Result<(), Invalid> {
    let (lo, hi) = d.support();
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
            path,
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
            path,
            format!("[{lo}, {hi}]"),
            "the initial yaw must stay within (-90, 90) degrees, like the commands",
        ));
    }
    if let Target::InitialAngle(i) = def.target {
        let max_tilt = scenario.limits.max_tilt_rad.to_degrees();
        if i < 2 && (lo <= -max_tilt || hi >= max_tilt) {
            return Err(Invalid::new(
                path,
                format!("[{lo}, {hi}]"),
                format!("initial roll and pitch must stay below scenario.limits.max_tilt_deg = {max_tilt}"),
            ));
        }
    }
    Ok(())
}

/// The payload model's mass and position; it derives mass, inertia and CoG, so those cannot be
/// sampled beside it.
fn payload_parameters(
    spec: &UncertaintySpec,
    payload: &PayloadSpec,
    plant: &VehicleParams,
) -> Result<Vec<UncertainParam>, Invalid> {
    if let Some(def) = parameters::PARAMETERS
        .iter()
        .find(|p| p.payload_derived && spec.parameters.contains_key(p.key))
    {
        return Err(Invalid::new(
            format!("uncertainty.{}", def.key),
            def.key,
            "the payload model derives mass, inertia and centre of gravity: sample either the payload or these parameters, not both",
        ));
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
    let mut params = Vec::new();
    for (def, dspec) in parameters::payload_parameters().zip([&payload.mass, &payload.x, &payload.y, &payload.z]) {
        let path = format!("uncertainty.{}", def.key);
        let distribution = validated(def, &path, dspec)?;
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
    Ok(params)
}

/// Every vehicle the uncertainty can give has its centre of gravity inside the rotor arms, as
/// [`VehicleParams::validate`] requires of each sample: a sampled `x_g`, `y_g` or `z_g` must be
/// bounded inside (-l, l), and the payload's heaviest mass at its farthest position must keep the
/// combined CoG there (it moves monotonically in both, so the corners of the box are the extremes).
/// Otherwise some (or every) sample would be an invalid vehicle instead of a flight.
fn check_cog_within_arms(params: &[UncertainParam], plant: &VehicleParams) -> Result<(), Invalid> {
    let support = |key: &str| {
        params
            .iter()
            .find(|p| p.def.key == key)
            .map(|p| p.distribution.support())
    };
    let arm = support("arm_length").map_or(plant.arm_length, |(lo, _)| lo.min(plant.arm_length));
    let nominal = [plant.x_g, plant.y_g, plant.z_g];
    let payload_mass = support("payload.mass");
    for (axis, key) in ["x_g", "y_g", "z_g"].into_iter().enumerate() {
        if let Some((lo, hi)) = support(key)
            && !(lo > -arm && hi < arm)
        {
            return Err(Invalid::new(
                format!("uncertainty.{key}"),
                format!("[{lo}, {hi}]"),
                format!(
                    "the centre of gravity must stay inside the rotor arms, |{key}| < arm_length = {arm} m: bound the distribution within (-{arm}, {arm})"
                ),
            ));
        }
        let position = format!("payload.{}", ["x", "y", "z"][axis]);
        if let (Some((m_lo, m_hi)), Some((p_lo, p_hi))) = (payload_mass, support(&position)) {
            let m = plant.mass;
            let worst = [m_lo, m_hi]
                .into_iter()
                .flat_map(|m_p| [p_lo, p_hi].map(|r_p| (m_p, r_p, (m * nominal[axis] + m_p * r_p) / (m + m_p))))
                .max_by(|a, b| a.2.abs().total_cmp(&b.2.abs()))
                .expect("four corners");
            if worst.2.abs() >= arm || worst.2.is_nan() {
                return Err(Invalid::new(
                    format!("uncertainty.{position}"),
                    format!("[{p_lo}, {p_hi}]"),
                    format!(
                        "a payload of {} kg at {} m puts the vehicle's centre of gravity at {key} = {:.4} m, outside the rotor arms (arm_length = {arm} m): bound the payload's mass or position so that |{key}| < {arm} m",
                        worst.0, worst.1, worst.2
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// `[uncertainty.fault_motors]`: the sets and their cumulative probabilities; every motor that can
/// fail needs its effectiveness after the fault.
fn fault_motor_sets(spec: &UncertaintySpec, fm: &FaultMotorsSpec) -> Result<(Vec<Vec<usize>>, Vec<f64>), Invalid> {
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
            if !has_gamma(spec, m) {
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
    if fm.sets.iter().all(Vec::is_empty) {
        return Err(Invalid::new(
            "uncertainty.fault_motors.sets",
            format!("{:?}", fm.sets),
            "every set is empty, so no motor would ever fail: list the motors that can fail (an empty set beside them is the chance of no fault), or remove [uncertainty.fault_motors]",
        ));
    }
    let cumulative = choice_cumulative("uncertainty.fault_motors", fm.sets.len(), &fm.weights)?;
    Ok((fm.sets.clone(), cumulative))
}
