//! Minimising a function over a box [-r, r]^d of standard-normal space with a budget of
//! evaluations, populations evaluated in parallel: CMA-ES (Hansen 2016, "The CMA Evolution
//! Strategy: A Tutorial", arXiv:1604.00772, the default parameters of its Table 1 with positive
//! recombination weights only, i.e. the classic rather than the active update) with IPOP
//! restarts (Auger and Hansen 2005: each restart doubles the population, up to 4096), or the cross-entropy
//! method with a diagonal Gaussian (Rubinstein and Kroese 2004) as the simpler alternative.
//!
//! - **Box.** Candidates are drawn unbounded and repaired onto the box (coordinate-wise clipping):
//!   f is evaluated at the repaired point, and the candidate is ranked by
//!   f(repaired) + |candidate - repaired|^2, so the distribution is pulled back inside instead of
//!   drifting along a face (Hansen's "repair with penalty").
//! - **NaN** (no value at that point) ranks after every number.
//! - **Budget.** Exactly `budget` evaluations; the last population is cut short when the budget
//!   ends inside it (and not used for an update).
//! - **Determinism.** Candidates come from one ChaCha8 stream per restart, seeded from
//!   (seed, restart), drawn before the population is evaluated; evaluations run in parallel and
//!   are collected in order, so the result is bit-identical whatever the number of threads.
//!
//! No crate fits: `cmaes` 0.2 pins an older nalgebra, draws with its own RNG inside a closure API
//! and has no box handling; the others are unmaintained ports.

use super::SettingError;
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::numerics::splitmix64;

/// Which optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// CMA-ES with IPOP restarts.
    #[default]
    CmaEs,
    /// The cross-entropy method: a diagonal Gaussian refitted to the best fifth of each
    /// population, smoothed, restarted when it collapses.
    CrossEntropy,
}

impl Method {
    pub fn as_str(self) -> &'static str {
        match self {
            Method::CmaEs => "cmaes",
            Method::CrossEntropy => "cross_entropy",
        }
    }
}

/// How a search runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchSettings {
    pub method: Method,
    /// Evaluations in all.
    pub budget: usize,
    /// Half-width of the box in standard-normal units.
    pub radius: f64,
    /// Initial step size (CMA-ES) or standard deviation (cross-entropy); 1 makes the first
    /// population a draw of the campaign's own distribution.
    pub sigma0: f64,
    /// Population of the first run (default: 4 + floor(3 ln d) for CMA-ES, max(20, 2d) for the
    /// cross-entropy method).
    pub population: Option<usize>,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            method: Method::CmaEs,
            budget: 1000,
            radius: 3.0,
            sigma0: 1.0,
            population: None,
        }
    }
}

/// Most evaluations a search may spend: its points are kept in memory (about 2 kB each with the
/// caller's vehicle and flight), and a baseline flies as many again, so about 4 GB at most.
pub const MAX_BUDGET: usize = 1_000_000;

/// Why settings cannot run: the setting, its value and what is allowed.
pub fn check(s: &SearchSettings, dim: usize) -> Result<(), SettingError> {
    if s.budget == 0 {
        return Err(SettingError::new("budget", 0, "at least 1 evaluation"));
    }
    if s.budget > MAX_BUDGET {
        return Err(SettingError::new(
            "budget",
            s.budget,
            format!(
                "at most {MAX_BUDGET} (every evaluated point, with its vehicle and flight, is kept for the search's table: about 2 kB each, twice with the random baseline)"
            ),
        ));
    }
    if !(s.radius.is_finite() && (0.5..=8.0).contains(&s.radius)) {
        return Err(SettingError::new(
            "radius",
            s.radius,
            "must be in [0.5, 8] standard deviations",
        ));
    }
    if !(s.sigma0.is_finite() && s.sigma0 > 0.0 && s.sigma0 <= 2.0 * s.radius) {
        return Err(SettingError::new("sigma0", s.sigma0, "must be in (0, 2 x radius]"));
    }
    if let Some(p) = s.population
        && !(2..=100_000).contains(&p)
    {
        return Err(SettingError::new("population", p, "must be in [2, 100000]"));
    }
    if dim == 0 {
        return Err(SettingError::new(
            "dimensions",
            0,
            "nothing to search: no continuous dimension",
        ));
    }
    Ok(())
}

