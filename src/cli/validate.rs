//! `quadmc validate <campaign.toml>`: validates a campaign file as `run` would (overrides, every
//! controller designed, the distributions, the campaign's own checks) and says what it would run.

use std::process::ExitCode;

use super::CliError;
use super::args::ValidateArgs;
use crate::campaign::spec::SamplingMethod;

pub fn run(args: &ValidateArgs) -> Result<ExitCode, CliError> {
    let (campaign, _) = super::load_campaign(&args.campaign)?;
    for w in campaign.warnings() {
        log::warn!("{w}");
    }
    let names = campaign.controller_names();
    let mut shown = names.iter().take(6).cloned().collect::<Vec<_>>().join(", ");
    if names.len() > 6 {
        shown.push_str(&format!(", and {} more", names.len() - 6));
    }
    let sampling = match campaign.sampling() {
        SamplingMethod::Random => "random",
        SamplingMethod::LatinHypercube => "latin_hypercube",
        SamplingMethod::Sobol => "sobol",
    };
    super::say(format_args!(
        "{}: valid; {} samples ({sampling}), {} controllers ({shown}), {} checks",
        args.campaign.campaign.display(),
        campaign.samples(),
        names.len(),
        campaign.check_specs().len()
    ));
    Ok(ExitCode::SUCCESS)
}
