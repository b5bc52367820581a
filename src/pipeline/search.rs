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

use super::PipelineError;
use super::progress::Progress;
use crate::campaign::Campaign;
use crate::results::analyses::{self, AtPoint, RandomBaseline, SearchSummary, WorstPoint};
use crate::results::files::{OutputError, write_bytes_atomic};
use crate::results::parquet;
use crate::results::provenance::Provenance;
use crate::runner::{FlightOutcome, SampleResult, fly_case, fly_cases, fly_points, margin_of};
use crate::sampling::{Coordinate, SampledCase, case_at, coordinates, fixed_spec, sample_seed, unit_coordinate};
use crate::simulation::kernel::Kernel;
use crate::stats::normal_quantile;
use crate::stats::search::{SearchSettings, minimise};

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

/// What a search over a campaign flies: the controller, the coordinates, which of them are
/// searched and the categories searched one after another.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchPlan {
    pub controller: usize,
    pub coordinates: Vec<Coordinate>,
    pub continuous: Vec<usize>,
    pub categories: Vec<Category>,
}

/// The search of `controller` over `campaign`, or why it cannot run (before anything flies).
pub fn plan(campaign: &Campaign, controller: &str, settings: &SearchSettings) -> Result<SearchPlan, String> {
    let index = campaign.controller_index(controller)?;
    let coords = coordinates(campaign);
    let continuous: Vec<usize> = (0..coords.len())
        .filter(|&k| matches!(coords[k], Coordinate::Continuous(_)))
        .collect();
    if continuous.is_empty() {
        return Err(if coords.is_empty() {
            "the campaign has no random uncertainty: [uncertainty] must sample at least one parameter".into()
        } else {
            "the campaign has no continuous uncertainty to search (only categorical ones): fly each category with `quadmc run`".into()
        });
    }
    crate::stats::search::check(settings, continuous.len())?;
    // Every combination of categories with a non-zero probability.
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
                return Err(format!(
                    "the campaign's categorical uncertainties have more than {MAX_CATEGORIES} combinations, each searched on its own: fix some of them"
                ));
            }
        }
        categories = next;
    }
    let population = settings.population.unwrap_or(crate::stats::search::default_population(
        settings.method,
        continuous.len(),
    ));
    let per_category = MIN_PER_CATEGORY.max(2 * population);
    if categories.len() > 1 && settings.budget < categories.len() * per_category {
        return Err(format!(
            "--budget {}: the {} combinations of categories ({}) are searched one by one and need at least {per_category} simulations (two populations) each, a budget of at least {}",
            settings.budget,
            categories.len(),
            categories
                .iter()
                .filter_map(|c| c.label.clone())
                .collect::<Vec<_>>()
                .join(" | "),
            categories.len() * per_category
        ));
    }
    Ok(SearchPlan {
        controller: index,
        coordinates: coords,
        continuous,
        categories,
    })
}

/// One evaluated point, of the search or of the random baseline.
pub struct Point {
    pub search: &'static str,
    pub category: Option<String>,
    pub restart: Option<u32>,
    pub generation: Option<u32>,
    pub campaign_sample: Option<u64>,
    /// Standard-normal coordinates (None for categorical ones).
    pub z: Vec<Option<f64>>,
    pub u: Vec<f64>,
    pub margin: f64,
    pub case: SampledCase,
    pub flight: FlightOutcome,
}

/// What [`search`] found and wrote.
pub struct SearchOutcome {
    pub summary: SearchSummary,
    /// The search's points, then the baseline's.
    pub points: Vec<Point>,
    pub files: Vec<PathBuf>,
}

/// How a search runs besides the optimiser's settings.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    pub seed: u64,
    /// Fly the random baseline.
    pub baseline: bool,
    /// Draw the figures of the worst point's replay.
    pub plots: bool,
    pub quiet: bool,
    /// The kernel that flies each population and the baseline (every kernel gives the same bits).
    pub kernel: Kernel,
}

