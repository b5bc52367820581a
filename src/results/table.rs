//! Reading `samples.parquet` back compactly and typed: per row the sample index, controller, its
//! [`Outcome`] (the flight's own type) and the requested metric and parameter columns, for
//! statistics, reports and checks.

use std::path::Path;

use polars::prelude::*;

use super::columns;
use super::files::OutputError;
use crate::simulation::metrics::{Metric, Outcome};

/// Per-row view of a samples table.
#[derive(Debug, Clone)]
pub struct SampleTable {
    pub controllers: Vec<String>,
    pub n_samples: usize,
    /// Row-major by (sample, controller) as in samples.parquet.
    pub sample: Vec<u32>,
    /// Index into `controllers`.
    pub controller: Vec<u32>,
    /// How each row's run ended (with the divergence's reason and time).
    pub outcome: Vec<Outcome>,
    pub bounded: Vec<bool>,
    /// Whether the row's sample has a motor fault (post-fault metrics exist only then).
    pub fault: Vec<bool>,
    /// The robustness margin of each row (NaN where there is none: nothing flown).
    pub margin: Vec<f64>,
    /// Metric columns read.
    pub metrics: Vec<(Metric, Vec<f64>)>,
    /// Parameter columns that vary across samples, by column name.
    pub parameters: Vec<(String, Vec<f64>)>,
}

impl SampleTable {
    /// Reads the first `cap` samples with the given metrics and parameter columns (those that vary).
    pub fn read(
        path: &Path,
        controllers: &[String],
        cap: usize,
        metrics: &[Metric],
        parameter_columns: &[&str],
    ) -> Result<Self, OutputError> {
        let perr = |e: PolarsError| OutputError::polars(path, e);
        let mut cols = vec![
            "sample",
            "controller",
            "outcome",
            "divergence_reason",
            "divergence_time_s",
            "bounded",
            "fault_time_s",
            "margin",
        ];
        for c in metrics
            .iter()
            .map(|m| m.column())
            .chain(parameter_columns.iter().copied())
        {
            // A column can be both (fault_time_s is a sampled parameter); ask for it once.
            if !cols.contains(&c) {
                cols.push(c);
            }
        }
        let df = columns::read(path, &cols, Some(cap.saturating_mul(controllers.len())))?;
        let sample: Vec<u32> = columns::u64s(&df, "sample", 0)
            .map_err(perr)?
            .into_iter()
            .map(|v| v as u32)
            .collect();
        let controller = controller_codes(path, &df, controllers)?;
        let reasons = columns::opt_strs(&df, "divergence_reason").map_err(perr)?;
        let times = columns::opt_f64s(&df, "divergence_time_s").map_err(perr)?;
        let outcome = columns::opt_strs(&df, "outcome")
            .map_err(perr)?
            .iter()
            .zip(reasons.iter().zip(times))
            .map(|(o, (r, t))| Outcome::from_columns(o.as_deref(), r.as_deref(), t))
            .collect();
        let bounded = columns::bools(&df, "bounded").map_err(perr)?;
        let margin = columns::f64s(&df, "margin").map_err(perr)?;
        let fault = columns::opt_f64s(&df, "fault_time_s")
            .map_err(perr)?
            .into_iter()
            .map(|t| t.is_some())
            .collect();
        let metrics = metrics
            .iter()
            .map(|m| Ok((*m, columns::f64s(&df, m.column())?)))
            .collect::<PolarsResult<Vec<_>>>()
            .map_err(perr)?;
        let mut parameters = Vec::new();
        for &p in parameter_columns {
            let v = columns::f64s(&df, p).map_err(perr)?;
            let first = v.iter().copied().find(|x| x.is_finite());
            if first.is_some_and(|f| v.iter().any(|x| x.is_finite() && *x != f)) {
                parameters.push((p.to_string(), v));
            }
        }
        let n_samples = sample.iter().max().map(|m| *m as usize + 1).unwrap_or(0);
        Ok(Self {
            controllers: controllers.to_vec(),
            n_samples,
            sample,
            controller,
            outcome,
            bounded,
            fault,
            margin,
            metrics,
            parameters,
        })
    }