/// One evaluated point, with what the evaluation returned besides its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation<T> {
    /// The point (inside the box).
    pub point: Vec<f64>,
    /// f at the point (NaN: no value).
    pub value: f64,
    /// Which run (0, then each restart).
    pub restart: u32,
    /// Generation within the run.
    pub generation: u32,
    pub data: T,
}

/// Every evaluation, in order, and the best one.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult<T> {
    pub evaluations: Vec<Evaluation<T>>,
    /// Index of the smallest value (the first of equals); None when every value is NaN.
    pub best: Option<usize>,
    pub restarts: u32,
    /// Each run (the first, then each restart): where it started and why the one before ended.
    pub runs: Vec<Run>,
}

/// A point evaluated elsewhere (the best of a random baseline), which the search restarts from
/// when it is behind it, so that it cannot end above plain sampling by lack of a gradient.
#[derive(Debug, Clone, PartialEq)]
pub struct Anchor {
    pub point: Vec<f64>,
    pub value: f64,
}

/// Where a run started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// The centre of the box (the first run).
    Centre,
    /// A uniform point of the box (an IPOP restart).
    Random,
    /// The anchor, with the initial step again.
    Anchor,
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// The optimiser's own stop (flat history, step or condition limits).
    Converged,
    /// Every value of a generation was the same: no direction to follow.
    Flat,
    /// Half the budget was spent and its best was still above the anchor's value.
    Behind,
}

/// One run of the optimiser.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run {
    /// Index of its first evaluation.
    pub first: usize,
    pub start: Start,
    /// Why the run before it ended (None for the first).
    pub after: Option<Ended>,
}

/// How a candidate ranks: candidates without a value after every number, each class ordered by
/// value plus the box penalty (-0 equal to 0), then by candidate order.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rank {
    missing: bool,
    key: f64,
}

impl Rank {
    fn new(value: f64, penalty: f64) -> Self {
        if value.is_nan() {
            Rank {
                missing: true,
                key: penalty + 0.0,
            }
        } else {
            Rank {
                missing: false,
                key: value + penalty + 0.0,
            }
        }
    }
}

/// The largest population a restart grows to.
const MAX_POPULATION: usize = 4096;

/// The default population of a method in `dim` dimensions.
pub fn default_population(method: Method, dim: usize) -> usize {
    match method {
        Method::CmaEs => 4 + (3.0 * (dim as f64).ln()).floor() as usize,
        Method::CrossEntropy => (2 * dim).max(20),
    }
}

