//! Variance-based (Sobol') sensitivity indices by pick-freeze (docs/analysis.md): base matrices A
//! and B of N rows and k coordinates, two independent Owen scramblings of the same Sobol'
//! sequence (splitting one sequence of 2k dimensions into A and B, as is also done, left two of
//! the G function's 95% intervals covering in only 90% of scramblings), and for each group i of coordinates the matrix A_B^(i), A with group i's columns taken from
//! B. From the responses f(A), f(B) and f(A_B^(i)):
//!
//! - first-order S_i = mean(f(B) (f(A_B^(i)) - f(A))) / V (Saltelli et al. 2010, eq. (b) of
//!   table 2), total S_Ti = mean((f(A) - f(A_B^(i)))^2) / (2 V) (Jansen 1999), with V the
//!   variance of f(A) and f(B) together; the responses are first centred and scaled by the mean and
//!   standard deviation of all N(k + 2) of them, as SALib does (the indices do not change in
//!   theory, and centring removes the bias the product in S_i has when the mean is far from 0);
//! - 95% intervals by the percentile bootstrap over the N rows: resample r draws its rows from the
//!   stream of (seed, r), every index of a response on the same resamples.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::SettingError;
use crate::numerics::splitmix64;

/// Largest N: the points of `sobol_burley` (2^16 per sequence).
pub const MAX_ROWS: usize = 1 << 16;
/// Most coordinates of the base matrices: the dimensions of `sobol_burley`.
pub const MAX_COORDINATES: usize = 256;
/// Fewest events (and non-events) an indicator response needs among the 2N flights of A and B:
/// with fewer its variance, which the indices divide by, rests on a handful of flights, and the
/// bootstrap cannot say how uncertain that is.
pub const MIN_EVENTS: usize = 10;

/// Fewest and most bootstrap resamples.
pub const BOOTSTRAP_RANGE: (usize, usize) = (100, 100_000);

/// Checks a design's size: N a power of two from 4 to [`MAX_ROWS`] (Sobol' points are balanced
/// for powers of two), and the bootstrap's resamples. The coordinates (1 to [`MAX_COORDINATES`])
/// are the caller's to check: they are not a setting but the campaign's.
pub fn check(rows: usize, bootstrap: usize) -> Result<(), SettingError> {
    if !rows.is_power_of_two() || !(4..=MAX_ROWS).contains(&rows) {
        return Err(SettingError::new(
            "samples",
            rows,
            format!("a power of two from 4 to {MAX_ROWS} (the rows N of the base matrices A and B)"),
        ));
    }
    let (lo, hi) = BOOTSTRAP_RANGE;
    if !(lo..=hi).contains(&bootstrap) {
        return Err(SettingError::new(
            "bootstrap",
            bootstrap,
            format!("{lo} to {hi} resamples"),
        ));
    }
    Ok(())
}

/// Which matrix a point of the design belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Block {
    A,
    B,
    /// A with group `i`'s columns from B.
    AB(usize),
}

impl Block {
    /// The blocks of one row in the order SALib lays them out: A, A_B^(1), ..., A_B^(g), B.
    pub fn of_row(groups: usize) -> Vec<Block> {
        std::iter::once(Block::A)
            .chain((0..groups).map(Block::AB))
            .chain(std::iter::once(Block::B))
            .collect()
    }
}

/// Row `row` of the base matrices A and B (each `k` coordinates in (0, 1)): point `row` of two
/// scramblings of the Sobol' sequence, both keyed by `seed`.
pub fn base_row(row: usize, k: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let scramble = |matrix: u64| (splitmix64(seed ^ 0x534f_424f_4c00_0000 ^ matrix) >> 32) as u32;
    let (sa, sb) = (scramble(0), scramble(1));
    // f32 grid values k / 2^24 that can be 0: the half-cell offset keeps them inside (0, 1).
    let at = |d: usize, s: u32| sobol_burley::sample(row as u32, d as u32, s) as f64 + 0.5 / (1u64 << 24) as f64;
    ((0..k).map(|d| at(d, sa)).collect(), (0..k).map(|d| at(d, sb)).collect())
}

