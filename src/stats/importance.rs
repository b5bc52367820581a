//! Cross-entropy adaptive importance sampling (CE-AIS) with a Gaussian mixture: the probability
//! P(g(U) <= 0) for U standard normal in d dimensions, estimated by importance sampling from a
//! density fitted to the failure domain level by level. The cross-entropy method is Rubinstein and
//! Kroese's ("The Cross-Entropy Method", Springer 2004); its Gaussian-mixture form for reliability
//! is Kurtz and Song's ("Cross-entropy-based adaptive importance sampling using Gaussian mixture",
//! Structural Safety 42, 2013), and the choices below answer the problems Geyer, Papaioannou and
//! Straub found with it ("Cross entropy-based importance sampling using Gaussian densities
//! revisited", Structural Safety 76, 2019): weights that degenerate as the dimension grows, and
//! failure modes that the mixture loses.
//!
//! - **Levels.** Level l draws `n` points from the current density h_l and evaluates g at them
//!   (one call of `g`). Its threshold is b_l = max(0, the `rho`-quantile of g): the
//!   ceil(`rho` n)-th smallest value, a NaN ranking after every number. The elite points
//!   (g <= b_l) with weights W_i = phi(u_i) / h_l(u_i) are a weighted sample of phi restricted to
//!   {g <= b_l}, and the cross-entropy update is the mixture that maximises sum W_i ln q(u_i)
//!   over them (weighted EM, Kurtz and Song's eq. 20-22). Adaptation stops when b_l = 0
//!   (converged), when b_l >= b_(l-1) or two levels in a row each lower it by less than
//!   [`super::subset::STALL_FALL`] of its value (stalled: g approaches a floor above 0, e.g. it
//!   has no failure domain), or after `max_levels` levels.
//! - **Final stage.** `n_final` fresh points from the last fitted density h:
//!   P = mean(1{g <= 0} phi / h), its standard error from the sample variance of those terms.
//!   Only these points enter the estimate, so it is unbiased whatever density the adaptation
//!   ended with (the levels choose h; their points are not reused). The interval is the
//!   log-normal one of [`super::subset::log_normal_interval`], P exp(-+ z sigma) with
//!   sigma^2 = ln(1 + cov^2): the estimate is a positive, right-skewed mean of weights, and this
//!   interval stays above 0 and reaches further up than down. Its coverage is measured in the
//!   tests (93.5 to 96% of 200 runs per case), not assumed. With no failing final point there is
//!   no estimate of the spread: P = 0 and the interval is (0, NaN).
//! - **Components.** Every fit has K = `components` components (fewer only when the elite has
//!   fewer distinct points), as in Kurtz and Song. Choosing K by an information criterion (AIC,
//!   BIC) was tried and rejected: at the first level a weak mode is often touched by two or three
//!   elite points, the criterion judges a component for them not worth its parameters, and the
//!   mode is lost for good (the four-branch system lost one of its four modes in 10 to 40% of
//!   runs, depending on the criterion). A spare component costs little: it shares a mode with
//!   another. EM starts from weighted k-means whose seeds are chosen farthest-first (Gonzalez
//!   1985, "Clustering to minimize the maximum intercluster distance", Theoretical Computer
//!   Science 38): each seed is the point with the largest W_i D_i^2, D_i its distance to the
//!   seeds so far, so a small distant cluster gets a seed where the k-means sum of squares (even
//!   the best of several k-means++ seedings) would rather split a large elongated mode. Nothing
//!   in the fit is random.
//! - **Covariance.** The CE-optimal Gaussian across a linear limit state at distance beta has
//!   variance about 1 / beta^2 there (0.07 at beta = 3); but phi / h has infinite variance under
//!   h as soon as h has a variance below 1/2 in a direction where the failure domain is
//!   unbounded (Owen 2013, "Monte Carlo theory, methods and examples", ch. 9), and a finite
//!   fourth moment, which a trustworthy standard error needs, only above 3/4. Unbounded, a run on
//!   the 2-dimensional linear case at beta = 3 gave an estimate 7% low with a stated CoV of 1.7%.
//!   So the update is the cross-entropy one within Gaussians of covariance >= I (eigenvalues at
//!   least [`VARIANCE_FLOOR`] = 1): the constrained maximum-likelihood covariance keeps the
//!   sample covariance's eigenvectors and raises its eigenvalues below 1 to 1 (Won, Lim, Kim and
//!   Rajaratnam 2013, "Condition-number-regularized covariance estimation", JRSS B 75). Every
//!   moment of the weights is then finite. An eigenvalue above 1 is kept only when it exceeds
//!   the Marchenko-Pastur edge (1 + sqrt(d / ESS))^2, the largest that sampling noise alone gives
//!   a unit covariance estimated from ESS effective points; so h widens where the failure domain
//!   is wide (along a curved limit state, across two modes one component covers) and nowhere
//!   else. That also keeps full covariances safe in 10 dimensions from 100 elite points, where
//!   the smallest sample eigenvalue of a unit covariance is about 0.5.
//! - **Defensive component.** Every density after the first is
//!   h = alpha N(0, I) + (1 - alpha) q, q the fitted mixture and alpha = [`DEFENSIVE_WEIGHT`]
//!   (Hesterberg 1995, "Weighted average importance sampling and defensive mixture
//!   distributions", Technometrics 37): phi / h <= 1 / alpha everywhere, so a mode q missed still
//!   has density and its weights stay bounded.
//! - **Start points** (e.g. failure points a worst-case search found): the first density is then
//!   N(0, I) with weight max(alpha, 1 / (m + 1)) and N(s_j, I) for each of the m points sharing
//!   the rest, so nothing of the standard normal is lost; otherwise it is N(0, I).
//! - **NaN g** (a point with no value): never failing and never elite; the estimate is of
//!   P(g <= 0 and g has a value). They are counted in `missing`.
//!
//! Every point i of level l draws from its own ChaCha8 stream seeded from (seed, l, i), the
//! final stage's from (seed, [`FINAL_STAGE`], i), and the fits are deterministic, so a run is
//! bit-identical whatever the number of threads or however `g` evaluates its points.

