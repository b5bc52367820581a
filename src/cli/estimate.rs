//! `quadmc estimate <campaign.toml> --controller NAME`: the probability that the controller fails
//! (robustness margin <= 0) over the campaign's uncertainty, by subset simulation; plain Monte
//! Carlo when failures are common (the first level then decides). Writes `estimate.parquet`, and
//! adds the estimate to the campaign's report when that folder holds one.

use std::process::ExitCode;

use super::args::EstimateArgs;
use super::error::CliError;
use super::output::{quiet, say, thread_count, wrote};
use crate::pipeline::Study;
use crate::pipeline::estimate::{EstimateOptions, plan};
use crate::pipeline::input::Input;
use crate::report::terminal;

pub fn run(args: &EstimateArgs) -> Result<ExitCode, CliError> {
    let input = Input::load(&args.campaign.campaign, &args.campaign.overrides)?;
    let options = EstimateOptions {
        controller: args.controller.clone(),
        seed: args.seed.unwrap_or(input.campaign.seed()),
        kernel: args.kernel.select()?,
        threads: thread_count(args.study.threads)?,
        quiet: quiet(),
        force: args.study.force,
    };
    let plan = plan(input, args.estimator(), options, &args.destination())?;
    let done = plan.conduct()?;
    let file = plan.folder.join("estimate.parquet");
    say(terminal::estimate(&done.outcome.summary, &file));
    wrote(&done.files, &plan.folder);
    Ok(ExitCode::SUCCESS)
}
