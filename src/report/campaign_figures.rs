//! The PNG figures of a campaign report, drawn from [`super::ReportData`]: RMSE ECDFs, paired
//! scatters, box plots by controller, parameter sweeps, binned divergence rates, the sensitivity
//! bars, the failure map, time-series envelopes (the paper's figures with uncertainty bands) and
//! the running estimates. Statistics come prepared; this module only arranges and draws.

use std::path::{Path, PathBuf};

use super::ReportData;
use super::analysis::{self, RMSE_CHANNELS};
use super::plot::{self, Band, BarPanel, BoxPanel, ErrorBars, LinePanel, LineStyle, Marker, PointSet, Series};
use crate::model::parameters;
use crate::results::OutputError;

/// A written figure, for the HTML report.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Figure {
    pub file: String,
    pub title: String,
    pub caption: String,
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

const DIVERGED: plotters::style::RGBColor = plotters::style::RGBColor(214, 39, 40);

pub fn campaign_figures(dir: &Path, data: &ReportData) -> Result<Vec<Figure>, OutputError> {
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(|e| OutputError::io(&plots, e))?;
    let mut figs = Vec::new();
    let name = &data.campaign.name();
    let t = &data.table;
    let ctrls = &t.controllers;
    let add = |figs: &mut Vec<Figure>, path: PathBuf, title: &str, caption: &str| {
        figs.push(Figure {
            file: format!("plots/{}", path.file_name().unwrap().to_string_lossy()),
            title: title.into(),
            caption: caption.into(),
        });
    };

    // 1. ECDFs of the RMSE channels.
    let mut panels = Vec::new();
    for (col, label, unit) in RMSE_CHANNELS {
        let values = t.metric(col);
        let mut series = Vec::new();
        for (c, cname) in ctrls.iter().enumerate() {
            let mut v: Vec<f64> = t
                .rows(c)
                .filter(|&i| t.outcome[i] == 0)
                .map(|i| values[i])
                .filter(|x| x.is_finite())
                .collect();
            v.sort_by(f64::total_cmp);
            // The legend quotes the summary (all samples); the curve may be capped.
            let (p50, p95) = match data.quantiles(cname, col) {
                Some(q) => (q[2], q[4]),
                None => (
                    crate::stats::quantile_sorted(&v, 0.5),
                    crate::stats::quantile_sorted(&v, 0.95),
                ),
            };
            series.push(Series {
                label: format!(
                    "{cname}: p50 {}, p95 {}",
                    plot::format_value(p50),
                    plot::format_value(p95)
                ),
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
    plot::line_grid(&path, &format!("{name}: distribution of tracking RMSE"), &panels, 2)?;
    add(
        &mut figs,
        path,
        "Distribution of the RMSE",
        "Empirical CDFs over completed runs; the legend gives the median and 95th percentile.",
    );

    // 2. Paired scatter against the baseline.
    let base = ctrls.iter().position(|c| *c == data.campaign.baseline()).unwrap_or(0);
    let base_rows = t.row_by_sample(base);
    for (c, cname) in ctrls.iter().enumerate().filter(|(c, _)| *c != base) {
        let rows = t.row_by_sample(c);
        let mut panels = Vec::new();
        for (col, label, unit) in RMSE_CHANNELS {
            let v = t.metric(col);
            let (mut both, mut ctrl_div, mut base_div) = (Vec::new(), Vec::new(), Vec::new());
            for s in 0..t.n_samples {
                let (Some(b), Some(x)) = (base_rows[s], rows[s]) else {
                    continue;
                };
                match (t.outcome[b], t.outcome[x]) {
                    (0, 0) => both.push((v[b], v[x])),
                    (0, 1) => ctrl_div.push(v[b]),
                    (1, 0) => base_div.push(v[x]),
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
                    label: format!(
                        "{} diverged ({}), at the right",
                        data.campaign.baseline(),
                        base_div.len()
                    ),
                    color: plotters::style::RGBColor(120, 60, 160),
                    marker: Marker::Cross,
                    size: 5,
                    points: base_div.into_iter().map(|x| (hi, x)).collect(),
                });
            }
            panels.push(LinePanel {
                title: format!("RMSE of {label}, paired by sample"),
                x_label: format!("{} ({unit})", data.campaign.baseline()),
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
            &format!("{name}: {cname} against {}", data.campaign.baseline()),
            &panels,
            2,
        )?;
        add(
            &mut figs,
            path,
            &format!("Paired comparison: {cname}"),
            "Each point is one sample flown by both controllers; below the diagonal the controller tracks better than the baseline. Diverged runs are crosses on the edge.",
        );
    }

    // 3. Box plots of every metric by controller (from the summary's quantiles).
    let mut panels = Vec::new();
    for m in crate::results::summary::distribution_metrics()
        .into_iter()
        .filter(|m| *m != "flown_s")
    {
        let boxes: Vec<(String, plotters::style::RGBColor, [f64; 5])> = ctrls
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
            title: m.to_string(),
            y_label: String::new(),
            boxes,
        });
    }
    let path = plots.join("metrics_boxplot.png");
    plot::box_grid(
        &path,
        &format!("{name}: every metric by controller (p5, p25, p50, p75, p95)"),
        &panels,
        3,
    )?;
    add(
        &mut figs,
        path,
        "Metrics by controller",
        "Boxes span p25-p75 with the median; whiskers p5 and p95; over completed runs.",
    );

    // 4. Parameters against each RMSE, and against divergence.
    if !t.parameters.is_empty() {
        for (col, label, unit) in RMSE_CHANNELS {
            let v = t.metric(col);
            let panels: Vec<LinePanel> = t
                .parameters
                .iter()
                .map(|(pname, pv)| LinePanel {
                    title: format!("RMSE {label} vs {}", parameter_label(pname)),
                    x_label: parameter_label(pname),
                    y_label: format!("RMSE {label} ({unit})"),
                    points: ctrls
                        .iter()
                        .enumerate()
                        .map(|(c, cname)| PointSet {
                            label: cname.clone(),
                            color: plot::color(c),
                            marker: Marker::Dot,
                            size: 2,
                            points: t
                                .rows(c)
                                .filter(|&i| t.outcome[i] == 0)
                                .take(3000)
                                .map(|i| (pv[i], v[i]))
                                .collect(),
                        })
                        .collect(),
                    ..Default::default()
                })
                .collect();
            let path = plots.join(format!("parameters_vs_{col}.png"));
            plot::line_grid(
                &path,
                &format!("{name}: sampled parameters against the RMSE of {label}"),
                &panels,
                3,
            )?;
            add(
                &mut figs,
                path,
                &format!("Parameters against RMSE {label}"),
                "Each point is a completed run (at most 3000 per controller).",
            );
        }
        let panels: Vec<LinePanel> = t
            .parameters
            .iter()
            .map(|(pname, pv)| LinePanel {
                title: format!("divergence vs {}", parameter_label(pname)),
                x_label: parameter_label(pname),
                y_label: "divergence rate".into(),
                error_bars: ctrls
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
            &format!("{name}: divergence rate in deciles of each parameter (95% Clopper-Pearson)"),
            &panels,
            3,
        )?;
        add(
            &mut figs,
            path,
            "Divergence against the parameters",
            "Divergence rate in ten equal-count bins of each parameter, with 95% Clopper-Pearson intervals.",
        );

        // 5. Sensitivity bars.
        for cname in ctrls {
            let panels: Vec<BarPanel> = analysis::SENSITIVITY_METRICS
                .iter()
                .filter(|m| {
                    data.sensitivity
                        .iter()
                        .any(|s| s.controller == *cname && s.metric == **m && s.prcc.is_finite())
                })
                .map(|m| BarPanel {
                    title: format!("PRCC on {m}"),
                    y_label: "|PRCC|".into(),
                    bars: t
                        .parameters
                        .iter()
                        .map(|(p, _)| {
                            let s = data
                                .sensitivity
                                .iter()
                                .find(|s| s.controller == *cname && s.metric == *m && &s.parameter == p);
                            let r = s.map(|s| s.prcc).unwrap_or(f64::NAN);
                            let color = if r < 0.0 {
                                plotters::style::RGBColor(31, 119, 180)
                            } else {
                                plotters::style::RGBColor(214, 39, 40)
                            };
                            (short_parameter(p), r.abs(), color)
                        })
                        .collect(),
                })
                .collect();
            let path = plots.join(format!("sensitivity_{}.png", file_safe(cname)));
            plot::bar_grid(
                &path,
                &format!("{name}: {cname}, partial rank correlation (red positive, blue negative)"),
                &panels,
                2,
            )?;
            add(
                &mut figs,
                path,
                &format!("Sensitivity: {cname}"),
                "Absolute partial rank correlation coefficient of each sampled parameter on each metric; red bars increase the metric, blue decrease it.",
            );
        }

        // 6. Failure map on the two most influential parameters.
        if let Some((px, py)) = analysis::failure_map_parameters(&data.sensitivity, t) {
            let xv = &t.parameters.iter().find(|(n, _)| *n == px).expect("a parameter").1;
            let yv = &t.parameters.iter().find(|(n, _)| *n == py).expect("a parameter").1;
            let panels: Vec<LinePanel> = ctrls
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
                                color: plotters::style::RGBColor(44, 160, 44),
                                marker: Marker::Dot,
                                size: 3,
                                points: pick(&|i| t.outcome[i] == 0 && t.bounded[i]),
                            },
                            PointSet {
                                label: "completed, not bounded".into(),
                                color: plotters::style::RGBColor(255, 127, 14),
                                marker: Marker::Dot,
                                size: 3,
                                points: pick(&|i| t.outcome[i] == 0 && !t.bounded[i]),
                            },
                            PointSet {
                                label: "diverged".into(),
                                color: DIVERGED,
                                marker: Marker::Cross,
                                size: 4,
                                points: pick(&|i| t.outcome[i] == 1),
                            },
                        ],
                        ..Default::default()
                    }
                })
                .collect();
            let path = plots.join("failure_map.png");
            plot::line_grid(
                &path,
                &format!("{name}: outcome over the two most influential parameters"),
                &panels,
                2.min(panels.len()),
            )?;
            add(
                &mut figs,
                path,
                "Failure map",
                &format!(
                    "Outcome of each sample over {} and {}, the parameters with the largest rank correlation with divergence.",
                    parameter_label(&px),
                    parameter_label(&py)
                ),
            );
        }
    }

    // 7. Envelopes: the paper's Figs 3 and 5 with uncertainty bands.
    if let Some(env) = &data.envelopes {
        let channels = [
            ("Altitude z", "z (m, up)", "z_m"),
            ("Roll angle φ", "φ (deg)", "phi_deg"),
            ("Pitch angle θ", "θ (deg)", "theta_deg"),
            ("Yaw angle ψ", "ψ (deg)", "psi_deg"),
        ];
        for (c, cname) in ctrls.iter().enumerate() {
            let bands = analysis::envelope_bands(&env.envelopes[c], &env.times, &env.commands);
            let worst = data.worst_trace(cname);
            let panels: Vec<LinePanel> = channels
                .iter()
                .enumerate()
                .map(|(k, (title, unit, col))| {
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
                            points: rows.iter().map(|r| (r.0, r.1[col_index(col)])).collect(),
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
            plot::line_grid(&path, &format!("{name}: {cname}, tracking across samples"), &panels, 2)?;
            add(
                &mut figs,
                path,
                &format!("Envelopes: {cname}"),
                "Percentile bands of altitude and Euler angles across samples (computed on a 0.1 s grid while the campaign ran), the command, and the worst sample's trajectory. A diverged run leaves the bands at its divergence time: later bands describe the runs still flying.",
            );
        }
    }

    // 8. Running estimates of the headline statistics, estimate with its 95% band.
    let running = |pick: &dyn Fn(usize) -> Vec<(f64, f64, f64, f64)>| -> (Vec<Series>, Vec<Band>) {
        let mut series = Vec::new();
        let mut bands = Vec::new();
        for (c, cname) in ctrls.iter().enumerate() {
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
    };
    let (s_div, b_div) = running(&|c| data.convergence[c].divergence.clone());
    let (s_p95, b_p95) = running(&|c| data.convergence[c].p95.clone());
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
        &format!("{name}: running estimates with 95% intervals"),
        &panels,
        2,
    )?;
    add(
        &mut figs,
        path,
        "Convergence",
        "Estimates over the first n samples with 95% intervals (Clopper-Pearson for the rate, order statistics for the percentile): when the bands have settled the campaign was big enough.",
    );
    Ok(figs)
}

fn col_index(col: &str) -> usize {
    ["z_m", "phi_deg", "theta_deg", "psi_deg"]
        .iter()
        .position(|c| *c == col)
        .unwrap_or(0)
}

/// The campaign-file key of a parameter column, for short bar labels.
fn short_parameter(column: &str) -> String {
    parameters::by_column(column)
        .map(|p| p.key)
        .unwrap_or(column)
        .to_string()
}
