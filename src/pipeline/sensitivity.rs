//! Variance-based sensitivity (docs/analysis.md): Sobol' first-order and total indices of every
//! controller's margin, failure and metrics, on the campaign's sampled coordinates (the unit-cube
//! coordinates `sampling::case_at` maps, categorical ones included) or the groups of
//! `[sensitivity]`. The pick-freeze design of `stats::sobol` (N rows of A, B and one A_B^(i) per
//! group: N (d + 2) points) is flown by every controller with the plan's kernel, in chunks of base
//! rows written to `sobol/chunks/` as they finish, so an interrupted study resumes with
//! `--resume`. Writes `sensitivity_indices.parquet` (one row per controller, response and input),
//! `sensitivity_points.parquet` (every flight, with the columns of `samples.parquet`) and
//! `sobol.png`, and adds the indices to the campaign folder's report.

use std::path::{Path, PathBuf};

use polars::prelude::*;
use rayon::prelude::*;

use super::folders::Destination;
use super::input::Input;
use super::progress::Progress;
use super::{PipelineError, Study};
use crate::campaign::Campaign;
use crate::results::analyses::{self, SensitivitySummary, SobolIndex, StudyFlights};
use crate::results::columns;
use crate::results::files::OutputError;
use crate::results::parquet;
use crate::results::provenance::Provenance;
use crate::runner::{Flight, SampleResult, fly_cases};
use crate::sampling::{SampledCase, case_at};
use crate::simulation::kernel::Kernel;
use crate::simulation::metrics::{METRICS, WhenDiverged};
use crate::stats::sobol::{self, Block, Bootstrap, NoIndices, PickFreeze};

/// Confidence of the bootstrap intervals.
pub const CONFIDENCE: f64 = 0.95;

/// The study's folder under the campaign's.
pub const SUBFOLDER: &str = "sobol";

/// The chunks' folder in the study's: not `chunks/`, so a study written into a campaign folder
/// (`--out`) never touches the run's chunks.
pub const CHUNK_FOLDER: &str = "sobol_chunks";

/// Most flights of a study, all controllers together: its responses are held in memory
/// (about 160 bytes per flight) while the indices are computed.
pub const MAX_FLIGHTS: usize = 10_000_000;

/// How a sensitivity study runs.
#[derive(Debug, Clone)]
pub struct SensitivityOptions {
    /// Rows N of the base matrices (a power of two).
    pub rows: usize,
    /// Seed of the design's scrambling and of the bootstrap.
    pub seed: u64,
    /// Bootstrap resamples of the intervals.
    pub bootstrap: usize,
    /// The kernel that flies the points (every kernel gives the same bits).
    pub kernel: Kernel,
    pub threads: usize,
    pub quiet: bool,
    /// Keep the chunks an interrupted study of the same design finished.
    pub resume: bool,
    /// Write into a non-empty folder quadmc did not write before.
    pub force: bool,
}

/// A sensitivity study ready to fly.
pub struct SensitivityPlan {
    pub campaign: Campaign,
    pub provenance: Provenance,
    /// Each input's coordinates (dimensions of the unit cube).
    pub groups: Vec<Vec<usize>>,
    pub options: SensitivityOptions,
    /// Base rows per chunk.
    pub chunk_rows: usize,
    pub folder: PathBuf,
    /// The campaign folder whose report the study joins, when it was written into it.
    pub campaign_report: Option<PathBuf>,
}

/// One controller's responses, each named, over the design's points.
type Responses = Vec<(String, Vec<f64>)>;

/// What a sensitivity study found.
pub struct SensitivityOutcome {
    pub summary: SensitivitySummary,
    /// Every controller's, response's and input's indices.
    pub indices: Vec<SobolIndex>,
    /// Chunks flown now and kept from before.
    pub flown_chunks: usize,
    pub kept_chunks: usize,
}

