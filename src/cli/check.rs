//! `quadmc check <dir>`: judges threshold checks on a finished campaign from its Parquet files (no
//! simulation) and reports them on the terminal, as JUnit XML, as Markdown and in the HTML report.
//! Exit codes: 0 every check passed (or was inconclusive, unless --fail-on-inconclusive), 1 a check
//! failed, 2 an input error (unknown controller or metric, unreadable files), 3 an output could
//! not be written.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, anyhow};
use comfy_table::{Table, presets};
use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};

use super::{CliError, input, runtime};
use crate::campaign::Campaign;
use crate::campaign::spec::check::{CheckKind, CheckSpec, ThresholdsFile};
use crate::checks::{self, CheckResult, Verdict};
use crate::cli::args::{CheckArgs, CheckOptions};
use crate::results::table::SampleTable;
use crate::results::{self, parquet};

/// The checks to judge: from --thresholds, or the campaign's own.
pub fn load_checks(campaign: &Campaign, options: &CheckOptions) -> Result<Vec<CheckSpec>, CliError> {
    let checks = match &options.thresholds {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).map_err(|e| input(anyhow!("cannot read {}: {e}", path.display())))?;
            let file: ThresholdsFile = toml::from_str(&text)
                .map_err(|e| input(anyhow!("{}: {}", path.display(), e.to_string().trim_end())))?;
            file.checks
        }
        None => campaign.check_specs().to_vec(),
    };
    if checks.is_empty() {
        return Err(input(anyhow!(
            "no checks: add [[check]] entries to the campaign or pass --thresholds FILE"
        )));
    }
    let names = campaign.controller_names().to_vec();
    checks::validate(&checks, &names, campaign.baseline()).map_err(|e| {
        input(anyhow!(
            "{}{e}",
            options
                .thresholds
                .as_ref()
                .map(|p| format!("{}: ", p.display()))
                .unwrap_or_default()
        ))
    })?;
    // Regression references are inputs too: read them now, before anything runs, and make sure
    // each holds the statistic its check compares against (a missing one is never a silent pass).
    for c in &checks {
        load_reference(c, options)?;
    }
    Ok(checks)
}

/// The reference summary of a regression check (its own `reference`, or --reference), checked to
/// hold the statistic the check compares against. `None` for other kinds of check.
fn load_reference(c: &CheckSpec, options: &CheckOptions) -> Result<Option<checks::Reference>, CliError> {
    if c.kind != CheckKind::Regression {
        return Ok(None);
    }
    let name = c.name.clone().unwrap_or_else(|| checks::default_name(c));
    let Some(path) = c
        .reference
        .as_ref()
        .map(PathBuf::from)
        .or_else(|| options.reference.clone())
    else {
        return Err(input(anyhow!(
            "regression check {name:?} needs a reference summary: `reference = \"...\"` or --reference"
        )));
    };
    let reference = parquet::read(&path).map_err(|e| input(anyhow!("reference of check {name:?}: {e:#}")))?;
    let stat = c.statistic.as_deref().unwrap_or("p95");
    if checks::reference_value(&reference, &c.controller, &c.metric, stat).is_none() {
        return Err(input(anyhow!(
            "reference {} has no {stat} of {} for controller {:?} (check {name:?}); it must be the summary.parquet of a campaign with that controller",
            path.display(),
            c.metric,
            c.controller
        )));
    }
    Ok(Some(reference))
}

/// Evaluates checks on the campaign in `dir` (its samples.parquet).
pub fn evaluate(
    dir: &Path,
    campaign: &Campaign,
    checks: &[CheckSpec],
    options: &CheckOptions,
) -> Result<Vec<CheckResult>, CliError> {
    let names = campaign.controller_names().to_vec();
    let metrics = checks::check_metrics();
    let table = SampleTable::read_selected(&dir.join("samples.parquet"), &names, usize::MAX / 8, &metrics, &[])
        .map_err(input)?;
    // Regression checks: their own reference, or --reference.
    let mut results = Vec::new();
    for c in checks {
        let reference = load_reference(c, options)?;
        results.extend(checks::evaluate(
            std::slice::from_ref(c),
            &table,
            campaign.baseline(),
            reference.as_ref(),
        ));
    }
    Ok(results)
}

/// Whether the results fail the job.
pub fn failed(results: &[CheckResult], fail_on_inconclusive: bool) -> bool {
    results
        .iter()
        .any(|r| r.verdict == Verdict::Fail || (fail_on_inconclusive && r.verdict == Verdict::Inconclusive))
}

pub fn table(results: &[CheckResult], markdown: bool) -> String {
    let mut t = Table::new();
    t.load_style(if markdown {
        presets::ASCII_MARKDOWN
    } else {
        presets::UTF8_FULL_CONDENSED
    });
    t.set_header(vec![
        "check",
        "verdict",
        "estimate",
        "one-sided bounds",
        "bound",
        "runs",
    ]);
    for r in results {
        let verdict = match (markdown, r.verdict) {
            (true, Verdict::Pass) => "✅ pass",
            (true, Verdict::Fail) => "❌ fail",
            (true, Verdict::Inconclusive) => "⚠️ inconclusive",
            (false, v) => v.as_str(),
        };
        t.add_row(vec![
            r.name.clone(),
            verdict.to_string(),
            r.estimate_text.clone(),
            r.interval_text.clone(),
            r.bound_text.clone(),
            r.n.to_string(),
        ]);
    }
    t.to_string()
}

