//! Campaign statistics from `samples.parquet`, in one long table (`summary.parquet`) with a `kind`
//! column:
//!
//! - `distribution`: per controller and metric, over completed runs: n, mean, std, min, p50, p90,
//!   p95, p99, max, and p5, p25, p75 for box plots (linear-interpolation quantiles; polars group-by);
//! - `rate`: per controller, `divergence_rate` and `bounded_rate` over flown runs (invalid samples
//!   excluded) with two-sided 95% Clopper-Pearson intervals;
//! - `paired`: per controller against the baseline and metric, over samples both completed:
//!   `estimate` = fraction of samples where the controller's value is lower (better), with its
//!   Clopper-Pearson interval in `ci_low`/`ci_high`; `p50` = median paired difference
//!   (controller - baseline) with its distribution-free interval in `p50_ci_low`/`p50_ci_high`;
//!   and, for metric `divergence`, McNemar's exact test (`p_value`; `successes` = discordant pairs
//!   where only the baseline diverged, `n` = all discordant pairs).
//!
//! Columns are read from the Parquet file a few at a time, so memory grows by 8 bytes per row of
//! one column, never with the whole table.

use std::path::Path;

use polars::prelude::*;
use polars_io::SerReader;
use polars_io::parquet::read::ParquetReader;

use crate::metrics::METRIC_COLUMNS;
use crate::output::OutputError;
use crate::stats;

/// Confidence of every interval in the summary.
pub const CONFIDENCE: f64 = 0.95;

/// Metrics summarised as distributions (every metric column but `bounded`).
pub fn distribution_metrics() -> Vec<&'static str> {
    METRIC_COLUMNS.iter().copied().filter(|m| *m != "bounded").collect()
}

fn read_columns(path: &Path, columns: &[&str]) -> Result<DataFrame, OutputError> {
    let file = std::fs::File::open(path).map_err(|e| OutputError::io(path, e))?;
    ParquetReader::new(file)
        .with_columns(Some(columns.iter().map(|c| c.to_string()).collect()))
        .finish()
        .map_err(|e| OutputError::polars(path, e))
}

#[derive(Default)]
struct Rows {
    kind: Vec<&'static str>,
    controller: Vec<String>,
    baseline: Vec<Option<String>>,
    metric: Vec<String>,
    n: Vec<u64>,
    successes: Vec<Option<u64>>,
    stats: [Vec<Option<f64>>; 11],
    estimate: Vec<Option<f64>>,
    ci_low: Vec<Option<f64>>,
    ci_high: Vec<Option<f64>>,
    p50_ci: [Vec<Option<f64>>; 2],
    p_value: Vec<Option<f64>>,
}

const STAT_NAMES: [&str; 11] = [
    "mean", "std", "min", "p50", "p90", "p95", "p99", "max", "p5", "p25", "p75",
];

impl Rows {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        kind: &'static str,
        controller: &str,
        baseline: Option<&str>,
        metric: &str,
        n: u64,
        successes: Option<u64>,
        stats: [Option<f64>; 11],
        interval: (Option<f64>, Option<f64>, Option<f64>),
        p50_ci: [Option<f64>; 2],
        p_value: Option<f64>,
    ) {
        self.kind.push(kind);
        self.controller.push(controller.to_string());
        self.baseline.push(baseline.map(str::to_string));
        self.metric.push(metric.to_string());
        self.n.push(n);
        self.successes.push(successes);
        for (col, v) in self.stats.iter_mut().zip(stats) {
            col.push(v);
        }
        self.estimate.push(interval.0);
        self.ci_low.push(interval.1);
        self.ci_high.push(interval.2);
        for (col, v) in self.p50_ci.iter_mut().zip(p50_ci) {
            col.push(v);
        }
        self.p_value.push(p_value);
    }

    fn into_frame(self) -> PolarsResult<DataFrame> {
        let mut columns = vec![
            Column::new("kind".into(), self.kind),
            Column::new("controller".into(), self.controller),
            Column::new("baseline".into(), self.baseline),
            Column::new("metric".into(), self.metric),
            Column::new("n".into(), self.n),
            Column::new("successes".into(), self.successes),
        ];
        for (name, col) in STAT_NAMES.iter().zip(self.stats) {
            columns.push(Column::new((*name).into(), col));
        }
        columns.push(Column::new("estimate".into(), self.estimate));
        columns.push(Column::new("ci_low".into(), self.ci_low));
        columns.push(Column::new("ci_high".into(), self.ci_high));
        columns.push(Column::new("p50_ci_low".into(), self.p50_ci[0].clone()));
        columns.push(Column::new("p50_ci_high".into(), self.p50_ci[1].clone()));
        columns.push(Column::new("p_value".into(), self.p_value));
        DataFrame::new_infer_height(columns)
    }
}

