//! Campaign statistics from `samples.parquet` as a typed [`Summary`], written as one long table
//! (`summary.parquet`) with a `kind` column. Every distribution statistic exists in two
//! [`Scope`]s: `diverged_as_worst` (the default everywhere: a run that diverged counts as worse
//! than any completed run, +inf for an error, so a controller cannot look better by diverging) and
//! `completed_only` (conditional on completion, labelled as such wherever it is shown). Every row
//! says what it is over: `n`, and `diverged`, how many of the controller's flown runs diverged,
//! the same number in both scopes (counted in `n` as worst, or left out of it).
//!
//! - `distribution`: per controller, metric and scope: n, diverged, mean, std, min, p5, p25, p50,
//!   p75, p90, p95, p99, max (type-7 quantiles; mean +inf and std null once a run counts as +inf);
//! - `rate`: per controller, `divergence_rate` and `bounded_rate` over flown runs (invalid samples
//!   excluded) with two-sided 95% Clopper-Pearson intervals;
//! - `paired`: per controller against the baseline, metric and scope, over samples both flew
//!   (`diverged_as_worst`; both diverged is a tie) or both completed (`completed_only`):
//!   `estimate` = fraction of samples where the controller's value is lower (better), with its
//!   Clopper-Pearson interval in `ci_low`/`ci_high`; `p50` = median paired difference
//!   (controller - baseline) with its distribution-free interval in `p50_ci_low`/`p50_ci_high`;
//!   and, for metric `divergence`, McNemar's exact test (`p_value`; `successes` = discordant pairs
//!   where only the baseline diverged, `n` = all discordant pairs).
//!
//! Values that do not apply are nulls (a statistic of no runs, a rate of no flown runs).
//! Columns are read from the Parquet file a few at a time, so memory grows by 8 bytes per row of
//! one column, never with the whole table.

use std::path::Path;

use polars::prelude::*;

use super::columns;
use super::files::OutputError;
use super::table::SampleTable;
use crate::campaign::spec::check::DivergedRuns;
use crate::simulation::metrics::Metric;
use crate::stats;

/// Confidence of every interval in the summary.
pub const CONFIDENCE: f64 = 0.95;

/// Which runs a distribution statistic is over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// Every flown run, a diverged one counting as worse than any completed run
    /// ([`Metric::worst_if_diverged`]): the default.
    DivergedAsWorst,
    /// Completed runs only: conditional on completion.
    CompletedOnly,
}

impl Scope {
    pub const ALL: [Scope; 2] = [Scope::DivergedAsWorst, Scope::CompletedOnly];

    /// The `scope` column's value.
    pub fn name(self) -> &'static str {
        match self {
            Scope::DivergedAsWorst => "diverged_as_worst",
            Scope::CompletedOnly => "completed_only",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Scope::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The scope of a check that counts diverged runs as `diverged` says.
    pub fn of(diverged: DivergedRuns) -> Self {
        match diverged {
            DivergedRuns::Worst => Scope::DivergedAsWorst,
            DivergedRuns::Exclude => Scope::CompletedOnly,
        }
    }

    /// How a table or figure says what it is over.
    pub fn describe(self) -> &'static str {
        match self {
            Scope::DivergedAsWorst => "diverged runs count as worst",
            Scope::CompletedOnly => "completed runs only",
        }
    }
}

/// Statistics of a distribution (None where they do not exist, e.g. without runs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    pub mean: Option<f64>,
    pub std: Option<f64>,
    pub min: Option<f64>,
    pub p5: Option<f64>,
    pub p25: Option<f64>,
    pub p50: Option<f64>,
    pub p75: Option<f64>,
    pub p90: Option<f64>,
    pub p95: Option<f64>,
    pub p99: Option<f64>,
    pub max: Option<f64>,
}

/// Names of the [`Stats`] columns, in column order (the quantiles together, ascending).
const STATS: [&str; 11] = [
    "mean", "std", "min", "p5", "p25", "p50", "p75", "p90", "p95", "p99", "max",
];