/// The sensitivity study of `input`'s campaign, or why it cannot run (before anything flies).
pub fn plan(
    input: Input,
    options: SensitivityOptions,
    destination: &Destination,
) -> Result<SensitivityPlan, PipelineError> {
    let Input {
        campaign, provenance, ..
    } = input;
    let dims = campaign.uncertainty().dimensions();
    if dims == 0 {
        return Err(PipelineError::Input(
            "the campaign has no random uncertainty: [uncertainty] must sample at least one parameter".into(),
        ));
    }
    if dims > sobol::MAX_COORDINATES {
        return Err(PipelineError::Input(format!(
            "the campaign samples {dims} coordinates: a Sobol' design has at most {}",
            sobol::MAX_COORDINATES
        )));
    }
    sobol::check(options.rows, options.bootstrap)?;
    let groups: Vec<Vec<usize>> = campaign
        .sensitivity_groups()
        .iter()
        .map(|g| g.coordinates.clone())
        .collect();
    let flights = options.rows * (groups.len() + 2) * campaign.controllers().len();
    if flights > MAX_FLIGHTS {
        return Err(PipelineError::setting(
            "samples",
            options.rows,
            format!(
                "N (d + 2) flights for each of {} controllers with d = {} inputs: {flights} flights, at most {MAX_FLIGHTS} (their responses are held in memory); lower N or group the coordinates",
                campaign.controllers().len(),
                groups.len()
            ),
        ));
    }
    let chunk_rows = (campaign.chunk_size() as usize / (groups.len() + 2)).clamp(1, options.rows);
    Ok(SensitivityPlan {
        folder: destination.study_checked(&campaign, SUBFOLDER, options.force)?,
        campaign_report: destination.campaign_report(&campaign),
        campaign,
        provenance,
        groups,
        chunk_rows,
        options,
    })
}

impl SensitivityPlan {
    fn chunks(&self) -> usize {
        self.options.rows.div_ceil(self.chunk_rows)
    }

    fn chunk_file(&self, c: usize) -> PathBuf {
        self.folder.join(CHUNK_FOLDER).join(super::chunks::chunk_name(c as u64))
    }

    /// Points per base row: A, one A_B per group, B.
    fn per_row(&self) -> usize {
        self.groups.len() + 2
    }

    /// What ties a chunk to this study: the campaign file, the design and the build.
    fn chunk_metadata(&self, c: usize) -> Vec<(String, String)> {
        let groups: Vec<String> = self.groups.iter().map(|g| format!("{g:?}")).collect();
        let mut kv = self.provenance.key_values();
        kv.extend([
            ("quadmc_sobol_rows".to_string(), self.options.rows.to_string()),
            ("quadmc_sobol_seed".to_string(), self.options.seed.to_string()),
            ("quadmc_sobol_groups".to_string(), groups.join(";")),
            ("quadmc_sobol_chunk".to_string(), format!("{c} of {}", self.chunks())),
            ("quadmc_sobol_chunk_rows".to_string(), self.chunk_rows.to_string()),
        ]);
        kv
    }

    /// Whether chunk `c` on disk was written by this study (None: missing or unreadable, so
    /// flown again), or the reason it belongs to another.
    fn chunk_state(&self, c: usize) -> Option<Result<(), String>> {
        let md = parquet::read_metadata(&self.chunk_file(c)).ok()?;
        let value = |key: &str| md.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        Some(
            match self
                .chunk_metadata(c)
                .into_iter()
                .find(|(k, v)| value(k) != Some(v.as_str()))
            {
                None => Ok(()),
                Some((key, mine)) => Err(format!(
                    "{} was written by another study ({key} {}, this one {mine})",
                    self.chunk_file(c).display(),
                    value(&key).unwrap_or("missing")
                )),
            },
        )
    }

    /// The cases of chunk `c`'s points, in SALib's order (each row's A, A_B^(1..g), B), each
    /// with its index in the whole design.
    fn chunk_cases(&self, c: usize) -> Vec<SampledCase> {
        let k = self.campaign.uncertainty().dimensions();
        let rows = (c * self.chunk_rows)..((c + 1) * self.chunk_rows).min(self.options.rows);
        rows.flat_map(|row| {
            let (a, b) = sobol::base_row(row, k, self.options.seed);
            Block::of_row(self.groups.len())
                .into_iter()
                .enumerate()
                .map(move |(j, block)| (row, j, sobol::point(&a, &b, block, &self.groups)))
                .collect::<Vec<_>>()
        })
        .map(|(row, j, u)| {
            let mut case = case_at(&self.campaign, &u);
            case.index = (row * self.per_row() + j) as u64;
            case
        })
        .collect()
    }