use super::SettingError;
use super::subset::{STALL_FALL, log_normal_interval};
use nalgebra::{DMatrix, SymmetricEigen};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::numerics::splitmix64;

/// How a cross-entropy importance sampling runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImportanceSettings {
    /// Points drawn at each adaptation level.
    pub n: usize,
    /// Fraction of a level's points below its threshold (the elite the density is fitted to).
    pub rho: f64,
    /// Adaptation levels at most.
    pub max_levels: usize,
    /// Independent points from the final density for the estimate.
    pub n_final: usize,
    /// Mixture components (K; the defensive N(0, I) comes on top). More than the failure modes
    /// expected: a weak mode is found only if a component is left over for it.
    pub components: usize,
    /// Two-sided confidence of the interval.
    pub confidence: f64,
}

impl Default for ImportanceSettings {
    fn default() -> Self {
        Self {
            n: 1000,
            rho: 0.1,
            max_levels: 20,
            n_final: 1000,
            components: 8,
            confidence: 0.95,
        }
    }
}

/// Weight of N(0, I) in every sampling density after the first (alpha).
pub const DEFENSIVE_WEIGHT: f64 = 0.05;
/// Smallest variance of a fitted component in any direction: that of phi itself.
pub const VARIANCE_FLOOR: f64 = 1.0;
/// Most points per level or in the final stage (each is held in memory with its g).
pub const MAX_SAMPLES: usize = 1_000_000;
/// Most adaptation levels.
pub const MAX_LEVELS: usize = 100;
/// Most mixture components.
pub const MAX_COMPONENTS: usize = 20;
/// Most dimensions (each component holds d x d matrices).
pub const MAX_DIMENSIONS: usize = 1000;
/// Fewest elite points per level.
pub const MIN_ELITE: usize = 10;
/// The level index of the final stage's streams (adaptation levels count from 0).
pub const FINAL_STAGE: u64 = u64::MAX;
/// Weighted EM iterations at most per fit, and the gain in weighted mean log-likelihood (nats)
/// below which it stops: the density need only be good, not converged.
const EM_ITERATIONS: usize = 25;
const EM_TOLERANCE: f64 = 1e-4;

/// A component of a sampling density: weight, mean and covariance (rows), in standard-normal
/// space.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    pub weight: f64,
    pub mean: Vec<f64>,
    pub covariance: Vec<Vec<f64>>,
}

/// One adaptation level.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportanceLevel {
    /// b_l: the level's elite are its points with g <= threshold (0 at a converged last level).
    pub threshold: f64,
    /// Elite points (g <= threshold), which the next density was fitted to.
    pub samples: usize,
    /// Components of the density fitted at this level, the defensive one not counted.
    pub components: usize,
    /// Kish effective sample size (sum W)^2 / sum W^2 of the elite weights W = phi / h.
    pub ess: f64,
    /// Points of the level where g had no value (NaN).
    pub missing: usize,
}

/// The estimate of P(g <= 0).
#[derive(Debug, Clone, PartialEq)]
pub struct ImportanceResult {
    /// mean(1{g <= 0} phi / h) over the final stage only: unbiased given the final density h.
    /// 0 when no final point failed.
    pub probability: f64,
    /// Standard error of `probability` from the sample variance of the final terms; NaN when no
    /// final point failed (the weights then say nothing about the spread).
    pub standard_error: f64,
    /// `standard_error` / `probability` (NaN when no final point failed).
    pub cov: f64,
    /// Two-sided log-normal interval at `confidence` from `cov`; (0, NaN) when no final point
    /// failed: nothing then bounds the probability from above.
    pub interval: (f64, f64),
    /// Kish effective sample size of the failing final points' weights, (sum w)^2 / sum w^2
    /// (0 when none failed): how many equally weighted failures they are worth.
    pub ess: f64,
    /// Coefficient of variation (population standard deviation / mean) of the failing final
    /// points' weights, so that `ess` = `failures` / (1 + `weight_cov`^2); NaN when none failed.
    pub weight_cov: f64,
    /// Evaluations of g, adaptation and final stage.
    pub evaluations: u64,
    /// Whether adaptation reached threshold 0. False: it stalled or ran out of levels, so the
    /// final density was fitted to an event larger than g <= 0; the estimate is still unbiased,
    /// but may rest on few failures, and its interval with them.
    pub converged: bool,
    /// Failing points (g <= 0) of the final stage.
    pub failures: u64,
    /// Evaluations where g had no value (NaN), adaptation and final stage.
    pub missing: u64,
    /// Failing points of the first level when it drew from N(0, I) (no start points): n
    /// independent draws of the original distribution, which bound P from above when nothing
    /// else failed. None with start points.
    pub level0_failures: Option<u64>,
    /// phi / h at every final point, in draw order (the estimate is the mean of the failing ones'
    /// weights with a 0 for every other point).
    pub final_weights: Vec<f64>,
    pub levels: Vec<ImportanceLevel>,
    /// The final sampling density h; the first component is the defensive N(0, I).
    pub mixture: Vec<Component>,
}

/// Why settings cannot run: the setting, its value and what is allowed.
pub fn check(s: &ImportanceSettings, dim: usize) -> Result<(), SettingError> {
    if dim == 0 {
        return Err(SettingError::new("dimensions", 0, "at least 1: nothing to sample"));
    }
    if dim > MAX_DIMENSIONS {
        return Err(SettingError::new(
            "dimensions",
            dim,
            format!("at most {MAX_DIMENSIONS} (each component holds d x d matrices)"),
        ));
    }
    if !(s.rho > 0.0 && s.rho <= 0.5) {
        return Err(SettingError::new(
            "p0",
            s.rho,
            "must lie in (0, 0.5] (rho, the fraction of each level the next density is fitted to)",
        ));
    }
    if s.n > MAX_SAMPLES {
        return Err(SettingError::new(
            "samples_per_level",
            s.n,
            format!("at most {MAX_SAMPLES} (a level's points are held in memory)"),
        ));
    }
    // rho x n up to rounding (0.35 x 180 is 62.99999999999999).
    if (s.rho * s.n as f64) < MIN_ELITE as f64 - 1e-9 {
        return Err(SettingError::new(
            "samples_per_level",
            s.n,
            format!(
                "at least {} with p0 = {}: p0 x samples_per_level, the elite points of a level, must be at least {MIN_ELITE}",
                (MIN_ELITE as f64 / s.rho - 1e-9).ceil(),
                crate::numerics::shown(s.rho)
            ),
        ));
    }
    if !(1..=MAX_LEVELS).contains(&s.max_levels) {
        return Err(SettingError::new(
            "max_levels",
            s.max_levels,
            format!("must be in [1, {MAX_LEVELS}]"),
        ));
    }
    if !(2..=MAX_SAMPLES).contains(&s.n_final) {
        return Err(SettingError::new(
            "final_samples",
            s.n_final,
            format!("must be in [2, {MAX_SAMPLES}] (two points at least for a standard error)"),
        ));
    }
    if !(1..=MAX_COMPONENTS).contains(&s.components) {
        return Err(SettingError::new(
            "components",
            s.components,
            format!("must be in [1, {MAX_COMPONENTS}]"),
        ));
    }
    if !(s.confidence > 0.0 && s.confidence < 1.0) {
        return Err(SettingError::new("confidence", s.confidence, "must lie in (0, 1)"));
    }
    Ok(())
}

