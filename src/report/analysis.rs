//! Every statistic a campaign report shows, computed in one place from the campaign's Parquet
//! files (no simulation): ECDFs, paired scatters, box-plot quantiles, parameter sweeps and binned
//! divergence rates, partial rank correlation coefficients, the failure map, envelopes, running
//! estimates and the worst samples. Plot and HTML code only draw what this produces.

use std::path::Path;

use nalgebra::DMatrix;
use statrs::distribution::{ContinuousCDF, StudentsT};

use crate::results::files::OutputError;
use crate::results::table::SampleTable;
use crate::simulation::envelope::{self, Envelope, TIME_POINTS};
use crate::simulation::metrics::Metric;
use crate::simulation::metrics::Outcome;
use crate::stats;

/// A response of the sensitivity analysis: divergence (the 0/1 outcome over flown runs) or a
/// metric over completed runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Response {
    Diverged,
    /// The robustness margin over flown runs: defined for every run, diverged ones included, and
    /// falling continuously towards failure (`docs/analysis.md`).
    Margin,
    Metric(Metric),
}

impl Response {
    /// Its name in tables: `diverged` or the metric's column.
    pub fn name(self) -> &'static str {
        match self {
            Response::Diverged => "diverged",
            Response::Margin => "margin",
            Response::Metric(m) => m.column(),
        }
    }
}

/// The responses the sensitivity analysis covers.
pub const SENSITIVITY_RESPONSES: [Response; 8] = [
    Response::Diverged,
    Response::Margin,
    Response::Metric(Metric::RmseZ),
    Response::Metric(Metric::RmsePhi),
    Response::Metric(Metric::RmseTheta),
    Response::Metric(Metric::RmsePsi),
    Response::Metric(Metric::FinalWindowErrorMax),
    Response::Metric(Metric::SaturationFraction),
];

/// At most this many samples (the first ones) enter scatter plots and the rank correlations, so a
/// report of a huge campaign stays light; distributions, rates and running estimates use all.
pub const ANALYSIS_SAMPLE_CAP: usize = 20_000;

/// Empirical CDF of values, thinned to at most `points`: F(x) is the share of all values <= x,
/// so +inf values (diverged runs counted as worst) leave the curve below 1, at the share that
/// completed.
pub fn ecdf(values: impl Iterator<Item = f64>, points: usize) -> Vec<(f64, f64)> {
    let mut v: Vec<f64> = values.filter(|x| !x.is_nan()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let finite = v.iter().take_while(|x| x.is_finite()).count();
    if finite == 0 {
        return Vec::new();
    }
    let step = (finite / points.max(1)).max(1);
    let mut out: Vec<(f64, f64)> = (0..finite)
        .step_by(step)
        .map(|i| (v[i], (i + 1) as f64 / n as f64))
        .collect();
    let top = finite as f64 / n as f64;
    if out.last().map(|p| p.1) != Some(top) {
        out.push((v[finite - 1], top));
    }
    out
}

/// An axis range that keeps the bulk of the values readable: the range of the finite values, or,
/// where a few outliers would squash the rest into a corner, the 1st to 99th percentile with a
/// margin (what lies beyond is drawn on the edge).
pub fn robust_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let (min, max) = (v[0], v[v.len() - 1]);
    let (p1, p99) = (stats::quantile_sorted(&v, 0.01), stats::quantile_sorted(&v, 0.99));
    let bulk = (p99 - p1).max(1e-12 * p99.abs().max(1.0));
    let lo = if p1 - min > 0.25 * bulk { p1 - 0.1 * bulk } else { min };
    let hi = if max - p99 > 0.25 * bulk { p99 + 0.1 * bulk } else { max };
    Some((lo, hi))
}

