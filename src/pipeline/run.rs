//! A campaign run: the chunks of a shard flown in parallel and written one by one (so memory stays
//! flat and an interrupted run can resume), then, when every chunk exists, finalized into the
//! campaign's outputs. With `until_decided`, chunks are added until every check is decided.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use super::PipelineError;
use super::checks::{self, CheckPlan};
use super::chunks::{ChunkState, ChunkStore, Shard, chunk_count, chunk_samples, design_metadata};
use super::finalize::{Finalized, finalize};
use super::progress::Progress;
use crate::campaign::Campaign;
use crate::results::files::{OutputError, write_bytes_atomic};
use crate::results::manifest::{Manifest, RunStats};
use crate::results::provenance::Provenance;
use crate::results::{envelopes, parquet, samples};
use crate::runner::{self, fly_samples};

/// How a campaign is run.
#[derive(Debug, Clone)]
pub struct RunSettings {
    pub threads: usize,
    pub shard: Shard,
    /// Keep the chunks an interrupted run finished.
    pub resume: bool,
    /// Stop adding chunks once every check is decided (needs checks).
    pub until_decided: bool,
    /// No progress and no warnings on stderr.
    pub quiet: bool,
}

/// What a run did.
pub struct RunReport {
    /// The campaign as flown (with `until_decided`, cut to the samples that decided).
    pub campaign: Campaign,
    pub stats: RunStats,
    /// The shard's chunks, of `n_chunks`.
    pub chunks: std::ops::Range<u64>,
    pub n_chunks: u64,
    /// The outputs, when the run completed the campaign (not for a partial shard).
    pub finalized: Option<Finalized>,
    /// With `until_decided`: whether every check was decided before the cap.
    pub decided: Option<bool>,
}

