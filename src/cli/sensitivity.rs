//! `quadmc sensitivity <campaign.toml> --samples N`: Sobol' first-order and total indices of every
//! controller's margin, failure and metrics over the campaign's sampled coordinates (or its
//! `[sensitivity]` groups). Writes `sensitivity_indices.parquet`, `sensitivity_points.parquet`
//! and `sobol.png`, and adds the indices to the campaign's report when that folder holds one.

use std::process::ExitCode;

use super::args::SensitivityArgs;
use super::error::CliError;
use super::output::{quiet, say, thread_count, wrote};
use crate::pipeline::Study;
use crate::pipeline::input::Input;
use crate::pipeline::sensitivity::{SensitivityOptions, plan};
use crate::report::terminal;

pub fn run(args: &SensitivityArgs) -> Result<ExitCode, CliError> {
    let input = Input::load(&args.campaign.campaign, &args.campaign.overrides)?;
    let options = SensitivityOptions {
        rows: args.samples,
        seed: args.seed.unwrap_or(input.campaign.seed()),
        bootstrap: args.bootstrap,
        kernel: args.kernel.select()?,
        threads: thread_count(args.study.threads)?,
        quiet: quiet(),
        resume: args.resume,
        force: args.study.force,
    };
    let plan = plan(input, options, &args.destination())?;
    let done = plan.conduct()?;
    let o = &done.outcome;
    say(terminal::sensitivity(
        &o.summary,
        o.kept_chunks,
        o.kept_chunks + o.flown_chunks,
        &plan.folder,
    ));
    wrote(&done.files, &plan.folder);
    Ok(ExitCode::SUCCESS)
}
