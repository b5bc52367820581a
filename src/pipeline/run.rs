//! A campaign run: the chunks of a shard flown in parallel and written one by one (so memory stays
//! flat and an interrupted run can resume), then, when every chunk exists, finalized into the
//! campaign's outputs. With `until_decided`, chunks are added until every check is decided.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use super::checks::{self, CheckPlan, CheckRequest};
use super::chunks::{
    ChunkState, ChunkStore, ENVELOPE_CHUNKS, SAMPLE_CHUNKS, Shard, chunk_count, chunk_name, chunk_samples,
    design_metadata,
};
use super::finalize::{Assembled, assemble, write_outputs};
use super::folders::Destination;
use super::input::Input;
use super::progress::Progress;
use super::{PipelineError, Study};
use crate::campaign::Campaign;
use crate::campaign::spec::SamplingMethod;
use crate::checks::Looks;
use crate::results::files::{OutputError, write_bytes_atomic};
use crate::results::manifest::{Manifest, RunStats};
use crate::results::provenance::Provenance;
use crate::results::table::SampleTable;
use crate::results::{envelopes, parquet, samples};
use crate::runner::{self, fly_samples};
use crate::simulation::kernel::Kernel;
use crate::simulation::metrics::{DivergenceReason, Outcome};

/// How a campaign is run.
#[derive(Debug, Clone)]
pub struct RunSettings {
    pub threads: usize,
    pub shard: Shard,
    /// Keep the chunks an interrupted run finished.
    pub resume: bool,
    /// Add chunks until every check is decided, up to `max_samples` (needs checks).
    pub until_decided: bool,
    /// The sample cap of `until_decided` (default 16 times the campaign's samples).
    pub max_samples: Option<u64>,
    /// No progress and no warnings on stderr.
    pub quiet: bool,
    /// The simulation kernel (every kernel gives the same bits).
    pub kernel: Kernel,
    /// Write into a non-empty folder quadmc did not write before.
    pub force: bool,
}

/// A campaign run ready to fly: the campaign as it will be flown, where, and the checks.
pub struct RunPlan {
    /// With `until_decided`, the first samples of a campaign of the sample cap.
    pub campaign: Campaign,
    pub provenance: Provenance,
    pub folder: PathBuf,
    pub settings: RunSettings,
    pub checks: Option<CheckPlan>,
}

/// What a run did.
pub struct RunOutcome {
    /// The campaign as flown (with `until_decided`, cut to the samples that decided).
    pub campaign: Campaign,
    pub stats: RunStats,
    /// The shard's chunks, of `n_chunks`.
    pub chunks: std::ops::Range<u64>,
    pub n_chunks: u64,
    /// The campaign's data, when the run completed it (not for a partial shard).
    pub assembled: Option<Assembled>,
    /// With `until_decided`: whether every check was decided before the cap.
    pub decided: Option<bool>,
}

/// The run of `input`'s campaign into `destination` with `settings` and, when given, the checks
/// `checks` asks for; or why it cannot run (before anything flies or is created).
pub fn plan(
    input: Input,
    settings: RunSettings,
    checks: Option<&CheckRequest>,
    destination: &Destination,
) -> Result<RunPlan, PipelineError> {
    let Input {
        mut campaign,
        provenance,
        ..
    } = input;
    let folder = destination.campaign_checked(&campaign, settings.force)?;
    let mut checks = checks.map(|request| CheckPlan::new(&campaign, request)).transpose()?;
    if settings.until_decided {
        let Some(plan) = checks.as_mut() else {
            return Err(PipelineError::setting(
                "until_decided",
                true,
                "a sequential run adds samples until its checks are decided: it needs checks",
            ));
        };
        plan.looks = Looks::Sequential;
        campaign = sequential_campaign(&campaign, &settings)?;
    }
    let n_chunks = chunk_count(&campaign);
    if settings.shard.chunks(n_chunks).is_empty() {
        return Err(PipelineError::setting(
            "shard",
            format!("{}/{}", settings.shard.index, settings.shard.count),
            format!("the campaign has only {n_chunks} chunks: a shard without chunks would run nothing"),
        ));
    }
    Ok(RunPlan {
        campaign,
        provenance,
        folder,
        settings,
        checks,
    })
}

