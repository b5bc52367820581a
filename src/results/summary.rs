//! Campaign statistics from `samples.parquet` as a typed [`Summary`], written as one long table
//! (`summary.parquet`) with a `kind` column:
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

use super::columns;
use super::files::OutputError;
use super::table::{Outcome, SampleTable};
use crate::simulation::metrics::Metric;
use crate::stats;

/// Confidence of every interval in the summary.
pub const CONFIDENCE: f64 = 0.95;

/// Names of the [`Stats`] columns, in column order.
const STAT_NAMES: [&str; 11] = [
    "mean", "std", "min", "p50", "p90", "p95", "p99", "max", "p5", "p25", "p75",
];

/// Statistics of a distribution (None where not finite, e.g. without completed runs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    pub mean: Option<f64>,
    pub std: Option<f64>,
    pub min: Option<f64>,
    pub p50: Option<f64>,
    pub p90: Option<f64>,
    pub p95: Option<f64>,
    pub p99: Option<f64>,
    pub max: Option<f64>,
    pub p5: Option<f64>,
    pub p25: Option<f64>,
    pub p75: Option<f64>,
}

impl Stats {
    /// In the order of the summary's columns.
    fn to_array(self) -> [Option<f64>; 11] {
        [
            self.mean, self.std, self.min, self.p50, self.p90, self.p95, self.p99, self.max, self.p5, self.p25,
            self.p75,
        ]
    }

    fn from_array(a: [Option<f64>; 11]) -> Self {
        let [mean, std, min, p50, p90, p95, p99, max, p5, p25, p75] = a;
        Self {
            mean,
            std,
            min,
            p50,
            p90,
            p95,
            p99,
            max,
            p5,
            p25,
            p75,
        }
    }

    /// [p5, p25, p50, p75, p95], when all exist (box plots).
    pub fn box_quantiles(&self) -> Option<[f64; 5]> {
        Some([self.p5?, self.p25?, self.p50?, self.p75?, self.p95?])
    }

    /// A stored quantile.
    pub fn quantile(&self, q: Quantile) -> Option<f64> {
        match q {
            Quantile::P50 => self.p50,
            Quantile::P90 => self.p90,
            Quantile::P95 => self.p95,
            Quantile::P99 => self.p99,
        }
    }
}

/// The quantiles a summary stores that a regression check can compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantile {
    P50,
    P90,
    P95,
    P99,
}

impl Quantile {
    pub const ALL: [Quantile; 4] = [Quantile::P50, Quantile::P90, Quantile::P95, Quantile::P99];

    /// `p95`.
    pub fn name(self) -> &'static str {
        match self {
            Quantile::P50 => "p50",
            Quantile::P90 => "p90",
            Quantile::P95 => "p95",
            Quantile::P99 => "p99",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Quantile::ALL.into_iter().find(|q| q.name() == name)
    }

    /// The probability: 0.95 for p95.
    pub fn probability(self) -> f64 {
        match self {
            Quantile::P50 => 0.5,
            Quantile::P90 => 0.9,
            Quantile::P95 => 0.95,
            Quantile::P99 => 0.99,
        }
    }
}

/// The events whose rates the summary holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateEvent {
    /// The run diverged.
    Divergence,
    /// The run completed with its final-window error within the bound.
    Bounded,
}

impl RateEvent {
    /// The summary's `metric` value: `divergence_rate`.
    pub fn column(self) -> &'static str {
        match self {
            RateEvent::Divergence => "divergence_rate",
            RateEvent::Bounded => "bounded_rate",
        }
    }
}

/// `distribution` row.
#[derive(Debug, Clone, PartialEq)]
pub struct DistributionRow {
    pub controller: String,
    pub metric: Metric,
    /// Completed runs with a value.
    pub n: u64,
    pub stats: Stats,
}

/// `rate` row.
#[derive(Debug, Clone, PartialEq)]
pub struct RateRow {
    pub controller: String,
    pub event: RateEvent,
    /// Flown runs.
    pub n: u64,
    pub successes: u64,
    /// successes / n (NaN without flown runs), with its two-sided interval.
    pub estimate: f64,
    pub ci_low: f64,
    pub ci_high: f64,
}

