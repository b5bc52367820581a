//! `quadmc rerun <campaign.toml> --sample N`: one sample of a campaign, alone, with full time
//! series and the figures of `simulate`. The sample is drawn exactly as the campaign draws it, so
//! its metrics equal its rows of `samples.parquet` bit for bit.

use std::process::ExitCode;

use anyhow::anyhow;

use super::args::RerunArgs;
use super::{CliError, input};
use crate::report::terminal::{TableStyle, metrics_table};
use crate::results::provenance::Provenance;
use crate::sampling::draw_case;

pub fn run(args: &RerunArgs) -> Result<ExitCode, CliError> {
    let (campaign, text) = super::load_campaign(&args.campaign)?;
    if args.sample >= campaign.samples() {
        return Err(input(anyhow!(
            "--sample {}: the campaign has samples 0 to {}",
            args.sample,
            campaign.samples() - 1
        )));
    }
    let case = draw_case(&campaign, args.sample);
    let dir = args.output.out.clone().unwrap_or_else(|| {
        args.output
            .reports
            .join(campaign.name())
            .join("rerun")
            .join(format!("sample-{}", args.sample))
    });
    // Such a sample is an `invalid` row of the campaign: say so rather than fail obscurely.
    let flights = crate::runner::traced::fly_all(&campaign, &case.plant, &case.scenario).map_err(|e| {
        input(anyhow!(
            "sample {} is `invalid` in the campaign: its sampled plant is not a physical vehicle ({e}), so there is nothing to fly",
            args.sample
        ))
    })?;
    let provenance = Provenance::new(campaign.name(), &text, campaign.seed());
    let title = format!("{} sample {}", campaign.name(), args.sample);
    let files = crate::pipeline::single::write_outputs(&dir, &title, &flights, &provenance, !args.no_plots)?;
    super::say(format_args!(
        "sample {} (seed {}): mass {:.4} kg, CoG ({:.4}, {:.4}, {:.4}) m",
        case.index, case.seed, case.plant.mass, case.plant.x_g, case.plant.y_g, case.plant.z_g
    ));
    if let Some(f) = &case.fault {
        super::say(format_args!(
            "fault at {:.3} s: motors {:?}, effectiveness {:?}",
            f.t_s, f.motors, f.gamma
        ));
    }
    super::say(metrics_table(&flights, TableStyle::Terminal));
    super::say(format_args!("wrote {} files to {}", files.len(), dir.display()));
    Ok(ExitCode::SUCCESS)
}
