//! `quadmc search <campaign.toml> --controller NAME --budget N`: the point of the campaign's
//! uncertainty set where the controller's robustness margin is lowest, by CMA-ES (or the
//! cross-entropy method), beside the campaign's own random samples with the same number of
//! simulations. Writes `search.parquet`, `worst.toml` (which `quadmc simulate` flies again bit
//! for bit), its replay in `worst/` and `convergence.png`, and adds the search to the campaign's
//! report when that folder holds one.

use std::process::ExitCode;

use super::args::SearchArgs;
use super::error::CliError;
use super::output::{quiet, say, thread_count, wrote};
use crate::pipeline::Study;
use crate::pipeline::input::Input;
use crate::pipeline::search::{SearchOptions, plan};
use crate::report::terminal;

pub fn run(args: &SearchArgs) -> Result<ExitCode, CliError> {
    let input = Input::load(&args.campaign.campaign, &args.campaign.overrides)?;
    let options = SearchOptions {
        controller: args.controller.clone(),
        seed: args.seed.unwrap_or(input.campaign.seed()),
        baseline: !args.no_baseline,
        plots: !args.no_plots,
        quiet: quiet(),
        kernel: args.kernel.select()?,
        threads: thread_count(args.study.threads)?,
        force: args.study.force,
    };
    let plan = plan(input, args.settings(), options, &args.destination())?;
    let done = plan.conduct()?;
    let worst = done.outcome.worst.is_some().then(|| plan.folder.join("worst.toml"));
    let dimensions = plan.continuous.len();
    say(terminal::search(&done.outcome.summary, dimensions, worst.as_deref()));
    wrote(&done.files, &plan.folder);
    Ok(ExitCode::SUCCESS)
}