/// Partial rank correlation coefficients of each parameter with a response, with the p-value of
/// the usual t test (n - 2 - k degrees of freedom, k = other parameters). Ranks are average ranks;
/// the PRCC of parameter j is -P_jy / sqrt(P_jj P_yy) with P the inverse of the rank correlation
/// matrix of (parameters, response). Parameters or responses without variation give NaN.
pub fn prcc(parameters: &[Vec<f64>], response: &[f64]) -> Vec<(f64, f64)> {
    let k = parameters.len();
    let n = response.len();
    if k == 0 || n < k + 3 {
        return vec![(f64::NAN, f64::NAN); k];
    }
    let mut cols: Vec<Vec<f64>> = parameters.iter().map(|p| ranks(p)).collect();
    cols.push(ranks(response));
    let m = k + 1;
    let mut z = DMatrix::<f64>::zeros(n, m);
    for (j, c) in cols.iter().enumerate() {
        let mean = c.iter().sum::<f64>() / n as f64;
        let sd = (c.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        if sd == 0.0 {
            return vec![(f64::NAN, f64::NAN); k];
        }
        for (i, x) in c.iter().enumerate() {
            z[(i, j)] = (x - mean) / sd;
        }
    }
    let corr = z.transpose() * &z / n as f64;
    let Some(p) = corr.try_inverse() else {
        return vec![(f64::NAN, f64::NAN); k];
    };
    let df = (n - 2 - (k - 1)) as f64;
    let t_dist = StudentsT::new(0.0, 1.0, df).ok();
    (0..k)
        .map(|j| {
            let r = (-p[(j, k)] / (p[(j, j)] * p[(k, k)]).sqrt()).clamp(-1.0, 1.0);
            let t = r * (df / (1.0 - r * r).max(1e-300)).sqrt();
            let pv = t_dist.as_ref().map(|d| 2.0 * d.sf(t.abs())).unwrap_or(f64::NAN);
            (r, pv)
        })
        .collect()
}

/// Average ranks (1-based) of values; ties share their mean rank.
pub fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for &t in &idx[i..=j] {
            r[t] = rank;
        }
        i = j + 1;
    }
    r
}

/// One sensitivity result.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    pub controller: String,
    pub response: Response,
    pub parameter: String,
    pub prcc: f64,
    pub p_value: f64,
    pub n: usize,
}

/// Fewest residual degrees of freedom (n - 1 - k) a partial rank correlation is computed with.
pub const MIN_PRCC_DF: usize = 20;

/// Divergences (and completions) needed before the report attributes divergence to
/// parameters: a rank correlation with a handful of events says little, whatever its p-value.
pub const MIN_ATTRIBUTED_EVENTS: usize = 10;

/// Whether `diverged` of `flown` runs are enough, on both sides, to attribute divergence.
pub fn divergence_attributable(diverged: usize, flown: usize) -> bool {
    diverged.min(flown - diverged) >= MIN_ATTRIBUTED_EVENTS
}

/// Runs needed for the PRCCs of `k` parameters.
pub fn prcc_min_runs(k: usize) -> usize {
    k + 1 + MIN_PRCC_DF
}

/// PRCCs of every varying parameter on every sensitivity response, per controller: divergence
/// over flown runs, each metric over completed runs; NaN where there are fewer than
/// [`prcc_min_runs`] of them.
pub fn sensitivity(table: &SampleTable) -> Vec<Sensitivity> {
    let mut out = Vec::new();
    for (c, name) in table.controllers.iter().enumerate() {
        for response_kind in SENSITIVITY_RESPONSES {
            let rows: Vec<usize> = match response_kind {
                Response::Diverged => table.flown_rows(c).collect(),
                Response::Margin => table.flown_rows(c).filter(|&i| table.margin[i].is_finite()).collect(),
                Response::Metric(m) => table
                    .rows(c)
                    .filter(|&i| table.outcome[i].is_completed() && table.metric(m)[i].is_finite())
                    .collect(),
            };
            let response: Vec<f64> = rows
                .iter()
                .map(|&i| match response_kind {
                    Response::Diverged => (table.outcome[i].is_diverged()) as u8 as f64,
                    Response::Margin => table.margin[i],
                    Response::Metric(m) => table.metric(m)[i],
                })
                .collect();
            let params: Vec<Vec<f64>> = table
                .parameters
                .iter()
                .map(|(_, v)| rows.iter().map(|&i| v[i]).collect())
                .collect();
            // Too few runs for the degrees of freedom: no coefficient, and the report says why.
            let results = if rows.len() >= prcc_min_runs(params.len()) {
                prcc(&params, &response)
            } else {
                vec![(f64::NAN, f64::NAN); params.len()]
            };
            for ((pname, _), (r, p)) in table.parameters.iter().zip(results) {
                out.push(Sensitivity {
                    controller: name.clone(),
                    response: response_kind,
                    parameter: pname.clone(),
                    prcc: r,
                    p_value: p,
                    n: rows.len(),
                });
            }
        }
    }
    out
}