/// The campaign a sequential run flies: the first samples of a campaign of the sample cap (the
/// same samples a campaign of that size would draw), drawn independently.
fn sequential_campaign(campaign: &Campaign, settings: &RunSettings) -> Result<Campaign, PipelineError> {
    if settings.shard != Shard::WHOLE {
        return Err(PipelineError::setting(
            "shard",
            format!("{}/{}", settings.shard.index, settings.shard.count),
            "a sequential run (until decided) covers the whole campaign: it cannot run one shard",
        ));
    }
    // The confidence sequences hold for independent draws; the first n points of a Latin
    // hypercube or Sobol' design are neither independent nor a design of their own.
    let design = match campaign.sampling() {
        SamplingMethod::Random => None,
        SamplingMethod::LatinHypercube => Some(("latin_hypercube", "Latin hypercube")),
        SamplingMethod::Sobol => Some(("sobol", "Sobol'")),
    };
    if let Some((key, name)) = design {
        return Err(PipelineError::Input(format!(
            "campaign.sampling = \"{key}\": a sequential run (until decided) needs independent samples, allowed: \"random\" (the first samples of a {name} design are not independent draws, so bounds that hold at every look would not hold); set campaign.sampling = \"random\""
        )));
    }
    let max = crate::campaign::MAX_SAMPLES;
    let cap = settings
        .max_samples
        .unwrap_or(campaign.samples().saturating_mul(16).min(max));
    if cap > max || cap < campaign.samples() {
        return Err(PipelineError::setting(
            "max_samples",
            cap,
            format!("campaign.samples = {} to {max}", campaign.samples()),
        ));
    }
    campaign
        .with_samples(cap, cap)
        .map_err(|e| PipelineError::Input(format!("{} = {}: {}", e.path, e.value, e.allowed)))
}

impl Study for RunPlan {
    type Outcome = RunOutcome;

    fn folder(&self) -> &Path {
        &self.folder
    }

    fn threads(&self) -> usize {
        self.settings.threads
    }

    /// Flies the shard's chunks into the folder's chunk store and, when the campaign is complete,
    /// assembles its data.
    fn execute(&self) -> Result<RunOutcome, PipelineError> {
        let (campaign, settings, out) = (&self.campaign, &self.settings, &self.folder);
        log::debug!(
            "campaign {}: {} samples x {} controllers, seed {}, {} threads, {} kernel ({} lanes), into {}",
            campaign.name(),
            campaign.samples(),
            campaign.controllers().len(),
            campaign.seed(),
            settings.threads,
            settings.kernel.name(),
            settings.kernel.lanes(),
            out.display()
        );
        let job = Job {
            store: ChunkStore::new(out),
            campaign,
            provenance: &self.provenance,
            settings,
            checks: self.checks.as_ref(),
        };
        let n_chunks = chunk_count(campaign);
        let chunks = settings.shard.chunks(n_chunks);
        let (started, t_wall) = (SystemTime::now(), Instant::now());
        job.store.create()?;
        job.store.remove_temporary_files()?;
        let reuse = job.reusable_chunks(chunks.clone())?;
        job.store.remove_derived_outputs()?;
        write_campaign(out, campaign)?;
        let flown_chunks = job.fly_chunks(chunks.clone(), &reuse)?;
        let mut flown = campaign.clone();
        let mut decided = None;
        if settings.until_decided {
            let n = chunk_samples(campaign, flown_chunks.last_chunk - 1).end;
            decided = Some(flown_chunks.last_chunk < n_chunks);
            flown = campaign
                .with_samples(n, campaign.design_samples())
                .map_err(|e| PipelineError::Input(format!("{} = {}: {}", e.path, e.value, e.allowed)))?;
            write_campaign(out, &flown)?;
        }
        let stats = job.stats(&flown_chunks, &reuse, n_chunks, started, t_wall);
        let complete = chunks.start == 0 && (chunks.end == n_chunks || settings.until_decided);
        let assembled = if complete {
            let all: Vec<PathBuf> = (0..chunk_count(&flown)).map(|c| job.store.chunk_file(c)).collect();
            Some(assemble(out, &flown, &self.provenance, &all, self.checks.as_ref())?)
        } else {
            None
        };
        Ok(RunOutcome {
            campaign: flown,
            stats,
            chunks,
            n_chunks,
            assembled,
            decided,
        })
    }

