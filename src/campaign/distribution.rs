//! Validated distributions with their quantile functions. Every distribution is sampled through its
//! quantile function of a uniform number, so plain random, Latin hypercube and Sobol' designs share
//! one path.

use statrs::distribution::{Beta, ContinuousCDF, Normal};

/// The beta shapes accepted (alpha and beta each): wide enough for any payload or efficiency
/// prior (a shape of 10 000 is a spike of relative width 1%), narrow enough for the quantile
/// function to be evaluated quickly and accurately.
pub const BETA_SHAPES: (f64, f64) = (0.01, 10_000.0);

use super::error::Invalid;
use super::spec::uncertainty::DistributionSpec;
use crate::model::parameters::Parameter;

/// A validated distribution, ready to map uniforms to values.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    Fixed(f64),
    Uniform {
        low: f64,
        high: f64,
    },
    Normal {
        mean: f64,
        sd: f64,
    },
    TruncatedNormal {
        mean: f64,
        sd: f64,
        a: f64,
        b: f64,
        low: f64,
        high: f64,
        upper_tail: bool,
        p_a: f64,
        p_b: f64,
    },
    Lognormal {
        mu: f64,
        sigma: f64,
    },
    Beta {
        dist: Beta,
        low: f64,
        high: f64,
    },
    Choice {
        values: Vec<f64>,
        cumulative: Vec<f64>,
    },
}

/// The most extreme probabilities any sampler hands to [`Distribution::quantile`]: Latin
/// hypercube strata of a very large design reach ~1e-25 at the low end, and 1 - 2^-53 is the
/// largest f64 below 1. Validation evaluates draws there, so no reachable draw overflows.
pub const U_LOWEST: f64 = 1e-30;
pub const U_HIGHEST: f64 = 1.0 - f64::EPSILON / 2.0;

fn std_normal() -> Normal {
    Normal::new(0.0, 1.0).expect("standard normal")
}

/// Standard normal quantile, defined on (0, 1).
fn probit(u: f64) -> f64 {
    std_normal().inverse_cdf(u)
}

/// N(mean, sd^2) truly truncated to [low, high] (validated finite and ordered), with the tail
/// probabilities its quantile function inverts.
fn truncated_normal(path: &str, mean: f64, sd: f64, low: f64, high: f64) -> Result<Distribution, Invalid> {
    let (a, b) = ((low - mean) / sd, (high - mean) / sd);
    // Work in the upper tail when the interval lies above the mean, so the probabilities keep
    // their precision far out.
    let upper_tail = a > 0.0;
    let n = std_normal();
    let (p_a, p_b) = if upper_tail {
        (n.sf(a), n.sf(b))
    } else {
        (n.cdf(a), n.cdf(b))
    };
    let mass = (p_b - p_a).abs();
    // No representable mass, or an interval the tail probabilities cannot resolve.
    let resolvable = mass / p_a.max(p_b) > 1e-12;
    if mass.is_nan() || mass <= 1e-300 || !resolvable {
        return Err(Invalid::new(
            format!("{path}.low"),
            low,
            format!(
                "[{low}, {high}] is {a:.1} to {b:.1} standard deviations from the mean: the bounds leave no probability mass ({mass:.1e})"
            ),
        ));
    }
    Ok(Distribution::TruncatedNormal {
        mean,
        sd,
        a,
        b,
        low,
        high,
        upper_tail,
        p_a,
        p_b,
    })
}

impl Distribution {
    /// Validates a spec; `path` names it in errors and `unit` is the parameter's unit.
    pub fn from_spec(spec: &DistributionSpec, path: &str, unit: &str) -> Result<Self, Invalid> {
        let dist = Self::from_spec_unchecked(spec, path, unit)?;
        let (q_lo, q_hi) = (dist.quantile(U_LOWEST), dist.quantile(U_HIGHEST));
        if !(q_lo.is_finite() && q_hi.is_finite()) {
            return Err(Invalid::new(
                path.to_string(),
                format!("draws from {q_lo} to {q_hi}"),
                format!("the parameters must keep every draw a finite number ({unit})"),
            ));
        }
        Ok(dist)
    }

