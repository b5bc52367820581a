//! Merging sharded runs: the chunk files of shards of one campaign (same file, same overrides),
//! each chunk exactly once, assembled into the same outputs as an unsharded run, row for row.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::chunks::{ChunkStore, chunk_count};
use super::finalize::{Assembled, assemble, write_outputs};
use super::folders::Destination;
use super::input::Input;
use super::{PipelineError, Study};
use crate::campaign::Campaign;
use crate::results::files::write_bytes_atomic;
use crate::results::lock::FolderLock;
use crate::results::manifest::Manifest;
use crate::results::provenance::Provenance;

/// A merge ready to run: the shards' campaign, its manifests and every chunk once.
pub struct MergePlan {
    /// The shards' campaign, read from the first shard's resolved `campaign.toml`.
    pub campaign: Campaign,
    /// That file's text, written as the merged folder's `campaign.toml`.
    pub text: String,
    pub provenance: Provenance,
    /// The shards' manifests, their runs combined.
    pub manifest: Manifest,
    /// Every chunk of the campaign, in order.
    pub chunks: Vec<PathBuf>,
    pub shards: usize,
    pub folder: PathBuf,
    pub threads: usize,
    /// Each shard folder's lock, held until the merge ends: no run can write a shard meanwhile.
    _shard_locks: Vec<FolderLock>,
}

/// The merge of the shards in `dirs` (each written by `run --shard K/N`) into `destination`, or
/// why they cannot be merged: of different campaigns, a chunk twice, or chunks missing.
pub fn plan(
    dirs: &[PathBuf],
    destination: &Destination,
    threads: usize,
    force: bool,
) -> Result<MergePlan, PipelineError> {
    let first = dirs
        .first()
        .ok_or_else(|| PipelineError::Input("no shard folders to merge".into()))?;
    // One folder twice would lock itself ("in use by another quadmc") or count its chunks twice.
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    for (i, dir) in dirs.iter().enumerate() {
        if let Some(earlier) = dirs[..i].iter().find(|d| same(d, dir)) {
            return Err(PipelineError::Input(format!(
                "{} is given twice (also as {}): list each shard folder once",
                dir.display(),
                earlier.display()
            )));
        }
    }
    // Before reading them: a shard another quadmc is running in is refused.
    let mut shard_locks = Vec::new();
    for dir in dirs {
        shard_locks.extend(FolderLock::existing(dir)?);
    }
    let Input { campaign, text, .. } = Input::from_folder(first)?;
    let folder = destination.campaign(&campaign);
    if let Some(shard) = dirs.iter().find(|d| same(d, &folder)) {
        return Err(PipelineError::Input(format!(
            "{}: the merged folder cannot be one of the shards it merges (give another --out)",
            shard.display()
        )));
    }
    let manifests = read_manifests(dirs)?;
    let provenance = manifests[0].provenance.clone();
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
    let fingerprint = &manifests[0].fingerprint;
    if provenance.master_seed != campaign.seed()
        || provenance.campaign_name != campaign.name()
        || (!fingerprint.is_empty() && *fingerprint != crate::results::analyses::fingerprint(&campaign))
    {
        return Err(PipelineError::Input(format!(
            "{}: campaign.toml (seed {}, name {}) is not the campaign its manifest ran (seed {} of {}, or another model): the campaign.toml was changed after the run",
            first.display(),
            campaign.seed(),
            campaign.name(),
            provenance.master_seed,
            provenance.campaign_name
        )));
    }
    let mut manifest = manifests[0].clone();
    manifest.runs = manifests.iter().flat_map(|m| m.runs.clone()).collect();
    Ok(MergePlan {
        folder: destination.campaign_checked(&campaign, force)?,
        campaign,
        text,
        provenance,
        manifest,
        chunks: chunks.into_values().collect(),
        shards: dirs.len(),
        threads,
        _shard_locks: shard_locks,
    })
}

impl Study for MergePlan {
    type Outcome = Assembled;

    fn folder(&self) -> &Path {
        &self.folder
    }

    fn threads(&self) -> usize {
        self.threads
    }

    fn execute(&self) -> Result<Assembled, PipelineError> {
        write_bytes_atomic(&self.folder.join("campaign.toml"), self.text.as_bytes())?;
        assemble(&self.folder, &self.campaign, &self.provenance, &self.chunks, None)
    }

    fn write(&self, assembled: &Assembled) -> Result<Vec<PathBuf>, PipelineError> {
        let mut manifest = self.manifest.clone();
        let files = write_outputs(
            &self.folder,
            &self.campaign,
            &self.provenance,
            &mut manifest,
            &self.chunks,
            assembled,
            None,
        )?;
        manifest.write(&self.folder)?;
        Ok(files)
    }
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
