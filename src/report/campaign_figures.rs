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
use crate::results::summary::Scope;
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

/// Longest [`file_safe`] name: with a prefix and `.png` it stays far below the 255 bytes a file
/// name may have.
pub const MAX_FILE_SAFE_CHARS: usize = 64;

/// A file-name-safe form of a controller name (sweeps put `[`, `=` and `,` in names), at most
/// [`MAX_FILE_SAFE_CHARS`] characters: a longer one keeps its first 47 and ends in `-` and 16 hex
/// digits of the full name's SHA-256, so two names never share a file.
pub fn file_safe(name: &str) -> String {
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if safe.len() <= MAX_FILE_SAFE_CHARS {
        return safe;
    }
    use sha2::Digest;
    let digest = sha2::Sha256::digest(name.as_bytes());
    let hex: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
    format!("{}-{hex}", &safe[..MAX_FILE_SAFE_CHARS - 17])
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

/// One figure to draw: `None` when the data has nothing to show.
type Job<'a> = Box<dyn Fn(&Path) -> Result<Option<Figure>, OutputError> + Send + Sync + 'a>;

/// Draws every figure into `dir/plots`, in parallel (each figure is its own file, drawn from
/// shared read-only data, so the files do not depend on the thread count); returns them in report
/// order.
pub fn campaign_figures(dir: &Path, data: &ReportData) -> Result<Vec<Figure>, OutputError> {
    use rayon::prelude::*;
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(|e| OutputError::io(&plots, e))?;
    let n = data.table.controllers.len();
    let base = data.campaign.baseline_index();
    let mut jobs: Vec<Job> = vec![Box::new(|p| rmse_ecdf(p, data).map(Some))];
    for c in (0..n).filter(|c| *c != base) {
        jobs.push(Box::new(move |p| paired_scatter(p, data, c).map(Some)));
    }
    jobs.push(Box::new(|p| metrics_boxplot(p, data).map(Some)));
    if !data.table.parameters.is_empty() {
        for (metric, label, unit) in Metric::RMSE {
            jobs.push(Box::new(move |p| {
                parameters_vs_rmse(p, data, metric, label, unit).map(Some)
            }));
        }
        jobs.push(Box::new(|p| parameters_vs_divergence(p, data, false)));
        jobs.push(Box::new(|p| parameters_vs_divergence(p, data, true)));
        for c in 0..n {
            jobs.push(Box::new(move |p| sensitivity(p, data, c).map(Some)));
        }
        jobs.push(Box::new(|p| failure_map(p, data)));
    }
    if data.envelopes.is_some() {
        for c in 0..n {
            jobs.push(Box::new(move |p| envelope(p, data, c).map(Some)));
        }
    }
    jobs.push(Box::new(|p| convergence(p, data).map(Some)));
    let figs: Vec<Option<Figure>> = jobs.par_iter().map(|job| job(&plots)).collect::<Result<_, _>>()?;
    Ok(figs.into_iter().flatten().collect())
}

/// ECDFs of the RMSE channels over every flown run: a diverged run counts as worse than any
/// completed one, so a curve stops at the share that completed.
fn rmse_ecdf(plots: &Path, data: &ReportData) -> Result<Figure, OutputError> {
    let t = &data.table;
    let mut panels = Vec::new();
    for (metric, label, unit) in Metric::RMSE {
        let mut series = Vec::new();
        let mut all = Vec::new();
        for (c, cname) in t.controllers.iter().enumerate() {
            let v: Vec<f64> = t.rows(c).filter_map(|i| t.value_or_worst(metric, i)).collect();
            all.extend(v.iter().copied());
            let diverged = v.iter().filter(|x| x.is_infinite()).count();
            // The legend quotes the summary (all samples); the curve may be capped.
            let (p50, p95) = match data.quantiles(cname, metric) {
                Some(q) => (q[2], q[4]),
                None => (f64::NAN, f64::NAN),
            };
            series.push(Series {
                label: format!(
                    "{cname}: p50 {}, p95 {}; {diverged} of {} diverged",
                    quantile_label(p50),
                    quantile_label(p95),
                    v.len()
                ),
                color: plot::color(c),
                style: LineStyle::Solid,
                width: 2,
                points: analysis::ecdf(v.into_iter(), 800),
            });
        }
        panels.push(LinePanel {
            title: format!("RMSE of {label}, every flown run"),
            x_label: format!("RMSE {label} ({unit})"),
            y_label: "share of runs ≤ x".into(),
            series,
            x_range: analysis::robust_range(all.into_iter()).map(|(lo, hi)| plot::padded(lo, hi)),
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
        "Empirical CDFs over every flown run; a diverged run counts as worse than any completed one, so a curve levels off at the share of runs that completed. The legend gives the median and 95th percentile on the same terms (∞ where they fall on diverged runs). The axis ends at the 99th percentile when a few outliers would squash the rest.",
    ))
}

/// A quantile for a legend: `∞` where diverged runs put it.
fn quantile_label(v: f64) -> String {
    if v == f64::INFINITY { "∞".into() } else { sig3(v) }
}

/// Points of a scatter.
type Points = Vec<(f64, f64)>;

/// Points inside a range, and those beyond it moved onto its edge.
fn split_at_edges(points: Points, x: (f64, f64), y: (f64, f64)) -> (Points, Points) {
    let inside = |p: &(f64, f64)| p.0 >= x.0 && p.0 <= x.1 && p.1 >= y.0 && p.1 <= y.1;
    let (inside_pts, beyond): (Vec<_>, Vec<_>) = points.into_iter().partition(inside);
    let moved = beyond
        .into_iter()
        .map(|p| (p.0.clamp(x.0, x.1), p.1.clamp(y.0, y.1)))
        .collect();
    (inside_pts, moved)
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
            let (ob, ox) = (t.outcome[b], t.outcome[x]);
            match (ob.is_completed(), ox.is_completed()) {
                (true, true) => both.push((v[b], v[x])),
                (true, false) if ox.is_diverged() => ctrl_div.push(v[b]),
                (false, true) if ob.is_diverged() => base_div.push(v[x]),
                _ => {}
            }
        }
        // One range for both axes, from the samples both completed and robust to their outliers
        // (drawn on an edge); a run that diverged sits on the top or right edge.
        let range = if both.is_empty() {
            analysis::robust_range(ctrl_div.iter().chain(&base_div).copied())
        } else {
            analysis::robust_range(both.iter().flat_map(|p| [p.0, p.1]))
        };
        let (lo, hi) = range.map(|(lo, hi)| plot::padded(lo, hi)).unwrap_or((0.0, 1.0));
        let ctrl_div: Vec<f64> = ctrl_div.into_iter().map(|b| b.clamp(lo, hi)).collect();
        let base_div: Vec<f64> = base_div.into_iter().map(|x| x.clamp(lo, hi)).collect();
        let better = both.iter().filter(|p| p.1 < p.0).count();
        let n_both = both.len();
        let (both, beyond) = split_at_edges(both, (lo, hi), (lo, hi));
        let mut points = vec![PointSet {
            label: format!("both completed: {cname} lower in {better} of {n_both}"),
            color: plot::color(c),
            marker: Marker::Dot,
            size: 3,
            points: both,
        }];
        if !beyond.is_empty() {
            points.push(PointSet {
                label: format!("both completed, beyond the axis ({}), on the edge", beyond.len()),
                color: plot::color(c),
                marker: Marker::Triangle,
                size: 4,
                points: beyond,
            });
        }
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
                let diverged = data
                    .summary
                    .distribution(cname, m, Scope::DivergedAsWorst)
                    .filter(|d| d.diverged > 0 && d.n > 0)
                    .map(|d| format!(" ({} of {} diverged)", d.diverged, d.n))
                    .unwrap_or_default();
                (
                    format!("{cname}{diverged}"),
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
        "Boxes span p25-p75 with the median; whiskers p5 and p95; over every flown run, a diverged run counting as worse than any completed one: a box or whisker that reaches the diverged runs goes to the top edge (red triangle), and the label gives the share that diverged.",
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
    let completed = |c: usize| t.rows(c).filter(|&i| t.outcome[i].is_completed()).take(3000);
    let y_range = analysis::robust_range((0..t.controllers.len()).flat_map(|c| completed(c).map(|i| v[i])))
        .map(|(lo, hi)| plot::padded(lo, hi));
    let panels: Vec<LinePanel> = t
        .parameters
        .iter()
        .map(|(pname, pv)| {
            let mut points = Vec::new();
            for (c, cname) in t.controllers.iter().enumerate() {
                let pts: Vec<(f64, f64)> = completed(c).map(|i| (pv[i], v[i])).collect();
                let diverged = t.rows(c).filter(|&i| t.outcome[i].is_diverged()).count();
                let (inside, beyond) = match y_range {
                    Some(y) => split_at_edges(pts, (f64::NEG_INFINITY, f64::INFINITY), y),
                    None => (pts, Vec::new()),
                };
                points.push(PointSet {
                    label: if diverged > 0 {
                        format!("{cname} (completed; {diverged} diverged not shown)")
                    } else {
                        cname.clone()
                    },
                    color: plot::color(c),
                    marker: Marker::Dot,
                    size: 2,
                    points: inside,
                });
                if !beyond.is_empty() {
                    points.push(PointSet {
                        label: format!("{cname}: beyond the axis ({}), on the edge", beyond.len()),
                        color: plot::color(c),
                        marker: Marker::Triangle,
                        size: 3,
                        points: beyond,
                    });
                }
            }
            LinePanel {
                title: format!("RMSE {label} vs {}", parameter_label(pname)),
                x_label: parameter_label(pname),
                y_label: format!("RMSE {label} ({unit})"),
                points,
                y_range,
                ..Default::default()
            }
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
        "Each point is a completed run (at most 3000 per controller); where runs diverged, the divergence figure below shows them. Values beyond the 99th percentile are drawn on the edge.",
    ))
}

/// Divergence rate in deciles of each sampled parameter; with `rare`, only the controllers whose
/// rates are too small to see beside the others' (every interval below a tenth of the highest),
/// on their own axis. None where there is no such controller.
fn parameters_vs_divergence(plots: &Path, data: &ReportData, rare: bool) -> Result<Option<Figure>, OutputError> {
    let t = &data.table;
    // Per controller and parameter: (bin centre, rate, low, high) per bin.
    type Bins = Vec<(f64, f64, f64, f64)>;
    let bins: Vec<Vec<Bins>> = (0..t.controllers.len())
        .map(|c| {
            t.parameters
                .iter()
                .map(|(_, pv)| analysis::divergence_by_bin(t, c, pv, 10))
                .collect()
        })
        .collect();
    let highest = |c: usize| -> f64 {
        bins[c]
            .iter()
            .flatten()
            .map(|p| p.3)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
    };
    let all_top = (0..t.controllers.len()).map(highest).fold(0.0, f64::max);
    let shown: Vec<usize> = (0..t.controllers.len())
        .filter(|&c| !rare || highest(c) < 0.1 * all_top)
        .collect();
    if rare && (shown.is_empty() || shown.len() == t.controllers.len()) {
        return Ok(None);
    }
    let legend = |c: usize| {
        let flown = t.flown_rows(c).count();
        let diverged = t.rows(c).filter(|&i| t.outcome[i].is_diverged()).count();
        format!("{} ({diverged} of {flown} diverged)", t.controllers[c])
    };
    let panels: Vec<LinePanel> = t
        .parameters
        .iter()
        .enumerate()
        .map(|(k, (pname, _))| {
            let error_bars: Vec<ErrorBars> = shown
                .iter()
                .map(|&c| ErrorBars {
                    label: legend(c),
                    color: plot::color(c),
                    points: bins[c][k].clone(),
                })
                .collect();
            // The axis reaches just above the highest interval, so that a rate of 0.15% is not
            // drawn on the zero line; at least 1% and at most the whole 0-1 range.
            let top = error_bars
                .iter()
                .flat_map(|e| e.points.iter().map(|p| p.3))
                .filter(|v| v.is_finite())
                .fold(0.01, f64::max)
                .min(1.0)
                * 1.05;
            LinePanel {
                title: format!("divergence vs {}", parameter_label(pname)),
                x_label: parameter_label(pname),
                y_label: "divergence rate".into(),
                error_bars,
                y_range: Some((-0.02 * top, top)),
                ..Default::default()
            }
        })
        .collect();
    let (file, title, caption) = if rare {
        (
            "parameters_vs_divergence_rare.png",
            format!(
                "{}: divergence rate of the controllers that rarely diverge, on their own axis",
                data.campaign.name()
            ),
            "The same bins for the controllers whose rates the figure above draws on its zero line (every interval below a tenth of the highest), on an axis that reaches just above their intervals.",
        )
    } else {
        (
            "parameters_vs_divergence.png",
            format!(
                "{}: divergence rate in deciles of each parameter (95% Clopper-Pearson)",
                data.campaign.name()
            ),
            "Divergence rate in ten equal-count bins of each parameter, with 95% Clopper-Pearson intervals; the legend counts each controller's divergences. The axis reaches just above the highest interval.",
        )
    };
    let path = plots.join(file);
    plot::line_grid(&path, &title, &panels, 3)?;
    Ok(Some(Figure::new(
        &path,
        if rare {
            "Divergence against the parameters: the rare ones"
        } else {
            "Divergence against the parameters"
        },
        caption,
    )))
}

/// Controller `c`'s partial rank correlations of every parameter on every response, as signed
/// horizontal bars; a response with too few runs for the degrees of freedom says so in its place.
fn sensitivity(plots: &Path, data: &ReportData, c: usize) -> Result<Figure, OutputError> {
    let t = &data.table;
    let cname = &t.controllers[c];
    let k = t.parameters.len();
    let flown = t.flown_rows(c).count();
    let diverged = t.rows(c).filter(|&i| t.outcome[i].is_diverged()).count();
    let panels: Vec<BarPanel> = SENSITIVITY_RESPONSES
        .iter()
        .map(|r| {
            let rows: Vec<&analysis::Sensitivity> = data
                .sensitivity
                .iter()
                .filter(|s| s.controller == *cname && s.response == *r)
                .collect();
            let n = rows.first().map(|s| s.n).unwrap_or(0);
            let over = match r {
                analysis::Response::Diverged | analysis::Response::Margin => "flown runs",
                analysis::Response::Metric(_) => "completed runs",
            };
            let title = format!("PRCC on {} ({n} {over})", r.name());
            if *r == analysis::Response::Diverged && !analysis::divergence_attributable(diverged, flown) {
                return BarPanel {
                    title,
                    note: Some(format!(
                        "{diverged} of {flown} diverged: too few divergences or completions to attribute (at least {} of each)",
                        analysis::MIN_ATTRIBUTED_EVENTS
                    )),
                    ..Default::default()
                };
            }
            if rows.iter().all(|s| s.prcc.is_nan()) {
                let needed = analysis::prcc_min_runs(k);
                let note = if n < needed {
                    format!("{n} {over}: too few for {k} parameters (at least {needed})")
                } else {
                    format!("no variation in {}", r.name())
                };
                return BarPanel {
                    title,
                    note: Some(note),
                    ..Default::default()
                };
            }
            BarPanel {
                title,
                y_label: "partial rank correlation".into(),
                bars: rows
                    .iter()
                    .map(|s| {
                        let color = if s.prcc < 0.0 {
                            RGBColor(31, 119, 180)
                        } else {
                            RGBColor(214, 39, 40)
                        };
                        (short_parameter(&s.parameter), s.prcc, color)
                    })
                    .collect(),
                note: None,
            }
        })
        .collect();
    let path = plots.join(format!("sensitivity_{}.png", file_safe(cname)));
    plot::hbar_grid(
        &path,
        &format!(
            "{}: {cname}, partial rank correlation (red increases, blue decreases)",
            data.campaign.name()
        ),
        &panels,
        2,
        // Room beyond +-1 for the value labels.
        (-1.25, 1.25),
    )?;
    Ok(Figure::new(
        &path,
        &format!("Sensitivity: {cname}"),
        &format!(
            "Partial rank correlation coefficient of each sampled parameter on divergence (over flown runs) and on each metric (over completed runs); red bars increase it, blue decrease it. Computed only with at least {} degrees of freedom left, and for divergence only with at least {} divergences and {} completions.",
            analysis::MIN_PRCC_DF,
            analysis::MIN_ATTRIBUTED_EVENTS,
            analysis::MIN_ATTRIBUTED_EVENTS
        ),
    ))
}

/// Outcome of every sample of each controller over the two parameters that drive its margin most
/// (each controller its own axes), when there are any.
fn failure_map(plots: &Path, data: &ReportData) -> Result<Option<Figure>, OutputError> {
    let t = &data.table;
    let column = |name: &str| &t.parameters.iter().find(|(n, _)| n == name).expect("a parameter").1;
    let mut said = Vec::new();
    let mut panels = Vec::new();
    for (c, cname) in t.controllers.iter().enumerate() {
        let Some((px, py, significant)) = analysis::failure_map_axes(&data.sensitivity, cname) else {
            continue;
        };
        let (xv, yv) = (column(&px), column(&py));
        let pick = |f: &dyn Fn(usize) -> bool| -> Vec<(f64, f64)> {
            t.rows(c).filter(|&i| f(i)).take(4000).map(|i| (xv[i], yv[i])).collect()
        };
        said.push(format!(
            "{cname}: {} and {}{}",
            parameter_label(&px),
            parameter_label(&py),
            if significant {
                ""
            } else {
                " (not both significant drivers of its margin: |PRCC| >= 0.1 with p < 0.01; the axes show the largest correlations, which may be noise)"
            }
        ));
        panels.push(LinePanel {
            title: format!(
                "{cname}{}",
                if significant {
                    ""
                } else {
                    " (no significant driver pair)"
                }
            ),
            x_label: parameter_label(&px),
            y_label: parameter_label(&py),
            points: vec![
                PointSet {
                    label: "bounded".into(),
                    color: RGBColor(44, 160, 44),
                    marker: Marker::Dot,
                    size: 3,
                    points: pick(&|i| t.outcome[i].is_completed() && t.bounded[i]),
                },
                PointSet {
                    label: "completed, not bounded".into(),
                    color: RGBColor(255, 127, 14),
                    marker: Marker::Dot,
                    size: 3,
                    points: pick(&|i| t.outcome[i].is_completed() && !t.bounded[i]),
                },
                PointSet {
                    label: "diverged".into(),
                    color: DIVERGED,
                    marker: Marker::Cross,
                    size: 4,
                    points: pick(&|i| t.outcome[i].is_diverged()),
                },
            ],
            ..Default::default()
        });
    }
    if panels.is_empty() {
        return Ok(None);
    }
    let path = plots.join("failure_map.png");
    plot::line_grid(
        &path,
        &format!(
            "{}: outcome over the two parameters that drive each controller's margin",
            data.campaign.name()
        ),
        &panels,
        2.min(panels.len()),
    )?;
    Ok(Some(Figure::new(
        &path,
        "Failure map",
        &format!(
            "Outcome of each sample, per controller over the two sampled parameters with the largest partial rank correlation with its robustness margin (defined for every flown run, diverged ones included, and falling towards failure): {}.",
            said.join("; ")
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
    let flying: Vec<(f64, f64)> = (0..env.times.len())
        .filter(|&t| env.times[t].is_finite())
        .map(|t| (env.times[t], env.envelopes[c].total(t) as f64))
        .collect();
    let (first, last) = (
        flying.first().map(|p| p.1).unwrap_or(0.0),
        flying.last().map(|p| p.1).unwrap_or(0.0),
    );
    // Bands describe the runs still flying: once fewer than half are, they would show the few
    // survivors as if they were the campaign, so only a dashed median continues.
    let majority = |t: f64| {
        flying
            .iter()
            .find(|p| p.0 >= t - 1e-9)
            .is_some_and(|p| p.1 >= 0.5 * first)
    };
    let worst = data.worst_trace(cname);
    let mut panels: Vec<LinePanel> = channels
        .iter()
        .enumerate()
        .map(|(k, (title, unit))| {
            let (b, few): (Vec<_>, Vec<_>) = bands[k].iter().partition(|(t, _)| majority(*t));
            let mut series = vec![Series {
                label: "median".into(),
                color: plot::color(c),
                style: LineStyle::Solid,
                width: 2,
                points: b.iter().map(|(t, q)| (*t, q[2])).collect(),
            }];
            if !few.is_empty() {
                series.push(Series {
                    label: "median of fewer than half, still flying".into(),
                    color: plot::color(c),
                    style: LineStyle::Dashed,
                    width: 1,
                    points: few.iter().map(|(t, q)| (*t, q[2])).collect(),
                });
            }
            series.extend([Series {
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
            }]);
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
                        label: "p5-p95 of the runs flying".into(),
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
    panels.push(LinePanel {
        title: "Runs still flying (what the bands are over)".into(),
        x_label: "time (s)".into(),
        y_label: "runs".into(),
        series: vec![Series {
            label: format!("{cname}: {first:.0} → {last:.0}"),
            color: plot::color(c),
            style: LineStyle::Solid,
            width: 2,
            points: flying,
        }],
        y_range: Some((0.0, first.max(1.0) * 1.05)),
        ..Default::default()
    });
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
        "Percentile bands of altitude and Euler angles across samples (computed on a 0.1 s grid while the campaign ran), the command, and the worst sample's trajectory. A diverged run leaves the bands at its divergence time, so the bands describe only the runs still flying: the last panel counts them, and once fewer than half still fly the bands stop and a dashed median of the survivors continues.",
    ))
}

/// Running estimates of the divergence rate and the p95 of the RMSE of z, with 95% bands.
fn convergence(plots: &Path, data: &ReportData) -> Result<Figure, OutputError> {
    let (s_div, b_div) = running(data, &|c| data.convergence[c].divergence.clone(), 0.0);
    // An RMSE is never negative; the running p95 is +inf while diverged runs reach it (drawn at
    // the top of the axis).
    let (s_p95, b_p95) = running(data, &|c| data.convergence[c].p95.clone(), 0.0);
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
        "Estimates over the first n samples with 95% intervals (Clopper-Pearson for the rate; order statistics for the percentile, over every flown run with a diverged run counting as worst, drawn at the top where that makes it infinite): when the bands have settled the campaign was big enough.",
    ))
}

/// Per controller, a running estimate (n, estimate, low, high) as a line and its band, inside the
/// statistic's domain: a bound the sample cannot give (±inf) is drawn at the domain's edge
/// (`floor`) or at the top of the finite values.
fn running(
    data: &ReportData,
    pick: &dyn Fn(usize) -> Vec<(f64, f64, f64, f64)>,
    floor: f64,
) -> (Vec<Series>, Vec<Band>) {
    let all: Vec<Vec<(f64, f64, f64, f64)>> = (0..data.table.controllers.len()).map(pick).collect();
    // A bound too high to exist, or an estimate on diverged runs (+inf), is drawn at the top of
    // the finite values of every controller.
    let top = all
        .iter()
        .flatten()
        .flat_map(|p| [p.1, p.2, p.3])
        .filter(|v| v.is_finite())
        .fold(floor, f64::max);
    let mut series = Vec::new();
    let mut bands = Vec::new();
    for (c, (cname, pts)) in data.table.controllers.iter().zip(&all).enumerate() {
        let at_top = pts.last().is_some_and(|p| p.1 == f64::INFINITY);
        series.push(Series {
            label: if at_top {
                format!("{cname} (∞ at the top: on diverged runs)")
            } else {
                cname.clone()
            },
            color: plot::color(c),
            style: LineStyle::Solid,
            width: 2,
            points: pts.iter().map(|p| (p.0, p.1.min(top))).collect(),
        });
        bands.push(Band {
            label: format!("{cname} 95%"),
            color: plot::color(c),
            opacity: 0.22,
            points: pts
                .iter()
                .map(|p| (p.0, p.2.max(floor).min(top), p.3.min(top)))
                .collect(),
        });
    }
    (series, bands)
}

#[cfg(test)]
mod tests {
    use super::{MAX_FILE_SAFE_CHARS, file_safe};

    #[test]
    fn file_names_from_controller_names_are_safe_bounded_and_distinct() {
        assert_eq!(file_safe("mrac[gamma=0.1,nu=2]"), "mrac_gamma_0.1_nu_2_");
        let long = |end: &str| format!("mrac[gamma=0.1,q0={}{end}]", "1".repeat(300));
        let (a, b) = (file_safe(&long("0")), file_safe(&long("1")));
        assert_eq!(a.len(), MAX_FILE_SAFE_CHARS);
        assert_eq!(b.len(), MAX_FILE_SAFE_CHARS);
        assert_ne!(a, b, "two long names that differ only at the end get two files");
        assert!(a.starts_with("mrac_gamma_0.1_q0_111"), "{a}");
        assert!(a.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)));
    }
}