/// The point of `block` in a row with base rows `a` and `b`: group `i`'s columns from B in
/// A_B^(i).
pub fn point(a: &[f64], b: &[f64], block: Block, groups: &[Vec<usize>]) -> Vec<f64> {
    match block {
        Block::A => a.to_vec(),
        Block::B => b.to_vec(),
        Block::AB(i) => {
            let mut p = a.to_vec();
            for &c in &groups[i] {
                p[c] = b[c];
            }
            p
        }
    }
}

/// One response over a design: f(A), f(B) and each f(A_B^(i)), N values each.
#[derive(Debug, Clone, PartialEq)]
pub struct PickFreeze {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub ab: Vec<Vec<f64>>,
}

impl PickFreeze {
    /// From the responses laid out as [`Block::of_row`] row after row (SALib's `Y`).
    pub fn from_rows(y: &[f64], groups: usize) -> Self {
        let step = groups + 2;
        assert_eq!(y.len() % step, 0, "whole rows of A, the A_B and B");
        let column = |j: usize| y.iter().skip(j).step_by(step).copied().collect::<Vec<f64>>();
        PickFreeze {
            a: column(0),
            b: column(step - 1),
            ab: (1..=groups).map(column).collect(),
        }
    }

    pub fn rows(&self) -> usize {
        self.a.len()
    }
}

/// The indices of one response.
#[derive(Debug, Clone, PartialEq)]
pub struct Indices {
    /// First-order index of each group.
    pub s1: Vec<f64>,
    pub s1_interval: Vec<(f64, f64)>,
    /// Total index of each group.
    pub st: Vec<f64>,
    pub st_interval: Vec<(f64, f64)>,
    /// Sum of the first-order indices (1 minus it: the share of interactions) and its interval.
    pub s1_sum: f64,
    pub s1_sum_interval: (f64, f64),
    /// Mean and variance of the response over A and B.
    pub mean: f64,
    pub variance: f64,
}

/// Why a response has no indices.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoIndices {
    #[error("the response is the same on every row (variance 0): no input explains any of it")]
    Constant,
    #[error("{0} of the values are not finite numbers")]
    NotFinite(usize),
    /// An indicator with fewer than [`MIN_EVENTS`] events or non-events among A and B.
    #[error(
        "{events} of the {flights} flights of A and B are events: too few to apportion (at least {MIN_EVENTS} of each needed)"
    )]
    TooFewEvents { events: usize, flights: usize },
}

/// Settings of the intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bootstrap {
    pub resamples: usize,
    pub confidence: f64,
    pub seed: u64,
}

/// S1 and ST for the rows `rows` (with repeats) of normalised responses; NaN when the rows' A and
/// B hold one value (no variance to apportion).
fn estimate(y: &PickFreeze, rows: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let g = y.ab.len();
    let n = rows.len() as f64;
    let m = rows.iter().map(|&r| y.a[r] + y.b[r]).sum::<f64>() / (2.0 * n);
    let var = rows
        .iter()
        .map(|&r| (y.a[r] - m) * (y.a[r] - m) + (y.b[r] - m) * (y.b[r] - m))
        .sum::<f64>()
        / (2.0 * n);
    // The responses have unit variance over the design: a resample whose A and B hold one value
    // has a variance of rounding error, not 0.
    if var <= 1e-12 {
        return (vec![f64::NAN; g], vec![f64::NAN; g]);
    }
    let s1 = (0..g)
        .map(|i| rows.iter().map(|&r| y.b[r] * (y.ab[i][r] - y.a[r])).sum::<f64>() / n / var)
        .collect();
    let st = (0..g)
        .map(|i| {
            0.5 * rows
                .iter()
                .map(|&r| (y.a[r] - y.ab[i][r]) * (y.a[r] - y.ab[i][r]))
                .sum::<f64>()
                / n
                / var
        })
        .collect();
    (s1, st)
}

/// The variance of A and B together, computed as NumPy's `np.var` (mean first, then the mean
/// square deviation).
fn variance(a: &[f64], b: &[f64]) -> f64 {
    let n = (a.len() + b.len()) as f64;
    let m = a.iter().chain(b).sum::<f64>() / n;
    a.iter().chain(b).map(|v| (v - m) * (v - m)).sum::<f64>() / n
}

