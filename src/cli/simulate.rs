//! `quadmc simulate <campaign.toml>`: the campaign's nominal vehicle under every controller.

use std::process::ExitCode;

use anyhow::anyhow;

use super::args::SimulateArgs;
use super::{CliError, input};
use crate::report::terminal::{TableStyle, metrics_table};
use crate::results::provenance::Provenance;

pub fn run(args: &SimulateArgs) -> Result<ExitCode, CliError> {
    let (campaign, text) = super::load_campaign(&args.campaign)?;
    let dir = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| args.output.reports.join(campaign.name()).join("simulate"));
    let flights = crate::runner::traced::fly_all(&campaign, campaign.plant(), campaign.scenario())
        .map_err(|e| input(anyhow!("plant.{e}")))?;
    for f in flights.iter().filter(|f| f.panic.is_some()) {
        log::warn!(
            "controller {} panicked: {}",
            f.controller,
            f.panic.as_deref().unwrap_or("")
        );
    }
    let provenance = Provenance::new(campaign.name(), &text, campaign.seed());
    let files = crate::pipeline::single::write_outputs(&dir, campaign.name(), &flights, &provenance, !args.no_plots)?;
    super::say(metrics_table(&flights, TableStyle::Terminal));
    super::say(format_args!("wrote {} files to {}", files.len(), dir.display()));
    Ok(ExitCode::SUCCESS)
}