    /// Appends the rows of `later` (the next chunk's samples, read with the same controllers,
    /// metrics and parameter columns): the table of both files concatenated, without reading
    /// either again.
    pub fn append(&mut self, later: SampleTable) {
        assert_eq!(self.controllers, later.controllers, "tables of one campaign");
        self.n_samples = self.n_samples.max(later.n_samples);
        self.sample.extend(later.sample);
        self.controller.extend(later.controller);
        self.outcome.extend(later.outcome);
        self.bounded.extend(later.bounded);
        self.fault.extend(later.fault);
        self.margin.extend(later.margin);
        assert_eq!(self.metrics.len(), later.metrics.len(), "the same metrics read");
        for ((m, v), (n, w)) in self.metrics.iter_mut().zip(later.metrics) {
            assert_eq!(*m, n, "the same metrics read");
            v.extend(w);
        }
        // A parameter column is kept only where it varies, which can differ from file to file.
        let names = |t: &[(String, Vec<f64>)]| t.iter().map(|p| p.0.clone()).collect::<Vec<_>>();
        assert_eq!(
            names(&self.parameters),
            names(&later.parameters),
            "the same parameters read"
        );
        for ((_, v), (_, w)) in self.parameters.iter_mut().zip(later.parameters) {
            v.extend(w);
        }
    }

    /// A metric's column; it must have been read.
    pub fn metric(&self, m: Metric) -> &[f64] {
        &self
            .metrics
            .iter()
            .find(|(n, _)| *n == m)
            .unwrap_or_else(|| panic!("metric {m} was not read"))
            .1
    }

    /// Row `i`'s value of `metric` when a diverged run counts as worse than any completed one: a
    /// completed run's value, a diverged run's [`Metric::worst_if_diverged`] where the metric
    /// applies to its sample; None where it does not apply or nothing was flown.
    pub fn value_or_worst(&self, metric: Metric, i: usize) -> Option<f64> {
        let v = self.metric(metric)[i];
        match self.outcome[i] {
            Outcome::Completed => Some(v).filter(|v| !v.is_nan()),
            Outcome::Diverged { .. } if metric.needs_fault() && !self.fault[i] => None,
            Outcome::Diverged { .. } => Some(metric.worst_if_diverged(v)),
            Outcome::Invalid => None,
        }
    }

    /// Row `i`'s value of `metric` when the run completed (and the metric applies).
    pub fn completed_value(&self, metric: Metric, i: usize) -> Option<f64> {
        let v = self.metric(metric)[i];
        (self.outcome[i].is_completed() && !v.is_nan()).then_some(v)
    }

    /// Index of a controller by name.
    pub fn controller_index(&self, name: &str) -> Option<usize> {
        self.controllers.iter().position(|c| c == name)
    }

    /// Rows of controller `c`.
    pub fn rows(&self, c: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.sample.len()).filter(move |&i| self.controller[i] as usize == c)
    }

    /// Rows of controller `c` that were flown (completed or diverged).
    pub fn flown_rows(&self, c: usize) -> impl Iterator<Item = usize> + '_ {
        self.rows(c).filter(|&i| self.outcome[i].flown())
    }

    /// Per sample, controller `c`'s row (None if absent).
    pub fn row_by_sample(&self, c: usize) -> Vec<Option<usize>> {
        let mut v = vec![None; self.n_samples];
        for i in self.rows(c) {
            v[self.sample[i] as usize] = Some(i);
        }
        v
    }

    /// Parameter values by sample (taken from any controller's row: all controllers fly the same
    /// vehicle).
    pub fn parameter_by_sample(&self, values: &[f64]) -> Vec<f64> {
        let mut v = vec![f64::NAN; self.n_samples];
        for i in self.rows(0) {
            v[self.sample[i] as usize] = values[i];
        }
        v
    }
}

/// The `controller` column as indices into the campaign's controllers.
fn controller_codes(path: &Path, df: &DataFrame, controllers: &[String]) -> Result<Vec<u32>, OutputError> {
    let perr = |e: PolarsError| OutputError::polars(path, e);
    let mut codes = Vec::with_capacity(df.height());
    for name in columns::strs(df, "controller").map_err(perr)? {
        let code = controllers.iter().position(|c| *c == name).ok_or_else(|| {
            OutputError::format(
                path,
                format!(
                    "controller {name:?} is not one of the campaign's ({})",
                    controllers.join(", ")
                ),
            )
        })?;
        codes.push(code as u32);
    }
    Ok(codes)
}
