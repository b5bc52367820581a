//! What the terminal shows of each study's outcome (a campaign run, a shard, a search, an
//! estimate, judged checks, a validated campaign), and the tables it and Markdown share: the
//! campaign summary per controller, and one vehicle's metrics per controller.

use comfy_table::{Table, presets};

use crate::campaign::Campaign;
use crate::campaign::spec::SamplingMethod;
use crate::checks::CheckReport;
use crate::checks::export::table::{Style, render};
use crate::checks::result::Verdict;
use crate::results::analyses::{EstimateSummary, SearchSummary, SensitivitySummary};
use crate::results::manifest::RunStats;
use crate::results::summary::{RateEvent, RateRow, Scope, Summary};
use crate::results::verdict::ControllerVerdict;
use crate::runner::traced::TracedFlight;
use crate::sampling::SampledCase;
use crate::simulation::metrics::{Metric, Outcome};

/// How a table is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableStyle {
    Terminal,
    Markdown,
}

fn table(style: TableStyle) -> Table {
    let mut t = Table::new();
    t.load_style(match style {
        TableStyle::Markdown => presets::ASCII_MARKDOWN,
        TableStyle::Terminal => crate::results::format::terminal_table_preset(),
    });
    t
}

/// The campaign summary: per controller, divergence and bounded rates with intervals and the
/// median and p95 of the RMSEs, a diverged run counting as worse than any completed one, and the
/// verdict of each controller against the baseline below.
pub fn summary_table(summary: &Summary, controllers: &[String], verdicts: &[ControllerVerdict]) -> String {
    let mut t = table(TableStyle::Terminal);
    t.set_header(vec![
        "controller",
        "runs",
        "diverged (95% CI)",
        "bounded (95% CI)",
        "RMSE z m p50 / p95",
        "φ deg",
        "θ deg",
        "ψ deg",
    ]);
    let pct = |r: Option<&RateRow>| {
        r.map(|r| {
            format!(
                "{} ({:.1}% [{:.1}, {:.1}])",
                r.successes,
                100.0 * r.estimate,
                100.0 * r.ci_low,
                100.0 * r.ci_high
            )
        })
        .unwrap_or_default()
    };
    let value = |v: Option<f64>| v.map(quantile_text).unwrap_or_else(|| "–".into());
    for c in controllers {
        let d = summary.rate(c, RateEvent::Divergence);
        let q = |m: Metric| {
            summary
                .distribution(c, m, Scope::DivergedAsWorst)
                .map(|d| format!("{} / {}", value(d.stats.p50), value(d.stats.p95)))
                .unwrap_or_default()
        };
        let mut row = vec![
            c.clone(),
            d.map(|r| r.n.to_string()).unwrap_or_default(),
            pct(d),
            pct(summary.rate(c, RateEvent::Bounded)),
        ];
        row.extend(Metric::RMSE.iter().map(|(m, _, _)| q(*m)));
        t.add_row(row);
    }
    let mut out = t.to_string();
    out.push_str("\nRMSE quantiles over every flown run: a diverged run counts as worse than any completed one (∞).");
    for v in verdicts {
        let sentences = v.sentences();
        out.push_str(&format!("\n\n{}", sentences[0]));
        for s in &sentences[1..] {
            out.push_str(&format!("\n  {s}."));
        }
    }
    out
}

/// A quantile for a table: three decimals, `∞` where diverged runs put it.
fn quantile_text(v: f64) -> String {
    if v == f64::INFINITY {
        "∞".into()
    } else {
        format!("{v:.3}")
    }
}