fn f64s(df: &DataFrame, name: &str) -> PolarsResult<Vec<f64>> {
    Ok(df
        .column(name)?
        .cast(&DataType::Float64)?
        .f64()?
        .iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect())
}

fn strs(df: &DataFrame, name: &str) -> PolarsResult<Vec<String>> {
    Ok(df
        .column(name)?
        .str()?
        .iter()
        .map(|v| v.unwrap_or("").to_string())
        .collect())
}

/// Per-sample values of one controller's metric, indexed by sample (NaN where not completed).
fn by_sample(
    samples: &[u64],
    controllers: &[String],
    outcomes: &[String],
    values: &[f64],
    who: &str,
    n_samples: usize,
) -> Vec<f64> {
    let mut v = vec![f64::NAN; n_samples];
    for i in 0..samples.len() {
        if controllers[i] == who && outcomes[i] == "completed" {
            v[samples[i] as usize] = values[i];
        }
    }
    v
}

/// Computes the summary of a samples file; `controllers` in campaign order, `baseline` among them.
pub fn summarize(path: &Path, controllers: &[String], baseline: &str) -> Result<DataFrame, OutputError> {
    let perr = |e: PolarsError| OutputError::polars(path, e);
    let mut rows = Rows::default();
    let base = read_columns(path, &["sample", "controller", "outcome", "bounded"])?;
    let sample: Vec<u64> = base
        .column("sample")
        .map_err(perr)?
        .u64()
        .map_err(perr)?
        .iter()
        .map(|v| v.unwrap_or(0))
        .collect();
    let n_samples = sample.iter().max().map(|m| *m as usize + 1).unwrap_or(0);
    let ctrl = strs(&base, "controller").map_err(perr)?;
    let outcome = strs(&base, "outcome").map_err(perr)?;
    let bounded: Vec<bool> = base
        .column("bounded")
        .map_err(perr)?
        .bool()
        .map_err(perr)?
        .iter()
        .map(|v| v.unwrap_or(false))
        .collect();

    // Rates.
    for c in controllers {
        let mine = |i: &usize| ctrl[*i] == *c;
        let flown = (0..ctrl.len())
            .filter(mine)
            .filter(|&i| outcome[i] != "invalid")
            .count() as u64;
        let diverged = (0..ctrl.len())
            .filter(mine)
            .filter(|&i| outcome[i] == "diverged")
            .count() as u64;
        let bnd = (0..ctrl.len()).filter(mine).filter(|&i| bounded[i]).count() as u64;
        for (metric, k) in [("divergence_rate", diverged), ("bounded_rate", bnd)] {
            let (lo, hi) = stats::clopper_pearson(k, flown, CONFIDENCE);
            let est = if flown > 0 { k as f64 / flown as f64 } else { f64::NAN };
            rows.push(
                "rate",
                c,
                None,
                metric,
                flown,
                Some(k),
                [None; 11],
                (Some(est), Some(lo), Some(hi)),
                [None; 2],
                None,
            );
        }
        // McNemar on divergence against the baseline.
        if c != baseline {
            let div = |who: &str| -> Vec<Option<bool>> {
                let mut v = vec![None; n_samples];
                for i in 0..ctrl.len() {
                    if ctrl[i] == who && outcome[i] != "invalid" {
                        v[sample[i] as usize] = Some(outcome[i] == "diverged");
                    }
                }
                v
            };
            let (db, dc) = (div(baseline), div(c));
            let (mut only_base, mut only_ctrl) = (0u64, 0u64);
            for (b, x) in db.iter().zip(&dc) {
                match (b, x) {
                    (Some(true), Some(false)) => only_base += 1,
                    (Some(false), Some(true)) => only_ctrl += 1,
                    _ => {}
                }
            }
            let p = stats::mcnemar_exact(only_base, only_ctrl);
            rows.push(
                "paired",
                c,
                Some(baseline),
                "divergence",
                only_base + only_ctrl,
                Some(only_base),
                [None; 11],
                (None, None, None),
                [None; 2],
                Some(p),
            );
        }
    }

    // Distributions (polars group-by over completed runs) and paired comparisons, metric by metric.
    for metric in distribution_metrics() {
        let df = read_columns(path, &["sample", "controller", "outcome", metric])?;
        let q = |p: f64| col(metric).quantile(lit(p), QuantileMethod::Linear);
        let agg = df
            .clone()
            .lazy()
            .filter(col("outcome").eq(lit("completed")).and(col(metric).is_not_nan()))
            .group_by([col("controller")])
            .agg([
                col(metric).count().alias("n"),
                col(metric).mean().alias("mean"),
                col(metric).std(1).alias("std"),
                col(metric).min().alias("min"),
                q(0.5).alias("p50"),
                q(0.9).alias("p90"),
                q(0.95).alias("p95"),
                q(0.99).alias("p99"),
                col(metric).max().alias("max"),
                q(0.05).alias("p5"),
                q(0.25).alias("p25"),
                q(0.75).alias("p75"),
            ])
            .collect()
            .map_err(perr)?;
        let agg_ctrl = strs(&agg, "controller").map_err(perr)?;
        let mut stat_cols = Vec::new();
        for name in STAT_NAMES {
            stat_cols.push(f64s(&agg, name).map_err(perr)?);
        }
        let counts = f64s(&agg, "n").map_err(perr)?;
        for c in controllers {
            match agg_ctrl.iter().position(|x| x == c) {
                Some(j) => {
                    let st: [Option<f64>; 11] =
                        std::array::from_fn(|k| Some(stat_cols[k][j]).filter(|v| v.is_finite()));
                    rows.push(
                        "distribution",
                        c,
                        None,
                        metric,
                        counts[j] as u64,
                        None,
                        st,
                        (None, None, None),
                        [None; 2],
                        None,
                    );
                }
                None => rows.push(
                    "distribution",
                    c,
                    None,
                    metric,
                    0,
                    None,
                    [None; 11],
                    (None, None, None),
                    [None; 2],
                    None,
                ),
            }
        }

        let s: Vec<u64> = df
            .column("sample")
            .map_err(perr)?
            .u64()
            .map_err(perr)?
            .iter()
            .map(|v| v.unwrap_or(0))
            .collect();
        let cs = strs(&df, "controller").map_err(perr)?;
        let os = strs(&df, "outcome").map_err(perr)?;
        let vs = f64s(&df, metric).map_err(perr)?;
        let b = by_sample(&s, &cs, &os, &vs, baseline, n_samples);
        for c in controllers.iter().filter(|c| *c != baseline) {
            let x = by_sample(&s, &cs, &os, &vs, c, n_samples);
            let mut diffs: Vec<f64> = x.iter().zip(&b).map(|(x, b)| x - b).filter(|d| d.is_finite()).collect();
            diffs.sort_by(f64::total_cmp);
            let n = diffs.len() as u64;
            let better = diffs.iter().filter(|d| **d < 0.0).count() as u64;
            let (lo, hi) = stats::clopper_pearson(better, n, CONFIDENCE);
            let est = if n > 0 { Some(better as f64 / n as f64) } else { None };
            let median = stats::quantile_sorted(&diffs, 0.5);
            let (mlo, mhi) = stats::quantile_interval(&diffs, 0.5, CONFIDENCE);
            let finite = |v: f64| Some(v).filter(|v| v.is_finite());
            let mut st = [None; 11];
            st[3] = finite(median);
            rows.push(
                "paired",
                c,
                Some(baseline),
                metric,
                n,
                Some(better),
                st,
                (est, Some(lo), Some(hi)),
                [finite(mlo), finite(mhi)],
                None,
            );
        }
    }
    rows.into_frame().map_err(perr)
}
