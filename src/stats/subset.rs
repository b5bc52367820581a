//! Subset simulation (Au and Beck 2001, "Estimation of small failure probabilities in high
//! dimensions by subset simulation", Probabilistic Engineering Mechanics 16(4)): the probability
//! P(g(U) <= 0) for U standard normal in d dimensions, written as a product of conditional
//! probabilities of nested events F_j = {g <= b_j} with b_1 > b_2 > ... > 0, each about p0 and
//! estimated from samples of the previous level drawn by Markov chains.
//!
//! - Level 0: `n` independent draws of U.
//! - Each level keeps the `n p0` samples with the smallest g as seeds; b_j is the midpoint between
//!   the last kept and the first dropped value. Each seed starts a chain of `1 / p0` states by the
//!   modified (component-wise) Metropolis algorithm: for each coordinate a candidate
//!   xi_k = u_k + s Z is accepted with probability min(1, phi(xi_k) / phi(u_k)); the whole
//!   candidate replaces the state only if g(candidate) <= b_j, otherwise the chain repeats it.
//!   The chain's stationary law is the standard normal restricted to F_j.
//! - Stop at the first level whose fraction of g <= 0 is at least p0, or at `max_levels`:
//!   P = p0^m * (fraction at the last level).
//!
//! - Stop early, without a failure, when the levels stall: two levels in a row that each lower the
//!   threshold by less than 1% of its value ([`STALL_FALL`]; the margin approaches a floor above
//!   0). No failure reached is then said as such: [`SubsetResult::upper_bound`], the one-sided
//!   Clopper-Pearson bound from level 0's N independent draws, is the only claim made.
//!
//! Its coefficient of variation comes from Au and Beck's eq. 29 per level:
//! delta_j^2 = (1 - P_j) / (P_j N) (1 + gamma_j), with gamma_j from the autocorrelation of the
//! indicator along the chains of level j (0 at level 0). Summed as sum delta_j^2 (levels
//! uncorrelated, Au and Beck's estimate) it understates the spread measured over independent runs
//! (the levels share seeds); summed as (sum delta_j)^2 (fully correlated) it overstates it. Both are
//! reported; the interval, log-normal P exp(-+z sigma) with sigma^2 = ln(1 + delta^2), uses their
//! geometric mean, the tightest of the three whose coverage holds: measured over 200 seeds on
//! linear limit states (beta 3 to 5, 2 and 10 dimensions), a series system and a parabola, it
//! covered 93.5% to 98.5% where the uncorrelated CoV covered 81% to 93% (tests/flows/rare_events.rs).
//!
//! Every chain draws from its own ChaCha8 stream seeded from (seed, level, chain), so a run is
//! bit-identical whatever the number of threads or however `g` evaluates its points.

use super::SettingError;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::numerics::splitmix64;

/// A point of the standard normal space and its g.
pub type Point = (Vec<f64>, f64);

/// How a subset simulation runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubsetSettings {
    /// Samples per level (N); `n p0` and `1 / p0` must be whole numbers.
    pub n: usize,
    /// Conditional probability of each intermediate level (p0, typically 0.1).
    pub p0: f64,
    /// Levels after the first at most (the smallest probability reachable is p0^max_levels / n).
    pub max_levels: usize,
    /// Standard deviation of the component-wise proposal (Au and Beck use 1).
    pub proposal_sd: f64,
    /// Two-sided confidence of the interval.
    pub confidence: f64,
}

impl Default for SubsetSettings {
    fn default() -> Self {
        Self {
            n: 1000,
            p0: 0.1,
            max_levels: 20,
            proposal_sd: 1.0,
            confidence: 0.95,
        }
    }
}

/// One level: its threshold, its samples and what it contributes.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// b_j: the level's event is g <= threshold (0 at the last level).
    pub threshold: f64,
    /// The level's conditional probability estimate P_j.
    pub probability: f64,
    /// delta_j, its coefficient of variation.
    pub cov: f64,
    /// gamma_j, the chain-correlation factor (0 for independent samples).
    pub gamma: f64,
    /// The level's samples (each of `dim` coordinates) and their g, in chain order.
    pub samples: Vec<Point>,
}

