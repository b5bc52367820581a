//! Worst-case search: the point of a campaign's uncertainty set where a controller's robustness
//! margin is lowest (docs/analysis.md), by CMA-ES or the cross-entropy method
//! (`stats::search`), beside plain random sampling with the same number of simulations.
//!
//! - **Space.** Each continuous coordinate is searched in standard-normal units z in
//!   [-radius, radius] and mapped to the unit cube by u = Phi(z), then to a value by the
//!   distribution's quantile function (`sampling::case_at`), so bounded distributions stay inside
//!   their support and the search starts from the campaign's own distribution.
//! - **Categories.** Categorical uncertainties (`choice` distributions, which motors fail) have no
//!   order a search could use: every combination of their categories with a non-zero probability
//!   is searched on its own, with an equal share of the budget, one after another; the category's
//!   coordinate is held at the middle of its probability interval.
//! - **Random baseline.** As many plain random draws of the campaign's distribution as the search
//!   spent, draw i from the stream of (search seed, i): with the campaign's own seed and random
//!   sampling these are exactly the campaign's samples 0, 1, ... (the same rows as
//!   `samples.parquet`); another seed draws another independent set.
//! - **Outputs.** `search.parquet` (every evaluated point of both, with its parameters, outcome,
//!   metrics and margin), `worst.toml` (the worst point as a campaign of one vehicle, which
//!   `quadmc simulate` flies bit for bit as the search did), `worst/` (that replay, with time
//!   series and figures) and `convergence.png`.

use std::path::{Path, PathBuf};

use polars::prelude::*;
use rayon::prelude::*;

use super::folders::Destination;
use super::input::Input;
use super::progress::Progress;
use super::{PipelineError, Study};
use crate::campaign::Campaign;
use crate::campaign::distribution::choice_index;
use crate::results::analyses::{self, AtPoint, RandomBaseline, SearchSummary, WorstPoint};
use crate::results::files::{OutputError, write_bytes_atomic};
use crate::results::parquet;
use crate::results::provenance::Provenance;
use crate::runner::traced::TracedFlight;
use crate::runner::{Flight, SampleResult, fly_case, fly_cases, fly_points, margin_of};
use crate::sampling::{Coordinate, SampledCase, case_at, coordinates, fixed_spec, sample_seed, unit_coordinate};
use crate::simulation::kernel::Kernel;
use crate::stats::normal_quantile;
use crate::stats::search::{Anchor, Ended, Method, SearchSettings, Start, minimise};

/// At most this many combinations of categories are searched one by one.
pub const MAX_CATEGORIES: usize = 256;
/// Each combination gets at least this many simulations, and two populations.
pub const MIN_PER_CATEGORY: usize = 10;

/// One combination of categories: a label and the unit-cube value of each categorical coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct Category {
    pub label: Option<String>,
    pub fixed: Vec<(usize, f64)>,
}

/// How a search runs besides the optimiser's settings.
#[derive(Debug, Clone)]
pub struct SearchOptions {
    /// The controller whose worst case is searched.
    pub controller: String,
    /// Seed of the search and of the baseline's draws.
    pub seed: u64,
    /// Fly the random baseline.
    pub baseline: bool,
    /// Draw the figures of the worst point's replay.
    pub plots: bool,
    pub quiet: bool,
    /// The kernel that flies each population and the baseline (every kernel gives the same bits).
    pub kernel: Kernel,
    pub threads: usize,
    /// Write into a non-empty folder quadmc did not write before.
    pub force: bool,
}

/// A search ready to fly: the controller, the coordinates, which of them are searched and the
/// categories searched one after another.
#[derive(Debug, Clone)]
pub struct SearchPlan {
    pub campaign: Campaign,
    pub controller: usize,
    pub coordinates: Vec<Coordinate>,
    pub continuous: Vec<usize>,
    pub categories: Vec<Category>,
    pub settings: SearchSettings,
    pub options: SearchOptions,
    pub folder: PathBuf,
    /// The campaign folder whose report the search joins, when it was written into it.
    pub campaign_report: Option<PathBuf>,
    /// Of the campaign file read: `search.parquet` carries it like every other output.
    pub provenance: Provenance,
}