    /// Flies chunk `c` under every controller and writes it.
    fn fly_chunk(&self, c: usize, progress: &Progress) -> Result<(), PipelineError> {
        let cases = self.chunk_cases(c);
        let n = self.campaign.controllers().len();
        let mut flights: Vec<Vec<Flight>> = vec![Vec::with_capacity(n); cases.len()];
        for controller in 0..n {
            let flown = fly_cases(&self.campaign, controller, &cases, self.options.kernel, &|| {
                progress.inc()
            });
            for (f, flight) in flights.iter_mut().zip(flown) {
                f.push(flight);
            }
        }
        let results: Vec<SampleResult> = cases
            .into_iter()
            .zip(flights)
            .map(|(case, flights)| SampleResult {
                case,
                flights,
                bins: vec![None; n],
            })
            .collect();
        let path = self.chunk_file(c);
        let mut df = self.points_frame(&results).map_err(|e| OutputError::polars(&path, e))?;
        parquet::write(&path, &mut df, &self.chunk_metadata(c))?;
        log::debug!(
            "chunk {c} of {}: {} flights written to {}",
            self.chunks(),
            df.height(),
            path.display()
        );
        Ok(())
    }

    /// The rows of `samples.parquet` for the points, `sample` being the point's index in the
    /// design, after the point's base row, matrix and group.
    fn points_frame(&self, results: &[SampleResult]) -> PolarsResult<DataFrame> {
        let names = self.campaign.sensitivity_groups();
        let controllers = self.campaign.controllers();
        let mut df = crate::results::samples::samples_frame(controllers, results, self.campaign.requirement())?;
        let (mut row, mut matrix, mut group) = (Vec::new(), Vec::new(), Vec::new());
        for r in results {
            let (base, j) = (
                r.case.index as usize / self.per_row(),
                r.case.index as usize % self.per_row(),
            );
            let (m, g) = block_of(j, self.per_row(), names);
            for _ in controllers {
                row.push(base as u32);
                matrix.push(m);
                group.push(g.clone());
            }
        }
        let front = [
            Column::new("row".into(), row),
            Column::new("matrix".into(), matrix),
            Column::new("group".into(), group),
        ];
        // A point has no stream of its own: its seed column would be a constant.
        df.drop_in_place("seed")?;
        df.rename("sample", "point".into())?;
        let mut columns: Vec<Column> = front.into_iter().collect();
        columns.extend(df.into_columns());
        DataFrame::new_infer_height(columns)
    }