/// The estimate of P(g <= 0).
#[derive(Debug, Clone, PartialEq)]
pub struct SubsetResult {
    pub probability: f64,
    /// Coefficient of variation of `probability` as Au and Beck state it: sqrt(sum delta_j^2),
    /// the levels taken as uncorrelated. A lower estimate: seeds of each level come from the
    /// chains of the one before, and the spread measured over independent runs is larger.
    pub cov: f64,
    /// The same with the levels fully correlated: sum delta_j, an upper estimate.
    pub cov_upper: f64,
    /// The CoV of the interval: sqrt(cov x cov_upper), whose coverage is measured.
    pub cov_interval: f64,
    /// Two-sided log-normal interval at `confidence` from `cov_interval` (NaN bounds when no
    /// failure was reached).
    pub interval: (f64, f64),
    /// Evaluations of g.
    pub evaluations: u64,
    /// Whether the last level had at least N p0 failing samples (false: stopped at `max_levels`
    /// or stalled; `probability` is then p0^m times the last level's fraction, which may be 0).
    pub converged: bool,
    /// Whether the levels stalled (see [`STALL_FALL`]).
    pub stalled: bool,
    /// When no sample of the last level failed: the one-sided upper bound at `confidence` on the
    /// failure probability from level 0's independent draws (Clopper-Pearson), the only valid
    /// claim; `probability` and `interval` are then NaN.
    pub upper_bound: Option<f64>,
    pub levels: Vec<Level>,
}

/// A level lowers the threshold by less than this share of its value: two in a row stall the
/// levels (the margin has a floor above 0 where the chains move).
pub const STALL_FALL: f64 = 0.01;

/// Why settings cannot run.
/// Most samples per level.
pub const MAX_SAMPLES_PER_LEVEL: usize = 1_000_000;
/// Most levels after the first.
pub const MAX_LEVELS: usize = 100;

pub fn check(settings: &SubsetSettings) -> Result<(), SettingError> {
    let s = settings;
    let chains = s.n as f64 * s.p0;
    if !(s.p0 > 0.0 && s.p0 < 1.0) {
        return Err(SettingError::new("p0", s.p0, "must lie in (0, 1)"));
    }
    // 1 / p0 whole and at least 2: p0 = 0.5, 0.25, 0.2, 0.1, ... (a p0 within rounding of 1 would
    // keep every sample as a seed and leave none to move).
    if (1.0 / s.p0 - (1.0 / s.p0).round()).abs() > 1e-9 || (1.0 / s.p0).round() < 2.0 {
        return Err(SettingError::new(
            "p0",
            s.p0,
            "1 / p0 must be whole and at least 2 (0.5, 0.25, 0.2, 0.1 ...)",
        ));
    }
    if s.n > MAX_SAMPLES_PER_LEVEL {
        return Err(SettingError::new(
            "samples_per_level",
            s.n,
            format!("at most {MAX_SAMPLES_PER_LEVEL} (a level's points and margins are held in memory)"),
        ));
    }
    // Whole chains, and at least one: N p0 rounding to 0 would leave no chain to continue.
    if s.n >= 10 && chains.round() < 1.0 {
        return Err(SettingError::new(
            "p0",
            s.p0,
            format!(
                "at least 1 / samples_per_level = {} (samples_per_level x p0 is the number of chains, at least 1)",
                1.0 / s.n as f64
            ),
        ));
    }
    if s.n < 10 || (chains - chains.round()).abs() > 1e-9 || chains.round() < 1.0 {
        return Err(SettingError::new(
            "samples_per_level",
            s.n,
            format!(
                "at least 10, and samples_per_level x p0 (p0 = {}) must be a whole number of chains, at least 1",
                crate::numerics::shown(s.p0)
            ),
        ));
    }
    if s.max_levels > MAX_LEVELS {
        return Err(SettingError::new(
            "max_levels",
            s.max_levels,
            format!("at most {MAX_LEVELS} (p0^{MAX_LEVELS} is below any probability a flight test could mean)"),
        ));
    }
    if !(s.proposal_sd.is_finite() && s.proposal_sd > 0.0) {
        return Err(SettingError::new("proposal_sd", s.proposal_sd, "must be > 0"));
    }
    if !(s.confidence > 0.0 && s.confidence < 1.0) {
        return Err(SettingError::new("confidence", s.confidence, "must lie in (0, 1)"));
    }
    Ok(())
}

fn stream(seed: u64, level: u64, chain: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(splitmix64(splitmix64(seed ^ splitmix64(level)) ^ chain))
}