impl Stats {
    /// Of sorted values (+inf for a run counted as worst): type-7 quantiles; the mean is +inf and
    /// the standard deviation null once a value is infinite.
    pub fn of_sorted(v: &[f64]) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        let q = |p: f64| Some(stats::quantile_sorted(v, p));
        let finite = |x: f64| Some(x).filter(|x| !x.is_nan());
        Self {
            mean: finite(stats::mean(v)),
            std: finite(stats::sample_sd(v)),
            min: Some(v[0]),
            p5: q(0.05),
            p25: q(0.25),
            p50: q(0.5),
            p75: q(0.75),
            p90: q(0.9),
            p95: q(0.95),
            p99: q(0.99),
            max: Some(v[v.len() - 1]),
        }
    }

    /// In the order of [`STATS`].
    fn to_array(self) -> [Option<f64>; 11] {
        [
            self.mean, self.std, self.min, self.p5, self.p25, self.p50, self.p75, self.p90, self.p95, self.p99,
            self.max,
        ]
    }

    fn from_array(a: [Option<f64>; 11]) -> Self {
        let [mean, std, min, p5, p25, p50, p75, p90, p95, p99, max] = a;
        Self {
            mean,
            std,
            min,
            p5,
            p25,
            p50,
            p75,
            p90,
            p95,
            p99,
            max,
        }
    }

    /// [p5, p25, p50, p75, p95], when all exist (box plots; +inf where runs counted as worst).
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
    pub scope: Scope,
    /// Runs the statistics are over.
    pub n: u64,
    /// Flown runs (where the metric applies) that diverged: counted in `n` for
    /// `diverged_as_worst`, left out of it for `completed_only`.
    pub diverged: u64,
    pub stats: Stats,
}

impl DistributionRow {
    /// Share of the runs that diverged.
    pub fn diverged_share(&self) -> f64 {
        self.diverged as f64 / self.n as f64
    }
}

/// `rate` row.
#[derive(Debug, Clone, PartialEq)]
pub struct RateRow {
    pub controller: String,
    pub event: RateEvent,
    /// Flown runs.
    pub n: u64,
    /// Of those, runs that diverged.
    pub diverged: u64,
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
    pub scope: Scope,
    /// Samples both flew (`diverged_as_worst`) or both completed (`completed_only`).
    pub n: u64,
    /// Samples both flew where the controller diverged: in `n` for `diverged_as_worst`, left
    /// out of it for `completed_only`.
    pub diverged: u64,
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
    /// Samples both flew.
    pub pairs: u64,
    /// Samples where the controller diverged.
    pub diverged: u64,
    /// Discordant pairs.
    pub discordant: u64,
    /// Discordant pairs where only the baseline diverged.
    pub only_baseline: u64,
    pub p_value: f64,
}

impl McNemarRow {
    /// Discordant pairs where only the controller diverged.
    pub fn only_controller(&self) -> u64 {
        self.discordant - self.only_baseline
    }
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
    pub fn distribution(&self, controller: &str, metric: Metric, scope: Scope) -> Option<&DistributionRow> {
        self.rows.iter().find_map(|r| match r {
            SummaryRow::Distribution(d) if d.controller == controller && d.metric == metric && d.scope == scope => {
                Some(d)
            }
            _ => None,
        })
    }

    pub fn rate(&self, controller: &str, event: RateEvent) -> Option<&RateRow> {
        self.rows.iter().find_map(|r| match r {
            SummaryRow::Rate(d) if d.controller == controller && d.event == event => Some(d),
            _ => None,
        })
    }