    /// Each controller's responses over the whole design, read back from the chunks (margin,
    /// failure and every metric, in the design's point order), and its diverged flights. A metric
    /// that counts a diverged flight as worse than any completed one (an error, an effort) has no
    /// value on it: what it reached before diverging is not comparable.
    fn responses(&self) -> Result<(Vec<Responses>, Vec<usize>), PipelineError> {
        let n = self.campaign.controllers().len();
        let names: Vec<&str> = std::iter::once("margin")
            .chain(METRICS.iter().map(|m| m.column))
            .collect();
        let mut values: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); names.len()]; n];
        let mut diverged: Vec<Vec<bool>> = vec![Vec::new(); n];
        for c in 0..self.chunks() {
            let path = self.chunk_file(c);
            let bad = |e: PolarsError| PipelineError::Input(format!("{}: {e}", path.display()));
            let mut wanted = names.clone();
            wanted.push("outcome");
            let df = columns::read(&path, &wanted, None)?;
            let rows = ((c + 1) * self.chunk_rows).min(self.options.rows) - c * self.chunk_rows;
            if df.height() != rows * self.per_row() * n {
                return Err(PipelineError::Input(format!(
                    "{} holds {} rows, not the {} of its {rows} base rows: damaged outside quadmc; run again without --resume",
                    path.display(),
                    df.height(),
                    rows * self.per_row() * n
                )));
            }
            for (i, o) in columns::strs(&df, "outcome").map_err(bad)?.iter().enumerate() {
                diverged[i % n].push(o == "diverged");
            }
            for (k, column) in names.iter().enumerate() {
                for (i, v) in columns::f64s(&df, column).map_err(bad)?.into_iter().enumerate() {
                    values[i % n][k].push(v);
                }
            }
        }
        let counts = diverged.iter().map(|d| d.iter().filter(|&&x| x).count()).collect();
        let responses = values
            .into_iter()
            .zip(&diverged)
            .map(|(mut per, diverged)| {
                let margin = per[0].clone();
                let failure = margin
                    .iter()
                    .map(|&m| if m.is_nan() { f64::NAN } else { (m <= 0.0) as u8 as f64 })
                    .collect();
                let mut out = vec![("margin".to_string(), margin), ("failure".to_string(), failure)];
                for (def, mut v) in METRICS.iter().zip(per.drain(1..)) {
                    if def.when_diverged == WhenDiverged::Infinite {
                        for (x, &d) in v.iter_mut().zip(diverged) {
                            if d {
                                *x = f64::NAN;
                            }
                        }
                    }
                    out.push((def.column.to_string(), v));
                }
                out
            })
            .collect();
        Ok((responses, counts))
    }

    /// The indices of every controller and response.
    fn indices(&self, responses: &[Responses]) -> Vec<SobolIndex> {
        let names = self.campaign.controller_names();
        let tasks: Vec<(usize, usize)> = (0..responses.len())
            .flat_map(|c| (0..responses[c].len()).map(move |r| (c, r)))
            .collect();
        let boot = Bootstrap {
            resamples: self.options.bootstrap,
            confidence: CONFIDENCE,
            seed: self.options.seed,
        };
        tasks
            .par_iter()
            .flat_map_iter(|&(c, r)| {
                let (response, y) = &responses[c][r];
                let y = PickFreeze::from_rows(y, self.groups.len());
                let computed = if response == "failure" {
                    sobol::indicator_indices(&y, boot)
                } else {
                    sobol::indices(&y, boot)
                };
                let status = computed
                    .as_ref()
                    .err()
                    .map(|e| why_none(response, e, responses[c][r].1.len(), self.per_row()));
                let warning = computed
                    .is_ok()
                    .then(|| caution(&responses[c], self.options.rows, self.per_row()))
                    .flatten();
                self.campaign
                    .sensitivity_groups()
                    .iter()
                    .enumerate()
                    .map(|(i, g)| {
                        let got = computed.as_ref().ok();
                        SobolIndex {
                            controller: names[c].clone(),
                            response: response.clone(),
                            input: g.name.clone(),
                            s1: got.map(|x| x.s1[i]),
                            s1_low: got.map(|x| x.s1_interval[i].0),
                            s1_high: got.map(|x| x.s1_interval[i].1),
                            st: got.map(|x| x.st[i]),
                            st_low: got.map(|x| x.st_interval[i].0),
                            st_high: got.map(|x| x.st_interval[i].1),
                            s1_sum: got.map(|x| x.s1_sum),
                            s1_sum_low: got.map(|x| x.s1_sum_interval.0),
                            s1_sum_high: got.map(|x| x.s1_sum_interval.1),
                            mean: got.map(|x| x.mean),
                            variance: got.map(|x| x.variance),
                            status: status.clone(),
                            caution: warning.clone(),
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    fn flights(&self, responses: &[Responses], diverged: &[usize]) -> Vec<StudyFlights> {
        self.campaign
            .controller_names()
            .iter()
            .zip(responses)
            .zip(diverged)
            .map(|((name, r), &diverged)| {
                let margin = &r[0].1;
                StudyFlights {
                    controller: name.clone(),
                    flights: margin.len(),
                    diverged,
                    failed: margin.iter().filter(|&&m| m <= 0.0).count(),
                    no_margin: margin.iter().filter(|m| m.is_nan()).count(),
                }
            })
            .collect()
    }
}

/// The matrix and group of the `j`-th point of a row.
fn block_of(j: usize, per_row: usize, groups: &[crate::campaign::CoordinateGroup]) -> (&'static str, Option<String>) {
    if j == 0 {
        ("A", None)
    } else if j == per_row - 1 {
        ("B", None)
    } else {
        ("A_B", Some(groups[j - 1].name.clone()))
    }
}

/// A warning for indices computed on a response whose variance rests on a few failed flights:
/// failures among A and B that are more than none and fewer than `MIN_EVENTS`.
fn caution(responses: &Responses, rows: usize, per_row: usize) -> Option<String> {
    let failure = &responses.iter().find(|(name, _)| name == "failure")?.1;
    let in_a_and_b = (0..rows)
        .flat_map(|r| [r * per_row, r * per_row + per_row - 1])
        .filter(|&k| failure[k] == 1.0)
        .count();
    (in_a_and_b > 0 && in_a_and_b < sobol::MIN_EVENTS).then(|| {
        format!(
            "{in_a_and_b} of the {} flights of A and B failed, and those few carry much of the variance: the indices and intervals rest on them; see quadmc search and estimate for the failures",
            2 * rows
        )
    })
}

/// Why a response has no indices, in the table's words.
fn why_none(response: &str, e: &NoIndices, flights: usize, per_row: usize) -> String {
    match (response, e) {
        ("failure", NoIndices::Constant) => {
            format!(
                "the same on all {} flights of A and B (no failure, or all failed): nothing to apportion",
                2 * flights / per_row
            )
        }
        (_, NoIndices::Constant) => format!(
            "the same on all {} flights of A and B: nothing to apportion",
            2 * flights / per_row
        ),
        ("margin" | "failure", NoIndices::NotFinite(k)) => format!(
            "{k} of {flights} flights have no margin (an invalid vehicle or a panic, see sensitivity_points.parquet): the indices need a value on every flight"
        ),
        (_, NoIndices::TooFewEvents { events, flights }) => {
            let minority = if *events < sobol::MIN_EVENTS {
                format!("only {events} of the {flights} flights of A and B failed")
            } else {
                format!(
                    "only {} of the {flights} flights of A and B did not fail",
                    flights - events
                )
            };
            format!(
                "{minority}: too few to apportion ({} of each needed); see margin",
                sobol::MIN_EVENTS
            )
        }
        (_, NoIndices::NotFinite(k)) => format!(
            "undefined on {k} of {flights} flights (diverged, whose value is not comparable, or nothing to measure, e.g. no fault): not computed on the rest, which would condition on completing; see margin and failure, which count every flight"
        ),
    }
}

impl Study for SensitivityPlan {
    type Outcome = SensitivityOutcome;

    fn folder(&self) -> &Path {
        &self.folder
    }

    fn threads(&self) -> usize {
        self.options.threads
    }

    /// Flies the chunks not kept from an earlier run of the same study into `chunks/`, then
    /// computes the indices from all of them.
    fn execute(&self) -> Result<SensitivityOutcome, PipelineError> {
        let chunk_dir = self.folder.join(CHUNK_FOLDER);
        std::fs::create_dir_all(&chunk_dir).map_err(|e| OutputError::io(&chunk_dir, e))?;
        super::chunks::ChunkStore::new(&self.folder).remove_temporary_files()?;
        let mut todo = Vec::new();
        for c in 0..self.chunks() {
            match (self.options.resume, self.chunk_state(c)) {
                (true, Some(Ok(()))) => log::debug!("chunk {c}: kept from the interrupted study"),
                (true, Some(Err(why))) => {
                    return Err(PipelineError::Input(format!(
                        "cannot resume: {why}; run again without --resume to start over"
                    )));
                }
                _ => todo.push(c),
            }
        }
        let controllers = self.campaign.controllers().len();
        let rows_todo: usize = todo
            .iter()
            .map(|&c| ((c + 1) * self.chunk_rows).min(self.options.rows) - c * self.chunk_rows)
            .sum();
        let progress = Progress::counting(
            Some((rows_todo * self.per_row() * controllers) as u64),
            1,
            self.options.quiet,
            "simulations",
        );
        let flown = todo.iter().try_for_each(|&c| self.fly_chunk(c, &progress));
        progress.finish();
        flown?;
        let (responses, diverged) = self.responses()?;
        let indices = self.indices(&responses);
        let o = &self.options;
        let summary = SensitivitySummary {
            campaign: self.campaign.name().to_string(),
            fingerprint: analyses::fingerprint(&self.campaign),
            rows: o.rows,
            groups: self
                .campaign
                .sensitivity_groups()
                .iter()
                .map(|g| {
                    let names = self.campaign.uncertainty().coordinate_names();
                    (
                        g.name.clone(),
                        g.coordinates.iter().map(|&d| names[d].clone()).collect(),
                    )
                })
                .collect(),
            seed: o.seed,
            bootstrap: o.bootstrap,
            confidence: CONFIDENCE,
            simulations: o.rows * self.per_row() * controllers,
            flights: self.flights(&responses, &diverged),
            kernel: o.kernel.name().to_string(),
            lanes: o.kernel.lanes(),
            indices: indices
                .iter()
                .filter(|x| x.response == "margin" || x.response == "failure")
                .cloned()
                .collect(),
        };
        Ok(SensitivityOutcome {
            summary,
            indices,
            flown_chunks: todo.len(),
            kept_chunks: self.chunks() - todo.len(),
        })
    }

    /// `sensitivity_indices.parquet`, `sensitivity_points.parquet`, `sobol.png`, and the
    /// campaign's report updated when the study went into its folder.
    fn write(&self, outcome: &SensitivityOutcome) -> Result<Vec<PathBuf>, PipelineError> {
        let summary = &outcome.summary;
        let mut kv = self.provenance.key_values();
        kv.push(("quadmc_sobol_rows".into(), summary.rows.to_string()));
        kv.push(("quadmc_sobol_seed".into(), summary.seed.to_string()));
        let points = self.folder.join("sensitivity_points.parquet");
        let chunks: Vec<PathBuf> = (0..self.chunks()).map(|c| self.chunk_file(c)).collect();
        parquet::concat_files(&chunks, &points, &kv)?;
        let path = self.folder.join("sensitivity_indices.parquet");
        let mut df = indices_frame(&outcome.indices, summary).map_err(|e| OutputError::polars(&path, e))?;
        let json = serde_json::to_string(summary).map_err(|e| OutputError::format(&path, e.to_string()))?;
        kv.push((analyses::SUMMARY_KEY.to_string(), json));
        parquet::write(&path, &mut df, &kv)?;
        let figure = self.folder.join("sobol.png");
        crate::report::sobol::figure(&figure, summary)?;
        let mut files = vec![path, points, figure];
        if let Some(dir) = &self.campaign_report {
            files.extend(super::folders::add_to_report(dir, &self.campaign)?);
        }
        Ok(files)
    }
}

/// One row per controller, response and input.
fn indices_frame(rows: &[SobolIndex], s: &SensitivitySummary) -> PolarsResult<DataFrame> {
    let text = |f: fn(&SobolIndex) -> &str| rows.iter().map(f).collect::<Vec<&str>>();
    let num = |f: fn(&SobolIndex) -> Option<f64>| rows.iter().map(f).collect::<Vec<Option<f64>>>();
    let coordinates: Vec<String> = rows
        .iter()
        .map(|r| {
            s.groups
                .iter()
                .find(|(g, _)| *g == r.input)
                .map(|(_, c)| c.join(" + "))
                .unwrap_or_default()
        })
        .collect();
    let flights: Vec<u64> = rows
        .iter()
        .map(|r| {
            s.flights
                .iter()
                .find(|f| f.controller == r.controller)
                .map_or(0, |f| f.flights as u64)
        })
        .collect();
    DataFrame::new_infer_height(vec![
        Column::new("controller".into(), text(|r| &r.controller)),
        Column::new("response".into(), text(|r| &r.response)),
        Column::new("input".into(), text(|r| &r.input)),
        Column::new("coordinates".into(), coordinates),
        Column::new("s1".into(), num(|r| r.s1)),
        Column::new("s1_low".into(), num(|r| r.s1_low)),
        Column::new("s1_high".into(), num(|r| r.s1_high)),
        Column::new("st".into(), num(|r| r.st)),
        Column::new("st_low".into(), num(|r| r.st_low)),
        Column::new("st_high".into(), num(|r| r.st_high)),
        Column::new("s1_sum".into(), num(|r| r.s1_sum)),
        Column::new("s1_sum_low".into(), num(|r| r.s1_sum_low)),
        Column::new("s1_sum_high".into(), num(|r| r.s1_sum_high)),
        Column::new("mean".into(), num(|r| r.mean)),
        Column::new("variance".into(), num(|r| r.variance)),
        Column::new("confidence".into(), vec![s.confidence; rows.len()]),
        Column::new("rows".into(), vec![s.rows as u64; rows.len()]),
        Column::new("flights".into(), flights),
        Column::new(
            "status".into(),
            rows.iter().map(|r| r.status.clone()).collect::<Vec<_>>(),
        ),
        Column::new(
            "caution".into(),
            rows.iter().map(|r| r.caution.clone()).collect::<Vec<_>>(),
        ),
    ])
}
