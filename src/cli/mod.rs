//! The work of each subcommand, composed from the library's modules. Errors carry the exit code
//! they map to.

pub mod args;
pub mod check;
pub mod merge;
pub mod report;
pub mod rerun;
pub mod run;
pub mod simulate;
pub mod single;

use std::process::ExitCode;

use crate::cli::args::{Cli, Command};

/// A failure and the exit code it maps to.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad arguments or input files: exit code 2.
    #[error("{0:#}")]
    Input(anyhow::Error),
    /// Outputs could not be produced: exit code 3.
    #[error("{0:#}")]
    Runtime(anyhow::Error),
}

impl CliError {
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Input(_) => ExitCode::from(2),
            CliError::Runtime(_) => ExitCode::from(3),
        }
    }
}

pub fn input(e: impl Into<anyhow::Error>) -> CliError {
    CliError::Input(e.into())
}

pub fn runtime(e: impl Into<anyhow::Error>) -> CliError {
    CliError::Runtime(e.into())
}

/// Loads and validates the campaign of the command line, with its `--set` overrides. Returns the
/// campaign and the text its provenance hash is computed from (file plus overrides).
pub fn load_campaign(args: &crate::cli::args::CampaignArgs) -> Result<(crate::campaign::Campaign, String), CliError> {
    let path = &args.campaign;
    let mut text =
        std::fs::read_to_string(path).map_err(|e| input(anyhow::anyhow!("cannot read {}: {e}", path.display())))?;
    let overrides = args
        .overrides
        .iter()
        .map(|o| crate::campaign::paths::parse_override(o))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| input(anyhow::anyhow!(e)))?;
    let file = path.display().to_string();
    let campaign = crate::campaign::Campaign::parse_with_overrides(&text, &file, &overrides).map_err(input)?;
    // The campaign's own checks are part of its input: a bad one stops every command before it runs.
    crate::checks::validate(campaign.check_specs(), campaign.controller_names(), campaign.baseline()).map_err(|e| {
        let inv = crate::campaign::error::Invalid::new(e.path, "", e.message);
        input(crate::campaign::error::CampaignError::invalid(&file, &text, inv))
    })?;
    for o in &args.overrides {
        text.push_str(&format!("\n# --set {o}"));
    }
    Ok((campaign, text))
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<ExitCode, CliError> {
    match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Rerun(args) => rerun::run(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Check(args) => check::run(&args),
    }
}