/// Runs the search of `plan` and writes its outputs into `out`.
pub fn search(
    campaign: &Campaign,
    plan: &SearchPlan,
    settings: &SearchSettings,
    options: RunOptions,
    out: &Path,
) -> Result<SearchOutcome, PipelineError> {
    // A folder searched before: nothing of that search may pass for this one's.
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
    let total = settings.budget * if options.baseline { 2 } else { 1 };
    let progress = Progress::counting(Some(total as u64), 1, options.quiet, "simulations");
    let mut points = Vec::with_capacity(total);
    let mut restarts = 0;
    let k = plan.categories.len();
    for (j, category) in plan.categories.iter().enumerate() {
        let share = settings.budget / k + usize::from(j < settings.budget % k);
        let s = SearchSettings {
            budget: share,
            ..*settings
        };
        let seed = crate::numerics::splitmix64(options.seed ^ crate::numerics::splitmix64(j as u64));
        let f = |zs: &[Vec<f64>]| {
            let us: Vec<Vec<f64>> = zs.iter().map(|z| point(plan, category, z)).collect();
            let flown = fly_points(campaign, plan.controller, &us, options.kernel, &|| progress.inc());
            zs.iter()
                .zip(us)
                .zip(flown)
                .map(|((z, u), (case, flight))| (margin_of(campaign, &case, &flight), (z.clone(), u, case, flight)))
                .collect()
        };
        let r = minimise(f, plan.continuous.len(), &s, seed);
        restarts += r.restarts;
        for e in r.evaluations {
            let (z, u, case, flight) = e.data;
            let mut searched = z.into_iter();
            let z = (0..u.len())
                .map(|k| {
                    plan.continuous
                        .contains(&k)
                        .then(|| searched.next().expect("a coordinate"))
                })
                .collect();
            points.push(Point {
                search: settings.method.as_str(),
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
    let searched = points.len();
    if options.baseline {
        let (us, cases): (Vec<Vec<f64>>, Vec<SampledCase>) = (0..settings.budget as u64)
            .map(|i| {
                let seed = sample_seed(options.seed, i);
                let u = crate::sampling::random_uniforms(campaign, seed);
                let mut case = case_at(campaign, &u);
                (case.index, case.seed) = (i, seed);
                (u, case)
            })
            .unzip();
        let flights = fly_cases(campaign, plan.controller, &cases, options.kernel, &|| progress.inc());
        let baseline: Vec<Point> = us
            .into_iter()
            .zip(cases)
            .zip(flights)
            .map(|((u, case), flight)| Point {
                search: "random",
                category: None,
                restart: None,
                generation: None,
                campaign_sample: Some(case.index),
                z: z_of(plan, &u),
                margin: margin_of(campaign, &case, &flight),
                u,
                case,
                flight,
            })
            .collect();
        points.extend(baseline);
    }
    progress.finish();
    let (search_points, random_points) = points.split_at(searched);
    let worst = lowest(search_points);
    let name = format!(
        "{}-worst",
        &campaign.name()[..campaign.name().len().min(crate::campaign::MAX_NAME_CHARS - 6)]
    );
    let mut files = Vec::new();
    let worst_point = match worst {
        Some(i) => {
            let p = &search_points[i];
            Some(WorstPoint {
                evaluation: i + 1,
                margin: p.margin,
                outcome: analyses::outcome_text(&p.flight),
                category: p.category.clone(),
                parameters: crate::sampling::random_values_at(campaign, &p.u),
                controllers: at_point(campaign, &p.case),
            })
        }
        None => None,
    };
    let failures = |ps: &[Point]| ps.iter().filter(|p| p.margin <= 0.0).count();
    let first = |ps: &[Point]| ps.iter().position(|p| p.margin <= 0.0).map(|i| i + 1);
    let summary = SearchSummary {
        campaign: campaign.name().to_string(),
        fingerprint: analyses::fingerprint(campaign),
        controller: campaign.controller_names()[plan.controller].clone(),
        method: settings.method.as_str().to_string(),
        budget: settings.budget,
        radius: settings.radius,
        sigma0: settings.sigma0,
        seed: options.seed,
        categories: plan.categories.iter().filter_map(|c| c.label.clone()).collect(),
        restarts,
        simulations: searched,
        failures: failures(search_points),
        first_failure: first(search_points),
        worst: worst_point,
        random: options.baseline.then(|| RandomBaseline {
            simulations: random_points.len(),
            best_margin: lowest(random_points).map(|i| random_points[i].margin),
            failures: failures(random_points),
            first_failure: first(random_points),
        }),
        kernel: options.kernel.name().to_string(),
        lanes: options.kernel.lanes(),
    };
    let path = out.join("search.parquet");
    let mut df = frame(campaign, plan, &points).map_err(|e| OutputError::polars(&path, e))?;
    let json = serde_json::to_string(&summary).map_err(|e| OutputError::format(&path, e.to_string()))?;
    let kv = vec![
        ("quadmc_campaign".to_string(), campaign.name().to_string()),
        ("quadmc_controller".to_string(), summary.controller.clone()),
        (analyses::SUMMARY_KEY.to_string(), json),
    ];
    parquet::write(&path, &mut df, &kv)?;
    files.push(path);
    let figure = out.join("convergence.png");
    crate::report::search::convergence(
        &figure,
        &summary,
        &best_so_far(search_points),
        &best_so_far(random_points),
    )?;
    files.push(figure);
    // Last, so a replay that failed its check leaves the search's results in place.
    if let Some(i) = worst {
        let (file, replay) = write_worst(campaign, plan, &search_points[i], &name, out, options.plots)?;
        files.push(file);
        files.extend(replay);
    }
    Ok(SearchOutcome { summary, points, files })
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
                outcome: analyses::outcome_text(&flight),
            }
        })
        .collect()
}

/// Writes `worst.toml` and its replay under `simulate` (`worst/`), and checks that the replay
/// gives the search's margin bit for bit.
fn write_worst(
    campaign: &Campaign,
    plan: &SearchPlan,
    p: &Point,
    name: &str,
    out: &Path,
    plots: bool,
) -> Result<(PathBuf, Vec<PathBuf>), PipelineError> {
    let spec = fixed_spec(campaign, &p.u, name);
    let controller = &campaign.controller_names()[plan.controller];
    let body = toml::to_string(&spec).map_err(|e| PipelineError::Runtime(format!("worst.toml: {e}")))?;
    let text = format!(
        "# The worst point found by `quadmc search` for controller {controller} on campaign {}: margin {:e}\n# ({}). `quadmc simulate` on this file flies it again bit for bit.\n{body}",
        campaign.name(),
        p.margin,
        analyses::outcome_text(&p.flight),
    );
    let path = out.join("worst.toml");
    let replay = Campaign::parse(&text, &path.display().to_string())
        .map_err(|e| PipelineError::Runtime(format!("the worst point's campaign does not validate: {e}")))?;
    let flights = crate::runner::traced::fly_all(&replay, replay.plant(), replay.scenario())
        .map_err(|e| PipelineError::Runtime(format!("the worst point's plant: {e}")))?;
    let replayed = flights[plan.controller].margin;
    if replayed.to_bits() != p.margin.to_bits() {
        return Err(PipelineError::Runtime(format!(
            "the replay of the worst point gives margin {replayed:e}, the search {:e}: a reproducibility defect",
            p.margin
        )));
    }
    write_bytes_atomic(&path, text.as_bytes())?;
    let provenance = Provenance::new(replay.name(), &text, replay.seed());
    let files = super::single::write_outputs(&out.join("worst"), name, &flights, &provenance, plots)?;
    Ok((path, files))
}

/// `search.parquet`: one row per evaluated point.
fn frame(campaign: &Campaign, plan: &SearchPlan, points: &[Point]) -> PolarsResult<DataFrame> {
    let c = plan.controller;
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
    let search_best = best_so_far(&points[..points.iter().take_while(|p| p.search != "random").count()]);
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
        let counter = if p.search == "random" {
            &mut n_random
        } else {
            &mut n_search
        };
        *counter += 1;
        evaluation.push(*counter);
    }
    let mut columns = vec![
        Column::new("search".into(), points.iter().map(|p| p.search).collect::<Vec<_>>()),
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
            format!("z_{}", coord.name()).into(),
            points.iter().map(|p| p.z[k]).collect::<Vec<_>>(),
        ));
        columns.push(Column::new(
            format!("u_{}", coord.name()).into(),
            points.iter().map(|p| p.u[k]).collect::<Vec<_>>(),
        ));
    }
    let mut df = DataFrame::new_infer_height(columns)?;
    df.hstack_mut(rows.columns())?;
    Ok(df)
}