/// The search of `options.controller` over `input`'s campaign, or why it cannot run (before
/// anything flies).
pub fn plan(
    input: Input,
    settings: SearchSettings,
    options: SearchOptions,
    destination: &Destination,
) -> Result<SearchPlan, PipelineError> {
    let (campaign, provenance) = (input.campaign, input.provenance);
    let controller = campaign
        .controller_index(&options.controller)
        .map_err(|allowed| PipelineError::setting("controller", &options.controller, allowed))?;
    let coordinates = coordinates(&campaign);
    let continuous: Vec<usize> = (0..coordinates.len())
        .filter(|&k| matches!(coordinates[k], Coordinate::Continuous(_)))
        .collect();
    if continuous.is_empty() {
        return Err(PipelineError::Input(if coordinates.is_empty() {
            "the campaign has no random uncertainty: [uncertainty] must sample at least one parameter".into()
        } else {
            "the campaign has no continuous uncertainty to search (only categorical ones): fly each category with `quadmc run`".into()
        }));
    }
    crate::stats::search::check(&settings, continuous.len())?;
    let categories = categories(&coordinates)?;
    let population = settings.population.unwrap_or(crate::stats::search::default_population(
        settings.method,
        continuous.len(),
    ));
    let per_category = MIN_PER_CATEGORY.max(2 * population);
    if categories.len() > 1 && settings.budget < categories.len() * per_category {
        return Err(PipelineError::setting(
            "budget",
            settings.budget,
            format!(
                "the {} combinations of categories ({}) are searched one by one and need at least {per_category} simulations (two populations) each, a budget of at least {}",
                categories.len(),
                categories
                    .iter()
                    .filter_map(|c| c.label.clone())
                    .collect::<Vec<_>>()
                    .join(" | "),
                categories.len() * per_category
            ),
        ));
    }
    let subfolder = super::folders::study_subfolder("search", &options.controller);
    Ok(SearchPlan {
        folder: destination.study_checked(&campaign, &subfolder, options.force)?,
        campaign_report: destination.campaign_report(&campaign),
        campaign,
        controller,
        coordinates,
        continuous,
        categories,
        settings,
        options,
        provenance,
    })
}

/// Every combination of categories with a non-zero probability.
fn categories(coords: &[Coordinate]) -> Result<Vec<Category>, PipelineError> {
    let mut categories = vec![Category {
        label: None,
        fixed: Vec::new(),
    }];
    for (k, c) in coords.iter().enumerate() {
        let Coordinate::Categorical { labels, cumulative, .. } = c else {
            continue;
        };
        let mut next = Vec::new();
        for cat in &categories {
            for (j, label) in labels.iter().enumerate() {
                let lo = if j == 0 { 0.0 } else { cumulative[j - 1] };
                if cumulative[j] <= lo {
                    continue;
                }
                let mut fixed = cat.fixed.clone();
                fixed.push((k, 0.5 * (lo + cumulative[j])));
                let label = match &cat.label {
                    Some(l) => format!("{l}; {label}"),
                    None => label.clone(),
                };
                next.push(Category {
                    label: Some(label),
                    fixed,
                });
            }
            if next.len() > MAX_CATEGORIES {
                return Err(PipelineError::Input(format!(
                    "the campaign's categorical uncertainties have more than {MAX_CATEGORIES} combinations, each searched on its own: fix some of them"
                )));
            }
        }
        categories = next;
    }
    Ok(categories)
}

/// Which sampler evaluated a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The search, with its method.
    Search(Method),
    /// The random baseline.
    Random,
}

impl Source {
    /// Its value in the `search` column: the method's name, or `random`.
    pub fn as_str(self) -> &'static str {
        match self {
            Source::Search(m) => m.as_str(),
            Source::Random => "random",
        }
    }
}