    fn from_spec_unchecked(spec: &DistributionSpec, path: &str, unit: &str) -> Result<Self, Invalid> {
        let finite = |field: &str, v: f64| -> Result<(), Invalid> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Invalid::new(
                    format!("{path}.{field}"),
                    v,
                    format!("must be a finite number ({unit})"),
                ))
            }
        };
        let positive = |field: &str, v: f64, what: &str| -> Result<(), Invalid> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Invalid::new(
                    format!("{path}.{field}"),
                    v,
                    format!("must be > 0 ({what})"),
                ))
            }
        };
        let ordered = |low: f64, high: f64| -> Result<(), Invalid> {
            if low < high {
                Ok(())
            } else {
                Err(Invalid::new(
                    format!("{path}.high"),
                    high,
                    format!("must be greater than {path}.low = {low}: the bounds leave no probability mass"),
                ))
            }
        };
        Ok(match spec {
            DistributionSpec::Fixed { value } => {
                finite("value", *value)?;
                Distribution::Fixed(*value)
            }
            DistributionSpec::Uniform { low, high } => {
                finite("low", *low)?;
                finite("high", *high)?;
                ordered(*low, *high)?;
                Distribution::Uniform { low: *low, high: *high }
            }
            DistributionSpec::Normal { mean, sd } => {
                finite("mean", *mean)?;
                positive("sd", *sd, unit)?;
                Distribution::Normal { mean: *mean, sd: *sd }
            }
            DistributionSpec::TruncatedNormal { mean, sd, low, high } => {
                finite("mean", *mean)?;
                positive("sd", *sd, unit)?;
                finite("low", *low)?;
                finite("high", *high)?;
                ordered(*low, *high)?;
                truncated_normal(path, *mean, *sd, *low, *high)?
            }
            DistributionSpec::Lognormal { mu, sigma } => {
                finite("mu", *mu)?;
                positive("sigma", *sigma, "of the logarithm")?;
                Distribution::Lognormal { mu: *mu, sigma: *sigma }
            }
            DistributionSpec::Beta { alpha, beta, low, high } => {
                // statrs' inverse regularised beta does not return for extreme shapes (1e7,
                // 1e-308): shapes are kept to where it is fast and accurate.
                for (field, shape) in [("alpha", *alpha), ("beta", *beta)] {
                    if !(BETA_SHAPES.0..=BETA_SHAPES.1).contains(&shape) {
                        return Err(Invalid::new(
                            format!("{path}.{field}"),
                            shape,
                            format!("a beta shape from {} to {}", BETA_SHAPES.0, BETA_SHAPES.1),
                        ));
                    }
                }
                finite("low", *low)?;
                finite("high", *high)?;
                ordered(*low, *high)?;
                Distribution::Beta {
                    dist: Beta::new(*alpha, *beta).expect("validated shapes"),
                    low: *low,
                    high: *high,
                }
            }
            DistributionSpec::Choice { values, weights } => {
                let cumulative = choice_cumulative(path, values.len(), weights)?;
                for (i, v) in values.iter().enumerate() {
                    finite(&format!("values[{i}]"), *v)?;
                }
                Distribution::Choice {
                    values: values.clone(),
                    cumulative,
                }
            }
        })
    }

    /// Smallest and largest value the distribution can produce.
    pub fn support(&self) -> (f64, f64) {
        match self {
            Distribution::Fixed(v) => (*v, *v),
            Distribution::Uniform { low, high } => (*low, *high),
            Distribution::Normal { .. } => (f64::NEG_INFINITY, f64::INFINITY),
            // The written bounds, not mean + sd * a, which can round one ulp outside them.
            Distribution::TruncatedNormal { low, high, .. } => (*low, *high),
            // Open at 0 and unbounded above, but draws come from u in [U_LOWEST, U_HIGHEST]: the
            // values there are what the plant can be given (0 or inf when mu overflows exp).
            Distribution::Lognormal { .. } => (self.quantile(U_LOWEST), self.quantile(U_HIGHEST)),
            Distribution::Beta { low, high, .. } => (*low, *high),
            Distribution::Choice { values, .. } => {
                values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(*v), hi.max(*v))
                })
            }
        }
    }

    /// Whether the value of a draw depends on the uniform (a fixed value uses no dimension).
    pub fn is_random(&self) -> bool {
        !matches!(self, Distribution::Fixed(_))
    }

    /// The value at probability `u` in (0, 1) (the quantile function).
    pub fn quantile(&self, u: f64) -> f64 {
        match self {
            Distribution::Fixed(v) => *v,
            Distribution::Uniform { low, high } => low + u * (high - low),
            Distribution::Normal { mean, sd } => mean + sd * probit(u),
            Distribution::TruncatedNormal {
                mean,
                sd,
                a,
                b,
                low,
                high,
                upper_tail,
                p_a,
                p_b,
            } => {
                let z = if *upper_tail {
                    -probit(p_a - u * (p_a - p_b))
                } else {
                    probit(p_a + u * (p_b - p_a))
                };
                // The clamps only absorb rounding at the ends of the interval (true truncation
                // comes from inverting the truncated CDF above).
                (mean + sd * z.clamp(*a, *b)).clamp(*low, *high)
            }
            Distribution::Lognormal { mu, sigma } => (mu + sigma * probit(u)).exp(),
            Distribution::Beta { dist, low, high } => low + (high - low) * dist.inverse_cdf(u),
            Distribution::Choice { values, cumulative } => values[choice_index(cumulative, u)],
        }
    }
}