/// ceil(rho n), robust to rho n being a whole number plus rounding (0.07 x 300 is
/// 21.000000000000004).
fn elite_count(s: &ImportanceSettings) -> usize {
    (s.rho * s.n as f64 - 1e-9).ceil().max(0.0) as usize
}

fn stream(seed: u64, level: u64, index: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(splitmix64(splitmix64(seed ^ splitmix64(level)) ^ index))
}

/// Estimates P(g(U) <= 0), U standard normal in `dim` dimensions. `g` is given all points of a
/// level (then of the final stage) at once and returns their values in order, so the caller
/// decides how they are evaluated ([`super::pointwise`] for a function of one point); NaN means
/// no value. `start` holds optional points of the standard-normal space to centre the first
/// density on (see the module documentation).
pub fn importance_sampling<G>(
    g: G,
    dim: usize,
    settings: &ImportanceSettings,
    start: &[Vec<f64>],
    seed: u64,
) -> Result<ImportanceResult, String>
where
    G: Fn(&[Vec<f64>]) -> Vec<f64>,
{
    check(settings, dim).map_err(|e| e.to_string())?;
    if let Some(p) = start
        .iter()
        .find(|p| p.len() != dim || p.iter().any(|x| !x.is_finite()))
    {
        return Err(format!(
            "start point {p:?}: must have {dim} finite coordinates (standard-normal space)"
        ));
    }
    let n = settings.n;
    let mut h = Mixture::initial(dim, start);
    let mut levels: Vec<ImportanceLevel> = Vec::new();
    let mut evaluations = 0u64;
    let mut missing = 0u64;
    let mut converged = false;
    let mut previous = f64::INFINITY;
    let mut level0_failures = None;
    for l in 0..settings.max_levels as u64 {
        let points: Vec<Vec<f64>> = (0..n as u64).map(|i| h.sample(&mut stream(seed, l, i))).collect();
        let values = evaluate(&g, &points);
        evaluations += n as u64;
        if l == 0 && start.is_empty() {
            level0_failures = Some(values.iter().filter(|v| **v <= 0.0).count() as u64);
        }
        let nan = values.iter().filter(|v| v.is_nan()).count();
        missing += nan as u64;
        // A NaN ranks after every number, whatever its sign bit.
        let mut keys: Vec<f64> = values
            .iter()
            .map(|&v| if v.is_nan() { f64::INFINITY } else { v })
            .collect();
        keys.sort_by(f64::total_cmp);
        let b = keys[elite_count(settings) - 1].max(0.0);
        let elite: Vec<usize> = (0..n).filter(|&i| values[i] <= b).collect();
        if elite.is_empty() {
            // Every value NaN: nothing to fit to.
            levels.push(ImportanceLevel {
                threshold: b,
                samples: 0,
                components: 0,
                ess: 0.0,
                missing: nan,
            });
            break;
        }
        let x: Vec<Vec<f64>> = elite.iter().map(|&i| points[i].clone()).collect();
        let log_w: Vec<f64> = x.iter().map(|u| log_phi(u) - h.log_density(u)).collect();
        let w = normalised(&log_w);
        let ess = 1.0 / w.iter().map(|w| w * w).sum::<f64>();
        let q = fit(&x, &w, settings.components);
        let components = q.parts.len();
        h = Mixture::defensive(dim, q);
        log::info!(
            "importance sampling: level {l}, threshold {b:.4}, {} elite points (ESS {ess:.1}), {evaluations} evaluations",
            elite.len()
        );
        levels.push(ImportanceLevel {
            threshold: b,
            samples: elite.len(),
            components,
            ess,
            missing: nan,
        });
        if b <= 0.0 {
            converged = true;
            break;
        }
        if b >= previous {
            break;
        }
        // Two levels in a row that each lower the threshold by less than 1% of it: the margin
        // has a floor above 0 (as in subset simulation).
        let t: Vec<f64> = levels.iter().rev().take(3).map(|l| l.threshold).collect();
        if t.len() == 3 && t[2] - t[1] < STALL_FALL * t[1].abs() && t[1] - t[0] < STALL_FALL * t[0].abs() {
            break;
        }
        previous = b;
    }

    // The final stage: fresh points from h, nothing of the adaptation reused.
    let points: Vec<Vec<f64>> = (0..settings.n_final as u64)
        .map(|i| h.sample(&mut stream(seed, FINAL_STAGE, i)))
        .collect();
    let values = evaluate(&g, &points);
    evaluations += points.len() as u64;
    missing += values.iter().filter(|v| v.is_nan()).count() as u64;
    let final_weights: Vec<f64> = points.iter().map(|u| (log_phi(u) - h.log_density(u)).exp()).collect();
    let weights: Vec<f64> = final_weights
        .iter()
        .zip(&values)
        .filter(|(_, v)| **v <= 0.0)
        .map(|(w, _)| *w)
        .collect();
    let n_final = points.len() as f64;
    let probability = weights.iter().sum::<f64>() / n_final;
    let (standard_error, cov, interval, ess, weight_cov) = if weights.is_empty() {
        (f64::NAN, f64::NAN, (0.0, f64::NAN), 0.0, f64::NAN)
    } else {
        // The terms are the failing points' weights and a 0 for every other point.
        let zeros = n_final - weights.len() as f64;
        let squares = weights.iter().map(|w| (w - probability).powi(2)).sum::<f64>() + zeros * probability.powi(2);
        let se = (squares / (n_final - 1.0) / n_final).sqrt();
        let cov = se / probability;
        let m = weights.len() as f64;
        let mean = weights.iter().sum::<f64>() / m;
        let sd = (weights.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / m).sqrt();
        let ess = weights.iter().sum::<f64>().powi(2) / weights.iter().map(|w| w * w).sum::<f64>();
        (
            se,
            cov,
            log_normal_interval(probability, cov, settings.confidence),
            ess,
            sd / mean,
        )
    };
    Ok(ImportanceResult {
        probability,
        standard_error,
        cov,
        interval,
        ess,
        weight_cov,
        evaluations,
        converged,
        failures: weights.len() as u64,
        missing,
        level0_failures,
        final_weights,
        levels,
        mixture: h.components(),
    })
}