    /// The manifest and, for a complete campaign, its outputs ([`write_outputs`]).
    fn write(&self, outcome: &RunOutcome) -> Result<Vec<PathBuf>, PipelineError> {
        let (out, flown) = (&self.folder, &outcome.campaign);
        let mut manifest = Manifest::new(&self.provenance, flown, vec![outcome.stats.clone()]);
        let store = ChunkStore::new(out);
        match &outcome.assembled {
            Some(assembled) => {
                let all: Vec<PathBuf> = (0..chunk_count(flown)).map(|c| store.chunk_file(c)).collect();
                write_outputs(
                    out,
                    flown,
                    &self.provenance,
                    &mut manifest,
                    &all,
                    assembled,
                    self.checks.as_ref(),
                )
            }
            None => {
                manifest.outputs = outcome
                    .chunks
                    .clone()
                    .flat_map(|c| [SAMPLE_CHUNKS, ENVELOPE_CHUNKS].map(|d| format!("{d}/{}", chunk_name(c))))
                    .collect();
                manifest.write(out)?;
                Ok(outcome.chunks.clone().map(|c| store.chunk_file(c)).collect())
            }
        }
    }
}

/// One run's campaign, chunk store and settings.
struct Job<'a> {
    store: ChunkStore,
    campaign: &'a Campaign,
    provenance: &'a Provenance,
    settings: &'a RunSettings,
    checks: Option<&'a CheckPlan>,
}

/// What flying a shard's chunks did.
struct FlownChunks {
    sim_time: Duration,
    chunks_run: u64,
    samples_run: u64,
    /// One past the last chunk of the run (earlier than the shard's end when checks decided).
    last_chunk: u64,
}

