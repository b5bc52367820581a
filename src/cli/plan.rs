//! `quadmc plan <campaign.toml>`: how a campaign splits into shards, for the scripts that submit
//! it to a cluster (`deploy/`). They read the campaign's name, its chunk count and the array to
//! submit from here instead of parsing the file, so the output folders are named as `run` and
//! `merge` name them and a shard count with an empty shard is refused before anything is queued.

use std::process::ExitCode;

use anyhow::anyhow;
use clap::Args;

use super::args::CampaignArgs;
use super::{CliError, input};
use crate::pipeline::chunks::{Shard, chunk_count};

#[derive(Debug, Args)]
#[command(
    after_help = "Prints shell-readable lines, e.g. for a campaign of 64 samples in chunks of 16:

  name=smoke          [campaign].name: shards go to <reports>/shards/<name>/shard-K, the merge to <reports>/<name>
  samples=64
  chunk_size=16
  chunks=4            the most shards a campaign can have (one chunk each)
  shards=4            --shards, or the chunk count
  array=0-3           the indices to submit (sbatch --array, an Indexed Job's completions)

Shard K of N runs `quadmc run <campaign.toml> --shard K/N --out <reports>/shards/<name>/shard-K --resume`."
)]
pub struct PlanArgs {
    #[command(flatten)]
    pub campaign: CampaignArgs,
    /// The number of shards (1 to the chunk count; default: the chunk count).
    #[arg(long, value_name = "N")]
    pub shards: Option<u64>,
}

pub fn run(args: &PlanArgs) -> Result<ExitCode, CliError> {
    let (campaign, _) = super::load_campaign(&args.campaign)?;
    let chunks = chunk_count(&campaign);
    let shards = args.shards.unwrap_or(chunks);
    if shards == 0 || shards > chunks {
        return Err(input(anyhow!(
            "--shards {shards}: 1 to {chunks} (the campaign's {} samples make {chunks} chunks of {}; a shard without chunks would run nothing)",
            campaign.samples(),
            campaign.chunk_size()
        )));
    }
    // Every shard owns at least one chunk here: Shard::chunks splits evenly.
    debug_assert!((0..shards).all(|k| {
        !Shard {
            index: k,
            count: shards,
        }
        .chunks(chunks)
        .is_empty()
    }));
    let text = format!(
        "name={}\nsamples={}\nchunk_size={}\nchunks={chunks}\nshards={shards}\narray=0-{}\n",
        campaign.name(),
        campaign.samples(),
        campaign.chunk_size(),
        shards - 1
    );
    super::emit(text.as_bytes())?;
    Ok(ExitCode::SUCCESS)
}
