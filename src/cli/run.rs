//! `quadmc run <campaign.toml>`: the campaign runner. Samples are processed in chunks of
//! `campaign.chunk_size()`; each finished chunk is written atomically to `chunks/chunk-NNNNNN.parquet`
//! (so memory stays flat and an interrupted run can `--resume`), and when every chunk exists the
//! chunks are concatenated into `samples.parquet` and summarised.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, anyhow};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::{CliError, input, runtime};
use crate::campaign::Campaign;
use crate::cli::args::{RunArgs, Shard};
use crate::results::manifest::{Manifest, RunStats};
use crate::results::provenance::Provenance;
use crate::results::{self, parquet, samples};
use crate::runner::fly_samples;

/// Name of chunk `c`'s file.
pub fn chunk_file(dir: &Path, c: u64) -> PathBuf {
    dir.join("chunks").join(format!("chunk-{c:06}.parquet"))
}

/// Name of chunk `c`'s envelope file.
pub fn envelope_file(dir: &Path, c: u64) -> PathBuf {
    dir.join("chunks").join(format!("envelope-{c:06}.parquet"))
}

/// Number of chunks of a campaign.
pub fn chunk_count(campaign: &Campaign) -> u64 {
    campaign.samples().div_ceil(campaign.chunk_size())
}

/// Samples of chunk `c`.
pub fn chunk_samples(campaign: &Campaign, c: u64) -> std::ops::Range<u64> {
    let start = c * campaign.chunk_size();
    start..(start + campaign.chunk_size()).min(campaign.samples())
}

/// Chunks of shard K/N: a contiguous range, the shards together covering every chunk once.
pub fn shard_chunks(n_chunks: u64, shard: Shard) -> std::ops::Range<u64> {
    (shard.index * n_chunks / shard.count)..((shard.index + 1) * n_chunks / shard.count)
}

/// Metadata that identifies what a chunk holds: the design its samples were drawn from.
fn design_metadata(campaign: &Campaign) -> Vec<(String, String)> {
    vec![
        ("quadmc_design_samples".into(), campaign.design_samples().to_string()),
        ("quadmc_sampling".into(), format!("{:?}", campaign.sampling())),
    ]
}

/// What `--resume` finds in an existing chunk file.
enum ChunkState {
    /// Written by this binary for this campaign: kept.
    Done,
    /// Unreadable (damaged outside quadmc; its own writes are atomic): flown again.
    Damaged,
    /// A different campaign, design or binary: refused, the user must start over.
    Foreign(String),
}

/// Whether a finished chunk file belongs to this run: same campaign hash, same design (an
/// `--until-decided` run changes the design size without changing the file), same rows, same build.
fn chunk_state(path: &Path, provenance: &Provenance, campaign: &Campaign, expected_rows: usize) -> ChunkState {
    let Ok(md) = parquet::read_metadata(path) else {
        return ChunkState::Damaged;
    };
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
    ChunkState::Done
}

/// Removes the outputs derived from a campaign's chunks. Done when a run starts, so that a run
/// killed before it finishes leaves no old results beside its new campaign.toml for `check` or
/// `report` to judge, and again before the outputs are rebuilt (a stale checks.json would put old
/// verdicts in the new report).
fn remove_derived_outputs(dir: &Path) -> Result<(), CliError> {
    for stale in [
        "samples.parquet",
        "summary.parquet",
        "envelopes.parquet",
        "traces.parquet",
        "worst.parquet",
        "checks.json",
        "checks.junit.xml",
        "checks.md",
        "index.html",
    ] {
        let path = dir.join(stale);
        if path.exists() {
            std::fs::remove_file(&path)
                .with_context(|| format!("removing {}", path.display()))
                .map_err(runtime)?;
        }
    }
    Ok(())
}

fn timestamp(t: SystemTime) -> String {
    humantime::format_rfc3339_seconds(t).to_string()
}

/// Reports progress on a terminal with a bar, otherwise with a log line every 10 s.
struct Progress {
    bar: Option<ProgressBar>,
    log: Option<Mutex<(Instant, u64)>>,
    total: u64,
    per_sample: u64,
    start: Instant,
}