impl Job<'_> {
    /// Which chunks of the shard can be kept: with `resume`, those this build wrote for this
    /// campaign; every other existing chunk file is removed (a damaged one is flown again, one of
    /// another campaign or build is refused).
    fn reusable_chunks(&self, chunks: std::ops::Range<u64>) -> Result<Vec<bool>, PipelineError> {
        let mut reuse = vec![false; chunk_count(self.campaign) as usize];
        for c in chunks {
            let path = self.store.chunk_file(c);
            if !path.exists() {
                continue;
            }
            if self.settings.resume {
                match self.store.state(c, self.provenance, self.campaign) {
                    ChunkState::Done => {
                        log::debug!("chunk {c}: kept from the interrupted run");
                        reuse[c as usize] = true;
                        continue;
                    }
                    ChunkState::Damaged => {
                        log::warn!(
                            "{} is unreadable or lacks its envelope file: flying chunk {c} again",
                            path.display()
                        );
                    }
                    ChunkState::Foreign(why) => {
                        return Err(PipelineError::Input(format!(
                            "{} does not belong to this run ({why}): start over without resuming",
                            path.display()
                        )));
                    }
                }
            }
            self.store.remove(c)?;
        }
        Ok(reuse)
    }

    /// Flies and writes every chunk not reused, in order, on the current pool;
    /// with `until_decided`, stops once the checks are decided on the chunks so far.
    fn fly_chunks(&self, chunks: std::ops::Range<u64>, reuse: &[bool]) -> Result<FlownChunks, PipelineError> {
        let campaign = self.campaign;
        let todo: u64 = chunks
            .clone()
            .filter(|c| !reuse[*c as usize])
            .map(|c| chunk_samples(campaign, c).end - chunk_samples(campaign, c).start)
            .sum();
        let progress = Progress::new(todo, campaign.controllers().len() as u64, self.settings.quiet);
        let kv = self.provenance.key_values();
        let mut flown = FlownChunks {
            sim_time: Duration::ZERO,
            chunks_run: 0,
            samples_run: 0,
            last_chunk: chunks.end,
        };
        // A sequential run's looks judge the chunks read so far, each chunk file read once.
        let mut looked: Option<SampleTable> = None;
        for c in chunks {
            if !reuse[c as usize] {
                let range = chunk_samples(campaign, c);
                let t = Instant::now();
                let results = fly_samples(campaign, range.clone(), self.settings.kernel, &|| progress.inc());
                flown.sim_time += t.elapsed();
                log::debug!(
                    "chunk {c}: samples {}..{} flown in {:.2} s",
                    range.start,
                    range.end,
                    t.elapsed().as_secs_f64()
                );
                if log::log_enabled!(log::Level::Trace) {
                    trace_unfinished(campaign, &results);
                }
                self.write_chunk(c, &results, &kv)?;
                flown.chunks_run += 1;
                flown.samples_run += range.end - range.start;
            }
            if let (true, Some(plan)) = (self.settings.until_decided, self.checks) {
                let chunk = checks::read_for_checks(&self.store.chunk_file(c), campaign, plan)?;
                let so_far = match looked.take() {
                    Some(mut table) => {
                        table.append(chunk);
                        table
                    }
                    None => chunk,
                };
                let decided = checks::judge_table(&so_far, plan).decided();
                log::debug!("look after chunk {c}: {} samples, decided: {decided}", so_far.n_samples);
                if decided {
                    flown.last_chunk = c + 1;
                    break;
                }
                looked = Some(so_far);
            }
        }
        progress.finish();
        Ok(flown)
    }

    /// Writes chunk `c`: its envelope file first, so a chunk counts as done once its samples file
    /// exists.
    fn write_chunk(
        &self,
        c: u64,
        results: &[runner::SampleResult],
        kv: &[(String, String)],
    ) -> Result<(), PipelineError> {
        let campaign = self.campaign;
        let path = self.store.chunk_file(c);
        let mut df = samples::samples_frame(campaign.controllers(), results, campaign.requirement())
            .map_err(|e| OutputError::polars(&path, e))?;
        let mut md = kv.to_vec();
        md.push(("quadmc_chunk_index".into(), c.to_string()));
        md.push((
            "quadmc_chunk_first_sample".into(),
            chunk_samples(campaign, c).start.to_string(),
        ));
        md.push(("quadmc_chunk_rows".into(), df.height().to_string()));
        md.extend(design_metadata(campaign));
        let names = campaign.controller_names();
        let env_path = self.store.envelope_file(c);
        let mut env = envelopes::to_frame(names, &runner::envelopes(results, names.len()), campaign.scenario())
            .map_err(|e| OutputError::polars(&env_path, e))?;
        parquet::write(&env_path, &mut env, &md)?;
        parquet::write(&path, &mut df, &md)?;
        Ok(())
    }

    /// The run's counts and timings, for the manifest.
    fn stats(
        &self,
        flown: &FlownChunks,
        reuse: &[bool],
        n_chunks: u64,
        started: SystemTime,
        t_wall: Instant,
    ) -> RunStats {
        let s = self.settings;
        let simulations = flown.samples_run * self.campaign.controllers().len() as u64;
        let secs = flown.sim_time.as_secs_f64();
        let per_s = if secs > 0.0 { simulations as f64 / secs } else { 0.0 };
        RunStats {
            threads: s.threads,
            shard: format!("{}/{}", s.shard.index, s.shard.count),
            chunks_total: n_chunks,
            chunks_run: flown.chunks_run,
            chunks_reused: reuse.iter().filter(|r| **r).count() as u64,
            samples_run: flown.samples_run,
            simulations,
            simulation_s: secs,
            simulations_per_s: per_s,
            simulations_per_s_per_thread: per_s / s.threads as f64,
            started: timestamp(started),
            finished: timestamp(SystemTime::now()),
            wall_s: t_wall.elapsed().as_secs_f64(),
            until_decided: s.until_decided,
            kernel: s.kernel.name().to_string(),
            lanes: s.kernel.lanes(),
        }
    }
}

fn write_campaign(out: &Path, campaign: &Campaign) -> Result<(), PipelineError> {
    write_bytes_atomic(&out.join("campaign.toml"), campaign.resolved_toml().as_bytes())?;
    Ok(())
}

fn timestamp(t: SystemTime) -> String {
    humantime::format_rfc3339_seconds(t).to_string()
}

/// `-vv`: every flight that did not complete, as it happened.
fn trace_unfinished(campaign: &Campaign, results: &[runner::SampleResult]) {
    for r in results {
        for (name, flight) in campaign.controller_names().iter().zip(&r.flights) {
            let why = flight.message.as_deref().unwrap_or("");
            match flight.result.outcome {
                Outcome::Completed => {}
                Outcome::Invalid => log::trace!("sample {} {name}: invalid: {why}", r.case.index),
                Outcome::Diverged {
                    reason: DivergenceReason::Panic,
                    ..
                } => log::trace!("sample {} {name}: panicked: {why}", r.case.index),
                Outcome::Diverged { reason, t_s } => {
                    log::trace!(
                        "sample {} {name}: diverged at {t_s:.3} s ({})",
                        r.case.index,
                        reason.as_str()
                    )
                }
            }
        }
    }
}
