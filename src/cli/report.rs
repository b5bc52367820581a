//! `quadmc report <dir>`: rebuilds a campaign's plots and `index.html` from its Parquet files
//! (no re-simulation), e.g. after `quadmc merge` or with a newer version of the tool.

use std::process::ExitCode;

use anyhow::anyhow;

use super::args::ReportArgs;
use super::error::{CliError, input};
use super::output::say;
use crate::pipeline::input::Input;
use crate::report::data::ReportData;
use crate::results::lock::FolderLock;

pub fn run(args: &ReportArgs) -> Result<ExitCode, CliError> {
    let dir = &args.dir;
    if !dir.is_dir() {
        return Err(input(anyhow!("{} is not a folder", dir.display())));
    }
    // First, so a folder a run is still writing says so; creates nothing.
    let _lock = FolderLock::existing(dir).map_err(crate::pipeline::PipelineError::from)?;
    Input::finished_folder(dir)?;
    let checks = crate::pipeline::checks::read_report(dir)?;
    // Reading is the folder's inputs (a damaged one is exit 2), drawing and writing the outputs.
    let data = ReportData::load(dir, checks.as_ref()).map_err(input)?;
    let files = crate::report::build_report(dir, &data)?;
    say(format_args!(
        "wrote {} files; open {}",
        files.len(),
        dir.join("index.html").display()
    ));
    Ok(ExitCode::SUCCESS)
}
