//! The PNG figures of a campaign report, drawn from [`ReportData`], one function per figure: RMSE
//! ECDFs, paired scatters, box plots by controller, parameter sweeps, binned divergence rates, the
//! sensitivity bars, the failure map, time-series envelopes (the paper's figures with uncertainty
//! bands) and the running estimates. Statistics come prepared; this module only arranges and draws.

use std::path::Path;

use plotters::style::RGBColor;

use super::analysis::{self, SENSITIVITY_RESPONSES};
use super::data::ReportData;
use super::plot::{self, Band, BarPanel, BoxPanel, ErrorBars, LinePanel, LineStyle, Marker, PointSet, Series};
use crate::model::parameters;
use crate::results::files::OutputError;
use crate::results::format::sig3;
use crate::results::table::Outcome;
use crate::simulation::metrics::Metric;

/// A written figure, for the HTML report.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Figure {
    pub file: String,
    pub title: String,
    pub caption: String,
}

impl Figure {
    fn new(path: &Path, title: &str, caption: &str) -> Self {
        Self {
            file: format!("plots/{}", path.file_name().expect("a file").to_string_lossy()),
            title: title.into(),
            caption: caption.into(),
        }
    }
}

/// A file-name-safe form of a controller name (sweeps put `[`, `=` and `,` in names).
pub fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Axis label of a parameter column (`mass_kg` -> `mass (kg)`), from the parameter registry.
pub fn parameter_label(column: &str) -> String {
    parameters::by_column(column)
        .map(|p| p.label())
        .unwrap_or_else(|| column.to_string())
}

/// The campaign-file key of a parameter column, for short bar labels.
fn short_parameter(column: &str) -> String {
    parameters::by_column(column)
        .map(|p| p.key)
        .unwrap_or(column)
        .to_string()
}

const DIVERGED: RGBColor = RGBColor(214, 39, 40);

/// Draws every figure into `dir/plots`; returns them in report order.
pub fn campaign_figures(dir: &Path, data: &ReportData) -> Result<Vec<Figure>, OutputError> {
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(|e| OutputError::io(&plots, e))?;
    let mut figs = vec![rmse_ecdf(&plots, data)?];
    let base = data.campaign.baseline_index();
    for c in (0..data.table.controllers.len()).filter(|c| *c != base) {
        figs.push(paired_scatter(&plots, data, c)?);
    }
    figs.push(metrics_boxplot(&plots, data)?);
    if !data.table.parameters.is_empty() {
        for (metric, label, unit) in Metric::RMSE {
            figs.push(parameters_vs_rmse(&plots, data, metric, label, unit)?);
        }
        figs.push(parameters_vs_divergence(&plots, data)?);
        for c in 0..data.table.controllers.len() {
            figs.push(sensitivity(&plots, data, c)?);
        }
        figs.extend(failure_map(&plots, data)?);
    }
    if data.envelopes.is_some() {
        for c in 0..data.table.controllers.len() {
            figs.push(envelope(&plots, data, c)?);
        }
    }
    figs.push(convergence(&plots, data)?);
    Ok(figs)
}

/// ECDFs of the RMSE channels over completed runs.
fn rmse_ecdf(plots: &Path, data: &ReportData) -> Result<Figure, OutputError> {
    let t = &data.table;
    let mut panels = Vec::new();
    for (metric, label, unit) in Metric::RMSE {
        let values = t.metric(metric);
        let mut series = Vec::new();
        for (c, cname) in t.controllers.iter().enumerate() {
            let mut v: Vec<f64> = t
                .rows(c)
                .filter(|&i| t.outcome[i] == Outcome::Completed)
                .map(|i| values[i])
                .filter(|x| x.is_finite())
                .collect();
            v.sort_by(f64::total_cmp);
            // The legend quotes the summary (all samples); the curve may be capped.
            let (p50, p95) = match data.quantiles(cname, metric) {
                Some(q) => (q[2], q[4]),
                None => (
                    crate::stats::quantile_sorted(&v, 0.5),
                    crate::stats::quantile_sorted(&v, 0.95),
                ),
            };
            series.push(Series {
                label: format!("{cname}: p50 {}, p95 {}", sig3(p50), sig3(p95)),
                color: plot::color(c),
                style: LineStyle::Solid,
                width: 2,
                points: analysis::ecdf(v.into_iter(), 800),
            });
        }
        panels.push(LinePanel {
            title: format!("RMSE of {label} (completed runs)"),
            x_label: format!("RMSE {label} ({unit})"),
            y_label: "fraction of samples ≤ x".into(),
            series,
            y_range: Some((0.0, 1.02)),
            legend_lower_right: true,
            ..Default::default()
        });
    }
    let path = plots.join("rmse_ecdf.png");
    plot::line_grid(
        &path,
        &format!("{}: distribution of tracking RMSE", data.campaign.name()),
        &panels,
        2,
    )?;
    Ok(Figure::new(
        &path,
        "Distribution of the RMSE",
        "Empirical CDFs over completed runs; the legend gives the median and 95th percentile.",
    ))
}

