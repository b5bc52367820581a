//! The self-contained HTML report (`index.html`): tables prepared here from [`ReportData`], the
//! figures embedded as data URIs, rendered with an embedded minijinja template whose `.html` name
//! turns on auto-escaping, so every string from a campaign file is escaped.

use std::path::{Path, PathBuf};

use base64::Engine;
use serde::Serialize;

use super::analysis::{self, Response};
use super::campaign_figures::{Figure, parameter_label};
use super::data::ReportData;
use crate::results::files::{OutputError, write_bytes_atomic};
use crate::results::format;
use crate::results::summary::{RateEvent, RateRow, Scope};
use crate::results::verdict::{ControllerVerdict, format_p};
use crate::simulation::metrics::Metric;

const TEMPLATE: &str = include_str!("templates/report.html");

#[derive(Serialize)]
struct SummaryRow {
    controller: String,
    runs: String,
    divergence: String,
    bounded: String,
    /// RMSE p50 / p95 per channel, diverged runs as worst.
    rmse: Vec<String>,
    saturation: String,
    /// Median motor-command variation (N/s): an MRAC that tracks by chattering shows here.
    variation: String,
    /// Completed runs, and the RMSE p50 / p95 over them only.
    completed: String,
    /// Diverged runs the completed-only quantiles leave out.
    left_out: String,
    rmse_completed: Vec<String>,
}

#[derive(Serialize)]
struct PairedRow {
    controller: String,
    metric: String,
    completed_only: bool,
    n: String,
    diverged: String,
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
    format::finite(v)
}

/// A metric as a reader names it, with its unit: `RMSE z (m)`, `saturated fraction`.
fn metric_label(m: Metric) -> String {
    let d = m.def();
    match d.unit {
        "1" => d.label.to_string(),
        unit => format!("{} ({unit})", d.label),
    }
}

/// A quantile: `∞` where diverged runs put it.
fn quantile(v: Option<f64>) -> String {
    match v {
        Some(f64::INFINITY) => "∞".into(),
        Some(v) => num(v),
        None => "–".into(),
    }
}

fn pct(est: f64, lo: f64, hi: f64) -> String {
    if est.is_finite() {
        format!("{:.1}% [{:.1}, {:.1}]", 100.0 * est, 100.0 * lo, 100.0 * hi)
    } else {
        "–".into()
    }
}

fn rate_pct(r: Option<&RateRow>) -> String {
    r.map(|r| format!("{} ({})", r.successes, pct(r.estimate, r.ci_low, r.ci_high)))
        .unwrap_or_default()
}

/// Renders and writes `index.html`.
pub fn write_report(dir: &Path, data: &ReportData, figures: &[Figure]) -> Result<PathBuf, OutputError> {
    let html = render(data, figures).map_err(|e| OutputError::format(dir, e))?;
    let path = dir.join("index.html");
    write_bytes_atomic(&path, html.as_bytes())?;
    Ok(path)
}

/// Per controller: runs, rates and the RMSE quantiles in both scopes.
fn summary_rows(data: &ReportData) -> Vec<SummaryRow> {
    let s = &data.summary;
    let quantiles = |c: &str, scope: Scope| -> Vec<String> {
        Metric::RMSE
            .iter()
            .map(|(m, _, _)| {
                s.distribution(c, *m, scope)
                    .map(|d| format!("{} / {}", quantile(d.stats.p50), quantile(d.stats.p95)))
                    .unwrap_or_default()
            })
            .collect()
    };
    // Medians over every flown run, a diverged one as worst (∞ once most diverged).
    let median = |c: &str, m: Metric, show: fn(f64) -> String| {
        s.distribution(c, m, Scope::DivergedAsWorst)
            .and_then(|d| d.stats.p50)
            .map(|v| if v.is_finite() { show(v) } else { "∞".into() })
            .unwrap_or_default()
    };
    data.campaign
        .controller_names()
        .iter()
        .map(|c| {
            let d = s.rate(c, RateEvent::Divergence);
            SummaryRow {
                controller: c.clone(),
                runs: d.map(|r| r.n.to_string()).unwrap_or_default(),
                divergence: rate_pct(d),
                bounded: rate_pct(s.rate(c, RateEvent::Bounded)),
                rmse: quantiles(c, Scope::DivergedAsWorst),
                saturation: median(c, Metric::SaturationFraction, |v| format!("{:.1}%", 100.0 * v)),
                variation: median(c, Metric::ThrustCmdVariation, |v| format!("{v:.0}")),
                completed: s
                    .distribution(c, Metric::RmseZ, Scope::CompletedOnly)
                    .map(|d| d.n.to_string())
                    .unwrap_or_default(),
                left_out: s
                    .distribution(c, Metric::RmseZ, Scope::CompletedOnly)
                    .map(|d| d.diverged.to_string())
                    .unwrap_or_default(),
                rmse_completed: quantiles(c, Scope::CompletedOnly),
            }
        })
        .collect()
}

