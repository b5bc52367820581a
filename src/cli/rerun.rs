//! `quadmc rerun <campaign.toml> --sample N`: one sample of a campaign, alone, with full time
//! series and the figures of `simulate`. The sample is drawn exactly as the campaign draws it, so
//! its metrics equal its rows of `samples.parquet` bit for bit.

use std::process::ExitCode;

use super::args::RerunArgs;
use super::error::CliError;
use super::output::{say, wrote};
use crate::pipeline::input::Input;
use crate::pipeline::single;
use crate::report::terminal::{self, TableStyle, metrics_table};

pub fn run(args: &RerunArgs) -> Result<ExitCode, CliError> {
    let input = Input::load(&args.campaign.campaign, &args.campaign.overrides)?;
    let c = &input.campaign;
    let (case, flights) = single::fly_sample(c, args.sample)?;
    let subfolder = format!("rerun/sample-{}", args.sample);
    let dir = args
        .output
        .destination()
        .study_checked(c, &subfolder, args.output.force)?;
    let title = format!("{} sample {}", c.name(), args.sample);
    let files = single::write_outputs(&dir, &title, &flights, &input.provenance, !args.no_plots)?;
    say(terminal::sample(&case));
    say(metrics_table(&flights, TableStyle::Terminal));
    wrote(&files, &dir);
    Ok(ExitCode::SUCCESS)
}