/// Minimises `f` over [-radius, radius]^dim. `f` evaluates a population at once (so the caller
/// decides how: in parallel, in SIMD lanes) and returns, in the population's order, each point's
/// value and the data kept with the evaluation.
///
/// With an `anchor`, a run ends early when a generation is flat or when half the budget is spent
/// with the best value still above the anchor's, and the next run (once) starts at the anchor.
pub fn minimise<T>(
    f: impl Fn(&[Vec<f64>]) -> Vec<(f64, T)>,
    dim: usize,
    settings: &SearchSettings,
    seed: u64,
    anchor: Option<&Anchor>,
) -> SearchResult<T> {
    assert!(check(settings, dim).is_ok(), "settings checked by the caller");
    let r = settings.radius;
    let mut evaluations: Vec<Evaluation<T>> = Vec::with_capacity(settings.budget);
    let mut restart = 0u32;
    let mut population = settings.population;
    let mut runs: Vec<Run> = Vec::new();
    let mut ended: Option<Ended> = None;
    let mut anchor_left = anchor;
    let mut best = f64::NAN;
    while evaluations.len() < settings.budget {
        let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ splitmix64(0x5345_4152_4348 ^ restart as u64)));
        // The first run starts at the centre (the nominal vehicle); restarts at the anchor when the
        // search is behind it, else anywhere in the box.
        let behind = |best: f64, a: &Anchor| best.is_nan() || a.value < best;
        let start = match anchor_left {
            _ if restart == 0 => Start::Centre,
            Some(a) if behind(best, a) => Start::Anchor,
            _ => Start::Random,
        };
        let mean: Vec<f64> = match start {
            Start::Centre => vec![0.0; dim],
            Start::Anchor => {
                anchor_left = None;
                anchor
                    .expect("an anchor")
                    .point
                    .iter()
                    .map(|v| v.clamp(-r, r))
                    .collect()
            }
            Start::Random => (0..dim).map(|_| r * (2.0 * rng.random::<f64>() - 1.0)).collect(),
        };
        runs.push(Run {
            first: evaluations.len(),
            start,
            after: ended,
        });
        let mut opt: Box<dyn Optimiser> = match settings.method {
            Method::CmaEs => Box::new(CmaEs::new(mean, settings.sigma0, population)),
            Method::CrossEntropy => Box::new(CrossEntropy::new(mean, settings.sigma0, population)),
        };
        let lambda = opt.population();
        let mut generation = 0u32;
        loop {
            let remaining = settings.budget - evaluations.len();
            if remaining == 0 {
                break;
            }
            let candidates = opt.ask(&mut rng);
            let repaired: Vec<Vec<f64>> = candidates
                .iter()
                .map(|x| x.iter().map(|v| v.clamp(-r, r)).collect())
                .collect();
            let n = candidates.len().min(remaining);
            let results = f(&repaired[..n]);
            assert_eq!(results.len(), n, "one value per candidate");
            let mut values = Vec::with_capacity(n);
            for (x, (v, data)) in repaired.iter().zip(results) {
                values.push(v);
                if !v.is_nan() && (best.is_nan() || v < best) {
                    best = v;
                }
                evaluations.push(Evaluation {
                    point: x.clone(),
                    value: v,
                    restart,
                    generation,
                    data,
                });
            }
            if n < candidates.len() {
                break;
            }
            let ranked: Vec<Rank> = candidates
                .iter()
                .zip(&repaired)
                .zip(&values)
                .map(|((x, xr), v)| {
                    let penalty: f64 = x.iter().zip(xr).map(|(a, b)| (a - b) * (a - b)).sum();
                    Rank::new(*v, penalty)
                })
                .collect();
            let stop = opt.tell(&candidates, &ranked);
            generation += 1;
            if anchor_left.is_some() {
                let (lo, hi) = values
                    .iter()
                    .filter(|v| !v.is_nan())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
                // Every value equal, or none at all (lo and hi still at their infinities).
                if hi <= lo {
                    ended = Some(Ended::Flat);
                    break;
                }
                if 2 * evaluations.len() >= settings.budget && anchor_left.is_some_and(|a| behind(best, a)) {
                    ended = Some(Ended::Behind);
                    break;
                }
            }
            if stop {
                ended = Some(Ended::Converged);
                break;
            }
        }
        restart += 1;
        // IPOP doubles the population of a restart anywhere in the box; a restart at the anchor
        // keeps it, to adapt within the budget left (at most half).
        let to_anchor = anchor_left.is_some_and(|a| best.is_nan() || a.value < best);
        if settings.method == Method::CmaEs && !to_anchor {
            population = Some((2 * lambda).min(MAX_POPULATION.max(lambda)));
        }
    }
    let best = evaluations
        .iter()
        .enumerate()
        .filter(|(_, e)| !e.value.is_nan())
        .min_by(|a, b| (a.1.value + 0.0).total_cmp(&(b.1.value + 0.0)).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i);
    SearchResult {
        evaluations,
        best,
        restarts: restart.saturating_sub(1),
        runs,
    }
}