/// Per controller but the baseline: paired comparisons of every metric in both scopes, and
/// McNemar on divergence.
fn paired_rows(data: &ReportData) -> (Vec<PairedRow>, Vec<McNemarRow>) {
    let s = &data.summary;
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let mut paired = Vec::new();
    let mut mcnemar = Vec::new();
    for c in data
        .campaign
        .controller_names()
        .iter()
        .filter(|c| c.as_str() != data.campaign.baseline())
    {
        for scope in Scope::ALL {
            for m in Metric::ALL.into_iter().filter(|m| *m != Metric::FlownS) {
                if let Some(p) = s.paired(c, m, scope).filter(|p| p.n > 0) {
                    paired.push(PairedRow {
                        controller: c.clone(),
                        metric: metric_label(m),
                        completed_only: scope == Scope::CompletedOnly,
                        n: p.n.to_string(),
                        diverged: p.diverged.to_string(),
                        better: pct(nan(p.fraction_better), p.ci_low, p.ci_high),
                        median: format!(
                            "{} [{}, {}]",
                            format::bound(nan(p.median)),
                            format::bound(nan(p.median_ci[0])),
                            format::bound(nan(p.median_ci[1]))
                        ),
                    });
                }
            }
        }
        if let Some(m) = s.mcnemar(c) {
            mcnemar.push(McNemarRow {
                controller: c.clone(),
                only_base: m.only_baseline.to_string(),
                only_ctrl: m.only_controller().to_string(),
                p: format_p(m.p_value),
            });
        }
    }
    (paired, mcnemar)
}

/// The sensitivity results worth reading (|PRCC| >= 0.1; on divergence only where there are
/// enough divergences to attribute), by controller and response.
fn sensitivity_rows(data: &ReportData) -> Vec<SensitivityRow> {
    let t = &data.table;
    let attributable = |controller: &str| {
        t.controllers.iter().position(|c| c == controller).is_some_and(|c| {
            let diverged = t.rows(c).filter(|&i| t.outcome[i].is_diverged()).count();
            analysis::divergence_attributable(diverged, t.flown_rows(c).count())
        })
    };
    let mut rows: Vec<SensitivityRow> = data
        .sensitivity
        .iter()
        .filter(|x| x.prcc.is_finite() && x.prcc.abs() >= 0.1)
        .filter(|x| x.response != Response::Diverged || attributable(&x.controller))
        .map(|x| SensitivityRow {
            controller: x.controller.clone(),
            metric: match x.response {
                Response::Metric(m) => metric_label(m),
                Response::Margin => "robustness margin".into(),
                Response::Diverged => "diverged (0/1)".into(),
            },
            parameter: parameter_label(&x.parameter),
            prcc: format!("{:+.3}", x.prcc),
            p: format_p(x.p_value),
            n: x.n,
        })
        .collect();
    rows.sort_by_key(|r| (r.controller.clone(), r.metric.clone()));
    rows
}

/// Per controller, in a sentence, what drives its divergence: nothing when it never diverged,
/// no attribution from a handful of events.
fn drivers(data: &ReportData) -> Vec<Driver> {
    let t = &data.table;
    data.campaign
        .controller_names()
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let flown = t.flown_rows(c).count();
            let diverged = t.rows(c).filter(|&i| t.outcome[i].is_diverged()).count();
            let d = analysis::drivers(&data.sensitivity, name, Response::Diverged);
            let text = if diverged == 0 {
                format!("never diverged in {flown} runs.")
            } else if !analysis::divergence_attributable(diverged, flown) {
                format!(
                    "diverged in {diverged} of {flown} runs: too few divergences or completions to attribute to a parameter (at least {} of each).",
                    analysis::MIN_ATTRIBUTED_EVENTS
                )
            } else if d.is_empty() {
                format!(
                    "diverged in {diverged} of {flown} runs; no sampled parameter has a significant rank correlation with it (|PRCC| ≥ 0.1, p < 0.01)."
                )
            } else {
                let list: Vec<String> = d
                    .iter()
                    .take(3)
                    .map(|s| format!("{} (PRCC {:+.2})", parameter_label(&s.parameter), s.prcc))
                    .collect();
                format!("diverged in {diverged} of {flown} runs, driven by {}.", list.join(", "))
            };
            Driver {
                controller: name.clone(),
                text,
            }
        })
        .collect()
}

/// The figures as data URIs.
fn figure_contexts(data: &ReportData, figures: &[Figure]) -> Vec<FigureCtx> {
    figures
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
        .collect()
}

