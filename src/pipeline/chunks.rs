//! The chunk store of a campaign folder: chunk files and their names, which chunks a shard owns,
//! the metadata that ties a chunk to its campaign, design and build, and the rules `--resume`
//! applies to a chunk it finds. A chunk is written atomically, its envelope file first, so a chunk
//! whose samples file exists is complete.

use std::path::{Path, PathBuf};

use super::PipelineError;
use crate::campaign::Campaign;
use crate::results::files::OutputError;
use crate::results::parquet;
use crate::results::provenance::Provenance;

/// Which part of a campaign a run covers: `K/N` runs shard K (0-based) of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: a shard is K/N, e.g. 0/4 (K from 0 to N-1)"))?;
        let index: u64 = k.trim().parse().map_err(|_| format!("`{k}` is not a shard index"))?;
        let count: u64 = n.trim().parse().map_err(|_| format!("`{n}` is not a shard count"))?;
        if count == 0 || index >= count {
            return Err(format!("shard {index}/{count}: K must lie in 0..N-1 and N >= 1"));
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// The whole campaign.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Its chunks: a contiguous range, the shards together covering every chunk once.
    pub fn chunks(self, n_chunks: u64) -> std::ops::Range<u64> {
        (self.index * n_chunks / self.count)..((self.index + 1) * n_chunks / self.count)
    }
}

/// Number of chunks of a campaign.
pub fn chunk_count(campaign: &Campaign) -> u64 {
    campaign.samples().div_ceil(campaign.chunk_size())
}

/// How a campaign splits into `shards` shards (default one per chunk), as the shell-readable
/// lines `quadmc plan` prints for the cluster scripts; every shard owns at least one chunk.
pub fn shard_plan(campaign: &Campaign, shards: Option<u64>) -> Result<String, PipelineError> {
    let chunks = chunk_count(campaign);
    let shards = shards.unwrap_or(chunks);
    if shards == 0 || shards > chunks {
        return Err(PipelineError::setting(
            "shards",
            shards,
            format!(
                "1 to {chunks} (the campaign's {} samples make {chunks} chunks of {}; a shard without chunks would run nothing)",
                campaign.samples(),
                campaign.chunk_size()
            ),
        ));
    }
    Ok(format!(
        "name={}\nsamples={}\nchunk_size={}\nchunks={chunks}\nshards={shards}\narray=0-{}\n",
        campaign.name(),
        campaign.samples(),
        campaign.chunk_size(),
        shards - 1
    ))
}

/// Samples of chunk `c`.
pub fn chunk_samples(campaign: &Campaign, c: u64) -> std::ops::Range<u64> {
    let start = c * campaign.chunk_size();
    start..(start + campaign.chunk_size()).min(campaign.samples())
}

/// The outputs derived from a campaign's chunks.
pub const DERIVED_OUTPUTS: [&str; 11] = [
    "samples.parquet",
    "summary.parquet",
    "sensitivity.parquet",
    "verdict.parquet",
    "envelopes.parquet",
    "traces.parquet",
    "worst.parquet",
    "checks.json",
    "checks.junit.xml",
    "checks.md",
    "index.html",
];

/// What `--resume` finds in an existing chunk file.
pub enum ChunkState {
    /// Written by this binary for this campaign: kept.
    Done,
    /// Unreadable (damaged outside quadmc; its own writes are atomic): flown again.
    Damaged,
    /// A different campaign, design or binary: refused, the user must start over.
    Foreign(String),
}

/// The chunk files of one campaign folder.
pub struct ChunkStore {
    dir: PathBuf,
}

