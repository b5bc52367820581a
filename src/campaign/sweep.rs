//! Sweeps: a `[[controller]]` with a `sweep` table expands into the cartesian product of its values,
//! one named controller per combination, all flying the same samples.

use super::error::Invalid;
use super::paths::set_path;
use super::spec::ControllerSpec;
use crate::control::ControllerSettings;

/// Most combinations one sweep may expand into.
pub const MAX_COMBINATIONS: u64 = 1_000;

/// Expands a controller's `sweep` table into the cartesian product of its values, in key order of
/// the file, the last key varying fastest.
pub fn expand(p: &str, c: &ControllerSpec) -> Result<Vec<(String, ControllerSettings)>, Invalid> {
    if c.sweep.is_empty() {
        return Ok(vec![(c.name.clone(), c.settings.clone())]);
    }
    // Count the combinations before building any: every one is a controller designed and flown.
    let combinations = c
        .sweep
        .values()
        .map(|v| v.as_array().map_or(1, |a| a.len().max(1) as u64))
        .try_fold(1u64, |n, len| n.checked_mul(len))
        .filter(|&n| n <= MAX_COMBINATIONS);
    if combinations.is_none() {
        let sizes: Vec<String> = c
            .sweep
            .values()
            .map(|v| v.as_array().map_or(1, |a| a.len()).to_string())
            .collect();
        return Err(Invalid::new(
            format!("{p}.sweep"),
            format!("{} combinations", sizes.join(" x ")),
            format!(
                "at most {MAX_COMBINATIONS} combinations (each is a controller designed and flown on every sample)"
            ),
        ));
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
        // TOML writes a float in full (`1e300` as 301 digits): the name would be unreadable.
        toml::Value::Float(_) => crate::numerics::shown(v.to_string()),
        other => other.to_string(),
    }
}
