//! `quadmc validate <campaign.toml>`: validates a campaign file as `run` would (overrides, every
//! controller designed, the distributions, the campaign's own checks) and says what it would run.

use std::process::ExitCode;

use super::args::ValidateArgs;
use super::error::CliError;
use super::output::say;
use crate::pipeline::input::Input;
use crate::report::terminal;

pub fn run(args: &ValidateArgs) -> Result<ExitCode, CliError> {
    let input = Input::load(&args.campaign.campaign, &args.campaign.overrides)?;
    for w in input.campaign.warnings() {
        log::warn!("{w}");
    }
    let file = args.campaign.campaign.display().to_string();
    say(terminal::validated(&file, &input.campaign));
    Ok(ExitCode::SUCCESS)
}
