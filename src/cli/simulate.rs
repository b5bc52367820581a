//! `quadmc simulate <campaign.toml>`: the campaign's nominal vehicle under every controller.

use std::process::ExitCode;

use super::CliError;
use super::single::{fly_all, metrics_table, write_outputs};
use crate::cli::args::SimulateArgs;
use crate::results::provenance::Provenance;

pub fn run(args: &SimulateArgs) -> Result<ExitCode, CliError> {
    let (campaign, text) = super::load_campaign(&args.campaign)?;
    let dir = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| args.output.reports.join(campaign.name()).join("simulate"));
    let flights = fly_all(&campaign, campaign.plant(), campaign.scenario())?;
    for f in flights.iter().filter(|f| f.panic.is_some()) {
        eprintln!(
            "warning: controller {} panicked: {}",
            f.controller,
            f.panic.as_deref().unwrap_or("")
        );
    }
    let provenance = Provenance::new(campaign.name(), &text, campaign.seed());
    let files = write_outputs(&dir, campaign.name(), &flights, &provenance, !args.no_plots)?;
    if !args.output.quiet {
        println!("{}", metrics_table(&flights, false));
        println!("wrote {} files to {}", files.len(), dir.display());
    }
    Ok(ExitCode::SUCCESS)
}
