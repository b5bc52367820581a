//! `manifest.json`: provenance and timings of a campaign's runs.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::files::{OutputError, write_bytes_atomic};
use super::provenance::Provenance;
use crate::campaign::Campaign;

/// Timings and counts of one run, for the manifest.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct RunStats {
    pub threads: usize,
    pub shard: String,
    pub chunks_total: u64,
    pub chunks_run: u64,
    pub chunks_reused: u64,
    pub samples_run: u64,
    pub simulations: u64,
    /// Wall time spent simulating (s), excluding output writing.
    pub simulation_s: f64,
    pub simulations_per_s: f64,
    pub simulations_per_s_per_thread: f64,
    pub started: String,
    pub finished: String,
    pub wall_s: f64,
    /// Whether the run looked after every chunk (`--until-decided`): its checks are judged with
    /// confidence sequences, also when judged again later.
    #[serde(default)]
    pub until_decided: bool,
    /// The simulation kernel (`scalar`, `batched-avx2`, ...) and the samples it flew at once per
    /// thread; manifests from before the batched kernel name none.
    #[serde(default)]
    pub kernel: String,
    #[serde(default)]
    pub lanes: usize,
}

/// `manifest.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    pub provenance: Provenance,
    pub samples: u64,
    pub sampling: String,
    pub chunk_size: u64,
    pub controllers: Vec<String>,
    pub baseline: String,
    /// One entry per run (several after a merge of shards or a resume).
    pub runs: Vec<RunStats>,
    pub outputs: Vec<String>,
    /// The model flown ([`super::analyses::fingerprint`]: every value a flight depends on), so a
    /// folder whose `campaign.toml` was changed after the run can be told; empty in manifests
    /// of earlier versions.
    #[serde(default)]
    pub fingerprint: String,
}

impl Manifest {
    /// The manifest of `campaign`'s outputs after `runs` (outputs listed when written).
    pub fn new(provenance: &Provenance, campaign: &Campaign, runs: Vec<RunStats>) -> Self {
        Self {
            provenance: provenance.clone(),
            samples: campaign.samples(),
            sampling: campaign.sampling().as_str().into(),
            chunk_size: campaign.chunk_size(),
            controllers: campaign.controller_names().to_vec(),
            baseline: campaign.baseline().to_string(),
            runs,
            outputs: Vec::new(),
            fingerprint: super::analyses::fingerprint(campaign),
        }
    }

    pub fn write(&self, dir: &Path) -> Result<(), OutputError> {
        let json = serde_json::to_string_pretty(self).map_err(|e| OutputError::format(dir, e.to_string()))?;
        write_bytes_atomic(&dir.join("manifest.json"), json.as_bytes())
    }

    pub fn read(dir: &Path) -> Result<Self, OutputError> {
        let path = dir.join("manifest.json");
        let json = std::fs::read_to_string(&path).map_err(|e| OutputError::io(&path, e))?;
        serde_json::from_str(&json).map_err(|e| OutputError::format(&path, e.to_string()))
    }
}