impl Progress {
    fn new(total_samples: u64, per_sample: u64, quiet: bool) -> Self {
        let tty = std::io::stderr().is_terminal();
        let bar = (!quiet && tty).then(|| {
            let bar = ProgressBar::with_draw_target(Some(total_samples), ProgressDrawTarget::stderr_with_hz(4));
            let per = per_sample as f64;
            bar.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} samples, {sims} sims/s, ETA {eta}",
                )
                .expect("valid template")
                .with_key(
                    "sims",
                    move |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{:.0}", s.per_sec() * per);
                    },
                )
                .progress_chars("=> "),
            );
            bar
        });
        let log = (!quiet && !tty).then(|| Mutex::new((Instant::now(), 0)));
        Self {
            bar,
            log,
            total: total_samples,
            per_sample,
            start: Instant::now(),
        }
    }

    fn inc(&self) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
        if let Some(log) = &self.log {
            let mut g = log.lock().expect("progress lock");
            g.1 += 1;
            if g.0.elapsed() >= Duration::from_secs(10) || g.1 == self.total {
                let elapsed = self.start.elapsed().as_secs_f64();
                let rate = g.1 as f64 / elapsed.max(1e-9);
                let eta = (self.total - g.1) as f64 / rate.max(1e-9);
                eprintln!(
                    "quadmc: {}/{} samples, {:.0} simulations/s, ETA {:.0} s",
                    g.1,
                    self.total,
                    rate * self.per_sample as f64,
                    eta
                );
                g.0 = Instant::now();
            }
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

pub fn run(args: &RunArgs) -> Result<ExitCode, CliError> {
    let (mut campaign, text) = super::load_campaign(&args.campaign)?;
    for w in campaign.warnings() {
        eprintln!("warning: {w}");
    }
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| args.output.reports.join(campaign.name()));
    // Checks are validated before anything runs.
    let checks = if args.check {
        Some(super::check::load_checks(&campaign, &args.check_options)?)
    } else {
        None
    };
    if args.until_decided {
        if args.shard.is_some() {
            return Err(input(anyhow!(
                "--until-decided runs the whole campaign: it cannot be combined with --shard"
            )));
        }
        // The samples are the first ones of a design of --max-samples: the same samples a
        // campaign of that size would draw.
        let cap = args.max_samples.unwrap_or(campaign.samples().saturating_mul(16));
        if cap < campaign.samples() {
            return Err(input(anyhow!(
                "--max-samples {cap} is below campaign.samples() = {}",
                campaign.samples()
            )));
        }
        campaign = with_samples(&campaign, cap, cap)?;
    }
    let provenance = Provenance::new(campaign.name(), &text, campaign.seed());
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if threads == 0 {
        return Err(input(anyhow!("--threads must be at least 1")));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(runtime)?;
    let shard = args.shard.unwrap_or(Shard { index: 0, count: 1 });
    let n_chunks = chunk_count(&campaign);
    let chunks = shard_chunks(n_chunks, shard);
    if chunks.is_empty() {
        return Err(input(anyhow!(
            "shard {}/{} has no chunks: the campaign has only {n_chunks}",
            shard.index,
            shard.count
        )));
    }
    let started = SystemTime::now();
    let t_wall = Instant::now();
    let chunk_dir = out.join("chunks");
    std::fs::create_dir_all(&chunk_dir)
        .with_context(|| format!("creating {}", chunk_dir.display()))
        .map_err(runtime)?;
    let n_ctrl = campaign.controllers().len();
    let names = campaign.controller_names().to_vec();

    // Which chunks exist already (kept with --resume; otherwise a run starts over).
    let mut reuse = vec![false; n_chunks as usize];
    for c in chunks.clone() {
        let path = chunk_file(&out, c);
        let range = chunk_samples(&campaign, c);
        let rows = (range.end - range.start) as usize * n_ctrl;
        if path.exists() {
            if args.resume {
                match chunk_state(&path, &provenance, &campaign, rows) {
                    ChunkState::Done if envelope_file(&out, c).exists() => {
                        reuse[c as usize] = true;
                        continue;
                    }
                    ChunkState::Done | ChunkState::Damaged => {
                        if !args.output.quiet {
                            eprintln!(
                                "warning: {} is unreadable or lacks its envelope file: flying chunk {c} again",
                                path.display()
                            );
                        }
                    }
                    ChunkState::Foreign(why) => {
                        return Err(input(anyhow!(
                            "{} does not belong to this run ({why}): run without --resume to start over",
                            path.display()
                        )));
                    }
                }
            }
            std::fs::remove_file(&path)
                .with_context(|| format!("removing {}", path.display()))
                .map_err(runtime)?;
        }
    }
    remove_derived_outputs(&out)?;
    results::write_bytes_atomic(&out.join("campaign.toml"), campaign.resolved_toml().as_bytes()).map_err(runtime)?;

    let samples_todo: u64 = chunks
        .clone()
        .filter(|c| !reuse[*c as usize])
        .map(|c| chunk_samples(&campaign, c).end - chunk_samples(&campaign, c).start)
        .sum();
    let progress = Progress::new(samples_todo, n_ctrl as u64, args.output.quiet);
    let mut sim_time = Duration::ZERO;
    let kv = provenance.key_values();
    let (mut chunks_run, mut samples_run) = (0u64, 0u64);
    let mut last_chunk = chunks.end;
    for c in chunks.clone() {
        if !reuse[c as usize] {
            let range = chunk_samples(&campaign, c);
            let t = Instant::now();
            let results = pool.install(|| fly_samples(&campaign, range.clone(), &|| progress.inc()));
            sim_time += t.elapsed();
            let mut df = samples::samples_frame(campaign.controllers(), &results)
                .context("building a chunk table")
                .map_err(runtime)?;
            let mut md = kv.clone();
            md.push(("quadmc_chunk_index".into(), c.to_string()));
            md.push(("quadmc_chunk_first_sample".into(), range.start.to_string()));
            md.push(("quadmc_chunk_rows".into(), df.height().to_string()));
            md.extend(design_metadata(&campaign));
            // The envelope first: a chunk counts as done once its samples file exists.
            let mut env = crate::simulation::envelope::to_frame(
                &names,
                &crate::runner::envelopes(&results, n_ctrl),
                campaign.scenario(),
            )
            .map_err(runtime)?;
            parquet::write(&envelope_file(&out, c), &mut env, &md).map_err(runtime)?;
            parquet::write(&chunk_file(&out, c), &mut df, &md).map_err(runtime)?;
            chunks_run += 1;
            samples_run += range.end - range.start;
        }
        if let (true, Some(checks)) = (args.until_decided, &checks) {
            // Judge the checks on the samples so far; stop once every one is decided.
            let done: Vec<PathBuf> = (0..=c).map(|k| chunk_file(&out, k)).collect();
            parquet::concat_files(&done, &out.join("samples.parquet"), &kv).map_err(runtime)?;
            let partial = with_samples(&campaign, chunk_samples(&campaign, c).end, campaign.design_samples())?;
            let results = super::check::evaluate(&out, &partial, checks, &args.check_options)?;
            if results
                .iter()
                .all(|r| r.verdict != crate::checks::Verdict::Inconclusive)
            {
                last_chunk = c + 1;
                break;
            }
        }
    }
    progress.finish();
    if args.until_decided {
        let n = chunk_samples(&campaign, last_chunk - 1).end;
        if !args.output.quiet {
            let verdict = if last_chunk < n_chunks {
                "every check decided"
            } else {
                "the sample cap reached"
            };
            println!(
                "--until-decided: {verdict} after {n} of at most {} samples",
                campaign.design_samples()
            );
        }
        campaign = with_samples(&campaign, n, campaign.design_samples())?;
        results::write_bytes_atomic(&out.join("campaign.toml"), campaign.resolved_toml().as_bytes())
            .map_err(runtime)?;
    }

    let simulations = samples_run * n_ctrl as u64;
    let secs = sim_time.as_secs_f64();
    let stats = RunStats {
        threads,
        shard: format!("{}/{}", shard.index, shard.count),
        chunks_total: n_chunks,
        chunks_run,
        chunks_reused: reuse.iter().filter(|r| **r).count() as u64,
        samples_run,
        simulations,
        simulation_s: secs,
        simulations_per_s: if secs > 0.0 { simulations as f64 / secs } else { 0.0 },
        simulations_per_s_per_thread: if secs > 0.0 {
            simulations as f64 / secs / threads as f64
        } else {
            0.0
        },
        started: timestamp(started),
        finished: timestamp(SystemTime::now()),
        wall_s: t_wall.elapsed().as_secs_f64(),
    };
    let mut manifest = Manifest {
        provenance: provenance.clone(),
        samples: campaign.samples(),
        sampling: format!("{:?}", campaign.sampling()),
        chunk_size: campaign.chunk_size(),
        controllers: names.clone(),
        baseline: campaign.baseline().to_string(),
        runs: vec![stats.clone()],
        outputs: Vec::new(),
    };
    let complete = chunks.start == 0 && (chunks.end == n_chunks || args.until_decided);
    if !complete {
        manifest.outputs = chunks.clone().map(|c| format!("chunks/chunk-{c:06}.parquet")).collect();
        write_manifest(&out, &manifest)?;
        if !args.output.quiet {
            println!(
                "shard {}/{}: chunks {}..{} of {} ({} simulations, {:.0} simulations/s) in {}; combine the shards with `quadmc merge`",
                shard.index,
                shard.count,
                chunks.start,
                chunks.end,
                n_chunks,
                simulations,
                stats.simulations_per_s,
                out.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let all: Vec<PathBuf> = (0..chunk_count(&campaign)).map(|c| chunk_file(&out, c)).collect();
    let files = finalize(&out, &campaign, &provenance, &mut manifest, &all, args.output.quiet)?;
    if !args.output.quiet {
        println!(
            "{} samples x {} controllers: {} simulations in {:.1} s, {:.0} simulations/s ({:.0} per thread, {} threads)",
            campaign.samples(),
            n_ctrl,
            simulations,
            secs,
            stats.simulations_per_s,
            stats.simulations_per_s_per_thread,
            threads
        );
        println!("wrote {} files to {}", files.len(), out.display());
    }
    if let Some(checks) = &checks {
        let results = super::check::evaluate(&out, &campaign, checks, &args.check_options)?;
        super::check::report(&out, &campaign, &results, &args.check_options, args.output.quiet)?;
        if super::check::failed(&results, args.check_options.fail_on_inconclusive) {
            return Ok(ExitCode::from(1));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The campaign with `samples` samples drawn from a design of `design_samples` (spec updated too,
/// so the resolved campaign.toml reproduces them).
fn with_samples(campaign: &Campaign, samples: u64, design_samples: u64) -> Result<Campaign, CliError> {
    campaign
        .with_samples(samples, design_samples)
        .map_err(|e| input(anyhow!("{} = {}: {}", e.path, e.value, e.allowed)))
}

pub fn write_manifest(dir: &Path, manifest: &Manifest) -> Result<(), CliError> {
    manifest.write(dir).map_err(runtime)
}

/// With every chunk of the campaign in `dir/chunks`: writes `samples.parquet`, `summary.parquet`,
/// `traces.parquet` (for `trace_samples`) and `manifest.json`; prints the summary table.
pub fn finalize(
    dir: &Path,
    campaign: &Campaign,
    provenance: &Provenance,
    manifest: &mut Manifest,
    chunks: &[PathBuf],
    quiet: bool,
) -> Result<Vec<PathBuf>, CliError> {
    if let Some(missing) = chunks.iter().find(|p| !p.exists()) {
        return Err(input(anyhow!(
            "{} is missing: the campaign is incomplete",
            missing.display()
        )));
    }
    let kv = provenance.key_values();
    remove_derived_outputs(dir)?;
    let samples_path = dir.join("samples.parquet");
    parquet::concat_files(chunks, &samples_path, &kv).map_err(runtime)?;
    let names = campaign.controller_names().to_vec();
    let mut summary =
        crate::results::summary::summarize(&samples_path, &names, campaign.baseline()).map_err(runtime)?;
    let summary_path = dir.join("summary.parquet");
    parquet::write(&summary_path, &mut summary, &kv).map_err(runtime)?;
    let mut files = vec![samples_path, summary_path];
    files.push(write_envelopes(dir, campaign, chunks, &kv)?);
    if !campaign.trace_samples().is_empty() {
        files.extend(write_traces(
            dir,
            campaign,
            campaign.trace_samples(),
            "traces.parquet",
            &kv,
        )?);
    }
    // The worst sample of each controller, flown again with full time series for the report.
    let worst = crate::report::worst_over_all(&dir.join("samples.parquet"), &names, 1).map_err(runtime)?;
    let mut worst_samples: Vec<u64> = worst.iter().flatten().map(|w| w.sample).collect();
    worst_samples.sort_unstable();
    worst_samples.dedup();
    if !worst_samples.is_empty() {
        files.extend(write_traces(dir, campaign, &worst_samples, "worst.parquet", &kv)?);
    }
    files.push(dir.join("campaign.toml"));
    files.push(dir.join("manifest.json"));
    manifest.outputs = files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().to_string()))
        .collect();
    manifest.outputs.push("index.html".into());
    manifest.outputs.push("plots/".into());
    write_manifest(dir, manifest)?;
    files.extend(crate::report::build_campaign_report(dir).map_err(runtime)?);
    if !quiet {
        println!("{}", summary_table(&summary, &names).map_err(runtime)?);
    }
    Ok(files)
}

/// Sums the chunks' envelope files into `envelopes.parquet`.
fn write_envelopes(
    dir: &Path,
    campaign: &Campaign,
    chunks: &[PathBuf],
    kv: &[(String, String)],
) -> Result<PathBuf, CliError> {
    let names = campaign.controller_names().to_vec();
    let mut total = vec![crate::simulation::envelope::Envelope::default(); names.len()];
    for chunk in chunks {
        let name = chunk
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("")
            .replace("chunk-", "envelope-");
        let path = chunk.with_file_name(name);
        let df = parquet::read(&path).map_err(input)?;
        let (envs, _) = crate::simulation::envelope::from_frame(&df, &names).map_err(runtime)?;
        for (t, e) in total.iter_mut().zip(&envs) {
            t.merge(e);
        }
    }
    let mut df = crate::simulation::envelope::to_frame(&names, &total, campaign.scenario()).map_err(runtime)?;
    let path = dir.join("envelopes.parquet");
    parquet::write(&path, &mut df, kv).map_err(runtime)?;
    Ok(path)
}

/// Flies the campaign's `trace_samples` again with full time series (`traces.parquet`).
fn write_traces(
    dir: &Path,
    campaign: &Campaign,
    samples: &[u64],
    file: &str,
    kv: &[(String, String)],
) -> Result<Option<PathBuf>, CliError> {
    use polars::prelude::*;
    let mut frames = Vec::new();
    for &i in samples {
        let case = crate::sampling::draw_case(campaign, i);
        // A sample that is not a physical vehicle is an `invalid` row of the campaign, not an error.
        if let Err(e) = crate::model::plant::Plant::new(case.plant) {
            eprintln!("note: sample {i} has no time series in {file}: its sampled plant is invalid ({e})");
            continue;
        }
        let flights = super::single::fly_all(campaign, &case.plant, &case.scenario)?;
        let runs: Vec<(&str, &[crate::simulation::flight::TraceRow])> = flights
            .iter()
            .map(|f| (f.controller.as_str(), f.trace.as_slice()))
            .collect();
        let mut df = results::frames::timeseries(&runs).map_err(runtime)?;
        let n = df.height();
        df.insert_column(0, Column::new("sample".into(), vec![i; n]))
            .map_err(runtime)?;
        frames.push(df.lazy());
    }
    if frames.is_empty() {
        return Ok(None);
    }
    let mut all = concat(frames, UnionArgs::default())
        .and_then(|l| l.collect())
        .map_err(runtime)?;
    let path = dir.join(file);
    parquet::write(&path, &mut all, kv).map_err(runtime)?;
    Ok(Some(path))
}

/// The terminal summary: per controller, divergence and bounded rates with intervals and the
/// median and p95 of the RMSEs.
pub fn summary_table(
    summary: &polars::prelude::DataFrame,
    controllers: &[String],
) -> polars::prelude::PolarsResult<String> {
    use crate::report::figures::{f64_column, str_column};
    let kind = str_column(summary, "kind")?;
    let ctrl = str_column(summary, "controller")?;
    let metric = str_column(summary, "metric")?;
    let est = f64_column(summary, "estimate")?;
    let lo = f64_column(summary, "ci_low")?;
    let hi = f64_column(summary, "ci_high")?;
    let p50 = f64_column(summary, "p50")?;
    let p95 = f64_column(summary, "p95")?;
    let n = f64_column(summary, "n")?;
    let find = |k: &str, c: &str, m: &str| (0..kind.len()).find(|&i| kind[i] == k && ctrl[i] == c && metric[i] == m);
    let mut t = comfy_table::Table::new();
    t.load_style(comfy_table::presets::UTF8_FULL_CONDENSED);
    t.set_header(vec![
        "controller",
        "runs",
        "diverged (95% CI)",
        "bounded (95% CI)",
        "RMSE z m p50 / p95",
        "φ deg",
        "θ deg",
        "ψ deg",
    ]);
    let pct = |i: Option<usize>| {
        i.map(|i| format!("{:.1}% [{:.1}, {:.1}]", 100.0 * est[i], 100.0 * lo[i], 100.0 * hi[i]))
            .unwrap_or_default()
    };
    for c in controllers {
        let d = find("rate", c, "divergence_rate");
        let b = find("rate", c, "bounded_rate");
        let q = |m: &str| {
            find("distribution", c, m)
                .map(|i| format!("{:.3} / {:.3}", p50[i], p95[i]))
                .unwrap_or_default()
        };
        t.add_row(vec![
            c.clone(),
            d.map(|i| format!("{}", n[i])).unwrap_or_default(),
            pct(d),
            pct(b),
            q("rmse_z_m"),
            q("rmse_phi_deg"),
            q("rmse_theta_deg"),
            q("rmse_psi_deg"),
        ]);
    }
    Ok(t.to_string())
}
