//! The robustness margin of one run (docs/analysis.md): one number, positive when the run meets
//! its requirement and negative when it fails, graded on both sides in the spirit of
//! signal-temporal-logic robustness, so that a search can minimise it and a rare-event estimator
//! can count margin <= 0.
//!
//! - A run that diverged at t_d fails: margin = -(T - t_d) / T in [-1, 0), lower the earlier.
//! - A completed run has one term per failure mechanism its requirement grades, each 1 on a run
//!   that used none of its allowance, 0 on the allowance and negative beyond it:
//!   - each graded divergence limit, by the share of the limit used *beyond what the command
//!     itself needs* (a 10 degree command uses a sixth of a 60 degree tilt limit on every vehicle:
//!     counted, that share would hide every difference between vehicles); Theta_hat on a log scale;
//!   - the final-window error against the boundedness bound (`bounded`);
//!   - each metric threshold (`max`, e.g. rmse_z_m <= 0.35);
//!   - motor saturation (`saturation`, a weight w): 1 - w s for the saturated share s, a precursor
//!     that lowers the margin but cannot break the requirement (w < 1).
//!
//!   When every term is positive the margin is their product, so that it falls continuously as
//!   *any* mechanism approaches its limit (a minimum would follow only the largest one). When a
//!   term is 0 or below, the requirement is broken and the margin is the smallest term. The two
//!   meet at 0, so the margin is continuous, and it is <= 0 exactly when the requirement is broken.

use super::flight::RunResult;
use super::metrics::{Limit, Metric, Outcome};
use crate::model::scenario::Scenario;

/// What a run must do to pass (`[scenario.requirement]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Requirement {
    /// The divergence limits whose closest approach grades a completed run (a run that crosses
    /// any limit diverges and fails whatever this holds).
    pub limits: Vec<Limit>,
    /// End bounded (the boundedness test).
    pub bounded: bool,
    /// Metric thresholds: metric <= value.
    pub max: Vec<(Metric, f64)>,
    /// Weight w in [0, 1) of the saturation term 1 - w s (0: saturation does not grade).
    pub saturation: f64,
}

/// The default weight of motor saturation: a run saturated at every grid point keeps half its
/// margin, so saturation ranks runs without ever outweighing a limit actually approached.
pub const DEFAULT_SATURATION_WEIGHT: f64 = 0.5;

impl Default for Requirement {
    fn default() -> Self {
        Self {
            limits: Limit::ALL.to_vec(),
            bounded: true,
            max: Vec::new(),
            saturation: DEFAULT_SATURATION_WEIGHT,
        }
    }
}

/// The share of each divergence limit ([`Limit`] order) that following the scenario's command
/// exactly would use: the largest commanded |phi| or |theta| over the tilt limit, and the largest
/// command step in z (from the initial altitude 0 on) over the altitude-error limit, since the
/// error right after a step is the step. The rate and Theta_hat limits have no such share (0).
pub fn command_need(scenario: &Scenario) -> [f64; 4] {
    let lim = &scenario.limits;
    let mut tilt: f64 = 0.0;
    let mut step: f64 = 0.0;
    let mut z_before = 0.0;
    for c in &scenario.commands {
        tilt = tilt.max(c.y_c[1].abs()).max(c.y_c[2].abs());
        step = step.max((c.y_c[0] - z_before).abs());
        z_before = c.y_c[0];
    }
    [
        (tilt / lim.max_tilt_rad).min(1.0),
        (step / lim.max_altitude_error_m).min(1.0),
        0.0,
        0.0,
    ]
}

/// The term of limit `limit` for a run that used the share `used` of it, given the share `need`
/// the command itself uses: 1 - (used - need)+ / (1 - need), 0 on the limit. Theta_hat grades on
/// a log scale, ln(1 + |Theta_hat|) / ln(1 + limit): a drifting adaptive law grows its parameters
/// exponentially, so the share of the limit is about 1e-5 in every healthy run and says nothing,
/// while the log counts the e-foldings left.
pub fn limit_term(limit: Limit, used: f64, need: f64, scenario: &Scenario) -> f64 {
    match limit {
        Limit::ThetaHat => {
            let max = scenario.limits.max_theta_hat_norm;
            1.0 - libm::log1p(used * max) / libm::log1p(max)
        }
        // A command that itself needs the whole limit: only reaching the limit counts.
        _ if need >= 1.0 => {
            if used < 1.0 {
                1.0
            } else {
                1.0 - used
            }
        }
        _ => 1.0 - (used - need).max(0.0) / (1.0 - need),
    }
}

