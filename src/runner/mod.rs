//! Flying a campaign's samples: every controller flies every sampled vehicle, samples in parallel
//! with rayon, results in sample order. This is the one way results are produced from a campaign:
//! `run`, `rerun` and any search over the uncertainty set call it. No files here; [`traced`] flies
//! one vehicle with full time series.

pub mod traced;

use rayon::prelude::*;

use crate::campaign::Campaign;
use crate::model::plant::Plant;
use crate::sampling::{SampledCase, draw_case};
use crate::simulation::envelope::{Envelope, EnvelopeRecorder, FlightBins};
use crate::simulation::flight::{NoRecorder, RunResult, simulate_catching};
use crate::simulation::kernel::{self, Kernel};

/// One controller's flight of one sample: its result (outcome and metrics) and, when it
/// panicked or could not fly, why.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// `Outcome::Invalid` (metrics unknown) when the sampled parameters do not describe a
    /// physical vehicle, e.g. an inertia about the CoG that is not positive definite.
    pub result: RunResult,
    /// The panic's message, or why the vehicle is invalid.
    pub message: Option<String>,
}

impl Flight {
    fn flown((result, panic): (RunResult, Option<String>)) -> Self {
        Flight { result, message: panic }
    }

    fn invalid(why: String) -> Self {
        Flight {
            result: RunResult::invalid(),
            message: Some(why),
        }
    }
}

/// A sample and every controller's flight of it.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleResult {
    pub case: SampledCase,
    pub flights: Vec<Flight>,
    /// Each flight's tracking errors on the envelope grid (None when nothing was flown).
    pub bins: Vec<Option<Box<FlightBins>>>,
}

/// The case at point `u` of the campaign's unit cube and controller `controller`'s flight of it:
/// what a search or a rare-event estimate evaluates.
pub fn fly_point(campaign: &Campaign, controller: usize, u: &[f64]) -> (SampledCase, Flight) {
    let case = crate::sampling::case_at(campaign, u);
    let flight = fly_case(campaign, controller, &case);
    (case, flight)
}

/// Controller `controller`'s flight of a case.
pub fn fly_case(campaign: &Campaign, controller: usize, case: &SampledCase) -> Flight {
    match Plant::new(case.plant) {
        Ok(plant) => {
            let flown = simulate_catching(
                &plant,
                campaign.mixer(),
                &campaign.controllers()[controller].built,
                &case.scenario,
                &mut crate::simulation::flight::NoRecorder,
            );
            Flight::flown(flown)
        }
        Err(e) => Flight::invalid(format!("sampled plant: {e}")),
    }
}