/// An ask-and-tell optimiser.
trait Optimiser {
    fn population(&self) -> usize;
    /// The next population's candidates.
    fn ask(&mut self, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>>;
    /// Their ranks; true when the run should restart.
    fn tell(&mut self, candidates: &[Vec<f64>], ranks: &[Rank]) -> bool;
}

/// Indices of `values` from the smallest, ties in candidate order.
fn order(ranks: &[Rank]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..ranks.len()).collect();
    idx.sort_by(|&a, &b| {
        let (x, y) = (ranks[a], ranks[b]);
        x.missing.cmp(&y.missing).then(x.key.total_cmp(&y.key)).then(a.cmp(&b))
    });
    idx
}

/// CMA-ES state (the tutorial's notation: m, sigma, C = B D^2 B^T, p_c, p_sigma).
struct CmaEs {
    n: usize,
    lambda: usize,
    mu: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_c: f64,
    c_s: f64,
    c_1: f64,
    c_mu: f64,
    d_s: f64,
    chi_n: f64,
    m: DVector<f64>,
    sigma: f64,
    sigma0: f64,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    p_c: DVector<f64>,
    p_s: DVector<f64>,
    generation: usize,
    /// Best value of each past generation, for the flat-fitness stop.
    history: Vec<f64>,
}

impl CmaEs {
    fn new(mean: Vec<f64>, sigma: f64, population: Option<usize>) -> Self {
        let n = mean.len();
        let nf = n as f64;
        let lambda = population.unwrap_or(default_population(Method::CmaEs, n)).max(2);
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_s = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu = (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let d_s = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_s;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Self {
            n,
            lambda,
            mu,
            weights,
            mu_eff,
            c_c,
            c_s,
            c_1,
            c_mu,
            d_s,
            chi_n,
            m: DVector::from_vec(mean),
            sigma,
            sigma0: sigma,
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            p_c: DVector::zeros(n),
            p_s: DVector::zeros(n),
            generation: 0,
            history: Vec::new(),
        }
    }
}

impl Optimiser for CmaEs {
    fn population(&self) -> usize {
        self.lambda
    }

    fn ask(&mut self, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        (0..self.lambda)
            .map(|_| {
                let z = DVector::from_fn(self.n, |_, _| StandardNormal.sample(rng));
                let y = &self.b * self.d.component_mul(&z);
                (&self.m + self.sigma * y).iter().copied().collect()
            })
            .collect()
    }

