//! The front door: a campaign file with its `--set` overrides, or the resolved campaign of a
//! finished folder, read, parsed and validated once (every value, every controller designed, the
//! campaign's own checks) into an [`Input`]: the campaign and the provenance of what was read.
//! Every study and command starts from one.

use std::path::Path;

use super::PipelineError;
use crate::campaign::Campaign;
use crate::campaign::error::{CampaignError, Invalid};
use crate::campaign::paths::parse_override;
use crate::checks::parse::{CheckError, Controllers};
use crate::results::provenance::Provenance;

/// A validated campaign and where it came from.
#[derive(Debug, Clone)]
pub struct Input {
    pub campaign: Campaign,
    /// The text its provenance hashes: the file, with each override appended as a comment.
    pub text: String,
    pub provenance: Provenance,
}

impl Input {
    /// Reads the campaign file at `path`, applies `overrides` (`path=value`, as `--set` gives them)
    /// and validates the result with its own checks.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Input, PipelineError> {
        let mut text = read(path)?;
        let parsed = overrides
            .iter()
            .map(|o| parse_override(o))
            .collect::<Result<Vec<_>, _>>()
            .map_err(PipelineError::Input)?;
        let file = path.display().to_string();
        let campaign = Campaign::parse_with_overrides(&text, &file, &parsed).map_err(input)?;
        own_checks(&campaign, &file, &text)?;
        for o in overrides {
            text.push_str(&format!("\n# --set {o}"));
        }
        let provenance = Provenance::new(campaign.name(), &text, campaign.seed());
        Ok(Input {
            campaign,
            text,
            provenance,
        })
    }

    /// The campaign a campaign folder holds (its resolved `campaign.toml`), validated.
    pub fn from_folder(dir: &Path) -> Result<Input, PipelineError> {
        let path = dir.join("campaign.toml");
        let text = read(&path)?;
        let file = path.display().to_string();
        let campaign = Campaign::parse(&text, &file).map_err(input)?;
        own_checks(&campaign, &file, &text)?;
        let provenance = Provenance::new(campaign.name(), &text, campaign.seed());
        Ok(Input {
            campaign,
            text,
            provenance,
        })
    }

    /// The campaign of a finished folder, with what `report` and `check` read from it checked far
    /// enough to know it is intact (the manifest, the Parquet footers), so a corrupt or truncated
    /// file is an input error naming it, not a failure halfway through writing outputs.
    pub fn finished_folder(dir: &Path) -> Result<Input, PipelineError> {
        for f in ["campaign.toml", "manifest.json", "samples.parquet", "summary.parquet"] {
            if !dir.join(f).is_file() {
                return Err(PipelineError::Input(format!(
                    "{} has no {f}: not a finished campaign folder (run or merge the campaign first)",
                    dir.display()
                )));
            }
        }
        let input = Self::from_folder(dir)?;
        let manifest = crate::results::manifest::Manifest::read(dir).map_err(input_error)?;
        if !manifest.fingerprint.is_empty()
            && manifest.fingerprint != crate::results::analyses::fingerprint(&input.campaign)
        {
            return Err(PipelineError::Input(format!(
                "{}: campaign.toml describes another model than the one its run flew (a parameter, controller, uncertainty or scenario value was changed after the run); restore it or run the campaign again",
                dir.display()
            )));
        }
        for f in ["samples.parquet", "summary.parquet"] {
            let path = dir.join(f);
            let kv = crate::results::parquet::read_metadata(&path).map_err(input_error)?;
            input.matches_provenance(&path, &kv)?;
        }
        // A summary of another schema is a damaged input, not a failure to write.
        let path = dir.join("summary.parquet");
        crate::results::parquet::read(&path)
            .and_then(|df| {
                crate::results::summary::Summary::from_frame(&df).map_err(|e| {
                    crate::results::files::OutputError::format(&path, format!("not a quadmc summary: {e}"))
                })
            })
            .map_err(input_error)?;
        // The run's other outputs the report reads: a damaged one, or one its manifest lists that
        // is gone, is refused (a report without it would hide part of the results silently).
        for f in ["envelopes.parquet", "worst.parquet"] {
            let path = dir.join(f);
            if path.is_file() {
                let kv = crate::results::parquet::read_metadata(&path).map_err(|e| damaged(&path, e))?;
                input.matches_provenance(&path, &kv)?;
            } else if manifest.outputs.iter().any(|o| o == f) {
                return Err(PipelineError::Input(format!(
                    "{}: missing, though the run wrote it (manifest.json lists it); {REWRITE}",
                    path.display()
                )));
            }
        }
        Ok(input)
    }

    /// Whether a file's provenance (its Parquet metadata) is of this campaign: the same name and
    /// master seed. A `campaign.toml` edited after the run would otherwise make `check` and
    /// `report` judge and describe other vehicles than the rows (a `rerun` of a sample would fly
    /// another one).
    fn matches_provenance(&self, path: &Path, kv: &[(String, String)]) -> Result<(), PipelineError> {
        let c = &self.campaign;
        let value = |key: &str| kv.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        for (key, field, ours) in [
            ("quadmc_master_seed", "campaign.seed", c.seed().to_string()),
            ("quadmc_campaign_name", "campaign.name", c.name().to_string()),
        ] {
            if let Some(theirs) = value(key)
                && theirs != ours
            {
                return Err(PipelineError::Input(format!(
                    "{field} = {ours} in the folder's campaign.toml, but {} was written with {theirs}: the campaign.toml was changed after the run; restore it or run the campaign again",
                    path.display()
                )));
            }
        }
        Ok(())
    }

    /// The controllers the campaign's checks may name.
    pub fn controllers(&self) -> Controllers<'_> {
        controllers(&self.campaign)
    }
}

/// The controllers of a campaign, as checks name them.
pub fn controllers(campaign: &Campaign) -> Controllers<'_> {
    Controllers {
        names: campaign.controller_names(),
        baseline: campaign.baseline_index(),
    }
}

fn read(path: &Path) -> Result<String, PipelineError> {
    crate::campaign::read_text(path).map_err(|e| PipelineError::Input(format!("cannot read {}: {e}", path.display())))
}

fn input(e: CampaignError) -> PipelineError {
    PipelineError::Input(e.to_string())
}

fn input_error(e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Input(e.to_string())
}

/// The campaign's own checks are part of its input: a bad one stops every command before it runs,
/// located in the campaign file.
fn own_checks(campaign: &Campaign, file: &str, text: &str) -> Result<(), PipelineError> {
    crate::checks::parse::validate(campaign.check_specs(), controllers(campaign)).map_err(|e| match e {
        CheckError::Invalid { path, message } => {
            input(CampaignError::invalid(file, text, Invalid::new(path, "", message)))
        }
        other => input_error(other),
    })
}

/// How a finished folder's damaged or missing output is written again.
const REWRITE: &str =
    "run the campaign again into this folder with --resume (its chunks are kept, so nothing flies again)";

/// A run's output that cannot be read.
fn damaged(path: &Path, e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Input(format!("{e} ({} is damaged); {REWRITE}", path.display()))
}
