//! Command-line interface: clap types only. Each subcommand's work lives in [`crate::commands`].
//!
//! Exit codes: 0 success; 1 a threshold check failed (or was inconclusive when told to fail);
//! 2 usage or input error (bad arguments, invalid campaign, unreadable inputs); 3 a runtime failure
//! (an output could not be written).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "quadmc", version, about = "Monte Carlo robustness analysis of quadrotor flight controllers: LQR with integral action vs closed-loop-reference MRAC", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Fly the campaign's nominal vehicle (its [plant] table, no sampling) under every controller and
    /// write time series, metrics and figures.
    Simulate(SimulateArgs),
}

/// Where outputs go.
#[derive(Debug, Clone, Args)]
pub struct OutputArgs {
    /// Root folder of reports; outputs go to <reports>/<campaign name>/.
    #[arg(long, default_value = "reports", value_name = "DIR")]
    pub reports: PathBuf,
    /// Write exactly into this folder instead of <reports>/<campaign name>/...
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// A campaign file and overrides of its values.
#[derive(Debug, Clone, Args)]
pub struct CampaignArgs {
    /// Campaign file (TOML).
    pub campaign: PathBuf,
    /// Override a campaign value, e.g. `--set scenario.dt_s=0.0005` or
    /// `--set 'controller[1].gamma=10.0'` (repeatable; the value is read as TOML).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub campaign: CampaignArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Skip the PNG figures.
    #[arg(long)]
    pub no_plots: bool,
}