/// Controller `c` against the baseline, sample by sample, per RMSE channel.
fn paired_scatter(plots: &Path, data: &ReportData, c: usize) -> Result<Figure, OutputError> {
    let t = &data.table;
    let (cname, baseline) = (&t.controllers[c], data.campaign.baseline());
    let base_rows = t.row_by_sample(data.campaign.baseline_index());
    let rows = t.row_by_sample(c);
    let mut panels = Vec::new();
    for (metric, label, unit) in Metric::RMSE {
        let v = t.metric(metric);
        let (mut both, mut ctrl_div, mut base_div) = (Vec::new(), Vec::new(), Vec::new());
        for s in 0..t.n_samples {
            let (Some(b), Some(x)) = (base_rows[s], rows[s]) else {
                continue;
            };
            match (t.outcome[b], t.outcome[x]) {
                (Outcome::Completed, Outcome::Completed) => both.push((v[b], v[x])),
                (Outcome::Completed, Outcome::Diverged) => ctrl_div.push(v[b]),
                (Outcome::Diverged, Outcome::Completed) => base_div.push(v[x]),
                _ => {}
            }
        }
        // One range for both axes, covering every value drawn (diverged ones sit on an edge).
        let all = || {
            both.iter()
                .flat_map(|p| [p.0, p.1])
                .chain(ctrl_div.iter().copied())
                .chain(base_div.iter().copied())
                .filter(|v| v.is_finite())
        };
        let lo = all().fold(f64::INFINITY, f64::min);
        let hi = all().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() {
            plot::padded(lo, hi)
        } else {
            (0.0, 1.0)
        };
        let better = both.iter().filter(|p| p.1 < p.0).count();
        let mut points = vec![PointSet {
            label: format!("both completed: {cname} lower in {better} of {}", both.len()),
            color: plot::color(c),
            marker: Marker::Dot,
            size: 3,
            points: both,
        }];
        if !ctrl_div.is_empty() {
            points.push(PointSet {
                label: format!("{cname} diverged ({}), at the top", ctrl_div.len()),
                color: DIVERGED,
                marker: Marker::Cross,
                size: 5,
                points: ctrl_div.into_iter().map(|b| (b, hi)).collect(),
            });
        }
        if !base_div.is_empty() {
            points.push(PointSet {
                label: format!("{baseline} diverged ({}), at the right", base_div.len()),
                color: RGBColor(120, 60, 160),
                marker: Marker::Cross,
                size: 5,
                points: base_div.into_iter().map(|x| (hi, x)).collect(),
            });
        }
        panels.push(LinePanel {
            title: format!("RMSE of {label}, paired by sample"),
            x_label: format!("{baseline} ({unit})"),
            y_label: format!("{cname} ({unit})"),
            points,
            diagonal: true,
            x_range: Some((lo, hi)),
            y_range: Some((lo, hi)),
            ..Default::default()
        });
    }
    let path = plots.join(format!("paired_{}.png", file_safe(cname)));
    plot::line_grid(
        &path,
        &format!("{}: {cname} against {baseline}", data.campaign.name()),
        &panels,
        2,
    )?;
    Ok(Figure::new(
        &path,
        &format!("Paired comparison: {cname}"),
        "Each point is one sample flown by both controllers; below the diagonal the controller tracks better than the baseline. Diverged runs are crosses on the edge.",
    ))
}