/// One evaluated point, of the search or of the random baseline.
pub struct Point {
    pub source: Source,
    pub category: Option<String>,
    pub restart: Option<u32>,
    pub generation: Option<u32>,
    pub campaign_sample: Option<u64>,
    /// Standard-normal coordinates (None for categorical ones).
    pub z: Vec<Option<f64>>,
    pub u: Vec<f64>,
    pub margin: f64,
    pub case: SampledCase,
    pub flight: Flight,
}

/// The worst point as a campaign of one vehicle, flown again as `quadmc simulate` flies it.
pub struct WorstReplay {
    /// Its index among the search's points.
    pub index: usize,
    /// `worst.toml`.
    pub text: String,
    pub name: String,
    pub provenance: Provenance,
    pub flights: Vec<TracedFlight>,
}

/// What a search found.
pub struct SearchOutcome {
    pub summary: SearchSummary,
    /// The search's points, then the baseline's.
    pub points: Vec<Point>,
    /// How many of `points` the search evaluated.
    pub searched: usize,
    /// The worst point's replay, or why it did not reproduce the search (a defect: the search's
    /// results are written all the same, the worst point is not).
    pub worst: Option<Result<WorstReplay, String>>,
}

impl Study for SearchPlan {
    type Outcome = SearchOutcome;

    fn folder(&self) -> &Path {
        &self.folder
    }

    fn threads(&self) -> usize {
        self.options.threads
    }

    fn execute(&self) -> Result<SearchOutcome, PipelineError> {
        let o = &self.options;
        let total = self.settings.budget * if o.baseline { 2 } else { 1 };
        let progress = Progress::counting(Some(total as u64), 1, o.quiet, "simulations");
        // The baseline flies first: its best point is where a search that is behind restarts.
        let baseline = if o.baseline {
            self.baseline_points(&progress)
        } else {
            Vec::new()
        };
        let (mut points, restarts, mut notes) = self.search_points(&progress, &baseline);
        let searched = points.len();
        points.extend(baseline);
        progress.finish();
        // The result is the lowest of the search and the baseline: never worse than random.
        let worst = lowest(&points);
        notes.extend(self.outcome_note(&points, searched, worst));
        let mut summary = self.summary(&points, searched, restarts, worst);
        summary.notes = notes;
        let worst = worst.map(|i| self.replay(i, &points[i]));
        Ok(SearchOutcome {
            summary,
            points,
            searched,
            worst,
        })
    }

    /// `search.parquet`, `convergence.png`, then `worst.toml` and its replay in `worst/`, and the
    /// campaign's report updated when the search went into its folder. Whatever an earlier search
    /// left in the folder goes first, so nothing of it can pass for this one's.
    fn write(&self, outcome: &SearchOutcome) -> Result<Vec<PathBuf>, PipelineError> {
        let out = &self.folder;
        for stale in ["search.parquet", "convergence.png", "worst.toml"] {
            let path = out.join(stale);
            if path.exists() {
                std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))?;
            }
        }
        let replay = out.join("worst");
        if replay.is_dir() {
            std::fs::remove_dir_all(&replay).map_err(|e| OutputError::io(&replay, e))?;
        }
        let campaign = &self.campaign;
        let summary = &outcome.summary;
        let path = out.join("search.parquet");
        let mut df = frame(self, &outcome.points).map_err(|e| OutputError::polars(&path, e))?;
        let json = serde_json::to_string(summary).map_err(|e| OutputError::format(&path, e.to_string()))?;
        let mut kv = self.provenance.key_values();
        kv.extend([
            ("quadmc_campaign".to_string(), campaign.name().to_string()),
            ("quadmc_controller".to_string(), summary.controller.clone()),
            (analyses::SUMMARY_KEY.to_string(), json),
        ]);
        parquet::write(&path, &mut df, &kv)?;
        let mut files = vec![path];
        let figure = out.join("convergence.png");
        let (search_points, random_points) = outcome.points.split_at(outcome.searched);
        crate::report::search::convergence(
            &figure,
            summary,
            &best_so_far(search_points),
            &best_so_far(random_points),
        )?;
        files.push(figure);
        if let Some(w) = &outcome.worst {
            let w = w.as_ref().map_err(|e| PipelineError::Runtime(e.clone()))?;
            let path = out.join("worst.toml");
            write_bytes_atomic(&path, w.text.as_bytes())?;
            files.push(path);
            files.extend(super::single::write_outputs(
                &out.join("worst"),
                &w.name,
                &w.flights,
                &w.provenance,
                self.options.plots,
            )?);
        }
        if let Some(dir) = &self.campaign_report {
            files.extend(super::folders::add_to_report(dir, campaign)?);
        }
        Ok(files)
    }
}

