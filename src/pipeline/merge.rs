//! Merging sharded runs: the chunk files of shards of one campaign (same file, same overrides),
//! each chunk exactly once, finalized into the same outputs as an unsharded run, row for row.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::PipelineError;
use super::checks::CheckPlan;
use super::chunks::{ChunkStore, chunk_count};
use super::finalize::{Finalized, finalize};
use crate::campaign::Campaign;
use crate::results::files::write_bytes_atomic;
use crate::results::lock::FolderLock;
use crate::results::manifest::Manifest;

/// The shards' campaign, read from the first shard's resolved `campaign.toml` (its text too).
pub fn shard_campaign(first: &Path) -> Result<(Campaign, String), PipelineError> {
    let file = first.join("campaign.toml");
    let text = std::fs::read_to_string(&file)
        .map_err(|e| PipelineError::Input(format!("cannot read {}: {e}", file.display())))?;
    let campaign =
        Campaign::parse(&text, &file.display().to_string()).map_err(|e| PipelineError::Input(e.to_string()))?;
    Ok((campaign, text))
}

/// Merges the shards in `dirs` into `out`; returns the outputs and the number of chunks.
pub fn merge(dirs: &[PathBuf], out: &Path, checks: Option<&CheckPlan>) -> Result<(Finalized, u64), PipelineError> {
    let (campaign, text) = shard_campaign(&dirs[0])?;
    let _lock = FolderLock::acquire(out)?;
    let manifests = read_manifests(dirs)?;
    let provenance = manifests[0].provenance.clone();
    // Every chunk exactly once, each belonging to this campaign.
    let mut chunks: BTreeMap<u64, PathBuf> = BTreeMap::new();
    for dir in dirs {
        for (index, path) in ChunkStore::new(dir).list(&provenance.campaign_sha256)? {
            if let Some(other) = chunks.insert(index, path.clone()) {
                return Err(PipelineError::Input(format!(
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
        return Err(PipelineError::Input(format!(
            "the shards miss chunks {missing:?} of 0..{n_chunks}: run the missing shards first"
        )));
    }
    write_bytes_atomic(&out.join("campaign.toml"), text.as_bytes())?;
    let mut manifest = manifests[0].clone();
    manifest.runs = manifests.iter().flat_map(|m| m.runs.clone()).collect();
    let paths: Vec<PathBuf> = chunks.into_values().collect();
    let finalized = finalize(out, &campaign, &provenance, &mut manifest, &paths, checks)?;
    manifest.write(out)?;
    Ok((finalized, n_chunks))
}

/// The shards' manifests, checked to be of one campaign.
fn read_manifests(dirs: &[PathBuf]) -> Result<Vec<Manifest>, PipelineError> {
    let mut manifests: Vec<Manifest> = Vec::new();
    for dir in dirs {
        let path = dir.join("manifest.json");
        let json = std::fs::read_to_string(&path)
            .map_err(|e| PipelineError::Input(format!("cannot read {}: {e}", path.display())))?;
        let m: Manifest = serde_json::from_str(&json)
            .map_err(|e| PipelineError::Input(format!("parsing {}: {e}", path.display())))?;
        if let Some(m0) = manifests.first()
            && m.provenance.campaign_sha256 != m0.provenance.campaign_sha256
        {
            return Err(PipelineError::Input(format!(
                "{} ran a different campaign (sha256 {}) than {} ({})",
                dir.display(),
                m.provenance.campaign_sha256,
                dirs[0].display(),
                m0.provenance.campaign_sha256
            )));
        }
        manifests.push(m);
    }
    Ok(manifests)
}
