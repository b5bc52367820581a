//! `[[controller]]` entries into the campaign's controllers: names checked, sweeps expanded,
//! settings validated, and each designed once on the design model, ready to fly.

use super::error::{Invalid, finite_positive};
use super::spec::CampaignSpec;
use super::sweep;
use crate::control::mrac::MracSettings;
use crate::control::{BuiltController, ControllerSettings};

/// One controller of the campaign: its name, settings as written, and the controller designed on
/// the campaign's design model.
#[derive(Debug, Clone)]
pub struct NamedController {
    pub name: String,
    pub settings: ControllerSettings,
    pub built: BuiltController,
}

/// Validates every `[[controller]]` (sweeps expanded) and designs each on the `[design]` model,
/// once: a controller that cannot be designed is an input error.
pub fn from_spec(spec: &CampaignSpec) -> Result<Vec<NamedController>, Invalid> {
    if spec.controllers.is_empty() {
        return Err(Invalid::new(
            "controller",
            "[]",
            "at least one [[controller]] is needed",
        ));
    }
    let mut names = std::collections::HashSet::new();
    let mut expanded: Vec<(String, String, ControllerSettings)> = Vec::new();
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
        for (name, settings) in sweep::expand(&p, c)? {
            if !names.insert(name.clone()) {
                return Err(Invalid::new(
                    format!("{p}.name"),
                    format!("{name:?}"),
                    "controller names must be unique",
                ));
            }
            validate_controller(&p, &settings)?;
            expanded.push((p.clone(), name, settings));
        }
    }
    // Designs are independent and cost milliseconds each (a Lyapunov solve per MRAC): a sweep of
    // 1 000 designs them on every core. The first error in file order is the one reported.
    use rayon::prelude::*;
    let built: Vec<Result<NamedController, Invalid>> = expanded
        .into_par_iter()
        .map(|(p, name, settings)| {
            // A controller that cannot be designed (no stabilising Riccati solution) is an input error.
            let built = settings.build(&spec.design).map_err(|e| {
                Invalid::new(
                    format!("{p}.type"),
                    &name,
                    format!("cannot be designed on the design model: {e}"),
                )
            })?;
            Ok(NamedController { name, settings, built })
        })
        .collect();
    built.into_iter().collect()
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
    for (name, v, what) in [
        (
            "sigma",
            m.sigma,
            "sigma-modification leakage (Gamma sigma is its rate, 1/s)",
        ),
        (
            "e_modification",
            m.e_modification,
            "e-modification leakage per unit of |B^T P e|",
        ),
        ("dead_zone", m.dead_zone, "dead-zone radius in sqrt(e^T P e)"),
        (
            "normalization",
            m.normalization,
            "weight n of Phi_bar^T Phi_bar in 1 + n Phi_bar^T Phi_bar",
        ),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Invalid::new(
                format!("{p}.{name}"),
                v,
                format!("{what}: finite and >= 0 (0: off)"),
            ));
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