/// `paired` row of a metric against the baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct PairedRow {
    pub controller: String,
    pub baseline: String,
    pub metric: Metric,
    /// Samples both completed.
    pub n: u64,
    /// Samples where the controller's value is lower.
    pub better: u64,
    pub fraction_better: Option<f64>,
    pub ci_low: f64,
    pub ci_high: f64,
    /// Median of controller - baseline, with its distribution-free interval.
    pub median: Option<f64>,
    pub median_ci: [Option<f64>; 2],
}

/// `paired` row of divergence against the baseline: McNemar's exact test.
#[derive(Debug, Clone, PartialEq)]
pub struct McNemarRow {
    pub controller: String,
    pub baseline: String,
    /// Discordant pairs.
    pub discordant: u64,
    /// Discordant pairs where only the baseline diverged.
    pub only_baseline: u64,
    pub p_value: f64,
}

/// One row of the summary.
#[derive(Debug, Clone, PartialEq)]
pub enum SummaryRow {
    Distribution(DistributionRow),
    Rate(RateRow),
    Paired(PairedRow),
    McNemar(McNemarRow),
}

/// A campaign's statistics, with typed lookups.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summary {
    pub rows: Vec<SummaryRow>,
}

impl Summary {
    pub fn distribution(&self, controller: &str, metric: Metric) -> Option<&DistributionRow> {
        self.rows.iter().find_map(|r| match r {
            SummaryRow::Distribution(d) if d.controller == controller && d.metric == metric => Some(d),
            _ => None,
        })
    }

    pub fn rate(&self, controller: &str, event: RateEvent) -> Option<&RateRow> {
        self.rows.iter().find_map(|r| match r {
            SummaryRow::Rate(d) if d.controller == controller && d.event == event => Some(d),
            _ => None,
        })
    }

    pub fn paired(&self, controller: &str, metric: Metric) -> Option<&PairedRow> {
        self.rows.iter().find_map(|r| match r {
            SummaryRow::Paired(d) if d.controller == controller && d.metric == metric => Some(d),
            _ => None,
        })
    }

    pub fn mcnemar(&self, controller: &str) -> Option<&McNemarRow> {
        self.rows.iter().find_map(|r| match r {
            SummaryRow::McNemar(d) if d.controller == controller => Some(d),
            _ => None,
        })
    }

    /// The long table written as `summary.parquet`.
    pub fn to_frame(&self) -> PolarsResult<DataFrame> {
        let mut f = Frame::default();
        for row in &self.rows {
            f.push(row);
        }
        f.into_frame()
    }

    /// A summary read back from its table. Only `kind`, `controller` and `metric` are required:
    /// a missing column reads as nulls and rows of an unknown kind or metric are skipped, so a
    /// summary filtered or trimmed by another tool still gives the rows it has.
    pub fn from_frame(df: &DataFrame) -> PolarsResult<Self> {
        let h = df.height();
        let present = |name: &str| df.column(name).is_ok();
        let opt = |name: &str| -> PolarsResult<Vec<Option<f64>>> {
            if present(name) {
                columns::opt_f64s(df, name)
            } else {
                Ok(vec![None; h])
            }
        };
        let count = |name: &str| -> PolarsResult<Vec<u64>> {
            if present(name) {
                columns::u64s(df, name, 0)
            } else {
                Ok(vec![0; h])
            }
        };
        let kind = columns::strs(df, "kind")?;
        let controller = columns::strs(df, "controller")?;
        let metric = columns::strs(df, "metric")?;
        let baseline = if present("baseline") {
            columns::strs(df, "baseline")?
        } else {
            vec![String::new(); h]
        };
        let (n, successes) = (count("n")?, count("successes")?);
        let stats: Vec<Vec<Option<f64>>> = STAT_NAMES.iter().map(|s| opt(s)).collect::<PolarsResult<_>>()?;
        let (estimate, ci_low, ci_high) = (opt("estimate")?, opt("ci_low")?, opt("ci_high")?);
        let (p50_lo, p50_hi, p_value) = (opt("p50_ci_low")?, opt("p50_ci_high")?, opt("p_value")?);
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let mut rows = Vec::with_capacity(h);
        for i in 0..h {
            let typed = Metric::from_column(&metric[i]);
            let row = match (kind[i].as_str(), metric[i].as_str(), typed) {
                ("distribution", _, Some(metric)) => SummaryRow::Distribution(DistributionRow {
                    controller: controller[i].clone(),
                    metric,
                    n: n[i],
                    stats: Stats::from_array(std::array::from_fn(|k| stats[k][i])),
                }),
                ("rate", m @ ("divergence_rate" | "bounded_rate"), _) => SummaryRow::Rate(RateRow {
                    controller: controller[i].clone(),
                    event: if m == "divergence_rate" {
                        RateEvent::Divergence
                    } else {
                        RateEvent::Bounded
                    },
                    n: n[i],
                    successes: successes[i],
                    estimate: nan(estimate[i]),
                    ci_low: nan(ci_low[i]),
                    ci_high: nan(ci_high[i]),
                }),
                ("paired", "divergence", _) => SummaryRow::McNemar(McNemarRow {
                    controller: controller[i].clone(),
                    baseline: baseline[i].clone(),
                    discordant: n[i],
                    only_baseline: successes[i],
                    p_value: nan(p_value[i]),
                }),
                ("paired", _, Some(metric)) => SummaryRow::Paired(PairedRow {
                    controller: controller[i].clone(),
                    baseline: baseline[i].clone(),
                    metric,
                    n: n[i],
                    better: successes[i],
                    fraction_better: estimate[i],
                    ci_low: nan(ci_low[i]),
                    ci_high: nan(ci_high[i]),
                    median: stats[3][i],
                    median_ci: [p50_lo[i], p50_hi[i]],
                }),
                _ => continue,
            };
            rows.push(row);
        }
        Ok(Self { rows })
    }
}

