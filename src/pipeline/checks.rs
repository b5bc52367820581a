//! The checks a study judges ([`CheckPlan::new`]: from a thresholds file or the campaign's own,
//! parsed with their regression references before anything runs), judging them on a campaign
//! folder and writing their outputs: `checks.json`, the JUnit XML and Markdown files (and
//! `$GITHUB_STEP_SUMMARY` when set).

use std::io::Write;
use std::path::{Path, PathBuf};

use super::PipelineError;
use crate::campaign::Campaign;
use crate::campaign::spec::check::ThresholdsFile;
use crate::checks::export::{json, junit, markdown};
use crate::checks::parse::CheckError;
use crate::checks::{self, Check, CheckReport, Looks};
use crate::results::files::{OutputError, write_bytes_atomic};
use crate::results::table::SampleTable;

/// Which checks to judge and where their outputs go, as asked.
#[derive(Debug, Clone, Default)]
pub struct CheckRequest {
    /// A thresholds file (`[[check]]` entries) instead of the campaign's own checks.
    pub thresholds: Option<PathBuf>,
    /// The reference summary of regression checks that name none.
    pub reference: Option<PathBuf>,
    /// An inconclusive check fails the job.
    pub fail_on_inconclusive: bool,
    /// JUnit XML output (default `<dir>/checks.junit.xml`).
    pub junit: Option<PathBuf>,
    /// Markdown output (default `<dir>/checks.md`).
    pub markdown: Option<PathBuf>,
}

/// The checks of a run and where their outputs go.
pub struct CheckPlan {
    pub checks: Vec<Check>,
    /// An inconclusive check fails the job.
    pub fail_on_inconclusive: bool,
    /// JUnit XML output (default `<dir>/checks.junit.xml`).
    pub junit: Option<PathBuf>,
    /// Markdown output (default `<dir>/checks.md`).
    pub markdown: Option<PathBuf>,
    /// How often the run looks: a sequential run's checks are judged with confidence sequences.
    pub looks: Looks,
}

impl CheckPlan {
    /// The checks `request` asks for on `campaign`, parsed and with their regression references
    /// read, and their output files' folders checked, before anything runs.
    pub fn new(campaign: &Campaign, request: &CheckRequest) -> Result<CheckPlan, PipelineError> {
        let specs = match &request.thresholds {
            Some(path) => {
                let text = crate::campaign::read_text(path)
                    .map_err(|e| PipelineError::Input(format!("cannot read {}: {e}", path.display())))?;
                let file: ThresholdsFile = toml::from_str(&text).map_err(|e| {
                    let (at, message) = crate::campaign::error::located(&path.display().to_string(), &text, &e);
                    PipelineError::Input(format!("{at}: {message}"))
                })?;
                file.checks
            }
            None => campaign.check_specs().to_vec(),
        };
        if specs.is_empty() {
            return Err(PipelineError::Input(
                "no checks: add [[check]] entries to the campaign or pass a thresholds file".into(),
            ));
        }
        let controllers = super::input::controllers(campaign);
        let checks = checks::parse::parse(&specs, controllers, request.reference.as_deref()).map_err(|e| {
            match (&e, &request.thresholds) {
                (CheckError::Invalid { .. }, Some(path)) => PipelineError::Input(format!("{}: {e}", path.display())),
                _ => PipelineError::Input(e.to_string()),
            }
        })?;
        // Report files go where they are asked to, into a folder that exists: a typo in a CI path
        // should fail now, not create directories somewhere or fail after the simulations.
        for (what, path) in [("JUnit", &request.junit), ("Markdown", &request.markdown)] {
            if let Some(path) = path
                && let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty())
                && !parent.is_dir()
            {
                return Err(PipelineError::Input(format!(
                    "the {what} output {}: the folder {} does not exist",
                    path.display(),
                    parent.display()
                )));
            }
        }
        Ok(CheckPlan {
            checks,
            fail_on_inconclusive: request.fail_on_inconclusive,
            junit: request.junit.clone(),
            markdown: request.markdown.clone(),
            looks: Looks::Single,
        })
    }
}

