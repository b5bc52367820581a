//! The figure of a Sobol' sensitivity study (`sobol.png`, drawn by `quadmc sensitivity`, embedded
//! by the campaign report): first-order and total indices of margin and failure with their
//! intervals, the controllers side by side for each input.

use std::path::Path;

use super::plot::{self, IndexPanel};
use crate::results::analyses::{SensitivitySummary, SobolIndex};
use crate::results::files::OutputError;

/// The responses the figure shows, with their panel titles.
pub const RESPONSES: [(&str, &str); 2] = [
    ("margin", "robustness margin"),
    ("failure", "failure (diverged or requirement broken)"),
];

/// The inputs in the order the figure and the report list them: by the largest total index any
/// controller has on either response, largest first.
pub fn ranked_inputs(s: &SensitivitySummary) -> Vec<String> {
    let mut inputs: Vec<(String, f64)> = s
        .groups
        .iter()
        .map(|(g, _)| {
            let top = s
                .indices
                .iter()
                .filter(|x| x.input == *g)
                .filter_map(|x| x.st)
                .fold(f64::NEG_INFINITY, f64::max);
            (g.clone(), top)
        })
        .collect();
    // Stable: inputs without indices keep the order of the groups.
    inputs.sort_by(|a, b| b.1.total_cmp(&a.1));
    inputs.into_iter().map(|(g, _)| g).collect()
}

/// An index with its interval, `0.73 [0.67, 0.80]`, or a dash.
pub fn with_interval(v: Option<f64>, lo: Option<f64>, hi: Option<f64>) -> String {
    match (v, lo, hi) {
        (Some(v), Some(lo), Some(hi)) => format!("{v:.2} [{lo:.2}, {hi:.2}]"),
        _ => "–".into(),
    }
}

/// What the terminal and the report say of one controller's response.
pub struct Ranked<'a> {
    /// Why it has no indices.
    pub status: Option<String>,
    /// Why its indices need care.
    pub caution: Option<String>,
    /// Its inputs, largest total index first.
    pub inputs: Vec<&'a SobolIndex>,
    /// The sum of its first-order indices with its interval.
    pub s1_sum: String,
}

/// The inputs of `controller`'s `response`, largest total index first.
pub fn ranked<'a>(s: &'a SensitivitySummary, controller: &str, response: &str) -> Ranked<'a> {
    let mut inputs: Vec<&SobolIndex> = s
        .indices
        .iter()
        .filter(|x| x.controller == controller && x.response == response)
        .collect();
    inputs.sort_by(|a, b| {
        b.st.unwrap_or(f64::NEG_INFINITY)
            .total_cmp(&a.st.unwrap_or(f64::NEG_INFINITY))
    });
    let first = inputs.first();
    Ranked {
        status: first.and_then(|x| x.status.clone()),
        caution: first.and_then(|x| x.caution.clone()),
        s1_sum: first.map_or("–".into(), |x| with_interval(x.s1_sum, x.s1_sum_low, x.s1_sum_high)),
        inputs,
    }
}

fn find<'a>(s: &'a SensitivitySummary, controller: &str, response: &str, input: &str) -> Option<&'a SobolIndex> {
    s.indices
        .iter()
        .find(|x| x.controller == controller && x.response == response && x.input == input)
}

/// `sobol.png`: one panel per response.
pub fn figure(path: &Path, s: &SensitivitySummary) -> Result<(), OutputError> {
    let inputs = ranked_inputs(s);
    let nan = f64::NAN;
    let panels: Vec<IndexPanel> = RESPONSES
        .iter()
        .map(|(response, title)| {
            let series: Vec<(String, plotters::style::RGBColor)> = s
                .flights
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    let status = find(s, &f.controller, response, &inputs[0]).and_then(|x| x.status.clone());
                    let label = match status {
                        Some(_) => format!("{} no indices (below)", f.controller),
                        None => format!("{} ({} of {} flights failed)", f.controller, f.failed, f.flights),
                    };
                    (label, plot::color(i))
                })
                .collect();
            let values = inputs
                .iter()
                .map(|input| {
                    s.flights
                        .iter()
                        .map(|f| match find(s, &f.controller, response, input) {
                            Some(x) => [
                                (x.s1.unwrap_or(nan), x.s1_low.unwrap_or(nan), x.s1_high.unwrap_or(nan)),
                                (x.st.unwrap_or(nan), x.st_low.unwrap_or(nan), x.st_high.unwrap_or(nan)),
                            ],
                            None => [(nan, nan, nan); 2],
                        })
                        .collect()
                })
                .collect();
            // Why each controller has no indices of this response, or why its indices need care,
            // one line each.
            let note = s
                .flights
                .iter()
                .filter_map(|f| {
                    let x = find(s, &f.controller, response, &inputs[0])?;
                    let why = x.status.clone().or_else(|| x.caution.clone())?;
                    Some(format!("{}: {why}", f.controller))
                })
                .collect::<Vec<_>>()
                .join("\n");
            IndexPanel {
                title: format!("{title}: N = {}", s.rows),
                x_label: format!(
                    "Sobol' index (dark: first-order S1, light: total ST; lines: {:.0}% bootstrap intervals)",
                    100.0 * s.confidence
                ),
                categories: inputs.clone(),
                series,
                values,
                note: (!note.is_empty()).then_some(note),
            }
        })
        .collect();
    // The axis spans [0, 1] and what the estimates and intervals reach beyond it, up to [-0.5, 2]
    // (farther ends are drawn as arrowheads at the edge).
    let reach = s
        .indices
        .iter()
        .flat_map(|x| [x.s1, x.s1_low, x.s1_high, x.st, x.st_low, x.st_high])
        .flatten();
    let (lo, hi) = reach.fold((0.0f64, 1.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let x_range = (lo.max(-0.5) - 0.05, hi.min(2.0) + 0.05);
    plot::index_grid(
        path,
        &format!("Variance-based sensitivity on {}", s.campaign),
        &panels,
        x_range,
    )
}