/// The parameters that drive `metric` for a controller: |PRCC| >= 0.1 and p < 0.01, strongest first.
pub fn drivers<'a>(sens: &'a [Sensitivity], controller: &str, response: Response) -> Vec<&'a Sensitivity> {
    let mut v: Vec<&Sensitivity> = sens
        .iter()
        .filter(|s| s.controller == controller && s.response == response && s.prcc.abs() >= 0.1 && s.p_value < 0.01)
        .collect();
    v.sort_by(|a, b| b.prcc.abs().total_cmp(&a.prcc.abs()));
    v
}

/// The axes of a controller's failure map: the two parameters with the largest rank correlation
/// with its margin (a response every flown run has, that falls continuously towards failure),
/// and whether both are significant drivers (|PRCC| >= 0.1, p < 0.01). None without two varying
/// parameters with a correlation.
pub fn failure_map_axes(sens: &[Sensitivity], controller: &str) -> Option<(String, String, bool)> {
    let mut v: Vec<&Sensitivity> = sens
        .iter()
        .filter(|s| s.controller == controller && s.response == Response::Margin && s.prcc.is_finite())
        .collect();
    v.sort_by(|a, b| {
        b.prcc
            .abs()
            .total_cmp(&a.prcc.abs())
            .then(a.parameter.cmp(&b.parameter))
    });
    let significant = |s: &Sensitivity| s.prcc.abs() >= 0.1 && s.p_value < 0.01;
    match v.as_slice() {
        [a, b, ..] => Some((
            a.parameter.clone(),
            b.parameter.clone(),
            significant(a) && significant(b),
        )),
        _ => None,
    }
}

/// Divergence rate of a controller in `bins` equal-count bins of a parameter: (bin centre,
/// rate, Clopper-Pearson low, high).
pub fn divergence_by_bin(table: &SampleTable, c: usize, param: &[f64], bins: usize) -> Vec<(f64, f64, f64, f64)> {
    let mut rows: Vec<usize> = table
        .rows(c)
        .filter(|&i| table.outcome[i].flown() && param[i].is_finite())
        .collect();
    rows.sort_by(|&a, &b| param[a].total_cmp(&param[b]));
    let n = rows.len();
    if n == 0 {
        return Vec::new();
    }
    let bins = bins.min(n);
    (0..bins)
        .map(|b| {
            let part = &rows[b * n / bins..(b + 1) * n / bins];
            let k = part.iter().filter(|&&i| table.outcome[i].is_diverged()).count() as u64;
            let centre = part.iter().map(|&i| param[i]).sum::<f64>() / part.len() as f64;
            let (lo, hi) = stats::clopper_pearson(k, part.len() as u64, crate::results::summary::CONFIDENCE);
            (centre, k as f64 / part.len() as f64, lo, hi)
        })
        .collect()
}

/// Running estimates over the first n samples (checkpoints spread over 1..N): the divergence
/// rate with its Clopper-Pearson interval, and the p95 of a metric over every flown run (a
/// diverged run counting as worst, +inf) with its order-statistic interval.
pub struct Convergence {
    pub divergence: Vec<(f64, f64, f64, f64)>,
    pub p95: Vec<(f64, f64, f64, f64)>,
}

pub fn convergence(table: &SampleTable, c: usize, metric: Metric, checkpoints: usize) -> Convergence {
    let rows = table.row_by_sample(c);
    let n = table.n_samples;
    let mut marks: Vec<usize> = (1..=checkpoints)
        .map(|i| ((i as f64 / checkpoints as f64) * n as f64).round() as usize)
        .filter(|m| *m >= 10)
        .collect();
    marks.dedup();
    let conf = crate::results::summary::CONFIDENCE;
    let mut divergence = Vec::new();
    let mut p95 = Vec::new();
    for &m in &marks {
        let prefix: Vec<usize> = rows[..m]
            .iter()
            .flatten()
            .copied()
            .filter(|&i| table.outcome[i].flown())
            .collect();
        let k = prefix.iter().filter(|&&i| table.outcome[i].is_diverged()).count() as u64;
        let flown = prefix.len() as u64;
        if flown > 0 {
            let (lo, hi) = stats::clopper_pearson(k, flown, conf);
            divergence.push((m as f64, k as f64 / flown as f64, lo, hi));
        }
        let mut v: Vec<f64> = prefix.iter().filter_map(|&i| table.value_or_worst(metric, i)).collect();
        v.sort_by(f64::total_cmp);
        if !v.is_empty() {
            let (lo, hi) = stats::quantile_interval(&v, 0.95, conf);
            p95.push((m as f64, stats::quantile_sorted(&v, 0.95), lo, hi));
        }
    }
    Convergence { divergence, p95 }
}