/// The indices of every group for one response, with bootstrap intervals.
pub fn indices(y: &PickFreeze, bootstrap: Bootstrap) -> Result<Indices, NoIndices> {
    let all = || y.a.iter().chain(&y.b).chain(y.ab.iter().flatten());
    let bad = all().filter(|v| !v.is_finite()).count();
    if bad > 0 {
        return Err(NoIndices::NotFinite(bad));
    }
    let (mean, variance_ab) = (
        y.a.iter().chain(&y.b).sum::<f64>() / (2 * y.rows()) as f64,
        variance(&y.a, &y.b),
    );
    // A response that takes one value on A and B explains nothing (and 0/0 on the A_B).
    let lo = y.a.iter().chain(&y.b).copied().fold(f64::INFINITY, f64::min);
    let hi = y.a.iter().chain(&y.b).copied().fold(f64::NEG_INFINITY, f64::max);
    if hi - lo <= 1e-12 * hi.abs().max(lo.abs()) {
        return Err(NoIndices::Constant);
    }
    let count = all().count() as f64;
    let m = all().sum::<f64>() / count;
    let sd = (all().map(|v| (v - m) * (v - m)).sum::<f64>() / count).sqrt();
    let scale = |v: &Vec<f64>| v.iter().map(|x| (x - m) / sd).collect::<Vec<f64>>();
    let z = PickFreeze {
        a: scale(&y.a),
        b: scale(&y.b),
        ab: y.ab.iter().map(scale).collect(),
    };
    let n = z.rows();
    let g = z.ab.len();
    let (s1, st) = estimate(&z, &(0..n).collect::<Vec<usize>>());
    let resampled: Vec<(Vec<f64>, Vec<f64>)> = (0..bootstrap.resamples)
        .into_par_iter()
        .map(|r| {
            let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(bootstrap.seed ^ splitmix64(r as u64)));
            let rows: Vec<usize> = (0..n).map(|_| rng.random_range(0..n)).collect();
            estimate(&z, &rows)
        })
        .collect();
    let interval = |values: Vec<f64>| percentile_interval(values, bootstrap.confidence);
    let s1_interval = (0..g)
        .map(|i| interval(resampled.iter().map(|r| r.0[i]).collect()))
        .collect();
    let st_interval = (0..g)
        .map(|i| interval(resampled.iter().map(|r| r.1[i]).collect()))
        .collect();
    let s1_sum_interval = interval(resampled.iter().map(|r| r.0.iter().sum()).collect());
    Ok(Indices {
        s1_sum: s1.iter().sum(),
        s1,
        s1_interval,
        st,
        st_interval,
        s1_sum_interval,
        mean,
        variance: variance_ab,
    })
}

/// The indices of an indicator response (1 for an event, 0 otherwise), when A and B hold at least
/// [`MIN_EVENTS`] events and as many non-events.
pub fn indicator_indices(y: &PickFreeze, bootstrap: Bootstrap) -> Result<Indices, NoIndices> {
    let flights = 2 * y.rows();
    let events = y.a.iter().chain(&y.b).filter(|&&v| v == 1.0).count();
    let finite = y.a.iter().chain(&y.b).all(|v| v.is_finite());
    if finite && events > 0 && events < flights && (events < MIN_EVENTS || flights - events < MIN_EVENTS) {
        return Err(NoIndices::TooFewEvents { events, flights });
    }
    indices(y, bootstrap)
}

/// The central `confidence` interval of bootstrap estimates. A resample whose A and B hold one
/// value gives NaN and is left out; when more than 1% of them do, the interval is unknown (NaN):
/// leaving them out would narrow it. (With the `MIN_EVENTS` a caller requires of an indicator,
/// on m >= 5 distinct rows, such a resample has a probability of about e^-m.)
fn percentile_interval(mut values: Vec<f64>, confidence: f64) -> (f64, f64) {
    let all = values.len();
    values.retain(|v| v.is_finite());
    if values.is_empty() || 100 * (all - values.len()) > all {
        return (f64::NAN, f64::NAN);
    }
    values.sort_by(f64::total_cmp);
    let alpha = 1.0 - confidence;
    (
        super::quantile_sorted(&values, alpha / 2.0),
        super::quantile_sorted(&values, 1.0 - alpha / 2.0),
    )
}

