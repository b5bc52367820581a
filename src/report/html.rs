//! The self-contained HTML report (`index.html`): tables prepared here from [`ReportData`], the
//! figures embedded as data URIs, rendered with an embedded minijinja template whose `.html` name
//! turns on auto-escaping, so every string from a campaign file is escaped.

use std::path::{Path, PathBuf};

use base64::Engine;
use serde::Serialize;

use super::ReportData;
use super::analysis::{self, RMSE_CHANNELS};
use super::campaign_figures::{Figure, parameter_label};
use super::figures::{f64_column, str_column};
use crate::results::{OutputError, write_bytes_atomic};

const TEMPLATE: &str = include_str!("templates/report.html");

#[derive(Serialize)]
struct SummaryRow {
    controller: String,
    runs: String,
    divergence: String,
    bounded: String,
    rmse: Vec<String>,
    saturation: String,
}

#[derive(Serialize)]
struct PairedRow {
    controller: String,
    metric: String,
    n: String,
    better: String,
    median: String,
}

#[derive(Serialize)]
struct McNemarRow {
    controller: String,
    only_base: String,
    only_ctrl: String,
    p: String,
}

#[derive(Serialize)]
struct SensitivityRow {
    controller: String,
    metric: String,
    parameter: String,
    prcc: String,
    p: String,
    n: usize,
}

#[derive(Serialize)]
struct Driver {
    controller: String,
    text: String,
}

#[derive(Serialize)]
struct FigureCtx {
    title: String,
    caption: String,
    data_uri: String,
}

#[derive(Serialize)]
struct WorstRow {
    controller: String,
    sample: u64,
    outcome: String,
    final_window: String,
    rmse_z: String,
    rmse_phi: String,
    command: String,
}

fn num(v: f64) -> String {
    if v.is_finite() {
        super::plot::format_value(v)
    } else {
        "–".into()
    }
}

fn pct(est: f64, lo: f64, hi: f64) -> String {
    if est.is_finite() {
        format!("{:.1}% [{:.1}, {:.1}]", 100.0 * est, 100.0 * lo, 100.0 * hi)
    } else {
        "–".into()
    }
}

/// Renders and writes `index.html`.
pub fn write_report(dir: &Path, data: &ReportData, figures: &[Figure]) -> Result<PathBuf, OutputError> {
    let html = render(data, figures).map_err(|e| OutputError::format(dir, e))?;
    let path = dir.join("index.html");
    write_bytes_atomic(&path, html.as_bytes())?;
    Ok(path)
}