/// Renders the per-controller metrics as a table (terminal or Markdown).
pub fn metrics_table(flights: &[TracedFlight], style: TableStyle) -> String {
    let mut t = table(style);
    t.set_header(vec![
        "controller",
        "outcome",
        "RMSE z (m)",
        "RMSE φ (deg)",
        "RMSE θ (deg)",
        "RMSE ψ (deg)",
        "saturated",
        "max ‖Θ̂‖",
        "bounded",
        "margin",
    ]);
    for f in flights {
        let m = &f.result.metrics;
        let outcome = match f.result.outcome {
            Outcome::Diverged { reason, t_s } => format!("diverged: {} at {t_s:.3} s", reason.as_str()),
            other => other.as_str().to_string(),
        };
        t.add_row(vec![
            f.controller.clone(),
            outcome,
            format!("{:.4}", m[Metric::RmseZ]),
            format!("{:.3}", m[Metric::RmsePhi]),
            format!("{:.3}", m[Metric::RmseTheta]),
            format!("{:.3}", m[Metric::RmsePsi]),
            format!("{:.1}%", 100.0 * m[Metric::SaturationFraction]),
            format!("{:.3}", m[Metric::ThetaHatNormMax]),
            if m.bounded { "yes" } else { "no" }.to_string(),
            if f.margin.is_nan() {
                "–".to_string()
            } else {
                format!("{:+.4}", f.margin)
            },
        ]);
    }
    t.to_string()
}

/// A complete campaign run: the summary table with its verdicts and what was flown.
pub fn campaign_run(
    campaign: &Campaign,
    stats: &RunStats,
    summary: &Summary,
    verdicts: &[ControllerVerdict],
) -> String {
    let c = campaign;
    format!(
        "{}\n{} samples x {} controllers: {} simulations in {:.1} s, {:.0} simulations/s ({:.0} per thread, {} threads)",
        summary_table(summary, c.controller_names(), verdicts),
        c.samples(),
        c.controllers().len(),
        stats.simulations,
        stats.simulation_s,
        stats.simulations_per_s,
        stats.simulations_per_s_per_thread,
        stats.threads
    )
}

/// One shard of a campaign, flown.
pub fn shard_run(stats: &RunStats, chunks: &std::ops::Range<u64>, n_chunks: u64, folder: &std::path::Path) -> String {
    format!(
        "shard {}: chunks {}..{} of {n_chunks} ({} simulations, {:.0} simulations/s) in {}; combine the shards with `quadmc merge`",
        stats.shard,
        chunks.start,
        chunks.end,
        stats.simulations,
        stats.simulations_per_s,
        folder.display()
    )
}

/// How a sequential run ended: every check decided, or the sample cap reached.
pub fn sequential(decided: bool, samples: u64, cap: u64) -> String {
    let verdict = if decided {
        "every check decided"
    } else {
        "the sample cap reached"
    };
    format!("--until-decided: {verdict} after {samples} of at most {cap} samples")
}

/// Judged checks: the table, the summary line and why each undecided or failed one is.
pub fn checks(report: &CheckReport) -> String {
    let mut out = format!("{}\n{}", render(&report.checks, Style::Terminal), report.summary);
    for r in report.checks.iter().filter(|r| r.verdict != Verdict::Pass) {
        out.push_str(&format!("\n  {} [{}]: {}", r.name, r.verdict.as_str(), r.message));
    }
    out
}

/// A validated campaign: what it would run.
pub fn validated(file: &str, campaign: &Campaign) -> String {
    let names = campaign.controller_names();
    let mut shown = names.iter().take(6).cloned().collect::<Vec<_>>().join(", ");
    if names.len() > 6 {
        shown.push_str(&format!(", and {} more", names.len() - 6));
    }
    let sampling = match campaign.sampling() {
        SamplingMethod::Random => "random",
        SamplingMethod::LatinHypercube => "latin_hypercube",
        SamplingMethod::Sobol => "sobol",
    };
    let mut out = format!(
        "{file}: valid; {} samples ({sampling}), {} controllers ({shown}), {} checks",
        campaign.samples(),
        names.len(),
        campaign.check_specs().len()
    );
    // The inputs a sensitivity study would give indices, when groups change them.
    let groups = campaign.sensitivity_groups();
    if groups.iter().any(|g| g.coordinates.len() > 1) {
        let coordinates = campaign.uncertainty().coordinate_names();
        let inputs: Vec<String> = groups
            .iter()
            .map(|g| {
                let members: Vec<&str> = g.coordinates.iter().map(|&d| coordinates[d].as_str()).collect();
                if members == [g.name.as_str()] {
                    g.name.clone()
                } else {
                    format!("{} ({})", g.name, members.join(" + "))
                }
            })
            .collect();
        out.push_str(&format!("\nsensitivity inputs: {}", inputs.join(", ")));
    }
    out
}