/// Judges the checks on the campaign's `samples.parquet` in `dir`.
pub fn judge(dir: &Path, campaign: &Campaign, plan: &CheckPlan) -> Result<CheckReport, PipelineError> {
    Ok(judge_table(
        &read_for_checks(&dir.join("samples.parquet"), campaign, plan)?,
        plan,
    ))
}

/// Judges the checks on samples already read (a sequential run's looks, chunk by chunk).
pub fn judge_table(table: &SampleTable, plan: &CheckPlan) -> CheckReport {
    let results = plan.checks.iter().map(|c| c.judge(table, plan.looks)).collect();
    CheckReport::new(results, plan.fail_on_inconclusive)
}

/// The samples of a chunk file as the checks read them.
pub fn read_for_checks(path: &Path, campaign: &Campaign, plan: &CheckPlan) -> Result<SampleTable, PipelineError> {
    SampleTable::read(
        path,
        campaign.controller_names(),
        usize::MAX / 8,
        &checks::metrics_needed(&plan.checks),
        &[],
    )
    .map_err(|e| PipelineError::Input(e.to_string()))
}

/// Where `write_outputs` writes: `checks.json`, the JUnit and the Markdown file.
pub fn output_files(dir: &Path, plan: &CheckPlan) -> [PathBuf; 3] {
    [
        dir.join("checks.json"),
        plan.junit.clone().unwrap_or_else(|| dir.join("checks.junit.xml")),
        plan.markdown.clone().unwrap_or_else(|| dir.join("checks.md")),
    ]
}

/// Writes `checks.json`, the JUnit and Markdown files; returns the files written.
pub fn write_outputs(
    dir: &Path,
    campaign: &str,
    report: &CheckReport,
    plan: &CheckPlan,
) -> Result<Vec<PathBuf>, PipelineError> {
    let [json_path, junit_path, md_path] = output_files(dir, plan);
    write_bytes_atomic(&json_path, &json::to_bytes(report))?;
    let xml = junit::to_bytes(campaign, report).map_err(|e| PipelineError::Runtime(e.to_string()))?;
    write_bytes_atomic(&junit_path, &xml)?;
    let md = markdown::to_bytes(campaign, report);
    write_bytes_atomic(&md_path, &md)?;
    if let Some(step) = std::env::var_os("GITHUB_STEP_SUMMARY") {
        let step = PathBuf::from(step);
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&step)
            .and_then(|mut f| f.write_all(&md))
            .map_err(|e| OutputError::io(&step, e))?;
    }
    Ok(vec![json_path, junit_path, md_path])
}

/// How the run that wrote `dir` looked at its samples: sequentially when any of its runs did
/// (`--until-decided`), per its manifest.
pub fn folder_looks(dir: &Path) -> Looks {
    let sequential =
        crate::results::manifest::Manifest::read(dir).is_ok_and(|m| m.runs.iter().any(|r| r.until_decided));
    if sequential { Looks::Sequential } else { Looks::Single }
}

/// The judged checks of a finished folder (`checks.json`), when there are any; a damaged file,
/// or one the manifest lists that is gone, is refused (a report would otherwise drop the
/// verdicts silently).
pub fn read_report(dir: &Path) -> Result<Option<CheckReport>, PipelineError> {
    let path = dir.join("checks.json");
    let again = "judge the checks again with quadmc check";
    match std::fs::read(&path) {
        Ok(bytes) => json::from_bytes(&bytes)
            .map(Some)
            .map_err(|e| PipelineError::Input(format!("{}: not judged checks ({e}); {again}", path.display()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let listed = crate::results::manifest::Manifest::read(dir)
                .is_ok_and(|m| m.outputs.iter().any(|o| o == "checks.json"));
            if listed {
                Err(PipelineError::Input(format!(
                    "{}: missing, though the checks were judged (manifest.json lists it); {again}",
                    path.display()
                )))
            } else {
                Ok(None)
            }
        }
        Err(e) => Err(PipelineError::Input(format!("cannot read {}: {e}", path.display()))),
    }
}
