//! `quadmc run <campaign.toml>`: the campaign runner.

use std::process::ExitCode;

use anyhow::anyhow;

use super::args::RunArgs;
use super::{CliError, input};
use crate::campaign::spec::SamplingMethod;
use crate::pipeline::chunks::Shard;
use crate::pipeline::run::{RunReport, RunSettings};
use crate::report::terminal::summary_table;
use crate::results::provenance::Provenance;

pub fn run(args: &RunArgs) -> Result<ExitCode, CliError> {
    let (mut campaign, text) = super::load_campaign(&args.campaign)?;
    for w in campaign.warnings() {
        log::warn!("{w}");
    }
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| args.output.reports.join(campaign.name()));
    let mut checks = match args.check {
        true => Some(super::check_plan(&campaign, &args.check_options)?),
        false => None,
    };
    if args.until_decided {
        if args.shard.is_some() {
            return Err(input(anyhow!(
                "--until-decided runs the whole campaign: it cannot be combined with --shard"
            )));
        }
        // The confidence sequences hold for independent draws; the first n points of a Latin
        // hypercube or Sobol' design are neither independent nor a design of their own.
        let design = match campaign.sampling() {
            SamplingMethod::Random => None,
            SamplingMethod::LatinHypercube => Some(("latin_hypercube", "Latin hypercube")),
            SamplingMethod::Sobol => Some(("sobol", "Sobol'")),
        };
        if let Some((key, name)) = design {
            return Err(input(anyhow!(
                "campaign.sampling = \"{key}\": --until-decided needs independent samples, allowed: \"random\" (the first samples of a {name} design are not independent draws, so bounds that hold at every look would not hold); add --set campaign.sampling=random"
            )));
        }
        if let Some(plan) = checks.as_mut() {
            plan.looks = crate::checks::Looks::Sequential;
        }
        // The samples are the first ones of a design of --max-samples: the same samples a
        // campaign of that size would draw.
        let max = crate::campaign::MAX_SAMPLES;
        let cap = args
            .max_samples
            .unwrap_or(campaign.samples().saturating_mul(16).min(max));
        if cap > max {
            return Err(input(anyhow!("--max-samples {cap}: at most {max}")));
        }
        if cap < campaign.samples() {
            return Err(input(anyhow!(
                "--max-samples {cap} is below campaign.samples = {}",
                campaign.samples()
            )));
        }
        campaign = campaign
            .with_samples(cap, cap)
            .map_err(|e| input(anyhow!("{} = {}: {}", e.path, e.value, e.allowed)))?;
    }
    let threads = super::thread_count(args.threads)?;
    let settings = RunSettings {
        threads,
        shard: args.shard.unwrap_or(Shard::WHOLE),
        resume: args.resume,
        until_decided: args.until_decided,
        quiet: super::quiet(),
        kernel: args.kernel.select(),
    };
    let provenance = Provenance::new(campaign.name(), &text, campaign.seed());
    log::debug!(
        "campaign {}: {} samples x {} controllers, seed {}, {} threads, {} kernel ({} lanes), into {}",
        campaign.name(),
        campaign.samples(),
        campaign.controllers().len(),
        campaign.seed(),
        threads,
        settings.kernel.name(),
        settings.kernel.lanes(),
        out.display()
    );
    let report = crate::pipeline::run::run(&campaign, &provenance, &out, &settings, checks.as_ref())?;
    print(&report, &out);
    Ok(super::checks_exit(
        report.finalized.as_ref().and_then(|f| f.checks.as_ref()),
    ))
}

fn print(report: &RunReport, out: &std::path::Path) {
    let (c, s) = (&report.campaign, &report.stats);
    if let Some(decided) = report.decided {
        let verdict = if decided {
            "every check decided"
        } else {
            "the sample cap reached"
        };
        super::say(format_args!(
            "--until-decided: {verdict} after {} of at most {} samples",
            c.samples(),
            c.design_samples()
        ));
    }
    let Some(finalized) = &report.finalized else {
        super::say(format_args!(
            "shard {}: chunks {}..{} of {} ({} simulations, {:.0} simulations/s) in {}; combine the shards with `quadmc merge`",
            s.shard,
            report.chunks.start,
            report.chunks.end,
            report.n_chunks,
            s.simulations,
            s.simulations_per_s,
            out.display()
        ));
        return;
    };
    super::say(summary_table(&finalized.summary, c.controller_names(), c.baseline()));
    super::say(format_args!(
        "{} samples x {} controllers: {} simulations in {:.1} s, {:.0} simulations/s ({:.0} per thread, {} threads)",
        c.samples(),
        c.controllers().len(),
        s.simulations,
        s.simulation_s,
        s.simulations_per_s,
        s.simulations_per_s_per_thread,
        s.threads
    ));
    super::say(format_args!(
        "wrote {} files to {}",
        finalized.files.len(),
        out.display()
    ));
    if let Some(checks) = &finalized.checks {
        super::print_checks(checks);
    }
}
