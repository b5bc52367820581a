//! `quadmc merge <dirs...>`: combines the chunk files of sharded runs (same campaign file, same
//! overrides) into the outputs of the whole campaign: the same `samples.parquet`, row for row and
//! in the same order, and the same summary as an unsharded run.

use std::process::ExitCode;

use super::CliError;
use super::args::MergeArgs;
use crate::pipeline::merge;
use crate::report::terminal::summary_table;

pub fn run(args: &MergeArgs) -> Result<ExitCode, CliError> {
    let campaign = super::folder_campaign(&args.dirs[0])?;
    let out = args.out.clone().unwrap_or_else(|| args.reports.join(campaign.name()));
    let (finalized, n_chunks) = merge::merge(&args.dirs, &out, None)?;
    super::say(summary_table(
        &finalized.summary,
        campaign.controller_names(),
        campaign.baseline(),
    ));
    super::say(format_args!(
        "merged {} shards ({} chunks) into {} ({} files)",
        args.dirs.len(),
        n_chunks,
        out.display(),
        finalized.files.len()
    ));
    Ok(ExitCode::SUCCESS)
}