/// Estimates P(g(U) <= 0), U standard normal in `dim` dimensions. `g` may be expensive: it is
/// given every point of a step at once (level 0's samples, then one candidate per chain at each
/// step of the chains, which all advance together) and returns their values in order, so the
/// caller decides how they are evaluated (in parallel, in SIMD lanes; [`super::pointwise`] for a
/// function of one point).
pub fn subset_simulation<G>(g: G, dim: usize, settings: &SubsetSettings, seed: u64) -> Result<SubsetResult, String>
where
    G: Fn(&[Vec<f64>]) -> Vec<f64>,
{
    check(settings).map_err(|e| e.to_string())?;
    let n = settings.n;
    let chains = (n as f64 * settings.p0).round() as usize;
    let steps = n / chains;
    // Level 0: independent draws, one stream per sample.
    let points: Vec<Vec<f64>> = (0..n as u64)
        .map(|i| {
            let mut rng = stream(seed, 0, i);
            (0..dim).map(|_| rng.sample(StandardNormal)).collect()
        })
        .collect();
    let values = evaluate(&g, &points);
    let mut samples: Vec<Point> = points.into_iter().zip(values).collect();
    let mut evaluations = n as u64;
    let mut levels: Vec<Level> = Vec::new();
    let mut product = 1.0;
    let mut cov2 = 0.0;
    loop {
        // Samples after level 0 come from chains: their estimates are correlated.
        let gamma_at = |b: f64| {
            if levels.is_empty() {
                0.0
            } else {
                level_gamma(&samples, steps, b)
            }
        };
        let failing = samples.iter().filter(|(_, gu)| *gu <= 0.0).count();
        let enough = failing as f64 >= settings.p0 * n as f64;
        let stalled = levels.len() >= 3 && {
            let b: Vec<f64> = levels[levels.len() - 3..].iter().map(|l| l.threshold).collect();
            (b[0] - b[1]) < STALL_FALL * b[1].abs() && (b[1] - b[2]) < STALL_FALL * b[2].abs()
        };
        if enough || stalled || levels.len() == settings.max_levels {
            let p = failing as f64 / n as f64;
            let gamma = gamma_at(0.0);
            let d2 = if p > 0.0 {
                (1.0 - p) / (p * n as f64) * (1.0 + gamma)
            } else {
                f64::INFINITY
            };
            cov2 += d2;
            product *= p;
            levels.push(Level {
                threshold: 0.0,
                probability: p,
                cov: d2.sqrt(),
                gamma,
                samples,
            });
            let cov = cov2.sqrt();
            let cov_upper = levels.iter().map(|l| l.cov).sum::<f64>();
            let cov_interval = (cov * cov_upper).sqrt();
            let (probability, interval, upper_bound) = if failing == 0 {
                let level0 = &levels[0].samples;
                let k = level0.iter().filter(|(_, gu)| *gu <= 0.0).count() as u64;
                let bound = super::clopper_pearson_upper(k, level0.len() as u64, settings.confidence);
                (f64::NAN, (f64::NAN, f64::NAN), Some(bound))
            } else {
                let interval = log_normal_interval(product, cov_interval, settings.confidence);
                (product, interval, None)
            };
            return Ok(SubsetResult {
                probability,
                cov,
                cov_upper,
                cov_interval,
                interval,
                evaluations,
                converged: enough,
                stalled: stalled && !enough,
                upper_bound,
                levels,
            });
        }
        // The n p0 smallest g are the seeds; the threshold lies between them and the rest.
        // A NaN g (a point with no flight) ranks after every number, whatever its sign bit.
        let key = |i: usize| {
            if samples[i].1.is_nan() {
                f64::INFINITY
            } else {
                samples[i].1
            }
        };
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| key(a).total_cmp(&key(b)).then(a.cmp(&b)));
        let threshold = 0.5 * (key(order[chains - 1]) + key(order[chains]));
        let gamma = gamma_at(threshold);
        let d2 = (1.0 - settings.p0) / (settings.p0 * n as f64) * (1.0 + gamma);
        cov2 += d2;
        product *= settings.p0;
        let level = levels.len() as u64 + 1;
        log::info!(
            "subset simulation: level {level}, threshold {threshold:.4}, P(g <= threshold) = {:.3e}, {evaluations} evaluations",
            product
        );
        let seeds: Vec<Point> = order[..chains].iter().map(|&i| samples[i].clone()).collect();
        levels.push(Level {
            threshold,
            probability: settings.p0,
            cov: d2.sqrt(),
            gamma,
            samples,
        });
        let (grown, e) = grow_chains(&g, &seeds, steps, threshold, settings.proposal_sd, |c| {
            stream(seed, level, c as u64)
        });
        evaluations += e;
        samples = grown;
    }
}

/// `g` at `points`, checked to give one value per point.
fn evaluate<G: Fn(&[Vec<f64>]) -> Vec<f64>>(g: &G, points: &[Vec<f64>]) -> Vec<f64> {
    let values = g(points);
    assert_eq!(values.len(), points.len(), "g gives one value per point");
    values
}