/// Controller `controller`'s flights of `cases`, in their order, flown in parallel (on the current
/// rayon pool) with `kernel`: each the same bits as [`fly_case`] gives, whatever the batching.
/// What a search's population or a rare-event estimate's level evaluates at once; `progress` is
/// called once per flight, as its batch ends.
pub fn fly_cases(
    campaign: &Campaign,
    controller: usize,
    cases: &[SampledCase],
    kernel: Kernel,
    progress: &(dyn Fn() + Sync),
) -> Vec<Flight> {
    if kernel == Kernel::Scalar {
        return cases
            .par_iter()
            .map(|c| {
                let f = fly_case(campaign, controller, c);
                progress();
                f
            })
            .collect();
    }
    cases
        .par_chunks(batch_size(cases.len(), kernel.lanes(), rayon::current_num_threads()))
        .flat_map_iter(|chunk| {
            let plants: Vec<Result<Plant, String>> = chunk
                .iter()
                .map(|c| Plant::new(c.plant).map_err(|e| format!("sampled plant: {e}")))
                .collect();
            let runs: Vec<(&Plant, &crate::model::scenario::Scenario)> = plants
                .iter()
                .zip(chunk)
                .filter_map(|(p, c)| Some((p.as_ref().ok()?, &c.scenario)))
                .collect();
            let built = &campaign.controllers()[controller].built;
            let mut flown = kernel::fly_runs(kernel, campaign.mixer(), built, &runs, |_| NoRecorder).into_iter();
            plants
                .into_iter()
                .map(|p| match p {
                    // fly_runs returns one result per run, in order.
                    Ok(_) => Flight::flown(flown.next().expect("a flight per valid plant").0),
                    Err(e) => Flight::invalid(e),
                })
                .inspect(|_| progress())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The cases at `points` of the campaign's unit cube and controller `controller`'s flights of
/// them ([`fly_cases`], which calls `progress`).
pub fn fly_points(
    campaign: &Campaign,
    controller: usize,
    points: &[Vec<f64>],
    kernel: Kernel,
    progress: &(dyn Fn() + Sync),
) -> Vec<(SampledCase, Flight)> {
    let cases: Vec<SampledCase> = points.iter().map(|u| crate::sampling::case_at(campaign, u)).collect();
    let flights = fly_cases(campaign, controller, &cases, kernel, progress);
    cases.into_iter().zip(flights).collect()
}

/// Runs per batch when `n` runs are split among `threads`: every thread gets work, each batch a
/// whole number of lanes (so no lane idles that a smaller split would have filled), and at most
/// [`BATCH`] runs.
fn batch_size(n: usize, lanes: usize, threads: usize) -> usize {
    let per_thread = n.div_ceil(threads.max(1)).max(1);
    (per_thread.div_ceil(lanes) * lanes).min(BATCH as usize)
}

/// The robustness margin (`simulation::margin`) of a flight of `case`. NaN when the case is not
/// a physical vehicle or the flight panicked (neither counts as the controller failing).
pub fn margin_of(campaign: &Campaign, case: &SampledCase, flight: &Flight) -> f64 {
    crate::simulation::margin::margin(&flight.result, campaign.requirement(), &case.scenario)
}

/// The margin of controller `controller` on the case at point `u` of the campaign's unit cube.
pub fn margin_at(campaign: &Campaign, controller: usize, u: &[f64]) -> f64 {
    let (case, flight) = fly_point(campaign, controller, u);
    margin_of(campaign, &case, &flight)
}

/// The margins of controller `controller` at `points` of the campaign's unit cube, flown with
/// `kernel`: each the bits [`margin_at`] gives.
pub fn margins_at(
    campaign: &Campaign,
    controller: usize,
    points: &[Vec<f64>],
    kernel: Kernel,
    progress: &(dyn Fn() + Sync),
) -> Vec<f64> {
    fly_points(campaign, controller, points, kernel, progress)
        .iter()
        .map(|(case, flight)| margin_of(campaign, case, flight))
        .collect()
}

/// Draws sample `index` and flies it under every controller.
pub fn fly_sample(campaign: &Campaign, index: u64) -> SampleResult {
    let case = draw_case(campaign, index);
    let n = campaign.controllers().len();
    let (flights, bins) = match Plant::new(case.plant) {
        Ok(plant) => campaign
            .controllers()
            .iter()
            .map(|ctrl| {
                let mut rec = EnvelopeRecorder::new(&case.scenario);
                let flown = simulate_catching(&plant, campaign.mixer(), &ctrl.built, &case.scenario, &mut rec);
                (Flight::flown(flown), Some(Box::new(rec.flight)))
            })
            .unzip(),
        Err(e) => (vec![Flight::invalid(format!("sampled plant: {e}")); n], vec![None; n]),
    };
    SampleResult { case, flights, bins }
}

/// Samples a thread flies together with the batched kernel (each controller's runs of them fill
/// the lanes in turn): enough that lanes seldom idle as the last runs end, few enough that the
/// threads share the work evenly.
const BATCH: u64 = 64;

/// Flies samples `range` in parallel (on the current rayon pool) with `kernel` and returns them
/// in index order; `progress` is called once per finished sample.
pub fn fly_samples(
    campaign: &Campaign,
    range: std::ops::Range<u64>,
    kernel: Kernel,
    progress: &(dyn Fn() + Sync),
) -> Vec<SampleResult> {
    if kernel == Kernel::Scalar {
        return range
            .into_par_iter()
            .map(|i| {
                let r = fly_sample(campaign, i);
                progress();
                r
            })
            .collect();
    }
    let starts: Vec<u64> = range.clone().step_by(BATCH as usize).collect();
    starts
        .into_par_iter()
        .flat_map_iter(|start| {
            let results = fly_batch(campaign, start..(start + BATCH).min(range.end), kernel);
            results.iter().for_each(|_| progress());
            results
        })
        .collect()
}

/// Samples `range` flown by the batched `kernel`: the same results as [`fly_sample`] gives for
/// each.
fn fly_batch(campaign: &Campaign, range: std::ops::Range<u64>, kernel: Kernel) -> Vec<SampleResult> {
    let cases: Vec<SampledCase> = range.map(|i| draw_case(campaign, i)).collect();
    let plants: Vec<Result<Plant, String>> = cases
        .iter()
        .map(|c| Plant::new(c.plant).map_err(|e| format!("sampled plant: {e}")))
        .collect();
    let valid: Vec<usize> = (0..cases.len()).filter(|&j| plants[j].is_ok()).collect();
    let runs: Vec<(&Plant, &crate::model::scenario::Scenario)> = valid
        .iter()
        .filter_map(|&j| Some((plants[j].as_ref().ok()?, &cases[j].scenario)))
        .collect();
    let n = campaign.controllers().len();
    let mut flights: Vec<Vec<Flight>> = (0..cases.len()).map(|_| Vec::with_capacity(n)).collect();
    let mut bins: Vec<Vec<Option<Box<FlightBins>>>> = (0..cases.len()).map(|_| Vec::with_capacity(n)).collect();
    for ctrl in campaign.controllers() {
        let flown = kernel::fly_runs(kernel, campaign.mixer(), &ctrl.built, &runs, |j| {
            EnvelopeRecorder::new(runs[j].1)
        });
        for (&j, (result, rec)) in valid.iter().zip(flown) {
            flights[j].push(Flight::flown(result));
            bins[j].push(Some(Box::new(rec.flight)));
        }
    }
    cases
        .into_iter()
        .zip(plants)
        .zip(flights.into_iter().zip(bins))
        .map(|((case, plant), (flights, bins))| match plant {
            Ok(_) => SampleResult { case, flights, bins },
            Err(e) => SampleResult {
                case,
                flights: vec![Flight::invalid(e); n],
                bins: vec![None; n],
            },
        })
        .collect()
}

/// The envelopes of a set of samples, one per controller.
pub fn envelopes(results: &[SampleResult], n_controllers: usize) -> Vec<Envelope> {
    let mut envs = vec![Envelope::default(); n_controllers];
    for r in results {
        for (env, bins) in envs.iter_mut().zip(&r.bins) {
            if let Some(b) = bins {
                env.add(b);
            }
        }
    }
    envs
}