fn summary_line(results: &[CheckResult]) -> String {
    let count = |v: Verdict| results.iter().filter(|r| r.verdict == v).count();
    format!(
        "{} checks: {} passed, {} failed, {} inconclusive",
        results.len(),
        count(Verdict::Pass),
        count(Verdict::Fail),
        count(Verdict::Inconclusive)
    )
}

/// JUnit XML: one test case per check; failures and (when they fail the job) inconclusive checks
/// are failures, other inconclusive checks are skipped; the message carries estimate, interval
/// and bound.
pub fn junit(campaign: &str, results: &[CheckResult], fail_on_inconclusive: bool) -> Result<String, CliError> {
    let mut suite = TestSuite::new(format!("quadmc checks: {campaign}"));
    for r in results {
        let message = format!(
            "{}: estimate {}, bounds {}, bound {}. {}",
            r.verdict.as_str(),
            r.estimate_text,
            r.interval_text,
            r.bound_text,
            r.message
        );
        let mut status = match r.verdict {
            Verdict::Pass => TestCaseStatus::success(),
            Verdict::Fail => TestCaseStatus::non_success(NonSuccessKind::Failure),
            Verdict::Inconclusive if fail_on_inconclusive => TestCaseStatus::non_success(NonSuccessKind::Failure),
            Verdict::Inconclusive => TestCaseStatus::skipped(),
        };
        if r.verdict != Verdict::Pass {
            status.set_message(message.clone());
            status.set_type(r.verdict.as_str());
        }
        let mut case = TestCase::new(r.name.clone(), status);
        case.set_classname(format!("quadmc.{campaign}.{}", r.controller));
        case.set_system_out(message);
        suite.add_test_case(case);
    }
    let mut report = Report::new("quadmc");
    report.add_test_suite(suite);
    report.to_string().map_err(runtime)
}

/// Writes checks.json, the JUnit and Markdown files, rebuilds the HTML report, prints the table.
pub fn report(
    dir: &Path,
    campaign: &Campaign,
    results: &[CheckResult],
    options: &CheckOptions,
    quiet: bool,
) -> Result<(), CliError> {
    let summary = summary_line(results);
    let json = serde_json::json!({ "summary": summary, "fail_on_inconclusive": options.fail_on_inconclusive, "checks": results });
    results::write_bytes_atomic(
        &dir.join("checks.json"),
        serde_json::to_string_pretty(&json).map_err(runtime)?.as_bytes(),
    )
    .map_err(runtime)?;
    let junit_path = options.junit.clone().unwrap_or_else(|| dir.join("checks.junit.xml"));
    results::write_bytes_atomic(
        &junit_path,
        junit(campaign.name(), results, options.fail_on_inconclusive)?.as_bytes(),
    )
    .map_err(runtime)?;
    let md = format!(
        "## quadmc checks: {}\n\n{summary}\n\n{}\n",
        campaign.name(),
        table(results, true)
    );
    let md_path = options.markdown.clone().unwrap_or_else(|| dir.join("checks.md"));
    results::write_bytes_atomic(&md_path, md.as_bytes()).map_err(runtime)?;
    if let Some(step) = std::env::var_os("GITHUB_STEP_SUMMARY") {
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&step)
            .with_context(|| "appending to $GITHUB_STEP_SUMMARY")
            .map_err(runtime)?;
        f.write_all(md.as_bytes()).map_err(runtime)?;
    }
    if dir.join("index.html").exists() {
        crate::report::rebuild_html(dir).map_err(runtime)?;
    }
    if !quiet {
        println!("{}", table(results, false));
        println!("{summary}");
        for r in results.iter().filter(|r| r.verdict != Verdict::Pass) {
            println!("  {} [{}]: {}", r.name, r.verdict.as_str(), r.message);
        }
    }
    Ok(())
}

pub fn run(args: &CheckArgs) -> Result<ExitCode, CliError> {
    let toml_path = args.dir.join("campaign.toml");
    let text =
        std::fs::read_to_string(&toml_path).map_err(|e| input(anyhow!("cannot read {}: {e}", toml_path.display())))?;
    let campaign = Campaign::parse(&text, &toml_path.display().to_string()).map_err(input)?;
    if !args.dir.join("samples.parquet").is_file() {
        return Err(input(anyhow!(
            "{} has no samples.parquet: run or merge the campaign first",
            args.dir.display()
        )));
    }
    let checks = load_checks(&campaign, &args.options)?;
    let results = evaluate(&args.dir, &campaign, &checks, &args.options)?;
    report(&args.dir, &campaign, &results, &args.options, args.quiet)?;
    Ok(if failed(&results, args.options.fail_on_inconclusive) {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