/// Box plots of every metric by controller, from the summary's quantiles.
fn metrics_boxplot(plots: &Path, data: &ReportData) -> Result<Figure, OutputError> {
    let mut panels = Vec::new();
    for m in Metric::ALL.into_iter().filter(|m| *m != Metric::FlownS) {
        let boxes: Vec<(String, RGBColor, [f64; 5])> = data
            .table
            .controllers
            .iter()
            .enumerate()
            .map(|(c, cname)| {
                (
                    cname.clone(),
                    plot::color(c),
                    data.quantiles(cname, m).unwrap_or([f64::NAN; 5]),
                )
            })
            .collect();
        if boxes.iter().all(|b| b.2.iter().all(|v| v.is_nan())) {
            continue;
        }
        panels.push(BoxPanel {
            title: m.column().to_string(),
            y_label: String::new(),
            boxes,
        });
    }
    let path = plots.join("metrics_boxplot.png");
    plot::box_grid(
        &path,
        &format!(
            "{}: every metric by controller (p5, p25, p50, p75, p95)",
            data.campaign.name()
        ),
        &panels,
        3,
    )?;
    Ok(Figure::new(
        &path,
        "Metrics by controller",
        "Boxes span p25-p75 with the median; whiskers p5 and p95; over completed runs.",
    ))
}

/// Every sampled parameter against one RMSE channel, completed runs.
fn parameters_vs_rmse(
    plots: &Path,
    data: &ReportData,
    metric: Metric,
    label: &str,
    unit: &str,
) -> Result<Figure, OutputError> {
    let t = &data.table;
    let v = t.metric(metric);
    let panels: Vec<LinePanel> = t
        .parameters
        .iter()
        .map(|(pname, pv)| LinePanel {
            title: format!("RMSE {label} vs {}", parameter_label(pname)),
            x_label: parameter_label(pname),
            y_label: format!("RMSE {label} ({unit})"),
            points: t
                .controllers
                .iter()
                .enumerate()
                .map(|(c, cname)| PointSet {
                    label: cname.clone(),
                    color: plot::color(c),
                    marker: Marker::Dot,
                    size: 2,
                    points: t
                        .rows(c)
                        .filter(|&i| t.outcome[i] == Outcome::Completed)
                        .take(3000)
                        .map(|i| (pv[i], v[i]))
                        .collect(),
                })
                .collect(),
            ..Default::default()
        })
        .collect();
    let path = plots.join(format!("parameters_vs_{}.png", metric.column()));
    plot::line_grid(
        &path,
        &format!(
            "{}: sampled parameters against the RMSE of {label}",
            data.campaign.name()
        ),
        &panels,
        3,
    )?;
    Ok(Figure::new(
        &path,
        &format!("Parameters against RMSE {label}"),
        "Each point is a completed run (at most 3000 per controller).",
    ))
}

/// Divergence rate in deciles of each sampled parameter.
fn parameters_vs_divergence(plots: &Path, data: &ReportData) -> Result<Figure, OutputError> {
    let t = &data.table;
    let panels: Vec<LinePanel> = t
        .parameters
        .iter()
        .map(|(pname, pv)| LinePanel {
            title: format!("divergence vs {}", parameter_label(pname)),
            x_label: parameter_label(pname),
            y_label: "divergence rate".into(),
            error_bars: t
                .controllers
                .iter()
                .enumerate()
                .map(|(c, cname)| ErrorBars {
                    label: cname.clone(),
                    color: plot::color(c),
                    points: analysis::divergence_by_bin(t, c, pv, 10),
                })
                .collect(),
            y_range: Some((-0.02, 1.02)),
            ..Default::default()
        })
        .collect();
    let path = plots.join("parameters_vs_divergence.png");
    plot::line_grid(
        &path,
        &format!(
            "{}: divergence rate in deciles of each parameter (95% Clopper-Pearson)",
            data.campaign.name()
        ),
        &panels,
        3,
    )?;
    Ok(Figure::new(
        &path,
        "Divergence against the parameters",
        "Divergence rate in ten equal-count bins of each parameter, with 95% Clopper-Pearson intervals.",
    ))
}