impl SearchPlan {
    /// The search's points, category after category with an equal share of the budget, the
    /// restarts it made, and in words each restart from the baseline's best point of the category.
    fn search_points(&self, progress: &Progress, baseline: &[Point]) -> (Vec<Point>, u32, Vec<String>) {
        let (campaign, settings, o) = (&self.campaign, &self.settings, &self.options);
        let mut points = Vec::new();
        let mut restarts = 0;
        let mut notes = Vec::new();
        let k = self.categories.len();
        for (j, category) in self.categories.iter().enumerate() {
            let anchor = self.anchor(category, baseline);
            let share = settings.budget / k + usize::from(j < settings.budget % k);
            let s = SearchSettings {
                budget: share,
                ..*settings
            };
            let seed = crate::numerics::splitmix64(o.seed ^ crate::numerics::splitmix64(j as u64));
            let f = |zs: &[Vec<f64>]| {
                let us: Vec<Vec<f64>> = zs.iter().map(|z| point(self, category, z)).collect();
                let flown = fly_points(campaign, self.controller, &us, o.kernel, &|| progress.inc());
                zs.iter()
                    .zip(us)
                    .zip(flown)
                    .map(|((z, u), (case, flight))| (margin_of(campaign, &case, &flight), (z.clone(), u, case, flight)))
                    .collect()
            };
            let r = minimise(f, self.continuous.len(), &s, seed, anchor.as_ref());
            restarts += r.restarts;
            if let Some(a) = &anchor {
                notes.extend(restart_notes(
                    &r,
                    a,
                    (settings.sigma0, settings.radius),
                    points.len(),
                    category,
                ));
            }
            for e in r.evaluations {
                let (z, u, case, flight) = e.data;
                let mut searched = z.into_iter();
                let z = (0..u.len())
                    .map(|k| self.continuous.contains(&k).then(|| searched.next()).flatten())
                    .collect();
                points.push(Point {
                    source: Source::Search(settings.method),
                    category: category.label.clone(),
                    restart: Some(e.restart),
                    generation: Some(e.generation),
                    campaign_sample: None,
                    z,
                    u,
                    margin: e.value,
                    case,
                    flight,
                });
            }
        }
        (points, restarts, notes)
    }

    /// The baseline's lowest-margin point of `category`, in the searched coordinates.
    fn anchor(&self, category: &Category, baseline: &[Point]) -> Option<Anchor> {
        let inside = |p: &Point| {
            category.fixed.iter().all(|&(k, v)| match &self.coordinates[k] {
                Coordinate::Categorical { cumulative, .. } => {
                    choice_index(cumulative, p.u[k]) == choice_index(cumulative, v)
                }
                Coordinate::Continuous(_) => true,
            })
        };
        let members: Vec<&Point> = baseline.iter().filter(|p| inside(p)).collect();
        let best = members
            .iter()
            .filter(|p| !p.margin.is_nan())
            .min_by(|a, b| a.margin.total_cmp(&b.margin))?;
        Some(Anchor {
            point: self
                .continuous
                .iter()
                .map(|&k| best.z[k].expect("a searched coordinate"))
                .collect(),
            value: best.margin,
        })
    }

