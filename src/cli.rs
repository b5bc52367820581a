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

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Campaign file (TOML).
    pub campaign: PathBuf,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Skip the PNG figures.
    #[arg(long)]
    pub no_plots: bool,
}