/// `g` at `points`, checked to give one value per point.
fn evaluate<G: Fn(&[Vec<f64>]) -> Vec<f64>>(g: &G, points: &[Vec<f64>]) -> Vec<f64> {
    let values = g(points);
    assert_eq!(values.len(), points.len(), "g gives one value per point");
    values
}

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// ln phi(u), the standard normal density.
fn log_phi(u: &[f64]) -> f64 {
    -0.5 * (u.len() as f64 * LN_2PI + u.iter().map(|x| x * x).sum::<f64>())
}

/// exp(log_w) scaled to sum 1 (the largest taken out first: weights span many decades).
fn normalised(log_w: &[f64]) -> Vec<f64> {
    let top = log_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let w: Vec<f64> = log_w.iter().map(|l| (l - top).exp()).collect();
    let sum = w.iter().sum::<f64>();
    w.into_iter().map(|w| w / sum).collect()
}

/// ln sum exp(a).
fn log_sum_exp(a: &[f64]) -> f64 {
    let top = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if top == f64::NEG_INFINITY {
        return top;
    }
    top + a.iter().map(|x| (x - top).exp()).sum::<f64>().ln()
}

/// A normal density N(mean, covariance) with the Cholesky factor L of its covariance (L L^T)
/// and its inverse, each stored as rows up to the diagonal.
#[derive(Debug, Clone)]
struct Gaussian {
    mean: Vec<f64>,
    covariance: DMatrix<f64>,
    l: Vec<Vec<f64>>,
    l_inv: Vec<Vec<f64>>,
    log_det: f64,
}

impl Gaussian {
    fn new(mean: Vec<f64>, covariance: DMatrix<f64>) -> Self {
        let l = covariance
            .clone()
            .cholesky()
            .expect("a covariance >= I is positive definite")
            .l();
        let log_det = 2.0 * l.diagonal().iter().map(|x| x.ln()).sum::<f64>();
        let l_inv = l.clone().try_inverse().expect("the factor's diagonal is positive");
        let rows = |m: &DMatrix<f64>| (0..m.nrows()).map(|i| (0..=i).map(|j| m[(i, j)]).collect()).collect();
        Self {
            mean,
            covariance,
            l: rows(&l),
            l_inv: rows(&l_inv),
            log_det,
        }
    }

    fn standard(dim: usize) -> Self {
        Self::new(vec![0.0; dim], DMatrix::identity(dim, dim))
    }

    fn log_density(&self, u: &[f64]) -> f64 {
        // The exponent is -|y|^2 / 2 with y = L^-1 (u - mean).
        let y2: f64 = self
            .l_inv
            .iter()
            .map(|row| {
                row.iter()
                    .zip(u)
                    .zip(&self.mean)
                    .map(|((l, u), m)| l * (u - m))
                    .sum::<f64>()
                    .powi(2)
            })
            .sum();
        -0.5 * (u.len() as f64 * LN_2PI + self.log_det + y2)
    }
}

/// A mixture sum_k pi_k N(mu_k, Sigma_k).
#[derive(Debug, Clone)]
struct Mixture {
    parts: Vec<(f64, Gaussian)>,
}

impl Mixture {
    /// The first density: N(0, I), or N(0, I) and a unit Gaussian on each start point.
    fn initial(dim: usize, start: &[Vec<f64>]) -> Self {
        let mut parts = vec![(1.0, Gaussian::standard(dim))];
        if !start.is_empty() {
            let w0 = DEFENSIVE_WEIGHT.max(1.0 / (start.len() + 1) as f64);
            parts[0].0 = w0;
            for s in start {
                let g = Gaussian::new(s.clone(), DMatrix::identity(dim, dim));
                parts.push(((1.0 - w0) / start.len() as f64, g));
            }
        }
        Self { parts }
    }

    /// alpha N(0, I) + (1 - alpha) q.
    fn defensive(dim: usize, q: Mixture) -> Self {
        let mut parts = vec![(DEFENSIVE_WEIGHT, Gaussian::standard(dim))];
        parts.extend(q.parts.into_iter().map(|(w, g)| ((1.0 - DEFENSIVE_WEIGHT) * w, g)));
        Self { parts }
    }

    fn log_density(&self, u: &[f64]) -> f64 {
        let terms: Vec<f64> = self.parts.iter().map(|(w, g)| w.ln() + g.log_density(u)).collect();
        log_sum_exp(&terms)
    }

    /// A point: a component chosen by its weight, then mu + L z.
    fn sample(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let r: f64 = rng.random();
        let mut k = self.parts.len() - 1;
        let mut acc = 0.0;
        for (j, (w, _)) in self.parts.iter().enumerate() {
            acc += w;
            if r < acc {
                k = j;
                break;
            }
        }
        let g = &self.parts[k].1;
        let z: Vec<f64> = (0..g.mean.len()).map(|_| rng.sample(StandardNormal)).collect();
        g.l.iter()
            .zip(&g.mean)
            .map(|(row, m)| m + row.iter().zip(&z).map(|(l, z)| l * z).sum::<f64>())
            .collect()
    }

