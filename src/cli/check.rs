//! `quadmc check <dir>`: judges threshold checks on a finished campaign from its Parquet files (no
//! simulation) and reports them on the terminal, as JUnit XML, as Markdown and in the HTML report.
//! Exit codes: 0 every check passed (or was inconclusive, unless --fail-on-inconclusive), 1 a check
//! failed, 2 an input error (unknown controller or metric, unreadable files), 3 an output could
//! not be written.

use std::process::ExitCode;

use super::args::CheckArgs;
use super::error::CliError;
use super::output::say_checks;
use crate::pipeline::checks::{CheckPlan, folder_looks, judge, write_outputs};
use crate::pipeline::input::Input;
use crate::report::data::ReportData;
use crate::results::lock::FolderLock;

pub fn run(args: &CheckArgs) -> Result<ExitCode, CliError> {
    let dir = &args.dir;
    // Before reading, so a folder another quadmc is writing says so; creates nothing.
    let _lock = FolderLock::existing(dir).map_err(crate::pipeline::PipelineError::from)?;
    let input = Input::finished_folder(dir)?;
    let mut plan = CheckPlan::new(&input.campaign, &args.options.request())?;
    plan.looks = folder_looks(dir);
    let report = judge(dir, &input.campaign, &plan)?;
    // The report's data is read before anything is written: a damaged input is exit 2 with the
    // folder as it was, not exit 3 after the verdicts.
    let data = match dir.join("index.html").exists() {
        true => Some(ReportData::load(dir, Some(&report)).map_err(super::error::input)?),
        false => None,
    };
    write_outputs(dir, input.campaign.name(), &report, &plan)?;
    if let Some(data) = data {
        crate::report::rewrite_html(dir, &data)?;
    }
    say_checks(&report);
    Ok(if report.failed() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