    /// Which of the search and the baseline found the lowest margin, in words.
    fn outcome_note(&self, points: &[Point], searched: usize, worst: Option<usize>) -> Option<String> {
        let random = lowest(&points[searched..]).map(|i| points[searched + i].margin)?;
        let search = lowest(&points[..searched]).map(|i| points[i].margin);
        Some(match (worst, search) {
            (Some(w), _) if w >= searched => format!(
                "the lowest margin is the random samples' ({:+.4}, their simulation {}): the search did not go below it{}",
                random,
                w - searched + 1,
                search.map(|v| format!(" (its lowest {v:+.4})")).unwrap_or_default()
            ),
            (_, Some(v)) if v < random => {
                let (a, b) = distinct(v, random);
                format!("the search went below the random samples' lowest margin ({a} against {b})")
            }
            (_, Some(v)) => format!("the search ended level with the random samples' lowest margin ({v:+.4})"),
            _ => return None,
        })
    }

    /// As many plain random draws of the campaign's distribution as the search spent.
    fn baseline_points(&self, progress: &Progress) -> Vec<Point> {
        let (campaign, o) = (&self.campaign, &self.options);
        let (us, cases): (Vec<Vec<f64>>, Vec<SampledCase>) = (0..self.settings.budget as u64)
            .map(|i| {
                let seed = sample_seed(o.seed, i);
                let u = crate::sampling::random_uniforms(campaign, seed);
                let mut case = case_at(campaign, &u);
                (case.index, case.seed) = (i, seed);
                (u, case)
            })
            .unzip();
        let flights = fly_cases(campaign, self.controller, &cases, o.kernel, &|| progress.inc());
        us.into_iter()
            .zip(cases)
            .zip(flights)
            .map(|((u, case), flight)| Point {
                source: Source::Random,
                category: None,
                restart: None,
                generation: None,
                campaign_sample: Some(case.index),
                z: z_of(self, &u),
                margin: margin_of(campaign, &case, &flight),
                u,
                case,
                flight,
            })
            .collect()
    }

    /// The summary of a search's points (the first `searched` the search's, the rest the
    /// baseline's), with the worst point's controllers flown.
    fn summary(&self, points: &[Point], searched: usize, restarts: u32, worst: Option<usize>) -> SearchSummary {
        let (campaign, settings, o) = (&self.campaign, &self.settings, &self.options);
        let (search_points, random_points) = points.split_at(searched);
        let failures = |ps: &[Point]| ps.iter().filter(|p| p.margin <= 0.0).count();
        let first = |ps: &[Point]| ps.iter().position(|p| p.margin <= 0.0).map(|i| i + 1);
        SearchSummary {
            campaign: campaign.name().to_string(),
            fingerprint: analyses::fingerprint(campaign),
            controller: campaign.controller_names()[self.controller].clone(),
            method: settings.method.as_str().to_string(),
            budget: settings.budget,
            radius: settings.radius,
            sigma0: settings.sigma0,
            seed: o.seed,
            categories: self.categories.iter().filter_map(|c| c.label.clone()).collect(),
            restarts,
            simulations: searched,
            failures: failures(search_points),
            first_failure: first(search_points),
            best_margin: lowest(search_points).map(|i| search_points[i].margin),
            worst: worst.map(|i| {
                let p = &points[i];
                WorstPoint {
                    source: p.source.as_str().to_string(),
                    evaluation: if i < searched { i + 1 } else { i - searched + 1 },
                    margin: p.margin,
                    outcome: p.flight.result.outcome,
                    category: p.category.clone(),
                    parameters: crate::sampling::random_values_at(campaign, &p.u),
                    controllers: at_point(campaign, &p.case),
                }
            }),
            random: o.baseline.then(|| RandomBaseline {
                simulations: random_points.len(),
                best_margin: lowest(random_points).map(|i| random_points[i].margin),
                failures: failures(random_points),
                first_failure: first(random_points),
            }),
            notes: Vec::new(),
            kernel: o.kernel.name().to_string(),
            lanes: o.kernel.lanes(),
        }
    }