/// One chain of `steps` states from each seed by the modified Metropolis algorithm, restricted to
/// g <= threshold, stored one chain after another, and the evaluations of g they took (a
/// candidate equal to its state needs none). Chain c draws only from its own stream `rng(c)`, so
/// advancing all chains a step at a time (one call of `g` per step) gives each chain the states
/// it would have on its own.
fn grow_chains<G: Fn(&[Vec<f64>]) -> Vec<f64>>(
    g: &G,
    seeds: &[Point],
    steps: usize,
    threshold: f64,
    sd: f64,
    rng: impl Fn(usize) -> ChaCha8Rng,
) -> (Vec<Point>, u64) {
    let mut rngs: Vec<ChaCha8Rng> = (0..seeds.len()).map(rng).collect();
    let mut chains: Vec<Vec<Point>> = seeds
        .iter()
        .map(|s| {
            let mut chain = Vec::with_capacity(steps);
            chain.push(s.clone());
            chain
        })
        .collect();
    let mut evaluations = 0;
    for _ in 1..steps {
        let candidates: Vec<Vec<f64>> = chains
            .iter()
            .zip(&mut rngs)
            .map(|(chain, rng)| propose(&chain.last().expect("a state").0, sd, rng))
            .collect();
        let moved: Vec<usize> = (0..chains.len())
            .filter(|&c| candidates[c] != chains[c].last().expect("a state").0)
            .collect();
        let points: Vec<Vec<f64>> = moved.iter().map(|&c| candidates[c].clone()).collect();
        let values = evaluate(g, &points);
        evaluations += points.len() as u64;
        let mut next: Vec<Option<Point>> = vec![None; chains.len()];
        for ((&c, candidate), gc) in moved.iter().zip(points).zip(values) {
            if gc <= threshold {
                next[c] = Some((candidate, gc));
            }
        }
        for (chain, next) in chains.iter_mut().zip(next) {
            let state = next.unwrap_or_else(|| chain.last().expect("a state").clone());
            chain.push(state);
        }
    }
    (chains.into_iter().flatten().collect(), evaluations)
}

/// The modified Metropolis candidate from `state`: each coordinate moves to u + sd Z with
/// probability min(1, phi(xi) / phi(u)), else stays.
fn propose(state: &[f64], sd: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    state
        .iter()
        .map(|&u| {
            let xi = u + sd * rng.sample::<f64, _>(StandardNormal);
            // phi(xi) / phi(u) = exp((u^2 - xi^2) / 2)
            let accept = ((u * u - xi * xi) / 2.0).exp().min(1.0);
            if rng.random::<f64>() < accept { xi } else { u }
        })
        .collect()
}

/// gamma_j of Au and Beck's eq. 27: 2 sum_k (1 - k / Ns) rho(k), rho the autocorrelation of the
/// indicator g <= b along the chains (each `steps` long, stored one after another).
fn level_gamma(samples: &[Point], steps: usize, b: f64) -> f64 {
    let ind: Vec<f64> = samples.iter().map(|(_, gu)| if *gu <= b { 1.0 } else { 0.0 }).collect();
    let n = ind.len();
    let p = ind.iter().sum::<f64>() / n as f64;
    let r0 = p * (1.0 - p);
    if r0 <= 0.0 {
        return 0.0;
    }
    let chains = n / steps;
    let mut gamma = 0.0;
    for k in 1..steps {
        let mut acc = 0.0;
        for c in 0..chains {
            let base = c * steps;
            for i in 0..steps - k {
                acc += ind[base + i] * ind[base + i + k];
            }
        }
        let rk = acc / (n - k * chains) as f64 - p * p;
        gamma += 2.0 * (1.0 - k as f64 / steps as f64) * rk / r0;
    }
    gamma.max(0.0)
}

/// P exp(-+ z sigma), sigma^2 = ln(1 + cov^2): the interval of a log-normal estimate with that
/// coefficient of variation.
pub fn log_normal_interval(p: f64, cov: f64, confidence: f64) -> (f64, f64) {
    if p.is_nan() || p <= 0.0 || !cov.is_finite() {
        return (0.0, 1.0);
    }
    let z = crate::stats::normal_quantile(0.5 + confidence / 2.0);
    let sigma = (1.0 + cov * cov).ln().sqrt();
    ((p * (-z * sigma).exp()).max(0.0), (p * (z * sigma).exp()).min(1.0))
}