/// The HTML text of the report.
pub fn render(data: &ReportData, figures: &[Figure]) -> Result<String, String> {
    let s = &data.summary;
    let e = |e: polars::prelude::PolarsError| e.to_string();
    let kind = str_column(s, "kind").map_err(e)?;
    let ctrl = str_column(s, "controller").map_err(e)?;
    let metric = str_column(s, "metric").map_err(e)?;
    let col = |n: &str| f64_column(s, n).map_err(|x| x.to_string());
    let (n, succ, est, lo, hi, p50, p95, plo, phi, pval) = (
        col("n")?,
        col("successes")?,
        col("estimate")?,
        col("ci_low")?,
        col("ci_high")?,
        col("p50")?,
        col("p95")?,
        col("p50_ci_low")?,
        col("p50_ci_high")?,
        col("p_value")?,
    );
    let find = |k: &str, c: &str, m: &str| (0..kind.len()).find(|&i| kind[i] == k && ctrl[i] == c && metric[i] == m);
    let names = data.campaign.controller_names().to_vec();

    let summary_rows: Vec<SummaryRow> = names
        .iter()
        .map(|c| {
            let d = find("rate", c, "divergence_rate");
            let b = find("rate", c, "bounded_rate");
            SummaryRow {
                controller: c.clone(),
                runs: d.map(|i| format!("{}", n[i])).unwrap_or_default(),
                divergence: d.map(|i| pct(est[i], lo[i], hi[i])).unwrap_or_default(),
                bounded: b.map(|i| pct(est[i], lo[i], hi[i])).unwrap_or_default(),
                rmse: RMSE_CHANNELS
                    .iter()
                    .map(|(m, _, _)| {
                        find("distribution", c, m)
                            .map(|i| format!("{} / {}", num(p50[i]), num(p95[i])))
                            .unwrap_or_default()
                    })
                    .collect(),
                saturation: find("distribution", c, "saturation_fraction")
                    .map(|i| format!("{:.1}%", 100.0 * p50[i]))
                    .unwrap_or_default(),
            }
        })
        .collect();
    let rmse_headers: Vec<String> = RMSE_CHANNELS
        .iter()
        .map(|(_, l, u)| format!("RMSE {l} ({u}) p50 / p95"))
        .collect();

    let mut paired_rows = Vec::new();
    let mut mcnemar_rows = Vec::new();
    for c in names.iter().filter(|c| **c != data.campaign.baseline()) {
        for m in crate::results::summary::distribution_metrics()
            .into_iter()
            .filter(|m| *m != "flown_s")
        {
            if let Some(i) = find("paired", c, m).filter(|&i| n[i] > 0.0) {
                paired_rows.push(PairedRow {
                    controller: c.clone(),
                    metric: m.into(),
                    n: format!("{}", n[i]),
                    better: pct(est[i], lo[i], hi[i]),
                    median: format!("{} [{}, {}]", num(p50[i]), num(plo[i]), num(phi[i])),
                });
            }
        }
        if let Some(i) = find("paired", c, "divergence") {
            mcnemar_rows.push(McNemarRow {
                controller: c.clone(),
                only_base: format!("{}", succ[i]),
                only_ctrl: format!("{}", n[i] - succ[i]),
                p: format!("{:.3}", pval[i]),
            });
        }
    }

    let mut sensitivity_rows: Vec<SensitivityRow> = data
        .sensitivity
        .iter()
        .filter(|x| x.prcc.is_finite() && x.prcc.abs() >= 0.1)
        .map(|x| SensitivityRow {
            controller: x.controller.clone(),
            metric: x.metric.clone(),
            parameter: parameter_label(&x.parameter),
            prcc: format!("{:+.3}", x.prcc),
            p: if x.p_value < 1e-4 {
                "< 1e-4".into()
            } else {
                format!("{:.4}", x.p_value)
            },
            n: x.n,
        })
        .collect();
    sensitivity_rows.sort_by_key(|r| (r.controller.clone(), r.metric.clone()));

    let drivers: Vec<Driver> = names
        .iter()
        .filter_map(|c| {
            let d = analysis::drivers(&data.sensitivity, c, "diverged");
            if d.is_empty() {
                return None;
            }
            let list: Vec<String> = d
                .iter()
                .take(3)
                .map(|s| format!("{} (PRCC {:+.2})", parameter_label(&s.parameter), s.prcc))
                .collect();
            Some(Driver {
                controller: c.clone(),
                text: format!("divergence is driven by {}", list.join(", ")),
            })
        })
        .collect();

    let figures_ctx: Vec<FigureCtx> = figures
        .iter()
        .map(|f| {
            let bytes = std::fs::read(data.dir.join(&f.file)).unwrap_or_default();
            FigureCtx {
                title: f.title.clone(),
                caption: f.caption.clone(),
                data_uri: format!(
                    "data:image/png;base64,{}",
                    base64::engine::general_purpose::STANDARD.encode(bytes)
                ),
            }
        })
        .collect();

    let campaign_file = data.dir.join("campaign.toml");
    let worst: Vec<WorstRow> = data
        .worst
        .iter()
        .flatten()
        .map(|w| WorstRow {
            controller: w.controller.clone(),
            sample: w.sample,
            outcome: if w.outcome == "diverged" {
                format!("diverged at {:.3} s", w.divergence_time_s)
            } else {
                w.outcome.clone()
            },
            final_window: num(w.final_window_error_max),
            rmse_z: num(w.rmse_z_m),
            rmse_phi: num(w.rmse_phi_deg),
            command: format!("quadmc rerun {} --sample {}", campaign_file.display(), w.sample),
        })
        .collect();

    let mut env = minijinja::Environment::new();
    env.add_template("report.html", TEMPLATE).map_err(|e| e.to_string())?;
    let tmpl = env.get_template("report.html").map_err(|e| e.to_string())?;
    #[derive(Serialize)]
    struct Ctx<'a> {
        name: &'a str,
        description: &'a str,
        samples: u64,
        sampling: String,
        controllers: &'a [String],
        baseline: &'a str,
        rmse_headers: Vec<String>,
        summary_rows: Vec<SummaryRow>,
        paired_rows: Vec<PairedRow>,
        mcnemar_rows: Vec<McNemarRow>,
        checks: &'a Option<serde_json::Value>,
        drivers: Vec<Driver>,
        analysis_cap: usize,
        sensitivity_rows: Vec<SensitivityRow>,
        figures: Vec<FigureCtx>,
        worst: Vec<WorstRow>,
        provenance: &'a crate::results::provenance::Provenance,
        runs: &'a [crate::results::manifest::RunStats],
        campaign_toml: &'a str,
    }
    tmpl.render(minijinja::value::Serde(Ctx {
        name: data.campaign.name(),
        description: data.campaign.description(),
        samples: data.campaign.samples(),
        sampling: serde_json::to_value(data.campaign.sampling())
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        controllers: &names,
        baseline: data.campaign.baseline(),
        rmse_headers,
        summary_rows,
        paired_rows,
        mcnemar_rows,
        checks: &data.checks,
        drivers,
        analysis_cap: analysis::ANALYSIS_SAMPLE_CAP,
        sensitivity_rows,
        figures: figures_ctx,
        worst,
        provenance: &data.manifest.provenance,
        runs: &data.manifest.runs,
        campaign_toml: &data.campaign_toml,
    }))
    .map_err(|e| e.to_string())
}
