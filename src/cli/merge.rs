//! `quadmc merge <dirs...>`: combines the chunk files of sharded runs (same campaign file, same
//! overrides) into the outputs of the whole campaign: the same `samples.parquet`, row for row and
//! in the same order, and the same summary as an unsharded run.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, anyhow};

use super::run::{chunk_count, finalize, write_manifest};
use super::{CliError, input, runtime};
use crate::campaign::Campaign;
use crate::cli::args::MergeArgs;
use crate::results::manifest::Manifest;
use crate::results::parquet;

pub fn run(args: &MergeArgs) -> Result<ExitCode, CliError> {
    let first = &args.dirs[0];
    let campaign_file = first.join("campaign.toml");
    let text = std::fs::read_to_string(&campaign_file)
        .map_err(|e| input(anyhow!("cannot read {}: {e}", campaign_file.display())))?;
    let campaign = Campaign::parse(&text, &campaign_file.display().to_string()).map_err(input)?;

    let mut manifests: Vec<Manifest> = Vec::new();
    for dir in &args.dirs {
        let path = dir.join("manifest.json");
        let json = std::fs::read_to_string(&path).map_err(|e| input(anyhow!("cannot read {}: {e}", path.display())))?;
        let m: Manifest = serde_json::from_str(&json)
            .with_context(|| format!("parsing {}", path.display()))
            .map_err(input)?;
        if let Some(m0) = manifests.first()
            && m.provenance.campaign_sha256 != m0.provenance.campaign_sha256
        {
            return Err(input(anyhow!(
                "{} ran a different campaign (sha256 {}) than {} ({})",
                dir.display(),
                m.provenance.campaign_sha256,
                first.display(),
                m0.provenance.campaign_sha256
            )));
        }
        manifests.push(m);
    }
    let provenance = manifests[0].provenance.clone();

    // Every chunk exactly once, each belonging to this campaign.
    let mut chunks: BTreeMap<u64, PathBuf> = BTreeMap::new();
    for dir in &args.dirs {
        let chunk_dir = dir.join("chunks");
        let entries =
            std::fs::read_dir(&chunk_dir).map_err(|e| input(anyhow!("cannot read {}: {e}", chunk_dir.display())))?;
        for entry in entries {
            let path = entry.map_err(runtime)?.path();
            let Some(index) = path
                .file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_prefix("chunk-"))
                .and_then(|n| n.strip_suffix(".parquet"))
                .and_then(|n| n.parse::<u64>().ok())
            else {
                continue;
            };
            let md = parquet::read_metadata(&path).map_err(input)?;
            if !md
                .iter()
                .any(|(k, v)| k == "quadmc_campaign_sha256" && *v == provenance.campaign_sha256)
            {
                return Err(input(anyhow!("{} belongs to another campaign", path.display())));
            }
            if let Some(other) = chunks.insert(index, path.clone()) {
                return Err(input(anyhow!(
                    "chunk {index} is in both {} and {}",
                    other.display(),
                    path.display()
                )));
            }
        }
    }
    let n_chunks = chunk_count(&campaign);
    let missing: Vec<u64> = (0..n_chunks).filter(|c| !chunks.contains_key(c)).collect();
    if !missing.is_empty() {
        return Err(input(anyhow!(
            "the shards miss chunks {missing:?} of 0..{n_chunks}: run the missing shards first"
        )));
    }
    let out = args.out.clone().unwrap_or_else(|| args.reports.join(campaign.name()));
    crate::results::write_bytes_atomic(&out.join("campaign.toml"), text.as_bytes()).map_err(runtime)?;
    let mut manifest = manifests[0].clone();
    manifest.runs = manifests.iter().flat_map(|m| m.runs.clone()).collect();
    let paths: Vec<PathBuf> = chunks.into_values().collect();
    let files = finalize(&out, &campaign, &provenance, &mut manifest, &paths, args.quiet)?;
    write_manifest(&out, &manifest)?;
    if !args.quiet {
        println!(
            "merged {} shards ({} chunks) into {} ({} files)",
            args.dirs.len(),
            n_chunks,
            out.display(),
            files.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}