    pub fn paired(&self, controller: &str, metric: Metric, scope: Scope) -> Option<&PairedRow> {
        self.rows.iter().find_map(|r| match r {
            SummaryRow::Paired(d) if d.controller == controller && d.metric == metric && d.scope == scope => Some(d),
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
    /// a missing column reads as nulls (a missing `scope` as `diverged_as_worst`) and rows of an
    /// unknown kind, scope or metric are skipped, so a summary filtered or trimmed by another tool
    /// still gives the rows it has.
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
        let text = |name: &str| -> PolarsResult<Vec<String>> {
            if present(name) {
                columns::strs(df, name)
            } else {
                Ok(vec![String::new(); h])
            }
        };
        let kind = columns::strs(df, "kind")?;
        let controller = columns::strs(df, "controller")?;
        let metric = columns::strs(df, "metric")?;
        let (baseline, scope) = (text("baseline")?, text("scope")?);
        let (n, diverged, successes, pairs) = (count("n")?, count("diverged")?, count("successes")?, count("pairs")?);
        let stats: Vec<Vec<Option<f64>>> = STATS.iter().map(|s| opt(s)).collect::<PolarsResult<_>>()?;
        let (estimate, ci_low, ci_high) = (opt("estimate")?, opt("ci_low")?, opt("ci_high")?);
        let (p50_lo, p50_hi, p_value) = (opt("p50_ci_low")?, opt("p50_ci_high")?, opt("p_value")?);
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let mut rows = Vec::with_capacity(h);
        for i in 0..h {
            let typed = Metric::from_column(&metric[i]);
            let scope = match scope[i].as_str() {
                "" => Some(Scope::DivergedAsWorst),
                s => Scope::from_name(s),
            };
            let row = match (kind[i].as_str(), metric[i].as_str(), typed, scope) {
                ("distribution", _, Some(metric), Some(scope)) => SummaryRow::Distribution(DistributionRow {
                    controller: controller[i].clone(),
                    metric,
                    scope,
                    n: n[i],
                    diverged: diverged[i],
                    stats: Stats::from_array(std::array::from_fn(|k| stats[k][i])),
                }),
                ("rate", m @ ("divergence_rate" | "bounded_rate"), _, _) => SummaryRow::Rate(RateRow {
                    controller: controller[i].clone(),
                    event: if m == "divergence_rate" {
                        RateEvent::Divergence
                    } else {
                        RateEvent::Bounded
                    },
                    n: n[i],
                    diverged: diverged[i],
                    successes: successes[i],
                    estimate: nan(estimate[i]),
                    ci_low: nan(ci_low[i]),
                    ci_high: nan(ci_high[i]),
                }),
                ("paired", "divergence_rate", _, _) => SummaryRow::McNemar(McNemarRow {
                    controller: controller[i].clone(),
                    baseline: baseline[i].clone(),
                    pairs: pairs[i],
                    diverged: diverged[i],
                    discordant: n[i],
                    only_baseline: successes[i],
                    p_value: nan(p_value[i]),
                }),
                ("paired", _, Some(metric), Some(scope)) => SummaryRow::Paired(PairedRow {
                    controller: controller[i].clone(),
                    baseline: baseline[i].clone(),
                    metric,
                    scope,
                    n: n[i],
                    diverged: diverged[i],
                    better: successes[i],
                    fraction_better: estimate[i],
                    ci_low: nan(ci_low[i]),
                    ci_high: nan(ci_high[i]),
                    median: stats[5][i],
                    median_ci: [p50_lo[i], p50_hi[i]],
                }),
                _ => continue,
            };
            rows.push(row);
        }
        Ok(Self { rows })
    }
}

/// The columns of `summary.parquet`, filled row by row. Float values that do not exist (NaN)
/// are written as nulls.
#[derive(Default)]
struct Frame {
    kind: Vec<&'static str>,
    scope: Vec<Option<&'static str>>,
    controller: Vec<String>,
    baseline: Vec<Option<String>>,
    metric: Vec<String>,
    n: Vec<u64>,
    diverged: Vec<Option<u64>>,
    successes: Vec<Option<u64>>,
    pairs: Vec<Option<u64>>,
    stats: [Vec<Option<f64>>; 11],
    estimate: Vec<Option<f64>>,
    ci_low: Vec<Option<f64>>,
    ci_high: Vec<Option<f64>>,
    p50_ci: [Vec<Option<f64>>; 2],
    p_value: Vec<Option<f64>>,
}

/// A float as a cell: null where it does not exist.
fn cell(v: f64) -> Option<f64> {
    Some(v).filter(|v| !v.is_nan())
}

/// One row's cells before they go into [`Frame`].
struct Cells<'a> {
    kind: &'static str,
    scope: Option<Scope>,
    controller: &'a str,
    baseline: Option<&'a str>,
    metric: &'static str,
    n: u64,
    diverged: Option<u64>,
    successes: Option<u64>,
    pairs: Option<u64>,
    stats: Stats,
    interval: [Option<f64>; 3],
    p50_ci: [Option<f64>; 2],
    p_value: Option<f64>,
}

impl Frame {
    fn push(&mut self, row: &SummaryRow) {
        let c = match row {
            SummaryRow::Distribution(d) => Cells {
                kind: "distribution",
                scope: Some(d.scope),
                controller: &d.controller,
                baseline: None,
                metric: d.metric.column(),
                n: d.n,
                diverged: Some(d.diverged),
                successes: None,
                pairs: None,
                stats: d.stats,
                interval: [None; 3],
                p50_ci: [None; 2],
                p_value: None,
            },
            SummaryRow::Rate(r) => Cells {
                kind: "rate",
                scope: None,
                controller: &r.controller,
                baseline: None,
                metric: r.event.column(),
                n: r.n,
                diverged: Some(r.diverged),
                successes: Some(r.successes),
                pairs: None,
                stats: Stats::default(),
                interval: [cell(r.estimate), cell(r.ci_low), cell(r.ci_high)],
                p50_ci: [None; 2],
                p_value: None,
            },
            SummaryRow::Paired(p) => Cells {
                kind: "paired",
                scope: Some(p.scope),
                controller: &p.controller,
                baseline: Some(&p.baseline),
                metric: p.metric.column(),
                n: p.n,
                diverged: Some(p.diverged),
                successes: Some(p.better),
                pairs: None,
                stats: Stats {
                    p50: p.median,
                    ..Stats::default()
                },
                interval: [p.fraction_better, cell(p.ci_low), cell(p.ci_high)],
                p50_ci: p.median_ci,
                p_value: None,
            },
            SummaryRow::McNemar(m) => Cells {
                kind: "paired",
                scope: None,
                controller: &m.controller,
                baseline: Some(&m.baseline),
                metric: "divergence_rate",
                n: m.discordant,
                diverged: Some(m.diverged),
                successes: Some(m.only_baseline),
                pairs: Some(m.pairs),
                stats: Stats::default(),
                interval: [None; 3],
                p50_ci: [None; 2],
                p_value: cell(m.p_value),
            },
        };
        self.kind.push(c.kind);
        self.scope.push(c.scope.map(Scope::name));
        self.controller.push(c.controller.to_string());
        self.baseline.push(c.baseline.map(str::to_string));
        self.metric.push(c.metric.to_string());
        self.n.push(c.n);
        self.diverged.push(c.diverged);
        self.successes.push(c.successes);
        self.pairs.push(c.pairs);
        for (col, v) in self.stats.iter_mut().zip(c.stats.to_array()) {
            col.push(v.and_then(cell));
        }
        self.estimate.push(c.interval[0].and_then(cell));
        self.ci_low.push(c.interval[1]);
        self.ci_high.push(c.interval[2]);
        for (col, v) in self.p50_ci.iter_mut().zip(c.p50_ci) {
            col.push(v.and_then(cell));
        }
        self.p_value.push(c.p_value);
    }

