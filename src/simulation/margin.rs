//! The robustness margin of one run (docs/analysis.md): one number, positive when the run meets
//! its requirement and negative when it fails, graded on both sides in the spirit of
//! signal-temporal-logic robustness, so that a search can minimise it and a rare-event estimator
//! can count margin <= 0.
//!
//! - A run that diverged at t_d fails: margin = -(T - t_d) / T in [-1, 0), lower the earlier.
//! - A completed run: the smallest of the requirement's terms, each 1 - used / allowed:
//!   the closest approach to the divergence limits it grades (`limits`: all by default, the
//!   largest of their `*_use_max` columns), the
//!   final-window error against the boundedness bound (`bounded`), and each metric threshold
//!   (`max`, e.g. rmse_z_m <= 0.35). A term is 1 when nothing of its allowance was used, 0 on the
//!   limit and negative beyond it (a completed run that ends unbounded fails with
//!   1 - error / bound < 0).

use super::flight::RunResult;
use super::metrics::{Limit, Metric, Outcome};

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
}

impl Default for Requirement {
    fn default() -> Self {
        Self {
            limits: Limit::ALL.to_vec(),
            bounded: true,
            max: Vec::new(),
        }
    }
}

/// The margin of a run of a scenario of `duration_s` (NaN when nothing was flown).
pub fn margin(run: &RunResult, requirement: &Requirement, duration_s: f64, bound: f64) -> f64 {
    let m = &run.metrics;
    match run.outcome {
        Outcome::Diverged { t_s, .. } if t_s.is_finite() => -(duration_s - t_s).max(0.0) / duration_s,
        Outcome::Diverged { .. } | Outcome::Invalid => f64::NAN,
        Outcome::Completed => {
            let mut terms: Vec<f64> = Vec::with_capacity(2 + requirement.max.len());
            if !requirement.limits.is_empty() {
                let used = Limit::ALL
                    .into_iter()
                    .filter(|l| requirement.limits.contains(l))
                    .map(|l| m.limit_use[l as usize])
                    .fold(0.0, f64::max);
                terms.push(1.0 - used);
            }
            if requirement.bounded {
                terms.push(1.0 - m[Metric::FinalWindowErrorMax] / bound);
            }
            for (metric, max) in &requirement.max {
                terms.push(1.0 - metric.of(m) / max);
            }
            // A completed run with no requirement passes fully.
            terms.into_iter().fold(1.0, f64::min)
        }
    }
}