/// One sample of a campaign: its draw, and its fault when it has one.
pub fn sample(case: &SampledCase) -> String {
    let mut out = format!(
        "sample {} (seed {}): mass {:.4} kg, CoG ({:.4}, {:.4}, {:.4}) m",
        case.index, case.seed, case.plant.mass, case.plant.x_g, case.plant.y_g, case.plant.z_g
    );
    if let Some(f) = &case.fault {
        out.push_str(&format!(
            "\nfault at {:.3} s: motors {:?}, effectiveness {:?}",
            f.t_s, f.motors, f.gamma
        ));
    }
    out
}

fn margin_text(v: Option<f64>) -> String {
    v.map(|v| format!("{v:+.4}")).unwrap_or_else(|| "–".into())
}

fn failures_text(n: usize, first: Option<usize>, of: usize) -> String {
    match first {
        Some(i) => format!("{n} failing of {of}, the first at simulation {i}"),
        None => format!("no failure in {of}"),
    }
}

/// A worst-case search: what it flew, the lowest margin and where, every controller there, and
/// the random baseline beside it. `dimensions`: the continuous coordinates searched.
pub fn search(s: &SearchSummary, dimensions: usize, worst_file: Option<&std::path::Path>) -> String {
    let mut lines = vec![format!(
        "{} search of {} over {}: {} simulations in {dimensions} dimensions{}, {} restarts",
        s.method,
        s.controller,
        s.campaign,
        s.simulations,
        if s.categories.is_empty() {
            String::new()
        } else {
            format!(" x {} categories", s.categories.len())
        },
        s.restarts
    )];
    match &s.worst {
        Some(w) => {
            lines.push(format!(
                "lowest margin {:+.4} at simulation {}{}: {}{}",
                w.margin,
                w.evaluation,
                if w.source == "random" {
                    " of the random samples"
                } else {
                    ""
                },
                w.outcome,
                w.category.as_ref().map(|c| format!(" ({c})")).unwrap_or_default()
            ));
            let at: Vec<String> = w
                .controllers
                .iter()
                .map(|c| format!("{} {} ({})", c.controller, margin_text(c.margin), c.outcome))
                .collect();
            lines.push(format!("at that point: {}", at.join("; ")));
        }
        None => lines.push("no point had a margin (every vehicle invalid)".into()),
    }
    lines.push(format!(
        "search: lowest margin {}, {}",
        margin_text(s.best_margin),
        failures_text(s.failures, s.first_failure, s.simulations)
    ));
    if let Some(b) = &s.random {
        lines.push(format!(
            "random samples: lowest margin {}, {}",
            margin_text(b.best_margin),
            failures_text(b.failures, b.first_failure, b.simulations)
        ));
    }
    lines.extend(s.notes.iter().cloned());
    if let Some(worst) = worst_file {
        lines.push(format!(
            "the worst point: {} (`quadmc simulate {}` flies it again)",
            worst.display(),
            worst.display()
        ));
    }
    lines.join("\n")
}

/// What a rare-event estimate claims, in one line: the probability with its interval, or, when
/// no failure was reached, the one-sided bound and where it comes from.
pub fn estimate_claim(s: &EstimateSummary) -> String {
    let conf = 100.0 * s.confidence;
    if s.claim == "not_estimated" {
        return format!(
            "P({} fails): not estimated (no failure reached, and no independent draws of the campaign's distribution to bound it)",
            s.controller
        );
    }
    match s.upper_bound {
        Some(bound) if s.bound_failures > 0 => format!(
            "P({} fails) <= {bound:.2e} ({conf:.0}% one-sided bound from the {} of {} independent draws of the first level that failed); the final stage had no failure: not estimated",
            s.controller, s.bound_failures, s.bound_draws
        ),
        Some(bound) => format!(
            "P({} fails) <= {bound:.2e} ({conf:.0}% one-sided bound from the {} independent draws of the first level); no failure reached: not estimated",
            s.controller, s.bound_draws
        ),
        None => format!(
            "P({} fails) = {:.3e}, {conf:.0}% interval [{:.3e}, {:.3e}], CoV {:.2}",
            s.controller,
            s.probability,
            s.interval_low,
            s.interval_high,
            s.cov_interval.unwrap_or(s.cov_upper),
        ),
    }
}