    fn components(&self) -> Vec<Component> {
        self.parts
            .iter()
            .map(|(w, g)| Component {
                weight: *w,
                mean: g.mean.clone(),
                covariance: g.covariance.row_iter().map(|r| r.iter().copied().collect()).collect(),
            })
            .collect()
    }
}

/// The cross-entropy update: the mixture of K = min(`k`, distinct points) components fitted to
/// the elite points `x` with normalised weights `w` by weighted EM from weighted k-means.
fn fit(x: &[Vec<f64>], w: &[f64], k: usize) -> Mixture {
    let mut distinct: Vec<&Vec<f64>> = x.iter().collect();
    distinct.sort_by(|a, b| {
        a.iter()
            .zip(b.iter())
            .map(|(p, q)| p.total_cmp(q))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    distinct.dedup();
    let k = k.min(distinct.len());
    let assignment = if k == 1 { vec![0; x.len()] } else { k_means(x, w, k) };
    em(x, w, &assignment, k)
}

/// Squared Euclidean distance.
fn distance2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| (a - b) * (a - b)).sum()
}

/// Weighted k-means from farthest-first seeds: the first is the point with the largest
/// w_i |x_i - weighted mean|^2, each next one the point with the largest w_i D_i^2, D_i the
/// distance to the nearest seed; then Lloyd's iterations. The cluster of each point.
fn k_means(x: &[Vec<f64>], w: &[f64], k: usize) -> Vec<usize> {
    let d = x[0].len();
    let nearest = |p: &[f64], centres: &[Vec<f64>]| {
        (0..centres.len())
            .min_by(|&a, &b| distance2(p, &centres[a]).total_cmp(&distance2(p, &centres[b])))
            .expect("a centre")
    };
    let weighted_mean = |members: &mut dyn Iterator<Item = usize>| {
        let mut sum = vec![0.0; d];
        let mut mass = 0.0;
        for i in members {
            mass += w[i];
            for (s, p) in sum.iter_mut().zip(&x[i]) {
                *s += w[i] * p;
            }
        }
        (mass > 0.0).then(|| sum.into_iter().map(|s| s / mass).collect::<Vec<f64>>())
    };
    // Distances are to the weighted mean until the first seed is placed.
    let mut reference = vec![weighted_mean(&mut (0..x.len())).expect("positive weights")];
    let mut centres: Vec<Vec<f64>> = Vec::new();
    while centres.len() < k {
        let score = |i: usize| w[i] * distance2(&x[i], &reference[nearest(&x[i], &reference)]);
        // The first of equal scores, so that the seeds do not depend on float ties' order.
        let far = (0..x.len())
            .max_by(|&a, &b| score(a).total_cmp(&score(b)).then(b.cmp(&a)))
            .expect("a point");
        if score(far) <= 0.0 {
            break;
        }
        if centres.is_empty() {
            reference.clear();
        }
        centres.push(x[far].clone());
        reference.push(x[far].clone());
    }
    if centres.is_empty() {
        return vec![0; x.len()];
    }
    let mut assignment: Vec<usize> = x.iter().map(|p| nearest(p, &centres)).collect();
    for _ in 0..100 {
        for (c, centre) in centres.iter_mut().enumerate() {
            if let Some(m) = weighted_mean(&mut (0..x.len()).filter(|&i| assignment[i] == c)) {
                *centre = m;
            }
        }
        let next: Vec<usize> = x.iter().map(|p| nearest(p, &centres)).collect();
        if next == assignment {
            break;
        }
        assignment = next;
    }
    assignment
}

/// Weighted EM from a hard assignment into `k` clusters.
fn em(x: &[Vec<f64>], w: &[f64], assignment: &[usize], k: usize) -> Mixture {
    let r: Vec<Vec<f64>> = assignment
        .iter()
        .map(|&a| (0..k).map(|c| if c == a { 1.0 } else { 0.0 }).collect())
        .collect();
    let mut mixture = m_step(x, w, &r);
    let mut previous = f64::NEG_INFINITY;
    for _ in 0..EM_ITERATIONS {
        let (r, log_q) = e_step(x, &mixture);
        let log_likelihood = w.iter().zip(&log_q).map(|(w, l)| w * l).sum::<f64>();
        // The noise-edge rule makes EM not quite monotone: stop when it no longer gains.
        if log_likelihood - previous <= EM_TOLERANCE {
            break;
        }
        previous = log_likelihood;
        mixture = m_step(x, w, &r);
    }
    mixture
}

/// Responsibilities r_ik = pi_k N_k(x_i) / q(x_i) and ln q(x_i).
fn e_step(x: &[Vec<f64>], mixture: &Mixture) -> (Vec<Vec<f64>>, Vec<f64>) {
    x.iter()
        .map(|p| {
            let a: Vec<f64> = mixture.parts.iter().map(|(pi, g)| pi.ln() + g.log_density(p)).collect();
            let lse = log_sum_exp(&a);
            (a.iter().map(|a| (a - lse).exp()).collect(), lse)
        })
        .unzip()
}

/// Weighted maximum-likelihood components from responsibilities: pi_k = sum_i w_i r_ik, mu_k
/// and Sigma_k the weighted mean and covariance, the latter made >= I. Components with no weight
/// left are dropped.
fn m_step(x: &[Vec<f64>], w: &[f64], r: &[Vec<f64>]) -> Mixture {
    let k = r[0].len();
    let d = x[0].len();
    let mut parts = Vec::new();
    for c in 0..k {
        let v: Vec<f64> = w.iter().zip(r).map(|(w, r)| w * r[c]).collect();
        let mass = v.iter().sum::<f64>();
        if mass < 1e-12 {
            continue;
        }
        // Points this component does not explain (below 1e-12 of its mass) change nothing
        // visible: with separate modes they are most points.
        let members: Vec<usize> = (0..x.len()).filter(|&i| v[i] > 1e-12 * mass).collect();
        let mut mean = vec![0.0; d];
        for &i in &members {
            for (m, p) in mean.iter_mut().zip(&x[i]) {
                *m += v[i] * p;
            }
        }
        mean.iter_mut().for_each(|m| *m /= mass);
        // The lower triangle of sum_i v_i (x_i - mu)(x_i - mu)^T, row after row.
        let mut scatter = vec![0.0; d * d];
        let mut e = vec![0.0; d];
        for &i in &members {
            for ((e, p), m) in e.iter_mut().zip(&x[i]).zip(&mean) {
                *e = p - m;
            }
            for a in 0..d {
                let va = v[i] * e[a];
                for (s, eb) in scatter[a * d..=a * d + a].iter_mut().zip(&e) {
                    *s += va * eb;
                }
            }
        }
        let scatter = DMatrix::from_fn(d, d, |a, b| scatter[a.max(b) * d + a.min(b)] / mass);
        let ess = mass * mass / v.iter().map(|v| v * v).sum::<f64>();
        parts.push((mass, Gaussian::new(mean, at_least_identity(scatter, ess))));
    }
    let total = parts.iter().map(|(m, _)| m).sum::<f64>();
    for (m, _) in &mut parts {
        *m /= total;
    }
    Mixture { parts }
}

