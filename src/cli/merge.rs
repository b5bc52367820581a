//! `quadmc merge <dirs...>`: combines the chunk files of sharded runs (same campaign file, same
//! overrides) into the outputs of the whole campaign: the same `samples.parquet`, row for row and
//! in the same order, and the same summary as an unsharded run.

use std::process::ExitCode;

use super::args::MergeArgs;
use super::error::CliError;
use super::output::{say, thread_count};
use crate::pipeline::Study;
use crate::pipeline::folders::Destination;
use crate::pipeline::merge::plan;
use crate::report::terminal::summary_table;

pub fn run(args: &MergeArgs) -> Result<ExitCode, CliError> {
    let destination = Destination::new(&args.reports, args.out.as_deref());
    let plan = plan(&args.dirs, &destination, thread_count(args.threads)?, args.force)?;
    let done = plan.conduct()?;
    let c = &plan.campaign;
    say(summary_table(
        &done.outcome.summary,
        c.controller_names(),
        &done.outcome.verdicts,
    ));
    say(format_args!(
        "merged {} shards ({} chunks) into {} ({} files)",
        plan.shards,
        plan.chunks.len(),
        plan.folder.display(),
        done.files.len()
    ));
    Ok(ExitCode::SUCCESS)
}