    fn tell(&mut self, candidates: &[Vec<f64>], ranks: &[Rank]) -> bool {
        let n = self.n as f64;
        let idx = order(ranks);
        let y: Vec<DVector<f64>> = idx[..self.mu]
            .iter()
            .map(|&i| (DVector::from_column_slice(&candidates[i]) - &self.m) / self.sigma)
            .collect();
        let mut y_w = DVector::zeros(self.n);
        for (w, yi) in self.weights.iter().zip(&y) {
            y_w += *w * yi;
        }
        self.m += self.sigma * &y_w;
        // C^(-1/2) y_w = B D^-1 B^T y_w.
        let inv_sqrt = &self.b * (self.b.transpose() * &y_w).component_div(&self.d);
        self.p_s = (1.0 - self.c_s) * &self.p_s + (self.c_s * (2.0 - self.c_s) * self.mu_eff).sqrt() * inv_sqrt;
        self.generation += 1;
        let ps_norm = self.p_s.norm();
        let h_s = ps_norm / (1.0 - (1.0 - self.c_s).powi(2 * self.generation as i32)).sqrt() / self.chi_n
            < 1.4 + 2.0 / (n + 1.0);
        let h = if h_s { 1.0 } else { 0.0 };
        self.p_c = (1.0 - self.c_c) * &self.p_c + h * (self.c_c * (2.0 - self.c_c) * self.mu_eff).sqrt() * &y_w;
        let mut rank_mu = DMatrix::zeros(self.n, self.n);
        for (w, yi) in self.weights.iter().zip(&y) {
            rank_mu += *w * yi * yi.transpose();
        }
        let decay = 1.0 - self.c_1 - self.c_mu + (1.0 - h) * self.c_1 * self.c_c * (2.0 - self.c_c);
        self.c = decay * &self.c + self.c_1 * &self.p_c * self.p_c.transpose() + self.c_mu * rank_mu;
        self.c = (&self.c + self.c.transpose()) * 0.5;
        self.sigma *= ((self.c_s / self.d_s) * (ps_norm / self.chi_n - 1.0)).exp();
        let eig = self.c.clone().symmetric_eigen();
        if eig.eigenvalues.iter().any(|e| !(e.is_finite() && *e > 0.0)) {
            return true;
        }
        self.b = eig.eigenvectors;
        self.d = eig.eigenvalues.map(f64::sqrt);
        // Stops, simplified from the tutorial's: TolFun (the range of this generation's values
        // and of the best values of the last 10 + 30 n / lambda generations), TolX (the largest
        // standard deviation below 1e-12 sigma0) and ConditionCov.
        let finite = ranks.iter().filter(|r| !r.missing).map(|r| r.key);
        let (g_lo, g_hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
        let best = if g_lo.is_finite() { g_lo } else { 0.0 };
        self.history.push(best);
        let span = 10 + (30.0 * n / self.lambda as f64).ceil() as usize;
        let recent = &self.history[self.history.len().saturating_sub(span)..];
        let (lo, hi) = recent
            .iter()
            .fold(if g_lo <= g_hi { (g_lo, g_hi) } else { (best, best) }, |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        let flat = self.history.len() >= span && (hi - lo).abs() <= 1e-12;
        let d_max = self.d.max();
        let tol_x = self.sigma * d_max < 1e-12 * self.sigma0;
        let condition = (d_max / self.d.min()).powi(2) > 1e14;
        flat || tol_x || condition || !self.sigma.is_finite()
    }
}

/// The cross-entropy method with a diagonal Gaussian, refitted to the elite about the previous
/// mean and smoothed.
struct CrossEntropy {
    mean: Vec<f64>,
    sd: Vec<f64>,
    population: usize,
    elite: usize,
}

/// Weight of the new estimate in the smoothed update.
const CE_SMOOTHING: f64 = 0.7;

impl CrossEntropy {
    fn new(mean: Vec<f64>, sigma: f64, population: Option<usize>) -> Self {
        let d = mean.len();
        let population = population.unwrap_or(default_population(Method::CrossEntropy, d));
        Self {
            sd: vec![sigma; d],
            mean,
            population,
            elite: (population / 5).max(2),
        }
    }
}

impl Optimiser for CrossEntropy {
    fn population(&self) -> usize {
        self.population
    }

    fn ask(&mut self, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        (0..self.population)
            .map(|_| {
                self.mean
                    .iter()
                    .zip(&self.sd)
                    .map(|(m, s)| {
                        let z: f64 = StandardNormal.sample(rng);
                        m + s * z
                    })
                    .collect()
            })
            .collect()
    }

    fn tell(&mut self, candidates: &[Vec<f64>], ranks: &[Rank]) -> bool {
        let idx = order(ranks);
        let elite = &idx[..self.elite];
        let k = elite.len() as f64;
        for (j, (mean, sd)) in self.mean.iter_mut().zip(&mut self.sd).enumerate() {
            let m = elite.iter().map(|&i| candidates[i][j]).sum::<f64>() / k;
            // The spread about the previous mean, as CMA-ES's rank-mu update takes it: it stays
            // wide while the mean travels, where the spread about the new mean collapses early.
            let v = elite.iter().map(|&i| (candidates[i][j] - *mean).powi(2)).sum::<f64>() / k;
            *mean = CE_SMOOTHING * m + (1.0 - CE_SMOOTHING) * *mean;
            *sd = CE_SMOOTHING * v.sqrt() + (1.0 - CE_SMOOTHING) * *sd;
        }
        self.sd.iter().all(|s| *s < 1e-6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(method: Method, budget: usize) -> SearchSettings {
        SearchSettings {
            method,
            budget,
            ..Default::default()
        }
    }

    fn run(f: impl Fn(&[f64]) -> f64 + Sync, dim: usize, s: &SearchSettings, seed: u64) -> SearchResult<()> {
        minimise(crate::stats::pointwise(|x| (f(x), ())), dim, s, seed, None)
    }

    fn best(r: &SearchResult<()>) -> f64 {
        r.evaluations[r.best.unwrap()].value
    }

    #[test]
    fn cmaes_finds_the_minimum_of_a_shifted_sphere() {
        let f = |x: &[f64]| x.iter().map(|v| (v - 0.5).powi(2)).sum::<f64>();
        let r = run(f, 10, &settings(Method::CmaEs, 3000), 1);
        assert!(best(&r) < 1e-10, "{}", best(&r));
        assert_eq!(r.evaluations.len(), 3000);
    }

    /// An ellipsoid of condition 1e6 is solved only when the covariance learns the axes: an
    /// isotropic search (or a wrong rank-one or rank-mu update) stalls far above 1e-10.
    #[test]
    fn cmaes_learns_an_ill_conditioned_ellipsoid() {
        let n = 8;
        let f = |x: &[f64]| {
            x.iter()
                .enumerate()
                .map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1) as f64) * (v * 0.3 - 0.1).powi(2))
                .sum::<f64>()
        };
        let r = run(f, n, &settings(Method::CmaEs, 8000), 2);
        assert!(best(&r) < 1e-10, "{}", best(&r));
    }

    #[test]
    fn cmaes_follows_the_rosenbrock_valley() {
        let f = |x: &[f64]| {
            x.windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum::<f64>()
        };
        let r = run(f, 5, &settings(Method::CmaEs, 6000), 3);
        assert!(best(&r) < 1e-8, "{}", best(&r));
        let x = &r.evaluations[r.best.unwrap()].point;
        assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-3), "{x:?}");
    }