/// Normalised cumulative weights of a choice among `n` items.
pub fn choice_cumulative(path: &str, n: usize, weights: &[f64]) -> Result<Vec<f64>, Invalid> {
    if n == 0 {
        return Err(Invalid::new(format!("{path}.values"), "[]", "needs at least one value"));
    }
    let w: Vec<f64> = if weights.is_empty() {
        vec![1.0; n]
    } else {
        weights.to_vec()
    };
    if w.len() != n {
        return Err(Invalid::new(
            format!("{path}.weights"),
            format!("{} weights", w.len()),
            format!("needs one weight per value ({n})"),
        ));
    }
    if let Some((i, v)) = w.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
        return Err(Invalid::new(
            format!("{path}.weights[{i}]"),
            v,
            "weights must be finite and >= 0",
        ));
    }
    let total: f64 = w.iter().sum();
    if total.is_infinite() {
        return Err(Invalid::new(
            format!("{path}.weights"),
            format!("{w:?}"),
            "weights must sum to a finite number (they are normalised): scale them down",
        ));
    }
    if total.is_nan() || total <= 0.0 {
        return Err(Invalid::new(
            format!("{path}.weights"),
            format!("{w:?}"),
            "weights must not all be 0: they leave no probability mass",
        ));
    }
    let mut acc = 0.0;
    Ok(w.iter()
        .map(|x| {
            acc += x / total;
            acc
        })
        .collect())
}

/// Index chosen by probability `u` from normalised cumulative weights.
pub fn choice_index(cumulative: &[f64], u: f64) -> usize {
    cumulative.iter().position(|c| u < *c).unwrap_or(cumulative.len() - 1)
}

