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

use crate::results::OutputError;
use crate::simulation::metrics::METRIC_COLUMNS;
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

const COMPLETED: u8 = 0;
const DIVERGED: u8 = 1;
const INVALID: u8 = 2;

/// The per-row facts every statistic needs, compactly: sample index, controller and outcome codes.
struct Index {
    sample: Vec<u32>,
    controller: Vec<u32>,
    outcome: Vec<u8>,
    bounded: Vec<bool>,
    n_samples: usize,
}

impl Index {
    fn read(path: &Path, controllers: &[String]) -> Result<Self, OutputError> {
        let perr = |e: PolarsError| OutputError::polars(path, e);
        let df = read_columns(path, &["sample", "controller", "outcome", "bounded"])?;
        let sample: Vec<u32> = df
            .column("sample")
            .map_err(perr)?
            .u64()
            .map_err(perr)?
            .iter()
            .map(|v| v.unwrap_or(0) as u32)
            .collect();
        let mut controller = Vec::with_capacity(df.height());
        for v in df.column("controller").map_err(perr)?.str().map_err(perr)?.iter() {
            let name = v.unwrap_or("");
            let code = controllers.iter().position(|c| c == name).ok_or_else(|| {
                OutputError::format(path, format!("controller {name:?} is not one of the campaign's"))
            })?;
            controller.push(code as u32);
        }
        let outcome = df
            .column("outcome")
            .map_err(perr)?
            .str()
            .map_err(perr)?
            .iter()
            .map(|v| match v {
                Some("completed") => COMPLETED,
                Some("diverged") => DIVERGED,
                _ => INVALID,
            })
            .collect();
        let bounded = df
            .column("bounded")
            .map_err(perr)?
            .bool()
            .map_err(perr)?
            .iter()
            .map(|v| v.unwrap_or(false))
            .collect();
        let n_samples = sample.iter().max().map(|m| *m as usize + 1).unwrap_or(0);
        Ok(Self {
            sample,
            controller,
            outcome,
            bounded,
            n_samples,
        })
    }

    /// Values of controller `c` by sample (NaN where it did not complete).
    fn by_sample(&self, values: &[f64], c: u32) -> Vec<f64> {
        let mut v = vec![f64::NAN; self.n_samples];
        for i in 0..self.sample.len() {
            if self.controller[i] == c && self.outcome[i] == COMPLETED {
                v[self.sample[i] as usize] = values[i];
            }
        }
        v
    }
}

/// Computes the summary of a samples file; `controllers` in campaign order, `baseline` among them.
pub fn summarize(path: &Path, controllers: &[String], baseline: &str) -> Result<DataFrame, OutputError> {
    let perr = |e: PolarsError| OutputError::polars(path, e);
    let mut rows = Rows::default();
    let idx = Index::read(path, controllers)?;
    let base_code = controllers
        .iter()
        .position(|c| c == baseline)
        .expect("the baseline is a controller") as u32;

    // Rates, and McNemar on divergence against the baseline.
    let outcome_by_sample = |c: u32| -> Vec<Option<bool>> {
        let mut v = vec![None; idx.n_samples];
        for i in 0..idx.sample.len() {
            if idx.controller[i] == c && idx.outcome[i] != INVALID {
                v[idx.sample[i] as usize] = Some(idx.outcome[i] == DIVERGED);
            }
        }
        v
    };
    let base_div = outcome_by_sample(base_code);
    for (code, c) in controllers.iter().enumerate() {
        let code = code as u32;
        let mine: Vec<usize> = (0..idx.sample.len())
            .filter(|&i| idx.controller[i] == code && idx.outcome[i] != INVALID)
            .collect();
        let flown = mine.len() as u64;
        let diverged = mine.iter().filter(|&&i| idx.outcome[i] == DIVERGED).count() as u64;
        let bnd = mine.iter().filter(|&&i| idx.bounded[i]).count() as u64;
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
        if code != base_code {
            let (mut only_base, mut only_ctrl) = (0u64, 0u64);
            for (b, x) in base_div.iter().zip(&outcome_by_sample(code)) {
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

    // Distributions (polars group-by over completed runs) and paired comparisons, one metric column
    // in memory at a time.
    for metric in distribution_metrics() {
        let values = f64s(&read_columns(path, &[metric])?, metric).map_err(perr)?;
        let keep: Vec<usize> = (0..values.len())
            .filter(|&i| idx.outcome[i] == COMPLETED && !values[i].is_nan())
            .collect();
        let df = DataFrame::new_infer_height(vec![
            Column::new(
                "c".into(),
                keep.iter().map(|&i| idx.controller[i]).collect::<Vec<u32>>(),
            ),
            Column::new("v".into(), keep.iter().map(|&i| values[i]).collect::<Vec<f64>>()),
        ])
        .map_err(perr)?;
        let q = |p: f64| col("v").quantile(lit(p), QuantileMethod::Linear);
        let agg = df
            .lazy()
            .group_by([col("c")])
            .agg([
                col("v").count().alias("n"),
                col("v").mean().alias("mean"),
                col("v").std(1).alias("std"),
                col("v").min().alias("min"),
                q(0.5).alias("p50"),
                q(0.9).alias("p90"),
                q(0.95).alias("p95"),
                q(0.99).alias("p99"),
                col("v").max().alias("max"),
                q(0.05).alias("p5"),
                q(0.25).alias("p25"),
                q(0.75).alias("p75"),
            ])
            .collect()
            .map_err(perr)?;
        let agg_code: Vec<u32> = agg
            .column("c")
            .map_err(perr)?
            .u32()
            .map_err(perr)?
            .iter()
            .map(|v| v.unwrap_or(u32::MAX))
            .collect();
        let mut stat_cols = Vec::new();
        for name in STAT_NAMES {
            stat_cols.push(f64s(&agg, name).map_err(perr)?);
        }
        let counts = f64s(&agg, "n").map_err(perr)?;
        for (code, c) in controllers.iter().enumerate() {
            match agg_code.iter().position(|x| *x == code as u32) {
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

        let b = idx.by_sample(&values, base_code);
        for (code, c) in controllers
            .iter()
            .enumerate()
            .filter(|(code, _)| *code as u32 != base_code)
        {
            let x = idx.by_sample(&values, code as u32);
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