    /// The worst point as a campaign file, flown again under `simulate`: its margin must be the
    /// search's bit for bit.
    fn replay(&self, index: usize, p: &Point) -> Result<WorstReplay, String> {
        let campaign = &self.campaign;
        let name = format!(
            "{}-worst",
            &campaign.name()[..campaign.name().len().min(crate::campaign::MAX_NAME_CHARS - 6)]
        );
        let spec = fixed_spec(campaign, &p.u, &name);
        let controller = &campaign.controller_names()[self.controller];
        let body = toml::to_string(&spec).map_err(|e| format!("worst.toml: {e}"))?;
        let text = format!(
            "# The worst point found by `quadmc search` for controller {controller} on campaign {}: margin {:e}\n# ({}). `quadmc simulate` on this file flies it again bit for bit.\n{body}",
            campaign.name(),
            p.margin,
            p.flight.result.outcome,
        );
        let file = self.folder.join("worst.toml").display().to_string();
        let replay =
            Campaign::parse(&text, &file).map_err(|e| format!("the worst point's campaign does not validate: {e}"))?;
        let flights = crate::runner::traced::fly_all(&replay, replay.plant(), replay.scenario())
            .map_err(|e| format!("the worst point's plant: {e}"))?;
        let replayed = flights[self.controller].margin;
        if replayed.to_bits() != p.margin.to_bits() {
            return Err(format!(
                "the replay of the worst point gives margin {replayed:e}, the search {:e}: a reproducibility defect",
                p.margin
            ));
        }
        let provenance = Provenance::new(replay.name(), &text, replay.seed());
        Ok(WorstReplay {
            index,
            text,
            name,
            provenance,
            flights,
        })
    }
}

/// Each restart of `r` from the anchor, in words: when, why and from what. `before`: the search's
/// simulations in earlier categories.
fn restart_notes<T>(
    r: &crate::stats::search::SearchResult<T>,
    anchor: &Anchor,
    (sigma0, radius): (f64, f64),
    before: usize,
    category: &Category,
) -> Vec<String> {
    r.runs
        .iter()
        .filter(|run| run.start == Start::Anchor)
        .map(|run| {
            let best = r.evaluations[..run.first]
                .iter()
                .map(|e| e.value)
                .filter(|v| !v.is_nan())
                .fold(f64::INFINITY, f64::min);
            let why = match run.after {
                Some(Ended::Flat) => "met a generation whose margins were all equal",
                Some(Ended::Behind) => "had spent half its budget",
                _ => "had converged",
            };
            let clamped = anchor.point.iter().any(|z| z.abs() > radius);
            format!(
                "after {} simulations{} the search {why}, its lowest margin {} above the random samples' lowest {:+.4}: it restarted from the random samples' best point{} with its initial step {sigma0} again",
                before + run.first,
                category.label.as_ref().map(|l| format!(" of {l}")).unwrap_or_default(),
                if best.is_finite() { format!("{best:+.4}") } else { "none".into() },
                anchor.value,
                if clamped { " (moved onto the search box, which it lay outside)" } else { "" },
            )
        })
        .collect()
}

/// Two margins with enough decimals to tell them apart (4 at least, 12 at most).
fn distinct(a: f64, b: f64) -> (String, String) {
    (4..=12)
        .map(|d| (format!("{a:+.d$}"), format!("{b:+.d$}")))
        .find(|(x, y)| x != y)
        .unwrap_or_else(|| (format!("{a:+e}"), format!("{b:+e}")))
}

/// The unit-cube point of a category and the searched coordinates z.
fn point(plan: &SearchPlan, category: &Category, z: &[f64]) -> Vec<f64> {
    let mut u = vec![0.5; plan.coordinates.len()];
    for (&k, &zk) in plan.continuous.iter().zip(z) {
        u[k] = unit_coordinate(zk);
    }
    for &(k, v) in &category.fixed {
        u[k] = v;
    }
    u
}