impl ChunkStore {
    pub fn new(dir: &Path) -> Self {
        Self { dir: dir.to_path_buf() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Chunk `c`'s samples file.
    pub fn chunk_file(&self, c: u64) -> PathBuf {
        self.dir.join(SAMPLE_CHUNKS).join(chunk_name(c))
    }

    /// Chunk `c`'s envelope file.
    pub fn envelope_file(&self, c: u64) -> PathBuf {
        self.dir.join(ENVELOPE_CHUNKS).join(chunk_name(c))
    }

    /// Creates the folders of the chunks.
    pub fn create(&self) -> Result<(), PipelineError> {
        for sub in [SAMPLE_CHUNKS, ENVELOPE_CHUNKS] {
            let dir = self.dir.join(sub);
            std::fs::create_dir_all(&dir).map_err(|e| OutputError::io(&dir, e))?;
        }
        Ok(())
    }

    /// Whether a finished chunk file belongs to this run: same campaign hash, same design (an
    /// `--until-decided` run changes the design size without changing the file), same rows, same
    /// build.
    pub fn state(&self, c: u64, provenance: &Provenance, campaign: &Campaign) -> ChunkState {
        let Ok(md) = parquet::read_metadata(&self.chunk_file(c)) else {
            return ChunkState::Damaged;
        };
        let range = chunk_samples(campaign, c);
        let expected_rows = (range.end - range.start) as usize * campaign.controllers().len();
        let value = |key: &str| md.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        let has = |key: &str, v: &str| value(key) == Some(v);
        if !has("quadmc_campaign_sha256", &provenance.campaign_sha256)
            || !design_metadata(campaign).iter().all(|(k, v)| has(k, v))
            || !has("quadmc_chunk_rows", &expected_rows.to_string())
        {
            return ChunkState::Foreign("a different campaign file, overrides or chunk size".into());
        }
        // Bit-identity holds for one binary: results of another build must not be mixed in.
        for (key, mine) in [
            ("quadmc_version", &provenance.tool_version),
            ("quadmc_git_revision", &provenance.git_revision),
        ] {
            if !has(key, mine) {
                return ChunkState::Foreign(format!(
                    "written by another build of quadmc ({key} {}, this one {mine})",
                    value(key).unwrap_or("unknown")
                ));
            }
        }
        if !self.envelope_file(c).exists() {
            return ChunkState::Damaged;
        }
        ChunkState::Done
    }

    /// Removes chunk `c`'s samples file, if any.
    pub fn remove(&self, c: u64) -> Result<(), PipelineError> {
        remove_if_exists(&self.chunk_file(c))
    }

    /// Removes the outputs derived from the chunks. Done when a run starts, so that a run killed
    /// before it finishes leaves no old results beside its new campaign.toml for `check` or
    /// `report` to judge, and again before the outputs are rebuilt (a stale checks.json would put
    /// old verdicts in the new report).
    /// Removes the temporary files (`.<name>.<random>.tmp`) an interrupted run's atomic writes
    /// left in the folder, its chunks and its plots. Only called with the folder locked, so none
    /// of them is being written.
    pub fn remove_temporary_files(&self) -> Result<(), PipelineError> {
        for sub in ["", "chunks", SAMPLE_CHUNKS, ENVELOPE_CHUNKS, "plots"] {
            let dir = self.dir.join(sub);
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            for entry in entries {
                let path = entry.map_err(|e| OutputError::io(&dir, e))?.path();
                let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if name.starts_with('.') && name.ends_with(".tmp") && path.is_file() {
                    remove_if_exists(&path)?;
                }
            }
        }
        Ok(())
    }

    pub fn remove_derived_outputs(&self) -> Result<(), PipelineError> {
        // Only what an earlier run wrote, as its manifest lists it: a file of the same name that
        // quadmc did not write (a folder written into with force) stays.
        let Ok(manifest) = crate::results::manifest::Manifest::read(&self.dir) else {
            return Ok(());
        };
        // A complete run of an earlier version wrote its report (and so `sensitivity.parquet`)
        // without listing it.
        let listed = |f: &str| {
            manifest.outputs.iter().any(|o| o == f)
                || (f == "sensitivity.parquet" && manifest.outputs.iter().any(|o| o == "index.html"))
        };
        DERIVED_OUTPUTS
            .iter()
            .filter(|f| listed(f))
            .try_for_each(|f| remove_if_exists(&self.dir.join(f)))
    }

    /// The chunk files of a folder by index, each checked to belong to the campaign of `sha256`.
    pub fn list(&self, sha256: &str) -> Result<Vec<(u64, PathBuf)>, PipelineError> {
        let chunk_dir = self.dir.join(SAMPLE_CHUNKS);
        let entries = std::fs::read_dir(&chunk_dir)
            .map_err(|e| PipelineError::Input(format!("cannot read {}: {e}", chunk_dir.display())))?;
        let mut out = Vec::new();
        for entry in entries {
            let path = entry.map_err(|e| OutputError::io(&chunk_dir, e))?.path();
            let Some(index) = path
                .file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_prefix("chunk-"))
                .and_then(|n| n.strip_suffix(".parquet"))
                .and_then(|n| n.parse::<u64>().ok())
            else {
                continue;
            };
            let md = parquet::read_metadata(&path).map_err(|e| PipelineError::Input(e.to_string()))?;
            if !md.iter().any(|(k, v)| k == "quadmc_campaign_sha256" && v == sha256) {
                return Err(PipelineError::Input(format!(
                    "{} belongs to another campaign",
                    path.display()
                )));
            }
            out.push((index, path));
        }
        Ok(out)
    }
}

/// The folders of the chunks' two tables: one schema per folder, so that a reader given the
/// folder (`pd.read_parquet("chunks/samples")`) reads one table.
pub const SAMPLE_CHUNKS: &str = "chunks/samples";
pub const ENVELOPE_CHUNKS: &str = "chunks/envelopes";

/// File name of chunk `c` (the same in both folders).
pub fn chunk_name(c: u64) -> String {
    format!("chunk-{c:06}.parquet")
}

/// The envelope file of a samples chunk file: the same name in the envelopes' folder.
pub fn envelope_beside(chunk: &Path) -> PathBuf {
    let name = chunk.file_name().unwrap_or_default();
    chunk
        .parent()
        .and_then(Path::parent)
        .map(|chunks| chunks.join("envelopes").join(name))
        .unwrap_or_else(|| PathBuf::from(ENVELOPE_CHUNKS).join(name))
}

/// Metadata that identifies what a chunk holds: the design its samples were drawn from.
pub fn design_metadata(campaign: &Campaign) -> Vec<(String, String)> {
    vec![
        ("quadmc_design_samples".into(), campaign.design_samples().to_string()),
        ("quadmc_sampling".into(), campaign.sampling().as_str().into()),
    ]
}

fn remove_if_exists(path: &Path) -> Result<(), PipelineError> {
    if path.exists() {
        std::fs::remove_file(path).map_err(|e| OutputError::io(path, e))?;
    }
    Ok(())
}