/// Controller `c`'s partial rank correlations of every parameter on every response.
fn sensitivity(plots: &Path, data: &ReportData, c: usize) -> Result<Figure, OutputError> {
    let t = &data.table;
    let cname = &t.controllers[c];
    let panels: Vec<BarPanel> = SENSITIVITY_RESPONSES
        .iter()
        .filter(|r| {
            data.sensitivity
                .iter()
                .any(|s| s.controller == *cname && s.response == **r && s.prcc.is_finite())
        })
        .map(|r| BarPanel {
            title: format!("PRCC on {}", r.name()),
            y_label: "|PRCC|".into(),
            bars: t
                .parameters
                .iter()
                .map(|(p, _)| {
                    let s = data
                        .sensitivity
                        .iter()
                        .find(|s| s.controller == *cname && s.response == *r && &s.parameter == p);
                    let prcc = s.map(|s| s.prcc).unwrap_or(f64::NAN);
                    let color = if prcc < 0.0 {
                        RGBColor(31, 119, 180)
                    } else {
                        RGBColor(214, 39, 40)
                    };
                    (short_parameter(p), prcc.abs(), color)
                })
                .collect(),
        })
        .collect();
    let path = plots.join(format!("sensitivity_{}.png", file_safe(cname)));
    plot::bar_grid(
        &path,
        &format!(
            "{}: {cname}, partial rank correlation (red positive, blue negative)",
            data.campaign.name()
        ),
        &panels,
        2,
    )?;
    Ok(Figure::new(
        &path,
        &format!("Sensitivity: {cname}"),
        "Absolute partial rank correlation coefficient of each sampled parameter on each metric; red bars increase the metric, blue decrease it.",
    ))
}

/// Outcome of every sample over the two most influential parameters, when there are any.
fn failure_map(plots: &Path, data: &ReportData) -> Result<Option<Figure>, OutputError> {
    let t = &data.table;
    let Some((px, py)) = analysis::failure_map_parameters(&data.sensitivity, t) else {
        return Ok(None);
    };
    let xv = &t.parameters.iter().find(|(n, _)| *n == px).expect("a parameter").1;
    let yv = &t.parameters.iter().find(|(n, _)| *n == py).expect("a parameter").1;
    let panels: Vec<LinePanel> = t
        .controllers
        .iter()
        .enumerate()
        .map(|(c, cname)| {
            let pick = |f: &dyn Fn(usize) -> bool| -> Vec<(f64, f64)> {
                t.rows(c).filter(|&i| f(i)).take(4000).map(|i| (xv[i], yv[i])).collect()
            };
            LinePanel {
                title: cname.clone(),
                x_label: parameter_label(&px),
                y_label: parameter_label(&py),
                points: vec![
                    PointSet {
                        label: "bounded".into(),
                        color: RGBColor(44, 160, 44),
                        marker: Marker::Dot,
                        size: 3,
                        points: pick(&|i| t.outcome[i] == Outcome::Completed && t.bounded[i]),
                    },
                    PointSet {
                        label: "completed, not bounded".into(),
                        color: RGBColor(255, 127, 14),
                        marker: Marker::Dot,
                        size: 3,
                        points: pick(&|i| t.outcome[i] == Outcome::Completed && !t.bounded[i]),
                    },
                    PointSet {
                        label: "diverged".into(),
                        color: DIVERGED,
                        marker: Marker::Cross,
                        size: 4,
                        points: pick(&|i| t.outcome[i] == Outcome::Diverged),
                    },
                ],
                ..Default::default()
            }
        })
        .collect();
    let path = plots.join("failure_map.png");
    plot::line_grid(
        &path,
        &format!(
            "{}: outcome over the two most influential parameters",
            data.campaign.name()
        ),
        &panels,
        2.min(panels.len()),
    )?;
    Ok(Some(Figure::new(
        &path,
        "Failure map",
        &format!(
            "Outcome of each sample over {} and {}, the parameters with the largest rank correlation with divergence.",
            parameter_label(&px),
            parameter_label(&py)
        ),
    )))
}