/// Checks a distribution's support against the parameter's allowed range.
pub fn check_support(def: &Parameter, path: &str, dist: &Distribution, spec: &DistributionSpec) -> Result<(), Invalid> {
    let (lo, hi) = dist.support();
    if def.range.admits(lo, hi) {
        return Ok(());
    }
    let low_ok = def.range.admits_low(lo);
    let range = def.range;
    let hint = match spec {
        DistributionSpec::Normal { .. } => {
            "; a normal distribution is unbounded: use truncated_normal with bounds inside the range (or lognormal for a positive quantity)"
        }
        _ => "",
    };
    let (field, value) = match spec {
        DistributionSpec::Fixed { value } => ("value", *value),
        DistributionSpec::Choice { .. } => ("values", if low_ok { hi } else { lo }),
        DistributionSpec::Normal { mean, .. } => ("mean", *mean),
        DistributionSpec::Lognormal { mu, .. } => ("mu", *mu),
        _ => {
            if low_ok {
                ("high", hi)
            } else {
                ("low", lo)
            }
        }
    };
    Err(Invalid::new(
        format!("{path}.{field}"),
        value,
        format!("{} must stay within {range} ({}){hint}", def.key, def.unit),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(spec: DistributionSpec) -> Distribution {
        Distribution::from_spec(&spec, "u.x", "kg").unwrap()
    }

    #[test]
    fn quantiles_of_known_distributions() {
        let n = dist(DistributionSpec::Normal { mean: 2.0, sd: 0.5 });
        assert!((n.quantile(0.5) - 2.0).abs() < 1e-15);
        assert!((n.quantile(0.975) - (2.0 + 0.5 * 1.959963984540054)).abs() < 1e-9);
        let u = dist(DistributionSpec::Uniform { low: 1.0, high: 3.0 });
        assert_eq!(u.quantile(0.25), 1.5);
        let l = dist(DistributionSpec::Lognormal { mu: 0.5, sigma: 0.2 });
        assert!((l.quantile(0.5) - 0.5f64.exp()).abs() < 1e-12);
        let b = dist(DistributionSpec::Beta {
            alpha: 2.0,
            beta: 2.0,
            low: 0.5,
            high: 1.0,
        });
        assert!((b.quantile(0.5) - 0.75).abs() < 1e-9);
        let c = dist(DistributionSpec::Choice {
            values: vec![1.0, 2.0, 3.0],
            weights: vec![1.0, 0.0, 3.0],
        });
        assert_eq!(c.quantile(0.2), 1.0);
        assert_eq!(c.quantile(0.3), 3.0);
    }

    #[test]
    fn truncated_normal_is_truly_truncated_not_clamped() {
        let t = dist(DistributionSpec::TruncatedNormal {
            mean: 0.0,
            sd: 1.0,
            low: -1.0,
            high: 2.0,
        });
        // The median of N(0,1) restricted to [-1, 2]: Phi^-1((Phi(-1) + Phi(2)) / 2)
        let n = std_normal();
        let expected = n.inverse_cdf((n.cdf(-1.0) + n.cdf(2.0)) / 2.0);
        assert!((t.quantile(0.5) - expected).abs() < 1e-12);
        // The bounds are reached only at u = 0 and 1: no probability piles up on them.
        assert!(t.quantile(1e-6) > -1.0 && t.quantile(1.0 - 1e-6) < 2.0);
        // Far in the upper tail the quantiles stay accurate and inside.
        let far = dist(DistributionSpec::TruncatedNormal {
            mean: 0.0,
            sd: 1.0,
            low: 8.0,
            high: 9.0,
        });
        let m = far.quantile(0.5);
        assert!(m > 8.0 && m < 8.2, "{m}");
    }

    #[test]
    fn impossible_bounds_are_rejected() {
        let e = Distribution::from_spec(
            &DistributionSpec::Uniform { low: 2.0, high: 1.0 },
            "uncertainty.mass",
            "kg",
        )
        .unwrap_err();
        assert_eq!(e.path, "uncertainty.mass.high");
        let e = Distribution::from_spec(
            &DistributionSpec::TruncatedNormal {
                mean: 0.0,
                sd: 1.0,
                low: 40.0,
                high: 41.0,
            },
            "uncertainty.x",
            "m",
        )
        .unwrap_err();
        assert!(e.allowed.contains("no probability mass"), "{}", e.allowed);
        let e = Distribution::from_spec(
            &DistributionSpec::Normal { mean: 1.0, sd: -0.1 },
            "uncertainty.mass",
            "kg",
        )
        .unwrap_err();
        assert_eq!(e.path, "uncertainty.mass.sd");
        let e = Distribution::from_spec(
            &DistributionSpec::Choice {
                values: vec![1.0],
                weights: vec![0.0],
            },
            "u.c",
            "",
        )
        .unwrap_err();
        assert!(e.allowed.contains("probability mass"));
    }

    #[test]
    fn supports_are_checked_against_the_parameter_range() {
        let mass = crate::model::parameters::by_key("mass").unwrap();
        let spec = DistributionSpec::Normal { mean: 1.9, sd: 0.1 };
        let e = check_support(
            mass,
            "uncertainty.mass",
            &Distribution::from_spec(&spec, "uncertainty.mass", "kg").unwrap(),
            &spec,
        )
        .unwrap_err();
        assert!(e.allowed.contains("truncated_normal"), "{}", e.allowed);
        let g = crate::model::parameters::by_key("gamma_1").unwrap();
        let spec = DistributionSpec::Uniform { low: 0.5, high: 1.1 };
        let e = check_support(
            g,
            "uncertainty.gamma_1",
            &Distribution::from_spec(&spec, "", "").unwrap(),
            &spec,
        )
        .unwrap_err();
        assert_eq!(e.path, "uncertainty.gamma_1.high");
        assert!(e.allowed.contains("[0, 1]"), "{}", e.allowed);
        // A lognormal suits a strictly positive parameter (its support is open at 0 too).
        let spec = DistributionSpec::Lognormal { mu: 0.6, sigma: 0.1 };
        check_support(
            mass,
            "uncertainty.mass",
            &Distribution::from_spec(&spec, "", "").unwrap(),
            &spec,
        )
        .unwrap();
        // ... but not one that must stay within [0, 1].
        assert!(
            check_support(
                g,
                "uncertainty.gamma_1",
                &Distribution::from_spec(&spec, "", "").unwrap(),
                &spec
            )
            .is_err()
        );
    }

    #[test]
    fn truncated_normal_bounds_are_the_written_ones_to_the_bit() {
        // (0 - 0.7) / 0.15 * 0.15 + 0.7 rounds to -1.1e-16: the support must still be [0, 1].
        let g = crate::model::parameters::by_key("gamma_1").unwrap();
        let spec = DistributionSpec::TruncatedNormal {
            mean: 0.7,
            sd: 0.15,
            low: 0.0,
            high: 1.0,
        };
        let d = Distribution::from_spec(&spec, "uncertainty.gamma_1", "").unwrap();
        assert_eq!(d.support(), (0.0, 1.0));
        check_support(g, "uncertainty.gamma_1", &d, &spec).unwrap();
        for u in [U_LOWEST, 1e-12, 0.5, 1.0 - 1e-12, U_HIGHEST] {
            let v = d.quantile(u);
            assert!((0.0..=1.0).contains(&v), "{u}: {v}");
        }
        let tau = DistributionSpec::TruncatedNormal {
            mean: 0.025,
            sd: 0.015,
            low: 0.01,
            high: 0.05,
        };
        assert_eq!(dist(tau).support().0, 0.01);
    }

    #[test]
    fn parameters_whose_draws_overflow_are_rejected() {
        for spec in [
            DistributionSpec::Lognormal { mu: 720.0, sigma: 0.1 },
            DistributionSpec::Uniform {
                low: -1e308,
                high: 1e308,
            },
            DistributionSpec::Normal { mean: 0.0, sd: 1e308 },
        ] {
            let e = Distribution::from_spec(&spec, "uncertainty.mass", "kg").unwrap_err();
            assert_eq!(e.path, "uncertainty.mass");
            assert!(e.allowed.contains("finite"), "{}", e.allowed);
        }
        // exp underflows to a massless vehicle: the support check catches it, naming mu.
        let mass = crate::model::parameters::by_key("mass").unwrap();
        let spec = DistributionSpec::Lognormal { mu: -800.0, sigma: 0.1 };
        let d = Distribution::from_spec(&spec, "uncertainty.mass", "kg").unwrap();
        let e = check_support(mass, "uncertainty.mass", &d, &spec).unwrap_err();
        assert_eq!(e.path, "uncertainty.mass.mu");
    }
}
