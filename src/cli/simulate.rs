//! `quadmc simulate <campaign.toml>`: the campaign's nominal vehicle under every controller.

use std::process::ExitCode;

use super::args::SimulateArgs;
use super::error::CliError;
use super::output::{say, wrote};
use crate::pipeline::input::Input;
use crate::pipeline::single;
use crate::report::terminal::{TableStyle, metrics_table};

pub fn run(args: &SimulateArgs) -> Result<ExitCode, CliError> {
    let input = Input::load(&args.campaign.campaign, &args.campaign.overrides)?;
    let dir = args
        .output
        .destination()
        .study_checked(&input.campaign, "simulate", args.output.force)?;
    let flights = single::fly_nominal(&input.campaign)?;
    let c = &input.campaign;
    let files = single::write_outputs(&dir, c.name(), &flights, &input.provenance, !args.no_plots)?;
    say(metrics_table(&flights, TableStyle::Terminal));
    wrote(&files, &dir);
    Ok(ExitCode::SUCCESS)
}