/// Test functions with known indices.
pub mod analytic {
    use std::f64::consts::PI;

    /// The Ishigami function on u in (0, 1)^3 (x = pi (2u - 1)).
    pub fn ishigami(u: &[f64], a: f64, b: f64) -> f64 {
        let x: Vec<f64> = u.iter().map(|u| PI * (2.0 * u - 1.0)).collect();
        x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
    }

    /// Its first-order and total indices (Ishigami and Homma 1990; Sobol' and Levitan 1999).
    pub fn ishigami_indices(a: f64, b: f64) -> ([f64; 3], [f64; 3]) {
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
        let v = v1 + v2 + v13;
        ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
    }

    /// The Sobol' G function.
    pub fn g_function(u: &[f64], a: &[f64]) -> f64 {
        u.iter()
            .zip(a)
            .map(|(u, a)| ((4.0 * u - 2.0).abs() + a) / (1.0 + a))
            .product()
    }

    /// Its first-order and total indices.
    pub fn g_indices(a: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let vi: Vec<f64> = a.iter().map(|a| 1.0 / (3.0 * (1.0 + a).powi(2))).collect();
        let v = vi.iter().map(|v| 1.0 + v).product::<f64>() - 1.0;
        let s1 = vi.iter().map(|v_i| v_i / v).collect();
        let st = (0..a.len())
            .map(|i| {
                let others: f64 = (0..a.len()).filter(|&j| j != i).map(|j| 1.0 + vi[j]).product();
                vi[i] * others / v
            })
            .collect();
        (s1, st)
    }
}

#[cfg(test)]
mod tests {
    use super::analytic::*;
    use super::*;

    /// The responses of `f` over the design of N rows, `k` coordinates and one group each.
    fn responses(f: &dyn Fn(&[f64]) -> f64, n: usize, k: usize, seed: u64) -> PickFreeze {
        let groups: Vec<Vec<usize>> = (0..k).map(|i| vec![i]).collect();
        let mut y = Vec::new();
        for row in 0..n {
            let (a, b) = base_row(row, k, seed);
            for block in Block::of_row(k) {
                y.push(f(&point(&a, &b, block, &groups)));
            }
        }
        PickFreeze::from_rows(&y, k)
    }

    const BOOT: Bootstrap = Bootstrap {
        resamples: 1000,
        confidence: 0.95,
        seed: 7,
    };

