//! `quadmc estimate <campaign.toml> --controller NAME`: the probability that the controller fails
//! (robustness margin <= 0) over the campaign's uncertainty, by subset simulation; plain Monte
//! Carlo when failures are common (the first level then decides). Writes `estimate.parquet`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::anyhow;
use clap::Args;

use super::args::{CampaignArgs, KernelArgs};
use super::{CliError, input};
use crate::stats::subset::SubsetSettings;

#[derive(Debug, Args)]
pub struct EstimateArgs {
    #[command(flatten)]
    pub campaign: CampaignArgs,
    /// The controller whose failure probability is estimated.
    #[arg(long, value_name = "NAME")]
    pub controller: String,
    /// Samples per level (N; N p0 must be whole).
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub samples_per_level: usize,
    /// Conditional probability of each intermediate level (1 / p0 must be whole).
    #[arg(long, default_value_t = 0.1, value_name = "P")]
    pub p0: f64,
    /// Levels after the first at most.
    #[arg(long, default_value_t = 12, value_name = "N")]
    pub max_levels: usize,
    /// Seed of the chains (default: the campaign's seed).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    #[command(flatten)]
    pub kernel: KernelArgs,
    /// Output folder (default: <reports>/<campaign name>/estimate-<controller>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Root folder of reports.
    #[arg(long, default_value = "reports", value_name = "DIR")]
    pub reports: PathBuf,
}

pub fn run(args: &EstimateArgs) -> Result<ExitCode, CliError> {
    let (campaign, _) = super::load_campaign(&args.campaign)?;
    let settings = SubsetSettings {
        n: args.samples_per_level,
        p0: args.p0,
        max_levels: args.max_levels,
        ..Default::default()
    };
    let index =
        crate::pipeline::estimate::check(&campaign, &args.controller, &settings).map_err(|e| input(anyhow!(e)))?;
    let out = args.out.clone().unwrap_or_else(|| {
        args.reports
            .join(campaign.name())
            .join(format!("estimate-{}", args.controller))
    });
    let seed = args.seed.unwrap_or(campaign.seed());
    let _lock = crate::results::lock::FolderLock::acquire(&out).map_err(crate::pipeline::PipelineError::from)?;
    let (r, _, path) = crate::pipeline::estimate::estimate(
        &campaign,
        index,
        &settings,
        seed,
        args.kernel.select(),
        &out,
        super::quiet(),
    )?;
    let conf = 100.0 * settings.confidence;
    super::say(format_args!(
        "P({} fails) = {:.3e}, {conf:.0}% interval [{:.3e}, {:.3e}], CoV {:.2} to {:.2}{}",
        args.controller,
        r.probability,
        r.interval.0,
        r.interval.1,
        r.cov,
        r.cov_upper,
        if r.converged {
            ""
        } else {
            " (stopped at --max-levels: an upper estimate)"
        }
    ));
    super::say(format_args!(
        "{} levels of {} samples, {} simulations; every sample in {}",
        r.levels.len(),
        settings.n,
        r.evaluations,
        path.display()
    ));
    if args.out.is_none() {
        super::add_to_report(&args.reports.join(campaign.name()), &campaign).map_err(super::runtime)?;
    }
    Ok(ExitCode::SUCCESS)
}