    /// A linear function is minimised at a corner of the box; no evaluated point leaves it.
    #[test]
    fn the_box_holds_and_its_corner_is_found() {
        let f = |x: &[f64]| {
            x.iter()
                .enumerate()
                .map(|(i, v)| if i % 2 == 0 { *v } else { -*v })
                .sum::<f64>()
        };
        for method in [Method::CmaEs, Method::CrossEntropy] {
            let r = run(f, 6, &settings(method, 2000), 4);
            assert!(r.evaluations.iter().all(|e| e.point.iter().all(|v| v.abs() <= 3.0)));
            assert!(best(&r) < -18.0 + 1e-6, "{method:?}: {}", best(&r));
        }
    }

    #[test]
    fn cross_entropy_finds_the_minimum_of_a_sphere() {
        let f = |x: &[f64]| x.iter().map(|v| (v + 1.0).powi(2)).sum::<f64>();
        let r = run(f, 5, &settings(Method::CrossEntropy, 3000), 5);
        assert!(best(&r) < 1e-8, "{}", best(&r));
    }

    /// NaN ranks last: a search over a function undefined on half the box still descends in the
    /// other half, and never reports a NaN as best.
    #[test]
    fn nan_points_rank_last() {
        let f = |x: &[f64]| {
            if x[0] < 0.0 {
                f64::NAN
            } else {
                (x[0] - 1.0).powi(2) + x[1] * x[1]
            }
        };
        let r = run(f, 2, &settings(Method::CmaEs, 1500), 6);
        assert!(best(&r) < 1e-8, "{}", best(&r));
        assert!(r.evaluations.iter().any(|e| e.value.is_nan()));
    }