/// A sample worth a look.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WorstSample {
    pub controller: String,
    pub sample: u64,
    pub outcome: Outcome,
    pub final_window_error_max: f64,
    pub rmse_z_m: f64,
    pub rmse_phi_deg: f64,
}

/// The `k` worst samples of controller `c`: diverged ones first (earliest divergence first), then
/// the largest final-window tracking error.
pub fn worst_samples(table: &SampleTable, c: usize, k: usize) -> Vec<WorstSample> {
    let fw = table.metric(Metric::FinalWindowErrorMax);
    let mut rows: Vec<usize> = table.flown_rows(c).collect();
    rows.sort_by(|&a, &b| {
        let key = |i: usize| {
            if table.outcome[i].is_diverged() {
                (0, table.outcome[i].divergence_time_s().unwrap_or(f64::NAN))
            } else {
                (1, -fw[i])
            }
        };
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    rows.iter()
        .take(k)
        .map(|&i| WorstSample {
            controller: table.controllers[c].clone(),
            sample: table.sample[i] as u64,
            outcome: table.outcome[i],
            final_window_error_max: fw[i],
            rmse_z_m: table.metric(Metric::RmseZ)[i],
            rmse_phi_deg: table.metric(Metric::RmsePhi)[i],
        })
        .collect()
}

/// The `k` worst samples of every controller over the whole campaign (reads five columns).
pub fn worst_over_all(samples: &Path, controllers: &[String], k: usize) -> Result<Vec<Vec<WorstSample>>, OutputError> {
    let table = SampleTable::read(
        samples,
        controllers,
        usize::MAX / 8,
        &[Metric::FinalWindowErrorMax, Metric::RmseZ, Metric::RmsePhi],
        &[],
    )?;
    Ok((0..controllers.len()).map(|c| worst_samples(&table, c, k)).collect())
}

/// Percentile bands of one controller's outputs: per channel, (t, p5, p25, p50, p75, p95) of
/// y = y_c + error, and the number of samples flying.
pub fn envelope_bands(env: &Envelope, times: &[f64], commands: &[[f64; 4]]) -> Vec<Vec<(f64, [f64; 5])>> {
    (0..4)
        .map(|c| {
            (0..TIME_POINTS)
                .filter(|&t| times[t].is_finite() && env.total(t) > 0)
                .map(|t| {
                    let q = [0.05, 0.25, 0.5, 0.75, 0.95].map(|p| commands[t][c] + env.quantile(c, t, p));
                    (times[t], q)
                })
                .collect()
        })
        .collect()
}

/// Commands of a scenario at the envelope grid, in output units (m, deg).
pub fn envelope_commands(scenario: &crate::model::scenario::Scenario) -> Vec<[f64; 4]> {
    envelope::grid_steps(scenario)
        .iter()
        .map(|&k| {
            let y = scenario.command_at(k);
            [y[0], y[1].to_degrees(), y[2].to_degrees(), y[3].to_degrees()]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn average_ranks_with_ties() {
        assert_eq!(ranks(&[3.0, 1.0, 2.0, 2.0]), vec![4.0, 1.0, 2.5, 2.5]);
    }

    #[test]
    fn prcc_finds_a_monotone_driver_and_ignores_noise() {
        // y = exp(x1) + 0.1 x2 + noise-free: PRCC(x1) near 1, x3 (independent) near 0.
        let n = 500;
        let mut rng = 12345u64;
        let mut next = || {
            rng = crate::sampling::splitmix64(rng);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let x1: Vec<f64> = (0..n).map(|_| next()).collect();
        let x2: Vec<f64> = (0..n).map(|_| next()).collect();
        let x3: Vec<f64> = (0..n).map(|_| next()).collect();
        let y: Vec<f64> = (0..n).map(|i| (3.0 * x1[i]).exp() - 2.0 * x2[i]).collect();
        let r = prcc(&[x1, x2, x3], &y);
        assert!(r[0].0 > 0.9 && r[0].1 < 1e-10, "{:?}", r[0]);
        assert!(r[1].0 < -0.5, "{:?}", r[1]);
        assert!(r[2].0.abs() < 0.15 && r[2].1 > 0.001, "{:?}", r[2]);
    }

    #[test]
    fn ecdf_ends_at_one() {
        let e = ecdf([3.0, 1.0, 2.0, f64::NAN].into_iter(), 10);
        assert_eq!(e, vec![(1.0, 1.0 / 3.0), (2.0, 2.0 / 3.0), (3.0, 1.0)]);
    }
}