/// The worst samples, with the command that flies each again.
fn worst_rows(data: &ReportData) -> Vec<WorstRow> {
    // Relative to the report's folder, so the command still works once the folder is moved (a CI
    // artifact): run it there.
    data.worst
        .iter()
        .flatten()
        .map(|w| WorstRow {
            controller: w.controller.clone(),
            sample: w.sample,
            outcome: w.outcome.to_string(),
            final_window: num(w.final_window_error_max),
            rmse_z: num(w.rmse_z_m),
            rmse_phi: num(w.rmse_phi_deg),
            command: format!("quadmc rerun campaign.toml --sample {}", w.sample),
        })
        .collect()
}

#[derive(Serialize)]
struct SearchRow {
    controller: String,
    method: String,
    simulations: usize,
    margin: String,
    outcome: String,
    failures: String,
    random_margin: String,
    random_failures: String,
    others: String,
    command: String,
    parameters: String,
    /// What happened, in words (restarts from the random samples, which went lowest).
    notes: Vec<String>,
    figure: String,
}

#[derive(Serialize)]
struct EstimateRow {
    controller: String,
    probability: String,
    interval: String,
    cov: String,
    levels: String,
    simulations: usize,
    method: String,
    seed: u64,
}

fn signed(v: Option<f64>) -> String {
    v.map(|v| format!("{v:+.4}")).unwrap_or_else(|| "–".into())
}

fn failures(n: usize, first: Option<usize>) -> String {
    match first {
        Some(i) => format!("{n} / {i}"),
        None => "0 / –".into(),
    }
}

/// One row per search found in the campaign folder, with its convergence figure.
fn search_rows(data: &ReportData) -> Vec<SearchRow> {
    data.searches
        .iter()
        .map(|(dir, s)| {
            let w = s.worst.as_ref();
            let bytes = std::fs::read(dir.join("convergence.png")).unwrap_or_default();
            SearchRow {
                controller: s.controller.clone(),
                method: s.method.clone(),
                simulations: s.simulations,
                margin: match w {
                    Some(w) if w.source == "random" => format!("{} (a random sample)", signed(Some(w.margin))),
                    _ => signed(w.map(|w| w.margin)),
                },
                outcome: w
                    .map(|w| match &w.category {
                        Some(c) => format!("{} ({c})", w.outcome),
                        None => w.outcome.to_string(),
                    })
                    .unwrap_or_default(),
                failures: failures(s.failures, s.first_failure),
                random_margin: signed(s.random.as_ref().and_then(|r| r.best_margin)),
                random_failures: s
                    .random
                    .as_ref()
                    .map(|r| failures(r.failures, r.first_failure))
                    .unwrap_or_else(|| "not flown".into()),
                others: w
                    .map(|w| {
                        w.controllers
                            .iter()
                            .map(|c| format!("{} {} ({})", c.controller, signed(c.margin), c.outcome))
                            .collect::<Vec<_>>()
                            .join("; ")
                    })
                    .unwrap_or_default(),
                notes: s.notes.clone(),
                command: if w.is_some() {
                    let sub = dir.strip_prefix(&data.dir).unwrap_or(dir);
                    format!("quadmc simulate {}", sub.join("worst.toml").display())
                } else {
                    "no worst point (no run had a margin)".into()
                },
                parameters: w
                    .map(|w| {
                        w.parameters
                            .iter()
                            .map(|(k, v)| format!("{} = {}", k, format::finite(*v)))
                            .collect::<Vec<_>>()
                            .join(", ")
                    })
                    .unwrap_or_default(),
                figure: format!(
                    "data:image/png;base64,{}",
                    base64::engine::general_purpose::STANDARD.encode(bytes)
                ),
            }
        })
        .collect()
}

#[derive(Serialize)]
struct SobolStudy {
    heading: String,
    rows: Vec<SobolRow>,
    figure: String,
}

#[derive(Serialize)]
struct SobolRow {
    controller: String,
    failed: String,
    response: String,
    top: String,
    s1_sum: String,
}