/// The standard-normal coordinates of a point (None for the categorical ones).
fn z_of(plan: &SearchPlan, u: &[f64]) -> Vec<Option<f64>> {
    (0..u.len())
        .map(|k| plan.continuous.contains(&k).then(|| normal_quantile(u[k])))
        .collect()
}

/// The lowest margin's index (the first of equals; NaN never).
fn lowest(points: &[Point]) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| !p.margin.is_nan())
        .min_by(|a, b| a.1.margin.total_cmp(&b.1.margin).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i)
}

/// The lowest margin after each simulation (NaN until a margin is known).
fn best_so_far(points: &[Point]) -> Vec<f64> {
    let mut best = f64::NAN;
    points
        .iter()
        .map(|p| {
            if !p.margin.is_nan() && (best.is_nan() || p.margin < best) {
                best = p.margin;
            }
            best
        })
        .collect()
}

/// Every controller of the campaign flown at a case.
fn at_point(campaign: &Campaign, case: &SampledCase) -> Vec<AtPoint> {
    (0..campaign.controllers().len())
        .into_par_iter()
        .map(|c| {
            let flight = fly_case(campaign, c, case);
            let m = margin_of(campaign, case, &flight);
            AtPoint {
                controller: campaign.controller_names()[c].clone(),
                margin: Some(m).filter(|m| !m.is_nan()),
                outcome: flight.result.outcome,
            }
        })
        .collect()
}

/// `search.parquet`: one row per evaluated point.
fn frame(plan: &SearchPlan, points: &[Point]) -> PolarsResult<DataFrame> {
    let (campaign, c) = (&plan.campaign, plan.controller);
    let results: Vec<SampleResult> = points
        .iter()
        .map(|p| SampleResult {
            case: p.case.clone(),
            flights: vec![p.flight.clone()],
            bins: vec![None],
        })
        .collect();
    let rows =
        crate::results::samples::samples_frame(&campaign.controllers()[c..=c], &results, campaign.requirement())?
            .drop_many(["sample", "seed"]);
    let search_best = best_so_far(&points[..points.iter().take_while(|p| p.source != Source::Random).count()]);
    let random_best = best_so_far(&points[search_best.len()..]);
    let best: Vec<Option<f64>> = search_best
        .iter()
        .chain(&random_best)
        .map(|v| Some(*v).filter(|v| !v.is_nan()))
        .collect();
    let mut evaluation = Vec::with_capacity(points.len());
    let mut n_search = 0u64;
    let mut n_random = 0u64;
    for p in points {
        let counter = if p.source == Source::Random {
            &mut n_random
        } else {
            &mut n_search
        };
        *counter += 1;
        evaluation.push(*counter);
    }
    let mut columns = vec![
        Column::new(
            "search".into(),
            points.iter().map(|p| p.source.as_str()).collect::<Vec<_>>(),
        ),
        Column::new("evaluation".into(), evaluation),
        Column::new(
            "category".into(),
            points.iter().map(|p| p.category.clone()).collect::<Vec<_>>(),
        ),
        Column::new("restart".into(), points.iter().map(|p| p.restart).collect::<Vec<_>>()),
        Column::new(
            "generation".into(),
            points.iter().map(|p| p.generation).collect::<Vec<_>>(),
        ),
        Column::new(
            "campaign_sample".into(),
            points.iter().map(|p| p.campaign_sample).collect::<Vec<_>>(),
        ),
        Column::new("best_margin".into(), best),
    ];
    for (k, coord) in plan.coordinates.iter().enumerate() {
        columns.push(Column::new(
            format!("z_{}", coord.column()).into(),
            points.iter().map(|p| p.z[k]).collect::<Vec<_>>(),
        ));
        columns.push(Column::new(
            format!("u_{}", coord.column()).into(),
            points.iter().map(|p| p.u[k]).collect::<Vec<_>>(),
        ));
    }
    let mut df = DataFrame::new_infer_height(columns)?;
    df.hstack_mut(rows.columns())?;
    Ok(df)
}
