//! Reading `samples.parquet` back compactly: per row the sample index, controller and outcome
//! codes and the requested metric and parameter columns, for reports and threshold checks.

use std::path::Path;

use polars::prelude::*;
use polars_io::SerReader;
use polars_io::parquet::read::ParquetReader;

use super::OutputError;

/// Per-row view of a samples table.
pub struct SampleTable {
    pub controllers: Vec<String>,
    pub n_samples: usize,
    /// Row-major by (sample, controller) as in samples.parquet: outcome codes 0 completed,
    /// 1 diverged, 2 invalid.
    pub sample: Vec<u32>,
    pub controller: Vec<u32>,
    pub outcome: Vec<u8>,
    pub divergence_time: Vec<f64>,
    pub bounded: Vec<bool>,
    /// Metric columns by name.
    pub metrics: Vec<(String, Vec<f64>)>,
    /// Parameter columns that vary across samples, by name.
    pub parameters: Vec<(String, Vec<f64>)>,
}

fn read_columns(path: &Path, columns: &[String], rows: Option<usize>) -> Result<DataFrame, OutputError> {
    let file = std::fs::File::open(path).map_err(|e| OutputError::io(path, e))?;
    ParquetReader::new(file)
        .with_columns(Some(columns.to_vec()))
        .with_slice(rows.map(|n| (0, n)))
        .finish()
        .map_err(|e| OutputError::polars(path, e))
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

impl SampleTable {
    /// Reads what the report needs of `samples.parquet`: the first `cap` samples, every metric and
    /// the varying parameters.
    pub fn read(path: &Path, controllers: &[String], cap: usize, parameters: &[&str]) -> Result<Self, OutputError> {
        let metrics: Vec<&str> = crate::simulation::metrics::METRIC_COLUMNS
            .iter()
            .copied()
            .filter(|m| *m != "bounded")
            .collect();
        Self::read_selected(path, controllers, cap, &metrics, parameters)
    }

    /// Reads the first `cap` samples with the given metrics and parameter columns (those that vary).
    pub fn read_selected(
        path: &Path,
        controllers: &[String],
        cap: usize,
        metrics: &[&str],
        parameter_columns: &[&str],
    ) -> Result<Self, OutputError> {
        let perr = |e: PolarsError| OutputError::polars(path, e);
        let metric_names: Vec<String> = metrics.iter().map(|m| m.to_string()).collect();
        let mut cols: Vec<String> = ["sample", "controller", "outcome", "divergence_time_s", "bounded"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        cols.extend(metric_names.iter().cloned());
        cols.extend(parameter_columns.iter().map(|s| s.to_string()));
        let df = read_columns(path, &cols, Some(cap.saturating_mul(controllers.len())))?;
        let sample: Vec<u32> = df
            .column("sample")
            .map_err(perr)?
            .u64()
            .map_err(perr)?
            .iter()
            .map(|v| v.unwrap_or(0) as u32)
            .collect();
        let mut controller: Vec<u32> = Vec::with_capacity(df.height());
        for v in df.column("controller").map_err(perr)?.str().map_err(perr)?.iter() {
            let name = v.unwrap_or("");
            let code = controllers.iter().position(|c| c == name).ok_or_else(|| {
                OutputError::format(
                    path,
                    format!(
                        "controller {name:?} is not one of the campaign's ({})",
                        controllers.join(", ")
                    ),
                )
            })?;
            controller.push(code as u32);
        }
        let outcome: Vec<u8> = df
            .column("outcome")
            .map_err(perr)?
            .str()
            .map_err(perr)?
            .iter()
            .map(|v| match v {
                Some("completed") => 0,
                Some("diverged") => 1,
                _ => 2,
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
        let divergence_time = f64s(&df, "divergence_time_s").map_err(perr)?;
        let metrics = metric_names
            .iter()
            .map(|m| Ok((m.clone(), f64s(&df, m)?)))
            .collect::<PolarsResult<Vec<_>>>()
            .map_err(perr)?;
        let mut parameters = Vec::new();
        for &p in parameter_columns {
            let v = f64s(&df, p).map_err(perr)?;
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
            divergence_time,
            bounded,
            metrics,
            parameters,
        })
    }

    pub fn metric(&self, name: &str) -> &[f64] {
        &self.metrics.iter().find(|(n, _)| n == name).expect("a metric column").1
    }

    /// Rows of controller `c`.
    pub fn rows(&self, c: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.sample.len()).filter(move |&i| self.controller[i] as usize == c)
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