/// The columns of `summary.parquet`, filled row by row.
#[derive(Default)]
struct Frame {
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

impl Frame {
    fn push(&mut self, row: &SummaryRow) {
        let none2 = [None; 2];
        let (kind, controller, baseline, metric, n, successes, stats, interval, p50_ci, p_value) = match row {
            SummaryRow::Distribution(d) => (
                "distribution",
                &d.controller,
                None,
                d.metric.column(),
                d.n,
                None,
                d.stats,
                [None; 3],
                none2,
                None,
            ),
            SummaryRow::Rate(r) => (
                "rate",
                &r.controller,
                None,
                r.event.column(),
                r.n,
                Some(r.successes),
                Stats::default(),
                [Some(r.estimate), Some(r.ci_low), Some(r.ci_high)],
                none2,
                None,
            ),
            SummaryRow::Paired(p) => (
                "paired",
                &p.controller,
                Some(&p.baseline),
                p.metric.column(),
                p.n,
                Some(p.better),
                Stats {
                    p50: p.median,
                    ..Stats::default()
                },
                [p.fraction_better, Some(p.ci_low), Some(p.ci_high)],
                p.median_ci,
                None,
            ),
            SummaryRow::McNemar(m) => (
                "paired",
                &m.controller,
                Some(&m.baseline),
                "divergence",
                m.discordant,
                Some(m.only_baseline),
                Stats::default(),
                [None; 3],
                none2,
                Some(m.p_value),
            ),
        };
        self.kind.push(kind);
        self.controller.push(controller.clone());
        self.baseline.push(baseline.cloned());
        self.metric.push(metric.to_string());
        self.n.push(n);
        self.successes.push(successes);
        for (col, v) in self.stats.iter_mut().zip(stats.to_array()) {
            col.push(v);
        }
        self.estimate.push(interval[0]);
        self.ci_low.push(interval[1]);
        self.ci_high.push(interval[2]);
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
        let [lo, hi] = self.p50_ci;
        columns.push(Column::new("p50_ci_low".into(), lo));
        columns.push(Column::new("p50_ci_high".into(), hi));
        columns.push(Column::new("p_value".into(), self.p_value));
        DataFrame::new_infer_height(columns)
    }
}

/// Computes the summary of a samples file; `controllers` in campaign order, `baseline` among them.
pub fn summarize(path: &Path, controllers: &[String], baseline: &str) -> Result<Summary, OutputError> {
    let idx = SampleTable::read(path, controllers, usize::MAX / 8, &[], &[])?;
    let base = controllers
        .iter()
        .position(|c| c == baseline)
        .expect("the baseline is a controller");
    let mut summary = Summary::default();
    rates(&idx, base, &mut summary);
    // Distributions and paired comparisons, one metric column in memory at a time.
    for metric in Metric::ALL {
        let perr = |e: PolarsError| OutputError::polars(path, e);
        let values = columns::f64s(&columns::read(path, &[metric.column()], None)?, metric.column()).map_err(perr)?;
        distributions(&idx, metric, &values, &mut summary).map_err(perr)?;
        paired(&idx, base, metric, &values, &mut summary);
    }
    Ok(summary)
}

/// Per controller: divergence and bounded rates, and McNemar's test on divergence against the
/// baseline.
fn rates(idx: &SampleTable, base: usize, summary: &mut Summary) {
    // Per sample, whether controller c's flown run diverged.
    let diverged_by_sample = |c: usize| -> Vec<Option<bool>> {
        let mut v = vec![None; idx.n_samples];
        for i in idx.flown_rows(c) {
            v[idx.sample[i] as usize] = Some(idx.outcome[i] == Outcome::Diverged);
        }
        v
    };
    let base_div = diverged_by_sample(base);
    for (c, name) in idx.controllers.iter().enumerate() {
        let mine: Vec<usize> = idx.flown_rows(c).collect();
        let flown = mine.len() as u64;
        let diverged = mine.iter().filter(|&&i| idx.outcome[i] == Outcome::Diverged).count() as u64;
        let bounded = mine.iter().filter(|&&i| idx.bounded[i]).count() as u64;
        for (event, k) in [(RateEvent::Divergence, diverged), (RateEvent::Bounded, bounded)] {
            let (lo, hi) = stats::clopper_pearson(k, flown, CONFIDENCE);
            summary.rows.push(SummaryRow::Rate(RateRow {
                controller: name.clone(),
                event,
                n: flown,
                successes: k,
                estimate: if flown > 0 { k as f64 / flown as f64 } else { f64::NAN },
                ci_low: lo,
                ci_high: hi,
            }));
        }
        if c != base {
            let (mut only_base, mut only_ctrl) = (0u64, 0u64);
            for (b, x) in base_div.iter().zip(&diverged_by_sample(c)) {
                match (b, x) {
                    (Some(true), Some(false)) => only_base += 1,
                    (Some(false), Some(true)) => only_ctrl += 1,
                    _ => {}
                }
            }
            summary.rows.push(SummaryRow::McNemar(McNemarRow {
                controller: name.clone(),
                baseline: idx.controllers[base].clone(),
                discordant: only_base + only_ctrl,
                only_baseline: only_base,
                p_value: stats::mcnemar_exact(only_base, only_ctrl),
            }));
        }
    }
}

/// Per controller: the distribution of a metric over completed runs (polars group-by).
fn distributions(idx: &SampleTable, metric: Metric, values: &[f64], summary: &mut Summary) -> PolarsResult<()> {
    let keep: Vec<usize> = (0..values.len())
        .filter(|&i| idx.outcome[i] == Outcome::Completed && !values[i].is_nan())
        .collect();
    let df = DataFrame::new_infer_height(vec![
        Column::new(
            "c".into(),
            keep.iter().map(|&i| idx.controller[i]).collect::<Vec<u32>>(),
        ),
        Column::new("v".into(), keep.iter().map(|&i| values[i]).collect::<Vec<f64>>()),
    ])?;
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
        .collect()?;
    let agg_code = columns::u64s(&agg, "c", u64::MAX)?;
    let stat_cols: Vec<Vec<f64>> = STAT_NAMES
        .iter()
        .map(|name| columns::f64s(&agg, name))
        .collect::<PolarsResult<_>>()?;
    let counts = columns::f64s(&agg, "n")?;
    for (code, name) in idx.controllers.iter().enumerate() {
        let (n, stats) = match agg_code.iter().position(|x| *x == code as u64) {
            Some(j) => (
                counts[j] as u64,
                Stats::from_array(std::array::from_fn(|k| Some(stat_cols[k][j]).filter(|v| v.is_finite()))),
            ),
            None => (0, Stats::default()),
        };
        summary.rows.push(SummaryRow::Distribution(DistributionRow {
            controller: name.clone(),
            metric,
            n,
            stats,
        }));
    }
    Ok(())
}

/// Per controller but the baseline: paired differences of a metric over samples both completed.
fn paired(idx: &SampleTable, base: usize, metric: Metric, values: &[f64], summary: &mut Summary) {
    // Values of controller c by sample (NaN where it did not complete).
    let by_sample = |c: usize| {
        let mut v = vec![f64::NAN; idx.n_samples];
        for i in idx.rows(c).filter(|&i| idx.outcome[i] == Outcome::Completed) {
            v[idx.sample[i] as usize] = values[i];
        }
        v
    };
    let b = by_sample(base);
    for (c, name) in idx.controllers.iter().enumerate().filter(|(c, _)| *c != base) {
        let mut diffs: Vec<f64> = by_sample(c)
            .iter()
            .zip(&b)
            .map(|(x, b)| x - b)
            .filter(|d| d.is_finite())
            .collect();
        diffs.sort_by(f64::total_cmp);
        let n = diffs.len() as u64;
        let better = diffs.iter().filter(|d| **d < 0.0).count() as u64;
        let (lo, hi) = stats::clopper_pearson(better, n, CONFIDENCE);
        let (mlo, mhi) = stats::quantile_interval(&diffs, 0.5, CONFIDENCE);
        let finite = |v: f64| Some(v).filter(|v| v.is_finite());
        summary.rows.push(SummaryRow::Paired(PairedRow {
            controller: name.clone(),
            baseline: idx.controllers[base].clone(),
            metric,
            n,
            better,
            fraction_better: (n > 0).then(|| better as f64 / n as f64),
            ci_low: lo,
            ci_high: hi,
            median: finite(stats::quantile_sorted(&diffs, 0.5)),
            median_ci: [finite(mlo), finite(mhi)],
        }));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Summary {
        Summary {
            rows: vec![
                SummaryRow::Rate(RateRow {
                    controller: "lqr".into(),
                    event: RateEvent::Divergence,
                    n: 10,
                    successes: 1,
                    estimate: 0.1,
                    ci_low: 0.0025,
                    ci_high: 0.445,
                }),
                SummaryRow::McNemar(McNemarRow {
                    controller: "mrac".into(),
                    baseline: "lqr".into(),
                    discordant: 3,
                    only_baseline: 1,
                    p_value: 1.0,
                }),
                SummaryRow::Distribution(DistributionRow {
                    controller: "mrac".into(),
                    metric: Metric::RmseZ,
                    n: 9,
                    stats: Stats {
                        p50: Some(0.3),
                        p95: Some(0.4),
                        ..Stats::default()
                    },
                }),
                SummaryRow::Paired(PairedRow {
                    controller: "mrac".into(),
                    baseline: "lqr".into(),
                    metric: Metric::RmseZ,
                    n: 9,
                    better: 8,
                    fraction_better: Some(8.0 / 9.0),
                    ci_low: 0.5,
                    ci_high: 0.99,
                    median: Some(-0.01),
                    median_ci: [Some(-0.02), None],
                }),
            ],
        }
    }

    #[test]
    fn a_summary_reads_back_from_its_table() {
        let s = example();
        let df = s.to_frame().unwrap();
        assert_eq!(df.height(), 4);
        assert_eq!(Summary::from_frame(&df).unwrap(), s);
        assert_eq!(s.distribution("mrac", Metric::RmseZ).unwrap().stats.p95, Some(0.4));
        assert_eq!(s.mcnemar("mrac").unwrap().only_baseline, 1);
        assert!(s.paired("lqr", Metric::RmseZ).is_none());
    }

    #[test]
    fn a_trimmed_table_keeps_the_rows_it_has() {
        let df = df!(
            "kind" => ["distribution", "rate", "other"],
            "controller" => ["mrac", "mrac", "mrac"],
            "metric" => ["rmse_z_m", "divergence_rate", "x"],
            "p95" => [Some(0.95), None, None],
            "estimate" => [None, Some(0.0), None],
        )
        .unwrap();
        let s = Summary::from_frame(&df).unwrap();
        assert_eq!(s.rows.len(), 2, "the unknown row is skipped");
        assert_eq!(s.distribution("mrac", Metric::RmseZ).unwrap().stats.p95, Some(0.95));
        assert_eq!(s.rate("mrac", RateEvent::Divergence).unwrap().estimate, 0.0);
        assert!(Summary::from_frame(&df!("a" => [1]).unwrap()).is_err());
    }
}