/// Controller `c`'s altitude and attitude across samples: the paper's Figs 3 and 5 with
/// percentile bands, the command and the worst sample.
fn envelope(plots: &Path, data: &ReportData, c: usize) -> Result<Figure, OutputError> {
    let env = data.envelopes.as_ref().expect("envelopes were read");
    let cname = &data.table.controllers[c];
    let channels = [
        ("Altitude z", "z (m, up)"),
        ("Roll angle φ", "φ (deg)"),
        ("Pitch angle θ", "θ (deg)"),
        ("Yaw angle ψ", "ψ (deg)"),
    ];
    let bands = analysis::envelope_bands(&env.envelopes[c], &env.times, &env.commands);
    let worst = data.worst_trace(cname);
    let panels: Vec<LinePanel> = channels
        .iter()
        .enumerate()
        .map(|(k, (title, unit))| {
            let b = &bands[k];
            let mut series = vec![
                Series {
                    label: "median".into(),
                    color: plot::color(c),
                    style: LineStyle::Solid,
                    width: 2,
                    points: b.iter().map(|(t, q)| (*t, q[2])).collect(),
                },
                Series {
                    label: "command".into(),
                    color: plotters::style::BLACK,
                    style: LineStyle::Dashed,
                    width: 2,
                    points: env
                        .times
                        .iter()
                        .zip(&env.commands)
                        .filter(|(t, _)| t.is_finite())
                        .map(|(t, y)| (*t, y[k]))
                        .collect(),
                },
            ];
            if let Some((sample, rows)) = &worst {
                series.push(Series {
                    label: format!("worst sample ({sample})"),
                    color: DIVERGED,
                    style: LineStyle::Solid,
                    width: 1,
                    points: rows.iter().map(|r| (r.0, r.1[k])).collect(),
                });
            }
            LinePanel {
                title: title.to_string(),
                x_label: "time (s)".into(),
                y_label: unit.to_string(),
                series,
                bands: vec![
                    Band {
                        label: "p5-p95".into(),
                        color: plot::color(c),
                        opacity: 0.18,
                        points: b.iter().map(|(t, q)| (*t, q[0], q[4])).collect(),
                    },
                    Band {
                        label: "p25-p75".into(),
                        color: plot::color(c),
                        opacity: 0.38,
                        points: b.iter().map(|(t, q)| (*t, q[1], q[3])).collect(),
                    },
                ],
                ..Default::default()
            }
        })
        .collect();
    let path = plots.join(format!("envelope_{}.png", file_safe(cname)));
    plot::line_grid(
        &path,
        &format!("{}: {cname}, tracking across samples", data.campaign.name()),
        &panels,
        2,
    )?;
    Ok(Figure::new(
        &path,
        &format!("Envelopes: {cname}"),
        "Percentile bands of altitude and Euler angles across samples (computed on a 0.1 s grid while the campaign ran), the command, and the worst sample's trajectory. A diverged run leaves the bands at its divergence time: later bands describe the runs still flying.",
    ))
}

/// Running estimates of the divergence rate and the p95 of the RMSE of z, with 95% bands.
fn convergence(plots: &Path, data: &ReportData) -> Result<Figure, OutputError> {
    let (s_div, b_div) = running(data, &|c| data.convergence[c].divergence.clone());
    let (s_p95, b_p95) = running(data, &|c| data.convergence[c].p95.clone());
    let panels = vec![
        LinePanel {
            title: "Divergence rate".into(),
            x_label: "samples".into(),
            y_label: "divergence rate".into(),
            series: s_div,
            bands: b_div,
            ..Default::default()
        },
        LinePanel {
            title: "p95 of the RMSE of z".into(),
            x_label: "samples".into(),
            y_label: "p95 RMSE z (m)".into(),
            series: s_p95,
            bands: b_p95,
            ..Default::default()
        },
    ];
    let path = plots.join("convergence.png");
    plot::line_grid(
        &path,
        &format!("{}: running estimates with 95% intervals", data.campaign.name()),
        &panels,
        2,
    )?;
    Ok(Figure::new(
        &path,
        "Convergence",
        "Estimates over the first n samples with 95% intervals (Clopper-Pearson for the rate, order statistics for the percentile): when the bands have settled the campaign was big enough.",
    ))
}

/// Per controller, a running estimate (n, estimate, low, high) as a line and its band.
fn running(data: &ReportData, pick: &dyn Fn(usize) -> Vec<(f64, f64, f64, f64)>) -> (Vec<Series>, Vec<Band>) {
    let mut series = Vec::new();
    let mut bands = Vec::new();
    for (c, cname) in data.table.controllers.iter().enumerate() {
        let pts = pick(c);
        series.push(Series {
            label: cname.clone(),
            color: plot::color(c),
            style: LineStyle::Solid,
            width: 2,
            points: pts.iter().map(|p| (p.0, p.1)).collect(),
        });
        // An order statistic too high to exist is drawn at the top of the axis.
        let top = pts
            .iter()
            .flat_map(|p| [p.1, p.2, p.3])
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        bands.push(Band {
            label: format!("{cname} 95%"),
            color: plot::color(c),
            opacity: 0.22,
            points: pts
                .iter()
                .map(|p| (p.0, p.2.max(-top.abs() * 10.0), if p.3.is_finite() { p.3 } else { top }))
                .collect(),
        });
    }
    (series, bands)
}