    /// A flat function stops each run (flat fitness) and restarts with a doubled population, and
    /// the budget is spent exactly.
    #[test]
    fn restarts_double_the_population_and_the_budget_is_exact() {
        let r = run(|_| 1.0, 4, &settings(Method::CmaEs, 1001), 7);
        assert_eq!(r.evaluations.len(), 1001);
        assert!(r.restarts >= 2, "{}", r.restarts);
        let size = |k: u32| {
            r.evaluations
                .iter()
                .filter(|e| e.restart == k && e.generation == 0)
                .count()
        };
        assert_eq!(size(1), 2 * size(0));
        assert_eq!(size(2), 2 * size(1));
    }

    /// A plateau with one basin: the search sees no gradient until it is restarted from the
    /// anchor (a random baseline's best point, inside the basin), and then goes below it.
    #[test]
    fn a_search_behind_its_anchor_restarts_there_and_goes_below_it() {
        let c = [2.5, -2.5, 2.5, -2.5];
        let f = |x: &[f64]| {
            let d2: f64 = x.iter().zip(&c).map(|(a, b)| (a - b) * (a - b)).sum();
            if d2 < 1.0 { d2 } else { 1.0 }
        };
        let s = settings(Method::CmaEs, 600);
        let alone = run(f, 4, &s, 9);
        assert_eq!(
            best(&alone),
            1.0,
            "the plateau hides the basin from a search on its own"
        );
        let point = vec![2.1, -2.1, 2.1, -2.1];
        let anchor = Anchor {
            value: f(&point),
            point,
        };
        let r = minimise(crate::stats::pointwise(|x| (f(x), ())), 4, &s, 9, Some(&anchor));
        assert!(best(&r) < anchor.value / 10.0, "{} against {}", best(&r), anchor.value);
        assert_eq!(r.evaluations.len(), 600);
        let from_anchor: Vec<&Run> = r.runs.iter().filter(|run| run.start == Start::Anchor).collect();
        assert_eq!(from_anchor.len(), 1, "{:?}", r.runs);
        assert_eq!(from_anchor[0].after, Some(Ended::Flat));
        // Once ahead of the anchor, a search is left alone.
        let easy = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
        let far = Anchor {
            point: vec![2.0; 4],
            value: 16.0,
        };
        let r = minimise(crate::stats::pointwise(|x| (easy(x), ())), 4, &s, 9, Some(&far));
        assert!(r.runs.iter().all(|run| run.start != Start::Anchor), "{:?}", r.runs);
        assert_eq!(r, run(easy, 4, &s, 9));
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let f = |x: &[f64]| x.iter().map(|v| v.sin() + 0.1 * v * v).sum::<f64>();
        let run = |threads: usize, method: Method| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| run(f, 6, &settings(method, 700), 8))
        };
        for method in [Method::CmaEs, Method::CrossEntropy] {
            let a = run(1, method);
            let b = run(3, method);
            assert_eq!(a, b);
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        let ok = SearchSettings::default();
        assert!(check(&ok, 3).is_ok());
        assert!(check(&SearchSettings { budget: 0, ..ok }, 3).is_err());
        assert!(check(&SearchSettings { radius: 0.0, ..ok }, 3).is_err());
        assert!(check(&SearchSettings { radius: f64::NAN, ..ok }, 3).is_err());
        assert!(check(&SearchSettings { sigma0: -1.0, ..ok }, 3).is_err());
        assert!(
            check(
                &SearchSettings {
                    population: Some(1),
                    ..ok
                },
                3
            )
            .is_err()
        );
        assert!(check(&ok, 0).is_err());
    }
}
