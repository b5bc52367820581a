//! `quadmc plan <campaign.toml>`: how a campaign splits into shards, for the scripts that submit
//! it to a cluster (`deploy/`). They read the campaign's name, its chunk count and the array to
//! submit from here instead of parsing the file, so the output folders are named as `run` and
//! `merge` name them and a shard count with an empty shard is refused before anything is queued.

use std::process::ExitCode;

use super::args::PlanArgs;
use super::error::CliError;
use super::output::emit;
use crate::pipeline::chunks::shard_plan;
use crate::pipeline::input::Input;

pub fn run(args: &PlanArgs) -> Result<ExitCode, CliError> {
    let input = Input::load(&args.campaign.campaign, &args.campaign.overrides)?;
    emit(shard_plan(&input.campaign, args.shards)?.as_bytes())?;
    Ok(ExitCode::SUCCESS)
}
