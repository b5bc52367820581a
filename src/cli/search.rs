//! `quadmc search <campaign.toml> --controller NAME --budget N`: the point of the campaign's
//! uncertainty set where the controller's robustness margin is lowest, by CMA-ES (or the
//! cross-entropy method), beside the campaign's own random samples with the same number of
//! simulations. Writes `search.parquet`, `worst.toml` (which `quadmc simulate` flies again bit
//! for bit), its replay in `worst/` and `convergence.png`, and adds the search to the campaign's
//! report when that folder holds one.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::anyhow;
use clap::{Args, ValueEnum};

use super::args::{CampaignArgs, KernelArgs};
use super::{CliError, input, runtime};
use crate::pipeline::search::RunOptions;
use crate::stats::search::{Method, SearchSettings};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// CMA-ES with IPOP restarts.
    Cmaes,
    /// The cross-entropy method (diagonal Gaussian).
    CrossEntropy,
}

#[derive(Debug, Args)]
pub struct SearchArgs {
    #[command(flatten)]
    pub campaign: CampaignArgs,
    /// The controller whose worst case is searched.
    #[arg(long, value_name = "NAME")]
    pub controller: String,
    /// Simulations the search spends (the random baseline spends as many again).
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub budget: usize,
    #[arg(long, value_enum, default_value_t = MethodArg::Cmaes)]
    pub method: MethodArg,
    /// Half-width of the searched box in standard deviations of each parameter's normal score
    /// (3: from the 0.13% to the 99.87% quantile of every distribution).
    #[arg(long, default_value_t = 3.0, value_name = "R")]
    pub radius: f64,
    /// Initial step size in the same units (1: the first population is a draw of the campaign).
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub sigma0: f64,
    /// Population of the first run (default 4 + 3 ln d for CMA-ES, max(20, 2d) for cross-entropy).
    #[arg(long, value_name = "N")]
    pub population: Option<usize>,
    /// Seed of the search (default: the campaign's seed).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Skip the random baseline (the convergence figure then shows the search alone).
    #[arg(long)]
    pub no_baseline: bool,
    /// Skip the figures of the worst point's replay.
    #[arg(long)]
    pub no_plots: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub kernel: KernelArgs,
    /// Output folder (default: <reports>/<campaign name>/search-<controller>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Root folder of reports.
    #[arg(long, default_value = "reports", value_name = "DIR")]
    pub reports: PathBuf,
}

pub fn run(args: &SearchArgs) -> Result<ExitCode, CliError> {
    let (campaign, _) = super::load_campaign(&args.campaign)?;
    let settings = SearchSettings {
        method: match args.method {
            MethodArg::Cmaes => Method::CmaEs,
            MethodArg::CrossEntropy => Method::CrossEntropy,
        },
        budget: args.budget,
        radius: args.radius,
        sigma0: args.sigma0,
        population: args.population,
    };
    let plan = crate::pipeline::search::plan(&campaign, &args.controller, &settings).map_err(|e| input(anyhow!(e)))?;
    let pool = super::thread_pool(args.threads)?;
    let campaign_dir = args.reports.join(campaign.name());
    let out = args.out.clone().unwrap_or_else(|| {
        campaign_dir.join(format!(
            "search-{}",
            crate::report::campaign_figures::file_safe(&args.controller)
        ))
    });
    let options = RunOptions {
        seed: args.seed.unwrap_or(campaign.seed()),
        baseline: !args.no_baseline,
        plots: !args.no_plots,
        quiet: super::quiet(),
        kernel: args.kernel.select(),
    };
    let _lock = crate::results::lock::FolderLock::acquire(&out).map_err(crate::pipeline::PipelineError::from)?;
    let r = pool.install(|| crate::pipeline::search::search(&campaign, &plan, &settings, options, &out))?;
    let s = &r.summary;
    let m = |v: Option<f64>| v.map(|v| format!("{v:+.4}")).unwrap_or_else(|| "–".into());
    super::say(format_args!(
        "{} search of {} over {}: {} simulations in {} dimensions{}, {} restarts",
        s.method,
        s.controller,
        s.campaign,
        s.simulations,
        plan.continuous.len(),
        if s.categories.is_empty() {
            String::new()
        } else {
            format!(" x {} categories", s.categories.len())
        },
        s.restarts
    ));
    match &s.worst {
        Some(w) => {
            super::say(format_args!(
                "lowest margin {:+.4} at simulation {}: {}{}",
                w.margin,
                w.evaluation,
                w.outcome,
                w.category.as_ref().map(|c| format!(" ({c})")).unwrap_or_default()
            ));
            let at: Vec<String> = w
                .controllers
                .iter()
                .map(|c| format!("{} {} ({})", c.controller, m(c.margin), c.outcome))
                .collect();
            super::say(format_args!("at that point: {}", at.join("; ")));
        }
        None => super::say("no point had a margin (every vehicle invalid)"),
    }
    let failure = |n: usize, first: Option<usize>, of: usize| match first {
        Some(i) => format!("{n} failing of {of}, the first at simulation {i}"),
        None => format!("no failure in {of}"),
    };
    super::say(format_args!(
        "search: {}",
        failure(s.failures, s.first_failure, s.simulations)
    ));
    if let Some(b) = &s.random {
        super::say(format_args!(
            "random samples: lowest margin {}, {}",
            m(b.best_margin),
            failure(b.failures, b.first_failure, b.simulations)
        ));
    }
    let worst = out.join("worst.toml");
    if s.worst.is_some() {
        super::say(format_args!(
            "the worst point: {} (`quadmc simulate {}` flies it again)",
            worst.display(),
            worst.display()
        ));
    }
    super::say(format_args!("wrote {} files to {}", r.files.len(), out.display()));
    if args.out.is_none() {
        super::add_to_report(&campaign_dir, &campaign).map_err(runtime)?;
    }
    Ok(ExitCode::SUCCESS)
}