/// A rare-event estimate: what it claims, how the levels went, and what it cost.
pub fn estimate(s: &EstimateSummary, file: &std::path::Path) -> String {
    let mut lines = vec![estimate_claim(s)];
    let levels = if s.stalled {
        format!(
            "{}: the thresholds stalled after {} levels of {} samples (the margin reached a floor above 0)",
            s.method, s.levels, s.samples_per_level
        )
    } else if !s.converged {
        format!(
            "{}: {} levels of {} samples, stopped at the level cap (--max-levels) before enough samples failed",
            s.method, s.levels, s.samples_per_level
        )
    } else {
        format!("{}: {} levels of {} samples", s.method, s.levels, s.samples_per_level)
    };
    lines.push(levels);
    if let (Some(n), Some(0)) = (s.final_samples, s.final_failures) {
        lines.push(format!("final stage: none of {n} independent samples failed"));
    } else if let (Some(n), Some(k)) = (s.final_samples, s.final_failures) {
        lines.push(format!(
            "final stage: {k} of {n} independent samples failed; effective sample size of their weights {}, weight CoV {}",
            s.ess.map_or("–".into(), |e| format!("{e:.1}")),
            s.weight_cov.map_or("–".into(), |c| format!("{c:.2}")),
        ));
    } else if s.upper_bound.is_none() && s.levels > 1 {
        lines.push(format!(
            "CoV {:.2} with the levels uncorrelated, {:.2} fully correlated; the interval uses their geometric mean",
            s.cov, s.cov_upper
        ));
    }
    lines.push(format!(
        "{} simulations; every sample in {}",
        s.simulations,
        file.display()
    ));
    lines.join("\n")
}

/// A sensitivity study: its design and cost (with the chunks of `chunks` kept from an earlier
/// run), then per controller and response (margin, failure) the inputs of largest total index,
/// with the sum of first-order indices.
pub fn sensitivity(s: &SensitivitySummary, kept: usize, chunks: usize, folder: &std::path::Path) -> String {
    use crate::report::sobol::{RESPONSES, ranked, with_interval};
    let mut t = table(TableStyle::Terminal);
    t.set_header(vec![
        "controller",
        "failed / flights",
        "response",
        "largest total indices ST [95%] (first-order S1)",
        "sum of S1",
    ]);
    for f in &s.flights {
        for (response, _) in RESPONSES {
            let r = ranked(s, &f.controller, response);
            let top = match &r.status {
                Some(why) => format!("no indices: {why}"),
                None => {
                    r.inputs
                        .iter()
                        .take(3)
                        .map(|x| {
                            let s1 = x.s1.map_or("–".into(), |v| format!("{v:.2}"));
                            format!("{} {} (S1 {s1})", x.input, with_interval(x.st, x.st_low, x.st_high))
                        })
                        .collect::<Vec<_>>()
                        .join("\n")
                        + &r.caution.map(|c| format!("\ncaution: {c}")).unwrap_or_default()
                }
            };
            t.add_row(vec![
                f.controller.clone(),
                format!("{} / {}", f.failed, f.flights),
                response.to_string(),
                top,
                r.s1_sum,
            ]);
        }
    }
    format!(
        "Sobol' indices over N = {} rows and {} inputs: {} simulations ({} kernel); seed {}, {:.0}% bootstrap intervals of {} resamples{}\n{t}\nEvery response's indices in {}",
        s.rows,
        s.groups.len(),
        s.simulations,
        s.kernel,
        s.seed,
        100.0 * s.confidence,
        s.bootstrap,
        if kept > 0 {
            format!("; {kept} of {chunks} chunks kept from before")
        } else {
            String::new()
        },
        folder.join("sensitivity_indices.parquet").display()
    )
}
