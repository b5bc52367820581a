//! `[scenario.wind]`, `[scenario.gust]`, `[scenario.turbulence]` and `[scenario.sensing.*]`
//! checked against what the models allow, together with their `[uncertainty]` distributions;
//! and which parts of the environment the campaign uses.

use super::error::Invalid;
use super::uncertainty::Uncertainty;
use crate::model::environment::{Group, Parts, period_steps};
use crate::model::parameters::{PARAMETERS, Target};
use crate::model::scenario::Scenario;
use crate::model::sensing::D_MAX;

/// Validates the environment of `scenario` with the distributions of `uncertainty` (already
/// checked against their registry ranges) and returns the parts the campaign uses.
pub fn validate(scenario: &Scenario, uncertainty: &Uncertainty) -> Result<Parts, Invalid> {
    let env = &scenario.environment;
    let mut parts = scenario.parts;
    // The lowest value a key takes in any sample: its distribution's, or the fixed value.
    let sampled = |key: &str| uncertainty.parameters.iter().find(|p| p.def.key == key);
    let lowest = |key: &str, fixed: f64| sampled(key).map_or(fixed, |p| p.distribution.support().0);
    for def in PARAMETERS {
        let Target::Environment { part, get, .. } = def.target else {
            continue;
        };
        if sampled(def.key).is_some() {
            parts.set(part);
            continue;
        }
        let value = get(env);
        if !def.range.contains(value) {
            return Err(Invalid::new(
                format!("scenario.{}", def.key),
                value,
                format!("{} ({})", def.range.requirement(), def.unit),
            ));
        }
    }
    for (i, group) in Group::ALL.into_iter().enumerate() {
        let (_, _, rate_hz, delay_steps) = group.spec(&env.sensing);
        let path = format!("scenario.sensing.{}", group.key());
        if !(rate_hz.is_finite() && rate_hz >= 0.0) || period_steps(rate_hz, scenario.dt_s).is_err() {
            return Err(Invalid::new(
                format!("{path}.rate_hz"),
                rate_hz,
                format!(
                    "0 (every step) or a rate whose period is a whole number of steps of scenario.dt_s = {} s (1000, 500, 250 ... Hz at 1 ms)",
                    scenario.dt_s
                ),
            ));
        }
        if delay_steps > D_MAX {
            return Err(Invalid::new(
                format!("{path}.delay_steps"),
                delay_steps,
                format!("must lie in [0, {D_MAX}] steps"),
            ));
        }
        parts.sensing[i] |= rate_hz != 0.0 || delay_steps != 0;
    }
    if parts.turbulence {
        let t = &env.turbulence;
        let w20 = sampled("turbulence.w20").is_some() || t.w20 != 0.0;
        let direct = ["sigma_u", "sigma_v", "sigma_w"]
            .iter()
            .find(|c| sampled(&format!("turbulence.{c}")).is_some() || [t.sigma_u, t.sigma_v, t.sigma_w] != [0.0; 3]);
        if let (true, Some(c)) = (w20, direct) {
            return Err(Invalid::new(
                format!("scenario.turbulence.{c}"),
                "given",
                "the intensities come either from turbulence.w20 or directly from sigma_u, sigma_v, sigma_w: not both",
            ));
        }
        // Taylor's frozen field passes the vehicle at the airspeed, or at the steady wind's speed.
        let airspeed = lowest("turbulence.airspeed", t.airspeed);
        let wind = if parts.wind {
            lowest("wind.speed", env.wind.speed)
        } else {
            0.0
        };
        let airspeed_sampled = sampled("turbulence.airspeed").is_some();
        if airspeed <= 0.0 && (airspeed_sampled || wind <= 0.0) {
            return Err(Invalid::new(
                "scenario.turbulence.airspeed",
                airspeed,
                "the turbulence needs a speed at which it passes the vehicle in every sample: give turbulence.airspeed > 0 (m/s), or a steady wind.speed that stays above 0",
            ));
        }
    }
    Ok(parts)
}