    const G_A: [f64; 8] = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0];

    #[test]
    fn ishigami_indices_are_the_published_values() {
        let (s1, st) = ishigami_indices(7.0, 0.1);
        for (got, want) in s1.iter().chain(&st).zip([0.3139, 0.4424, 0.0, 0.5576, 0.4424, 0.2437]) {
            assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        }
    }

    #[test]
    fn estimates_at_n_2_14_are_within_0_01_of_the_analytic_indices() {
        let f = |u: &[f64]| ishigami(u, 7.0, 0.1);
        let got = indices(&responses(&f, 1 << 14, 3, 1), BOOT).unwrap();
        let (s1, st) = ishigami_indices(7.0, 0.1);
        for i in 0..3 {
            assert!(
                (got.s1[i] - s1[i]).abs() < 0.01,
                "Ishigami S1_{i}: {} vs {}",
                got.s1[i],
                s1[i]
            );
            assert!(
                (got.st[i] - st[i]).abs() < 0.01,
                "Ishigami ST_{i}: {} vs {}",
                got.st[i],
                st[i]
            );
        }
        let f = |u: &[f64]| g_function(u, &G_A);
        let got = indices(&responses(&f, 1 << 14, 8, 1), BOOT).unwrap();
        let (s1, st) = g_indices(&G_A);
        for i in 0..8 {
            assert!((got.s1[i] - s1[i]).abs() < 0.01, "G S1_{i}: {} vs {}", got.s1[i], s1[i]);
            assert!((got.st[i] - st[i]).abs() < 0.01, "G ST_{i}: {} vs {}", got.st[i], st[i]);
        }
    }

    /// Over 200 independent scramblings at N = 2^10, each 95% interval covers the true index in at
    /// least 93% of them (the least coverage over the indices is asserted).
    #[test]
    fn the_intervals_cover_the_truth() {
        type Case = (
            &'static str,
            usize,
            Box<dyn Fn(&[f64]) -> f64 + Sync>,
            (Vec<f64>, Vec<f64>),
        );
        let cases: [Case; 2] = [
            ("Ishigami", 3, Box::new(|u: &[f64]| ishigami(u, 7.0, 0.1)), {
                let (a, b) = ishigami_indices(7.0, 0.1);
                (a.to_vec(), b.to_vec())
            }),
            ("G", 8, Box::new(|u: &[f64]| g_function(u, &G_A)), g_indices(&G_A)),
        ];
        let mut least = usize::MAX;
        for (name, k, f, (s1, st)) in &cases {
            let reps = 200;
            let covered: Vec<(Vec<bool>, Vec<bool>)> = (0..reps)
                .into_par_iter()
                .map(|rep| {
                    let y = responses(f.as_ref(), 1 << 10, *k, 1000 + rep);
                    let got = indices(&y, Bootstrap { seed: rep, ..BOOT }).unwrap();
                    let inside = |(lo, hi): (f64, f64), v: f64| lo <= v && v <= hi;
                    (
                        (0..*k).map(|i| inside(got.s1_interval[i], s1[i])).collect(),
                        (0..*k).map(|i| inside(got.st_interval[i], st[i])).collect(),
                    )
                })
                .collect();
            for i in 0..*k {
                for (what, pick) in [("S1", 0), ("ST", 1)] {
                    let n = covered
                        .iter()
                        .filter(|c| if pick == 0 { c.0[i] } else { c.1[i] })
                        .count();
                    least = least.min(n);
                    assert!(
                        n as f64 >= 0.93 * reps as f64,
                        "{name} {what}_{i}: covered in {n} of {reps}"
                    );
                }
            }
        }
        eprintln!("least coverage of a 95% interval over Ishigami's 3 and G's 8 indices: {least} of 200");
    }

    #[test]
    fn the_estimate_is_the_same_on_any_thread_count() {
        let f = |u: &[f64]| ishigami(u, 7.0, 0.1);
        let y = responses(&f, 256, 3, 3);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        assert_eq!(one.install(|| indices(&y, BOOT)), three.install(|| indices(&y, BOOT)));
    }

    #[test]
    fn a_constant_or_undefined_response_has_no_indices() {
        let y = PickFreeze {
            a: vec![1.0; 8],
            b: vec![1.0; 8],
            ab: vec![vec![1.0; 8]],
        };
        assert_eq!(indices(&y, BOOT), Err(NoIndices::Constant));
        let mut z = y.clone();
        z.ab[0][3] = f64::NAN;
        assert_eq!(indices(&z, BOOT), Err(NoIndices::NotFinite(1)));
        // Three events among 16 flights of A and B: too few.
        let mut rare = y.clone();
        (rare.a[0], rare.b[1], rare.b[5]) = (0.0, 0.0, 0.0);
        assert_eq!(
            indicator_indices(&rare, BOOT),
            Err(NoIndices::TooFewEvents {
                events: 13,
                flights: 16
            })
        );
    }

    #[test]
    fn a_group_moves_its_columns_together() {
        let groups = vec![vec![0, 2], vec![1]];
        let (a, b) = ([0.1, 0.2, 0.3], [0.7, 0.8, 0.9]);
        assert_eq!(point(&a, &b, Block::AB(0), &groups), vec![0.7, 0.2, 0.9]);
        assert_eq!(point(&a, &b, Block::AB(1), &groups), vec![0.1, 0.8, 0.3]);
        assert_eq!(Block::of_row(2), vec![Block::A, Block::AB(0), Block::AB(1), Block::B]);
        assert!(check(1000, 1000).is_err() && check(1024, 1000).is_ok() && check(1024, 10).is_err());
    }
}