/// Runs `campaign` into `out`.
pub fn run(
    campaign: &Campaign,
    provenance: &Provenance,
    out: &Path,
    settings: &RunSettings,
    checks: Option<&CheckPlan>,
) -> Result<RunReport, PipelineError> {
    let store = ChunkStore::new(out);
    let n_chunks = chunk_count(campaign);
    let chunks = settings.shard.chunks(n_chunks);
    if chunks.is_empty() {
        return Err(PipelineError::Input(format!(
            "shard {}/{} has no chunks: the campaign has only {n_chunks}",
            settings.shard.index, settings.shard.count
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| PipelineError::Runtime(e.to_string()))?;
    let started = SystemTime::now();
    let t_wall = Instant::now();
    store.create()?;
    let reuse = reusable_chunks(&store, campaign, provenance, settings, chunks.clone())?;
    store.remove_derived_outputs()?;
    write_campaign(out, campaign)?;

    let todo: u64 = chunks
        .clone()
        .filter(|c| !reuse[*c as usize])
        .map(|c| chunk_samples(campaign, c).end - chunk_samples(campaign, c).start)
        .sum();
    let n_ctrl = campaign.controllers().len() as u64;
    let progress = Progress::new(todo, n_ctrl, settings.quiet);
    let kv = provenance.key_values();
    let (mut sim_time, mut chunks_run, mut samples_run) = (Duration::ZERO, 0u64, 0u64);
    let mut last_chunk = chunks.end;
    for c in chunks.clone() {
        if !reuse[c as usize] {
            let range = chunk_samples(campaign, c);
            let t = Instant::now();
            let results = pool.install(|| fly_samples(campaign, range.clone(), &|| progress.inc()));
            sim_time += t.elapsed();
            write_chunk(&store, campaign, c, &results, &kv)?;
            chunks_run += 1;
            samples_run += range.end - range.start;
        }
        if let (true, Some(plan)) = (settings.until_decided, checks)
            && decided_after(&store, campaign, plan, c, &kv)?
        {
            last_chunk = c + 1;
            break;
        }
    }
    progress.finish();
    let mut flown = campaign.clone();
    let mut decided = None;
    if settings.until_decided {
        let n = chunk_samples(campaign, last_chunk - 1).end;
        decided = Some(last_chunk < n_chunks);
        flown = campaign
            .with_samples(n, campaign.design_samples())
            .map_err(|e| PipelineError::Input(format!("{} = {}: {}", e.path, e.value, e.allowed)))?;
        write_campaign(out, &flown)?;
    }
    let simulations = samples_run * n_ctrl;
    let secs = sim_time.as_secs_f64();
    let per_s = if secs > 0.0 { simulations as f64 / secs } else { 0.0 };
    let stats = RunStats {
        threads: settings.threads,
        shard: format!("{}/{}", settings.shard.index, settings.shard.count),
        chunks_total: n_chunks,
        chunks_run,
        chunks_reused: reuse.iter().filter(|r| **r).count() as u64,
        samples_run,
        simulations,
        simulation_s: secs,
        simulations_per_s: per_s,
        simulations_per_s_per_thread: per_s / settings.threads as f64,
        started: timestamp(started),
        finished: timestamp(SystemTime::now()),
        wall_s: t_wall.elapsed().as_secs_f64(),
    };
    let mut manifest = Manifest::new(provenance, &flown, vec![stats.clone()]);
    let complete = chunks.start == 0 && (chunks.end == n_chunks || settings.until_decided);
    let finalized = if complete {
        let all: Vec<PathBuf> = (0..chunk_count(&flown)).map(|c| store.chunk_file(c)).collect();
        Some(finalize(out, &flown, provenance, &mut manifest, &all, checks)?)
    } else {
        manifest.outputs = chunks
            .clone()
            .map(|c| format!("chunks/{}", super::chunks::chunk_name(c)))
            .collect();
        manifest.write(out)?;
        None
    };
    Ok(RunReport {
        campaign: flown,
        stats,
        chunks,
        n_chunks,
        finalized,
        decided,
    })
}

/// Which chunks of the shard can be kept: with `resume`, those this build wrote for this
/// campaign; every other existing chunk file is removed (a damaged one is flown again, one of
/// another campaign or build is refused).
fn reusable_chunks(
    store: &ChunkStore,
    campaign: &Campaign,
    provenance: &Provenance,
    settings: &RunSettings,
    chunks: std::ops::Range<u64>,
) -> Result<Vec<bool>, PipelineError> {
    let mut reuse = vec![false; chunk_count(campaign) as usize];
    for c in chunks {
        let path = store.chunk_file(c);
        if !path.exists() {
            continue;
        }
        if settings.resume {
            match store.state(c, provenance, campaign) {
                ChunkState::Done => {
                    reuse[c as usize] = true;
                    continue;
                }
                ChunkState::Damaged => {
                    if !settings.quiet {
                        eprintln!(
                            "warning: {} is unreadable or lacks its envelope file: flying chunk {c} again",
                            path.display()
                        );
                    }
                }
                ChunkState::Foreign(why) => {
                    return Err(PipelineError::Input(format!(
                        "{} does not belong to this run ({why}): run without --resume to start over",
                        path.display()
                    )));
                }
            }
        }
        store.remove(c)?;
    }
    Ok(reuse)
}

/// Writes chunk `c`: its envelope file first, so a chunk counts as done once its samples file
/// exists.
fn write_chunk(
    store: &ChunkStore,
    campaign: &Campaign,
    c: u64,
    results: &[runner::SampleResult],
    kv: &[(String, String)],
) -> Result<(), PipelineError> {
    let path = store.chunk_file(c);
    let mut df = samples::samples_frame(campaign.controllers(), results).map_err(|e| OutputError::polars(&path, e))?;
    let mut md = kv.to_vec();
    md.push(("quadmc_chunk_index".into(), c.to_string()));
    md.push((
        "quadmc_chunk_first_sample".into(),
        chunk_samples(campaign, c).start.to_string(),
    ));
    md.push(("quadmc_chunk_rows".into(), df.height().to_string()));
    md.extend(design_metadata(campaign));
    let names = campaign.controller_names();
    let env_path = store.envelope_file(c);
    let mut env = envelopes::to_frame(names, &runner::envelopes(results, names.len()), campaign.scenario())
        .map_err(|e| OutputError::polars(&env_path, e))?;
    parquet::write(&env_path, &mut env, &md)?;
    parquet::write(&path, &mut df, &md)?;
    Ok(())
}

/// Whether every check is decided on the samples of chunks 0..=c.
fn decided_after(
    store: &ChunkStore,
    campaign: &Campaign,
    plan: &CheckPlan,
    c: u64,
    kv: &[(String, String)],
) -> Result<bool, PipelineError> {
    let done: Vec<PathBuf> = (0..=c).map(|k| store.chunk_file(k)).collect();
    parquet::concat_files(&done, &store.dir().join("samples.parquet"), kv)?;
    let partial = campaign
        .with_samples(chunk_samples(campaign, c).end, campaign.design_samples())
        .map_err(|e| PipelineError::Input(format!("{} = {}: {}", e.path, e.value, e.allowed)))?;
    Ok(checks::judge(store.dir(), &partial, plan)?.decided())
}

fn write_campaign(out: &Path, campaign: &Campaign) -> Result<(), PipelineError> {
    write_bytes_atomic(&out.join("campaign.toml"), campaign.resolved_toml().as_bytes())?;
    Ok(())
}

fn timestamp(t: SystemTime) -> String {
    humantime::format_rfc3339_seconds(t).to_string()
}
