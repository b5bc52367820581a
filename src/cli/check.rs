//! `quadmc check <dir>`: judges threshold checks on a finished campaign from its Parquet files (no
//! simulation) and reports them on the terminal, as JUnit XML, as Markdown and in the HTML report.
//! Exit codes: 0 every check passed (or was inconclusive, unless --fail-on-inconclusive), 1 a check
//! failed, 2 an input error (unknown controller or metric, unreadable files), 3 an output could
//! not be written.

use std::process::ExitCode;

use anyhow::anyhow;

use super::args::CheckArgs;
use super::{CliError, input, runtime};
use crate::pipeline::checks;

pub fn run(args: &CheckArgs) -> Result<ExitCode, CliError> {
    if !args.dir.join("samples.parquet").is_file() {
        return Err(input(anyhow!(
            "{} has no samples.parquet: run or merge the campaign first",
            args.dir.display()
        )));
    }
    let campaign = super::finished_folder_inputs(&args.dir)?;
    let mut plan = super::check_plan(&campaign, &args.options)?;
    let _lock = crate::results::lock::FolderLock::acquire(&args.dir).map_err(crate::pipeline::PipelineError::from)?;
    plan.looks = checks::folder_looks(&args.dir);
    let report = checks::judge(&args.dir, &campaign, &plan)?;
    checks::write_outputs(&args.dir, campaign.name(), &report, &plan)?;
    if args.dir.join("index.html").exists() {
        crate::report::rebuild_html(&args.dir, Some(&report)).map_err(runtime)?;
    }
    super::print_checks(&report);
    Ok(super::checks_exit(Some(&report)))
}