/// The margin of a run of `scenario` (NaN when nothing was flown).
pub fn margin(run: &RunResult, requirement: &Requirement, scenario: &Scenario) -> f64 {
    let duration_s = scenario.duration_s;
    let m = &run.metrics;
    match run.outcome {
        Outcome::Diverged { t_s, .. } if t_s.is_finite() => -(duration_s - t_s).max(0.0) / duration_s,
        Outcome::Diverged { .. } | Outcome::Invalid => f64::NAN,
        Outcome::Completed => {
            let need = command_need(scenario);
            // Requirement terms first (they decide the sign), in a fixed order.
            let mut terms = [0.0; 6];
            let mut n = 0;
            let mut push = |t: f64| {
                terms[n] = t;
                n += 1;
            };
            for l in Limit::ALL.into_iter().filter(|l| requirement.limits.contains(l)) {
                push(limit_term(l, m.limit_use[l as usize], need[l as usize], scenario));
            }
            if requirement.bounded {
                push(1.0 - m[Metric::FinalWindowErrorMax] / scenario.boundedness.bound);
            }
            let thresholds = requirement.max.iter().map(|(metric, max)| 1.0 - metric.of(m) / max);
            // A metric without a value (an after-fault RMSE of a sample without a fault) does
            // not grade the run.
            let required = terms[..n].iter().copied().chain(thresholds).filter(|t| !t.is_nan());
            let precursor = 1.0 - requirement.saturation * m[Metric::SaturationFraction];
            combine(required, precursor)
        }
    }
}

/// The smallest requirement term when one is <= 0 (broken), else the product of the precursor
/// with every term, in order. A completed run with no requirement and no saturation passes
/// fully (1).
fn combine(required: impl Iterator<Item = f64> + Clone, precursor: f64) -> f64 {
    let worst = required.clone().fold(f64::INFINITY, f64::min);
    if worst <= 0.0 {
        worst
    } else {
        required.fold(precursor, |p, t| p * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_meets_the_smallest_term_at_zero_and_keeps_the_sign() {
        let v = |terms: &[f64], pre: f64| combine(terms.iter().copied(), pre);
        assert_eq!(v(&[], 1.0), 1.0);
        assert_eq!(v(&[0.5, 0.8], 0.9), 0.9 * 0.5 * 0.8);
        assert_eq!(v(&[0.5, -0.2, -0.4], 0.9), -0.4);
        assert_eq!(v(&[0.5, 0.0], 0.9), 0.0);
        // Continuous at the boundary: a term just above 0 gives a margin just above 0.
        let above = v(&[1e-12, 0.7], 0.6);
        assert!(above > 0.0 && above < 1e-12);
        // Any term falling lowers the margin (a minimum would ignore all but the lowest).
        assert!(v(&[0.5, 0.7], 1.0) < v(&[0.5, 0.8], 1.0));
    }

    #[test]
    fn a_limit_term_counts_only_the_use_beyond_the_command_and_theta_hat_on_a_log_scale() {
        use crate::model::scenario as sc;
        let s = Scenario {
            duration_s: 20.0,
            dt_s: 0.001,
            commands: sc::default_command_profile(),
            faults: Vec::new(),
            initial: Default::default(),
            limits: Default::default(),
            boundedness: Default::default(),
            environment: Default::default(),
            parts: Default::default(),
            seed: 0,
        };
        let need = command_need(&s);
        // The default profile commands 10 degrees of tilt against the 60 degree limit and 1 m
        // steps against the 10 m altitude-error limit.
        assert!(
            (need[0] - 10.0 / s.limits.max_tilt_rad.to_degrees()).abs() < 1e-12,
            "{need:?}"
        );
        assert!(
            (need[1] - 1.0 / s.limits.max_altitude_error_m).abs() < 1e-12,
            "{need:?}"
        );
        assert_eq!(limit_term(Limit::Tilt, need[0], need[0], &s), 1.0);
        assert_eq!(limit_term(Limit::Tilt, 0.5 * need[0], need[0], &s), 1.0);
        assert_eq!(limit_term(Limit::Tilt, 1.0, need[0], &s), 0.0);
        let half = need[0] + 0.5 * (1.0 - need[0]);
        assert!((limit_term(Limit::Tilt, half, need[0], &s) - 0.5).abs() < 1e-15);
        assert_eq!(limit_term(Limit::Rate, 0.25, need[2], &s), 0.75);
        let max = s.limits.max_theta_hat_norm;
        assert_eq!(limit_term(Limit::ThetaHat, 0.0, 0.0, &s), 1.0);
        assert!(limit_term(Limit::ThetaHat, 1.0, 0.0, &s).abs() < 1e-15);
        // A command that needs the whole limit: 1 below it, 0 on it.
        assert_eq!(limit_term(Limit::Tilt, 0.99, 1.0, &s), 1.0);
        assert_eq!(limit_term(Limit::Tilt, 1.0, 1.0, &s), 0.0);
        let t = limit_term(Limit::ThetaHat, 10.0 / max, 0.0, &s);
        assert!((t - (1.0 - 11f64.ln() / (1.0 + max).ln())).abs() < 1e-12);
    }
}