    fn into_frame(self) -> PolarsResult<DataFrame> {
        let mut columns = vec![
            Column::new("kind".into(), self.kind),
            Column::new("scope".into(), self.scope),
            Column::new("controller".into(), self.controller),
            Column::new("baseline".into(), self.baseline),
            Column::new("metric".into(), self.metric),
            Column::new("n".into(), self.n),
            Column::new("diverged".into(), self.diverged),
            Column::new("successes".into(), self.successes),
            Column::new("pairs".into(), self.pairs),
        ];
        for (name, col) in STATS.iter().zip(self.stats) {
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
    let mut idx = SampleTable::read(path, controllers, usize::MAX / 8, &[], &[])?;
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
        idx.metrics = vec![(metric, values)];
        for scope in Scope::ALL {
            distributions(&idx, metric, scope, &mut summary);
            paired(&idx, base, metric, scope, &mut summary);
        }
    }
    Ok(summary)
}

/// The summary of a table in memory over the metrics it holds (controller `baseline` the
/// baseline): what [`summarize`] gives for the same rows.
pub fn summarize_table(idx: &SampleTable, baseline: usize) -> Summary {
    let mut summary = Summary::default();
    rates(idx, baseline, &mut summary);
    for (metric, _) in &idx.metrics {
        for scope in Scope::ALL {
            distributions(idx, *metric, scope, &mut summary);
            paired(idx, baseline, *metric, scope, &mut summary);
        }
    }
    summary
}

/// Per controller: divergence and bounded rates, and McNemar's test on divergence against the
/// baseline.
fn rates(idx: &SampleTable, base: usize, summary: &mut Summary) {
    // Per sample, whether controller c's flown run diverged.
    let diverged_by_sample = |c: usize| -> Vec<Option<bool>> {
        let mut v = vec![None; idx.n_samples];
        for i in idx.flown_rows(c) {
            v[idx.sample[i] as usize] = Some(idx.outcome[i].is_diverged());
        }
        v
    };
    let base_div = diverged_by_sample(base);
    for (c, name) in idx.controllers.iter().enumerate() {
        let mine: Vec<usize> = idx.flown_rows(c).collect();
        let flown = mine.len() as u64;
        let diverged = mine.iter().filter(|&&i| idx.outcome[i].is_diverged()).count() as u64;
        let bounded = mine.iter().filter(|&&i| idx.bounded[i]).count() as u64;
        for (event, k) in [(RateEvent::Divergence, diverged), (RateEvent::Bounded, bounded)] {
            let (lo, hi) = stats::clopper_pearson(k, flown, CONFIDENCE);
            summary.rows.push(SummaryRow::Rate(RateRow {
                controller: name.clone(),
                event,
                n: flown,
                diverged,
                successes: k,
                estimate: if flown > 0 { k as f64 / flown as f64 } else { f64::NAN },
                ci_low: lo,
                ci_high: hi,
            }));
        }
        if c != base {
            let (mut pairs, mut mine_diverged, mut only_base, mut only_ctrl) = (0u64, 0u64, 0u64, 0u64);
            for (b, x) in base_div.iter().zip(&diverged_by_sample(c)) {
                let (Some(b), Some(x)) = (b, x) else { continue };
                pairs += 1;
                mine_diverged += *x as u64;
                match (b, x) {
                    (true, false) => only_base += 1,
                    (false, true) => only_ctrl += 1,
                    _ => {}
                }
            }
            summary.rows.push(SummaryRow::McNemar(McNemarRow {
                controller: name.clone(),
                baseline: idx.controllers[base].clone(),
                pairs,
                diverged: mine_diverged,
                discordant: only_base + only_ctrl,
                only_baseline: only_base,
                p_value: stats::mcnemar_exact(only_base, only_ctrl),
            }));
        }
    }
}

/// The value of a row for a statistic in `scope`: with diverged runs as worst
/// ([`SampleTable::value_or_worst`]), or completed runs only.
fn scoped_value(idx: &SampleTable, metric: Metric, scope: Scope, i: usize) -> Option<f64> {
    match scope {
        Scope::DivergedAsWorst => idx.value_or_worst(metric, i),
        Scope::CompletedOnly => idx.completed_value(metric, i),
    }
}

/// Per controller: the distribution of a metric in a scope.
fn distributions(idx: &SampleTable, metric: Metric, scope: Scope, summary: &mut Summary) {
    for (c, name) in idx.controllers.iter().enumerate() {
        let rows: Vec<usize> = idx
            .rows(c)
            .filter(|&i| scoped_value(idx, metric, scope, i).is_some())
            .collect();
        let mut v: Vec<f64> = rows
            .iter()
            .filter_map(|&i| scoped_value(idx, metric, scope, i))
            .collect();
        v.sort_by(f64::total_cmp);
        summary.rows.push(SummaryRow::Distribution(DistributionRow {
            controller: name.clone(),
            metric,
            scope,
            n: v.len() as u64,
            // The same in both scopes: in completed_only, the runs left out.
            diverged: idx
                .rows(c)
                .filter(|&i| idx.outcome[i].is_diverged() && idx.value_or_worst(metric, i).is_some())
                .count() as u64,
            stats: Stats::of_sorted(&v),
        }));
    }
}

/// Per controller but the baseline: paired differences of a metric in a scope. With diverged runs
/// as worst, a sample both diverged on is a tie (difference 0). `diverged` counts the samples
/// both flew where the controller diverged, in either scope (left out of `completed_only`).
fn paired(idx: &SampleTable, base: usize, metric: Metric, scope: Scope, summary: &mut Summary) {
    // Values of controller c by sample in a scope, and whether it diverged there.
    let by_sample = |c: usize, scope: Scope| {
        let mut v = vec![None; idx.n_samples];
        for i in idx.rows(c) {
            if let Some(x) = scoped_value(idx, metric, scope, i) {
                v[idx.sample[i] as usize] = Some((x, idx.outcome[i].is_diverged()));
            }
        }
        v
    };
    let b = by_sample(base, scope);
    let b_flown = by_sample(base, Scope::DivergedAsWorst);
    for (c, name) in idx.controllers.iter().enumerate().filter(|(c, _)| *c != base) {
        let diverged = by_sample(c, Scope::DivergedAsWorst)
            .iter()
            .zip(&b_flown)
            .filter(|(x, b)| b.is_some() && x.is_some_and(|(_, x_div)| x_div))
            .count() as u64;
        let mut diffs: Vec<f64> = by_sample(c, scope)
            .iter()
            .zip(&b)
            .filter_map(|(x, b)| {
                let ((x, x_div), (b, b_div)) = ((*x)?, (*b)?);
                Some(if x_div && b_div { 0.0 } else { x - b }).filter(|d| !d.is_nan())
            })
            .collect();
        diffs.sort_by(f64::total_cmp);
        let n = diffs.len() as u64;
        let better = diffs.iter().filter(|d| **d < 0.0).count() as u64;
        let (lo, hi) = stats::clopper_pearson(better, n, CONFIDENCE);
        let (mlo, mhi) = stats::quantile_interval(&diffs, 0.5, CONFIDENCE);
        let finite = |v: f64| Some(v).filter(|v| !v.is_nan());
        summary.rows.push(SummaryRow::Paired(PairedRow {
            controller: name.clone(),
            baseline: idx.controllers[base].clone(),
            metric,
            scope,
            n,
            diverged,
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
                    diverged: 1,
                    successes: 1,
                    estimate: 0.1,
                    ci_low: 0.0025,
                    ci_high: 0.445,
                }),
                SummaryRow::McNemar(McNemarRow {
                    controller: "mrac".into(),
                    baseline: "lqr".into(),
                    pairs: 10,
                    diverged: 2,
                    discordant: 3,
                    only_baseline: 1,
                    p_value: 1.0,
                }),
                SummaryRow::Distribution(DistributionRow {
                    controller: "mrac".into(),
                    metric: Metric::RmseZ,
                    scope: Scope::DivergedAsWorst,
                    n: 10,
                    diverged: 1,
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
                    scope: Scope::CompletedOnly,
                    n: 9,
                    diverged: 0,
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
        assert_eq!(
            s.distribution("mrac", Metric::RmseZ, Scope::DivergedAsWorst)
                .unwrap()
                .stats
                .p95,
            Some(0.4)
        );
        assert!(s.distribution("mrac", Metric::RmseZ, Scope::CompletedOnly).is_none());
        assert_eq!(s.mcnemar("mrac").unwrap().only_controller(), 2);
        assert!(s.paired("lqr", Metric::RmseZ, Scope::CompletedOnly).is_none());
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
        assert_eq!(
            s.distribution("mrac", Metric::RmseZ, Scope::DivergedAsWorst)
                .unwrap()
                .stats
                .p95,
            Some(0.95)
        );
        assert_eq!(s.rate("mrac", RateEvent::Divergence).unwrap().estimate, 0.0);
        assert!(Summary::from_frame(&df!("a" => [1]).unwrap()).is_err());
    }
}