/// Each Sobol' study found in the campaign folder: per controller and response (margin,
/// failure) the inputs of largest total index, and its figure.
fn sobol_studies(data: &ReportData) -> Vec<SobolStudy> {
    use crate::report::sobol::{RESPONSES, ranked, with_interval};
    data.sobol
        .iter()
        .map(|(dir, s)| {
            let mut rows = Vec::new();
            for f in &s.flights {
                for (response, label) in RESPONSES {
                    let r = ranked(s, &f.controller, response);
                    let top = match &r.status {
                        Some(why) => format!("no indices: {why}"),
                        None => {
                            r.inputs
                                .iter()
                                .take(3)
                                .map(|x| {
                                    let st = with_interval(x.st, x.st_low, x.st_high);
                                    let s1 = with_interval(x.s1, x.s1_low, x.s1_high);
                                    format!("{}: ST {st}, S1 {s1}", x.input)
                                })
                                .collect::<Vec<_>>()
                                .join("; ")
                                + &r.caution.map(|c| format!(". Caution: {c}")).unwrap_or_default()
                        }
                    };
                    rows.push(SobolRow {
                        controller: f.controller.clone(),
                        failed: format!("{} / {}", f.failed, f.flights),
                        response: label.to_string(),
                        top,
                        s1_sum: r.s1_sum,
                    });
                }
            }
            let bytes = std::fs::read(dir.join("sobol.png")).unwrap_or_default();
            let grouped = s.groups.iter().any(|(_, c)| c.len() > 1);
            SobolStudy {
                heading: format!(
                    "{}/: N = {} rows, {} inputs ({}), {} simulations, seed {}, {:.0}% intervals from {} bootstrap resamples",
                    dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                    s.rows,
                    s.groups.len(),
                    if grouped {
                        "groups of the sampled coordinates"
                    } else {
                        "the sampled coordinates"
                    },
                    s.simulations,
                    s.seed,
                    100.0 * s.confidence,
                    s.bootstrap
                ),
                rows,
                figure: format!(
                    "data:image/png;base64,{}",
                    base64::engine::general_purpose::STANDARD.encode(bytes)
                ),
            }
        })
        .collect()
}

/// One row per rare-event estimate found in the campaign folder.
fn estimate_rows(data: &ReportData) -> Vec<EstimateRow> {
    data.estimates
        .iter()
        .map(|(_, e)| EstimateRow {
            controller: e.controller.clone(),
            probability: match e.upper_bound {
                Some(b) => format!("≤ {b:.2e} (no failure reached)"),
                None if e.claim == "not_estimated" => "not estimated (no failure reached)".into(),
                None => format!("{:.3e}", e.probability),
            },
            interval: match e.upper_bound {
                Some(_) => format!(
                    "{:.0}% one-sided, from {} independent draws",
                    100.0 * e.confidence,
                    e.bound_draws
                ),
                None if e.claim == "not_estimated" => "–".into(),
                None => format!(
                    "{:.0}% [{:.2e}, {:.2e}]",
                    100.0 * e.confidence,
                    e.interval_low,
                    e.interval_high
                ),
            },
            cov: match (e.cov_interval, e.ess) {
                (Some(c), Some(ess)) => format!("{c:.2} (ESS {ess:.0})"),
                (Some(c), None) => format!("{c:.2}"),
                _ => "–".into(),
            },
            levels: format!("{} × {}", e.levels, e.samples_per_level),
            simulations: e.simulations,
            method: e.method.clone(),
            seed: e.seed,
        })
        .collect()
}

/// The HTML text of the report.
pub fn render(data: &ReportData, figures: &[Figure]) -> Result<String, String> {
    let names = data.campaign.controller_names();
    let rmse_headers: Vec<String> = Metric::RMSE
        .iter()
        .map(|(_, l, u)| format!("RMSE {l} ({u}) p50 / p95"))
        .collect();
    let (paired_rows, mcnemar_rows) = paired_rows(data);
    let mut env = minijinja::Environment::new();
    // Verdict sentences are written to follow a colon; as a sentence of their own they start upper-case.
    env.add_filter("capitalize_first", |s: String| -> String {
        let mut c = s.chars();
        c.next()
            .map(|f| f.to_uppercase().chain(c).collect())
            .unwrap_or_default()
    });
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
        checks: Option<&'a crate::checks::CheckReport>,
        verdicts: &'a [ControllerVerdict],
        minimum_relevant_difference: String,
        drivers: Vec<Driver>,
        analysis_cap: usize,
        sensitivity_rows: Vec<SensitivityRow>,
        figures: Vec<FigureCtx>,
        worst: Vec<WorstRow>,
        searches: Vec<SearchRow>,
        estimates: Vec<EstimateRow>,
        sobol: Vec<SobolStudy>,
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
        controllers: names,
        baseline: data.campaign.baseline(),
        rmse_headers,
        summary_rows: summary_rows(data),
        paired_rows,
        mcnemar_rows,
        checks: data.checks.as_ref(),
        verdicts: &data.verdicts,
        minimum_relevant_difference: format!("{}%", 100.0 * data.campaign.minimum_relevant_difference()),
        drivers: drivers(data),
        analysis_cap: analysis::ANALYSIS_SAMPLE_CAP,
        sensitivity_rows: sensitivity_rows(data),
        figures: figure_contexts(data, figures),
        worst: worst_rows(data),
        searches: search_rows(data),
        estimates: estimate_rows(data),
        sobol: sobol_studies(data),
        provenance: &data.manifest.provenance,
        runs: &data.manifest.runs,
        campaign_toml: &data.campaign_toml,
    }))
    .map_err(|e| e.to_string())
}
