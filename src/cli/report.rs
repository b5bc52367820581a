//! `quadmc report <dir>`: rebuilds a campaign's plots and `index.html` from its Parquet files
//! (no re-simulation), e.g. after `quadmc merge` or with a newer version of the tool.

use std::process::ExitCode;

use anyhow::anyhow;

use super::args::ReportArgs;
use super::{CliError, input, runtime};

pub fn run(args: &ReportArgs) -> Result<ExitCode, CliError> {
    if !args.dir.is_dir() {
        return Err(input(anyhow!("{} is not a folder", args.dir.display())));
    }
    // First, so a folder a run is still writing says so.
    let _lock = crate::results::lock::FolderLock::acquire(&args.dir).map_err(crate::pipeline::PipelineError::from)?;
    for f in ["campaign.toml", "manifest.json", "samples.parquet", "summary.parquet"] {
        if !args.dir.join(f).is_file() {
            return Err(input(anyhow!(
                "{} has no {f}: not a finished campaign folder",
                args.dir.display()
            )));
        }
    }
    super::finished_folder_inputs(&args.dir)?;
    let checks = crate::pipeline::checks::read_report(&args.dir);
    let files = crate::report::build_campaign_report(&args.dir, checks.as_ref()).map_err(runtime)?;
    super::say(format_args!(
        "wrote {} files; open {}",
        files.len(),
        args.dir.join("index.html").display()
    ));
    Ok(ExitCode::SUCCESS)
}