/// The sample covariance `s` of `ess` effective points with each eigenvalue below the
/// Marchenko-Pastur edge (1 + sqrt(d / ess))^2 replaced by [`VARIANCE_FLOOR`]: raising those
/// below 1 is the maximum-likelihood covariance among those >= I, and those up to the edge are
/// what noise gives a unit variance.
fn at_least_identity(s: DMatrix<f64>, ess: f64) -> DMatrix<f64> {
    let edge = (1.0 + (s.nrows() as f64 / ess).sqrt()).powi(2);
    let eigen = SymmetricEigen::new(s);
    let values = eigen.eigenvalues.map(|v| if v > edge { v } else { VARIANCE_FLOOR });
    // V diag(values) V^T, symmetric by construction.
    let v = &eigen.eigenvectors;
    let d = values.len();
    DMatrix::from_fn(d, d, |i, j| {
        let (a, b) = (i.min(j), i.max(j));
        (0..d).map(|k| v[(a, k)] * values[k] * v[(b, k)]).sum()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::{normal_cdf, pointwise};

    /// A function of one point as a function of a batch, evaluated in order on this thread (the
    /// statistical tests run thousands of estimates; threads would only add overhead).
    fn each(f: impl Fn(&[f64]) -> f64) -> impl Fn(&[Vec<f64>]) -> Vec<f64> {
        move |points: &[Vec<f64>]| points.iter().map(|u| f(u)).collect()
    }

    /// beta - a.u with a = (1, ..., 1) / sqrt(d): P = Phi(-beta).
    fn linear(beta: f64, d: usize) -> impl Fn(&[f64]) -> f64 + Sync {
        move |u: &[f64]| beta - u.iter().sum::<f64>() / (d as f64).sqrt()
    }

    /// The series system of two opposite linear modes: P = 2 Phi(-beta).
    fn two_modes(beta: f64) -> impl Fn(&[f64]) -> f64 {
        move |u: &[f64]| (beta - u[0]).min(beta + u[0])
    }

    /// The four-branch series system (Waarts 2000; Au and Beck 2001, example 2) with k = 7.
    fn four_branch(u: &[f64]) -> f64 {
        let (s, t) = ((u[0] + u[1]) / 2f64.sqrt(), u[0] - u[1]);
        let k = 7.0 / 2f64.sqrt();
        (3.0 + 0.1 * t * t - s)
            .min(3.0 + 0.1 * t * t + s)
            .min(t + k)
            .min(-t + k)
    }

    /// Der Kiureghian and Dakessian's (1998) parabolic limit state, two design points.
    fn parabola(u: &[f64]) -> f64 {
        5.0 - u[1] - 0.5 * (u[0] - 0.1).powi(2)
    }

    fn phi(x: f64) -> f64 {
        (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
    }

    /// Composite Simpson's rule with `m` (even) intervals.
    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, m: usize) -> f64 {
        let h = (b - a) / m as f64;
        let inner: f64 = (1..m)
            .map(|i| f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
            .sum();
        (f(a) + inner + f(b)) * h / 3.0
    }

    /// P of the four-branch system: with s = (u1 + u2) / sqrt 2 and v = (u1 - u2) / sqrt 2
    /// (independent standard normals) it fails when |v| >= 3.5 or |s| >= 3 + v^2 / 5.
    fn four_branch_exact(m: usize) -> f64 {
        2.0 * normal_cdf(-3.5) + simpson(|v| phi(v) * 2.0 * normal_cdf(-(3.0 + v * v / 5.0)), -3.5, 3.5, m)
    }

    /// P of the parabola: given u1, u2 >= 5 - (u1 - 0.1)^2 / 2.
    fn parabola_exact(m: usize) -> f64 {
        simpson(
            |x| phi(x) * normal_cdf(-(5.0 - 0.5 * (x - 0.1).powi(2))),
            -12.0,
            12.0,
            m,
        )
    }

    #[test]
    fn the_references_by_quadrature_are_converged_and_match_the_literature() {
        let (p, q) = (parabola_exact(24_000), four_branch_exact(20_000));
        // Halving the step changes nothing visible: the quadrature error is far below the
        // estimators' standard errors (1e-5 of P at most here).
        assert!((p - parabola_exact(12_000)).abs() < 1e-12 * p);
        assert!((q - four_branch_exact(10_000)).abs() < 1e-12 * q);
        // About 3.0e-3 (Der Kiureghian and Dakessian 1998) and 2.22e-3 (Au and Beck 2001).
        assert!((p - 3.0e-3).abs() < 0.05e-3, "{p}");
        assert!((q - 2.22e-3).abs() < 0.01e-3, "{q}");
        eprintln!("parabola P = {p:.6e}, four-branch P = {q:.6e}");
    }

    /// What 200 seeds of one case measure.
    struct Summary {
        line: String,
        z: f64,
        covered: usize,
        runs: Vec<ImportanceResult>,
    }

    const SEEDS: u64 = 200;

    fn measure(name: &str, g: impl Fn(&[Vec<f64>]) -> Vec<f64>, dim: usize, exact: f64) -> Summary {
        let settings = ImportanceSettings::default();
        let runs: Vec<ImportanceResult> = (0..SEEDS)
            .map(|seed| importance_sampling(&g, dim, &settings, &[], 1000 + seed).unwrap())
            .collect();
        let p: Vec<f64> = runs.iter().map(|r| r.probability).collect();
        let m = p.len() as f64;
        let mean = p.iter().sum::<f64>() / m;
        let sd = (p.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
        let z = (mean - exact) / (sd / m.sqrt());
        let covered = runs
            .iter()
            .filter(|r| r.interval.0 <= exact && exact <= r.interval.1)
            .count();
        let stated = runs.iter().map(|r| r.cov).sum::<f64>() / m;
        let evaluations = runs.iter().map(|r| r.evaluations as f64).sum::<f64>() / m;
        let most = runs.iter().map(|r| r.evaluations).max().unwrap();
        let line = format!(
            "{name:<28} P = {exact:.3e}: mean {mean:.3e}, z {z:+.2}, covered {covered}/{SEEDS}, CoV stated {stated:.3} \
             measured {:.3}, evaluations {evaluations:.0} (at most {most})",
            sd / mean
        );
        eprintln!("{line}");
        Summary { line, z, covered, runs }
    }

    /// What every case must show over its 200 seeds: every run converged, the mean estimate
    /// lies within 2 standard errors (of the mean of 200) of the exact P, and the 95% interval
    /// holds it in at least 186 runs (93%).
    fn assert_sound(s: &Summary) {
        assert!(s.runs.iter().all(|r| r.converged), "{}", s.line);
        assert!(s.z.abs() <= 2.0, "{}", s.line);
        assert!(s.covered >= 186, "{}", s.line);
    }

    #[test]
    fn linear_limit_states_in_2_and_10_dimensions() {
        for d in [2usize, 10] {
            for beta in [3.0, 4.0, 5.0] {
                let name = format!("linear d = {d}, beta = {beta}");
                assert_sound(&measure(&name, each(linear(beta, d)), d, normal_cdf(-beta)));
            }
        }
    }

    /// Both modes keep their component: in every run the final density has at least a fifth of
    /// its weight on each side (a density on one mode would estimate half of P, and its interval
    /// would miss).
    #[test]
    fn a_series_system_with_two_opposite_modes_keeps_both() {
        let beta = 3.5;
        let s = measure(
            "two opposite modes, d = 2",
            each(two_modes(beta)),
            2,
            2.0 * normal_cdf(-beta),
        );
        assert_sound(&s);
        for r in &s.runs {
            let side = |sign: f64| -> f64 {
                r.mixture
                    .iter()
                    .filter(|c| sign * c.mean[0] > 1.5)
                    .map(|c| c.weight)
                    .sum()
            };
            assert!(side(1.0) > 0.2 && side(-1.0) > 0.2, "{:?}", r.mixture);
        }
    }

    /// Four modes, the two of |v| >= 3.5 with a fifth of P between them.
    #[test]
    fn the_four_branch_system() {
        assert_sound(&measure(
            "four-branch, d = 2",
            each(four_branch),
            2,
            four_branch_exact(20_000),
        ));
    }

    #[test]
    fn a_parabolic_limit_state_with_two_design_points() {
        assert_sound(&measure("parabola, d = 2", each(parabola), 2, parabola_exact(24_000)));
    }

    /// The points come from per-point streams and the fits are deterministic: evaluating in
    /// reverse order, or in parallel on any number of threads, changes no bit.
    #[test]
    fn results_are_bit_identical_however_g_evaluates() {
        let settings = ImportanceSettings::default();
        let reversed = |f: fn(&[f64]) -> f64| {
            move |points: &[Vec<f64>]| {
                let mut v: Vec<f64> = points.iter().rev().map(|u| f(u)).collect();
                v.reverse();
                v
            }
        };
        let threads = |n: usize, f: fn(&[f64]) -> f64, dim: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
                .install(|| importance_sampling(pointwise(f), dim, &settings, &[], 7).unwrap())
        };
        let linear10: fn(&[f64]) -> f64 = |u| 4.0 - u.iter().sum::<f64>() / 10f64.sqrt();
        for (f, dim) in [(four_branch as fn(&[f64]) -> f64, 2), (linear10, 10)] {
            let one = importance_sampling(each(f), dim, &settings, &[], 7).unwrap();
            assert_eq!(one, importance_sampling(reversed(f), dim, &settings, &[], 7).unwrap());
            assert_eq!(one, threads(1, f, dim));
            assert_eq!(one, threads(3, f, dim));
            assert_ne!(one, importance_sampling(each(f), dim, &settings, &[], 8).unwrap());
        }
    }

    #[test]
    fn settings_outside_their_ranges_are_refused_by_name() {
        let ok = ImportanceSettings::default();
        assert!(check(&ok, 10).is_ok());
        let refused = |s: ImportanceSettings, dim: usize| check(&s, dim).unwrap_err().setting;
        assert_eq!(refused(ok, 0), "dimensions");
        assert_eq!(refused(ok, MAX_DIMENSIONS + 1), "dimensions");
        assert_eq!(refused(ImportanceSettings { rho: 0.0, ..ok }, 2), "p0");
        assert_eq!(refused(ImportanceSettings { rho: 0.6, ..ok }, 2), "p0");
        assert_eq!(refused(ImportanceSettings { rho: f64::NAN, ..ok }, 2), "p0");
        assert_eq!(refused(ImportanceSettings { n: 99, ..ok }, 2), "samples_per_level");
        assert_eq!(
            refused(
                ImportanceSettings {
                    n: MAX_SAMPLES + 1,
                    ..ok
                },
                2
            ),
            "samples_per_level"
        );
        assert_eq!(refused(ImportanceSettings { max_levels: 0, ..ok }, 2), "max_levels");
        assert_eq!(refused(ImportanceSettings { n_final: 1, ..ok }, 2), "final_samples");
        assert_eq!(refused(ImportanceSettings { components: 0, ..ok }, 2), "components");
        assert_eq!(refused(ImportanceSettings { confidence: 1.0, ..ok }, 2), "confidence");
        // 0.1 x 100 is 10 elite points up to rounding: allowed.
        assert!(check(&ImportanceSettings { n: 100, ..ok }, 2).is_ok());
        let e = check(&ImportanceSettings { n: 99, ..ok }, 2).unwrap_err().to_string();
        assert!(e.contains("at least 100 with p0 = 0.1"), "{e}");
        // The estimator refuses them too, and start points of the wrong dimension.
        let g = each(linear(3.0, 2));
        assert!(importance_sampling(&g, 2, &ImportanceSettings { n: 10, ..ok }, &[], 1).is_err());
        assert!(importance_sampling(&g, 2, &ok, &[vec![1.0, 2.0, 3.0]], 1).is_err());
        assert!(importance_sampling(&g, 2, &ok, &[vec![1.0, f64::NAN]], 1).is_err());
    }

    /// 1 + u1^2 is never <= 0: the thresholds stop falling, the run says so, and the final stage,
    /// which finds no failure, claims no probability and no upper bound.
    #[test]
    fn a_limit_state_with_no_failure_domain_stalls_and_claims_nothing() {
        let settings = ImportanceSettings::default();
        let r = importance_sampling(each(|u: &[f64]| 1.0 + u[0] * u[0]), 3, &settings, &[], 5).unwrap();
        assert!(!r.converged);
        assert!(
            r.levels.len() < settings.max_levels,
            "a stall, not the level limit: {:?}",
            r.levels
        );
        let b: Vec<f64> = r.levels.iter().map(|l| l.threshold).collect();
        assert!(b[b.len() - 1] >= b[b.len() - 2], "{b:?}");
        assert_eq!(r.failures, 0);
        assert_eq!(r.probability, 0.0);
        assert!(r.standard_error.is_nan() && r.cov.is_nan() && r.weight_cov.is_nan());
        assert_eq!(r.interval.0, 0.0);
        assert!(r.interval.1.is_nan());
        assert_eq!(r.ess, 0.0);
        assert_eq!(r.evaluations, (r.levels.len() * settings.n + settings.n_final) as u64);
    }

    /// Out of levels before the threshold reaches 0: not converged, but the final stage still
    /// estimates without bias from the density it has (here a coarse one, hence the wide
    /// tolerance).
    #[test]
    fn running_out_of_levels_is_reported() {
        let settings = ImportanceSettings {
            max_levels: 2,
            ..Default::default()
        };
        let exact = normal_cdf(-4.5);
        let r = importance_sampling(each(linear(4.5, 2)), 2, &settings, &[], 3).unwrap();
        assert!(!r.converged);
        assert_eq!(r.levels.len(), 2);
        assert!(r.levels[1].threshold > 0.0);
        assert_eq!(r.evaluations, 3000);
        assert!(
            r.failures > 0 && (r.probability / exact - 1.0).abs() < 0.5,
            "{}",
            r.probability
        );
    }

    /// Points with no value (NaN, either sign bit) never fail and are counted: with half the
    /// space NaN the estimate is of the other half's failures.
    #[test]
    fn nan_points_count_as_no_failure_and_are_counted() {
        use std::sync::atomic::{AtomicU64, Ordering};
        let nans = AtomicU64::new(0);
        let g = |u: &[f64]| {
            if u[1] < 0.0 {
                nans.fetch_add(1, Ordering::Relaxed);
                if u[0] < 0.0 { -f64::NAN } else { f64::NAN }
            } else {
                3.0 - u[0]
            }
        };
        let exact = 0.5 * normal_cdf(-3.0);
        let settings = ImportanceSettings::default();
        let runs: Vec<ImportanceResult> = (0..50)
            .map(|seed| importance_sampling(each(g), 2, &settings, &[], 500 + seed).unwrap())
            .collect();
        assert_eq!(
            runs.iter().map(|r| r.missing).sum::<u64>(),
            nans.load(Ordering::Relaxed)
        );
        for r in &runs {
            assert!(r.converged);
            assert!(r.levels.iter().map(|l| l.missing as u64).sum::<u64>() <= r.missing);
        }
        let covered = runs
            .iter()
            .filter(|r| r.interval.0 <= exact && exact <= r.interval.1)
            .count();
        let mean = runs.iter().map(|r| r.probability).sum::<f64>() / 50.0;
        eprintln!("half NaN: P = {exact:.3e}, mean {mean:.3e}, covered {covered}/50");
        assert!(covered >= 45 && (mean / exact - 1.0).abs() < 0.05, "{mean} {covered}");
    }

    /// A start point at the design point puts half the first density there: the first level
    /// already reaches g <= 0, and the estimate is as good.
    #[test]
    fn a_start_point_at_the_failure_saves_levels() {
        let (beta, d) = (4.0, 10);
        let settings = ImportanceSettings::default();
        let start = vec![vec![beta / (d as f64).sqrt(); d]];
        let exact = normal_cdf(-beta);
        let runs: Vec<ImportanceResult> = (0..50)
            .map(|seed| importance_sampling(each(linear(beta, d)), d, &settings, &start, 900 + seed).unwrap())
            .collect();
        assert!(
            runs.iter()
                .all(|r| r.converged && r.levels.len() == 1 && r.evaluations == 2000)
        );
        let covered = runs
            .iter()
            .filter(|r| r.interval.0 <= exact && exact <= r.interval.1)
            .count();
        let mean = runs.iter().map(|r| r.probability).sum::<f64>() / 50.0;
        eprintln!("started at the design point: P = {exact:.3e}, mean {mean:.3e}, covered {covered}/50");
        assert!(covered >= 45 && (mean / exact - 1.0).abs() < 0.05, "{mean} {covered}");
    }

    /// A failure as common as 0.3: the first level's quantile is already below 0.
    #[test]
    fn a_common_failure_takes_one_level() {
        let r = importance_sampling(each(linear(0.5, 3)), 3, &ImportanceSettings::default(), &[], 2).unwrap();
        assert!(r.converged);
        assert_eq!(r.levels.len(), 1);
        assert_eq!(r.levels[0].threshold, 0.0);
        let exact = normal_cdf(-0.5);
        assert!(
            r.interval.0 <= exact && exact <= r.interval.1,
            "{} {:?}",
            r.probability,
            r.interval
        );
    }
}
