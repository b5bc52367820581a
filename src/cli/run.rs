//! `quadmc run <campaign.toml>`: the campaign runner.

use std::process::ExitCode;

use super::args::RunArgs;
use super::error::CliError;
use super::output::{quiet, say, say_checks, thread_count, wrote};
use crate::pipeline::Study;
use crate::pipeline::chunks::Shard;
use crate::pipeline::input::Input;
use crate::pipeline::run::{RunSettings, plan};
use crate::report::terminal;

pub fn run(args: &RunArgs) -> Result<ExitCode, CliError> {
    let input = Input::load(&args.campaign.campaign, &args.campaign.overrides)?;
    for w in input.campaign.warnings() {
        log::warn!("{w}");
    }
    let settings = RunSettings {
        threads: thread_count(args.threads)?,
        shard: args.shard.unwrap_or(Shard::WHOLE),
        resume: args.resume,
        until_decided: args.until_decided,
        max_samples: args.max_samples,
        quiet: quiet(),
        kernel: args.kernel.select()?,
        force: args.output.force,
    };
    let checks = args.check.then(|| args.check_options.request());
    let plan = plan(input, settings, checks.as_ref(), &args.output.destination())?;
    let done = plan.conduct()?;
    let o = &done.outcome;
    if let Some(decided) = o.decided {
        say(terminal::sequential(
            decided,
            o.campaign.samples(),
            o.campaign.design_samples(),
        ));
    }
    let Some(assembled) = &o.assembled else {
        say(terminal::shard_run(&o.stats, &o.chunks, o.n_chunks, &plan.folder));
        return Ok(ExitCode::SUCCESS);
    };
    say(terminal::campaign_run(
        &o.campaign,
        &o.stats,
        &assembled.summary,
        &assembled.verdicts,
    ));
    wrote(&done.files, &plan.folder);
    let failed = assembled.checks.as_ref().is_some_and(|c| c.failed());
    if let Some(checks) = &assembled.checks {
        say_checks(checks);
    }
    // The last line is where to look next.
    say(format_args!("report: {}", plan.folder.join("index.html").display()));
    Ok(if failed { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
