//! The probability that a controller fails (margin <= 0) over a campaign's uncertainty, by subset
//! simulation in standard-normal space (docs/analysis.md): a point z maps to the unit cube by
//! u = Phi(z), coordinate by coordinate, and u to a vehicle and scenario through each
//! distribution's quantile function (`sampling::case_at`), so bounded distributions stay inside
//! their support and the choice of failing motors is a coordinate like the others (piecewise
//! constant in it). Writes `estimate.parquet`: every sample of every level.

use std::path::{Path, PathBuf};

use polars::prelude::*;

use super::PipelineError;
use crate::campaign::Campaign;
use crate::results::analyses::EstimateSummary;
use crate::results::files::OutputError;
use crate::results::parquet;
use crate::sampling::unit_coordinate;
use crate::simulation::kernel::Kernel;
use crate::stats::subset::{SubsetResult, SubsetSettings, subset_simulation};

/// The unit-cube point of a standard-normal one.
pub fn to_unit_cube(z: &[f64]) -> Vec<f64> {
    z.iter().map(|&z| unit_coordinate(z)).collect()
}

/// Why a campaign cannot be estimated, before anything flies.
pub fn check(campaign: &Campaign, controller: &str, settings: &SubsetSettings) -> Result<usize, String> {
    let index = campaign.controller_index(controller)?;
    if campaign.uncertainty().dimensions() == 0 {
        return Err("the campaign has no random uncertainty: [uncertainty] must sample at least one parameter".into());
    }
    crate::stats::subset::check(settings)?;
    Ok(index)
}

/// Runs the estimate for controller `index`, flying each level's points with `kernel` (every
/// kernel gives the same bits), and writes `<out>/estimate.parquet`; a spinner (or log lines)
/// count the simulations unless `quiet`.
pub fn estimate(
    campaign: &Campaign,
    index: usize,
    settings: &SubsetSettings,
    seed: u64,
    kernel: Kernel,
    out: &Path,
    quiet: bool,
) -> Result<(SubsetResult, EstimateSummary, PathBuf), PipelineError> {
    let dims = campaign.uncertainty().dimensions();
    let progress = super::progress::Progress::counting(None, 1, quiet, "simulations");
    let g = |zs: &[Vec<f64>]| {
        let us: Vec<Vec<f64>> = zs.iter().map(|z| to_unit_cube(z)).collect();
        crate::runner::margins_at(campaign, index, &us, kernel, &|| progress.inc())
    };
    let result = subset_simulation(g, dims, settings, seed).map_err(PipelineError::Input);
    progress.finish();
    let result = result?;
    let path = out.join("estimate.parquet");
    let mut df = levels_frame(campaign, &result).map_err(|e| OutputError::polars(&path, e))?;
    let summary = EstimateSummary {
        campaign: campaign.name().to_string(),
        fingerprint: crate::results::analyses::fingerprint(campaign),
        controller: campaign.controller_names()[index].clone(),
        method: if result.levels.len() == 1 {
            "plain Monte Carlo (the first level decided)".into()
        } else {
            "subset simulation".into()
        },
        probability: result.probability,
        interval_low: result.interval.0,
        interval_high: result.interval.1,
        confidence: settings.confidence,
        cov: result.cov,
        cov_upper: result.cov_upper,
        levels: result.levels.len(),
        samples_per_level: settings.n,
        p0: settings.p0,
        simulations: result.evaluations as usize,
        converged: result.converged,
        seed,
        kernel: kernel.name().to_string(),
        lanes: kernel.lanes(),
    };
    let json = serde_json::to_string(&summary).map_err(|e| OutputError::format(&path, e.to_string()))?;
    let kv = vec![
        (crate::results::analyses::SUMMARY_KEY.to_string(), json),
        ("quadmc_campaign".to_string(), campaign.name().to_string()),
        (
            "quadmc_controller".to_string(),
            campaign.controller_names()[index].clone(),
        ),
        ("quadmc_estimate".to_string(), format!("{:e}", result.probability)),
        ("quadmc_seed".to_string(), seed.to_string()),
    ];
    parquet::write(&path, &mut df, &kv)?;
    Ok((result, summary, path))
}

/// One row per sample of every level: level, its threshold, the sample's margin, and its point
/// (standard-normal `z_k` and unit-cube `u_k`, one pair per dimension of the campaign).
fn levels_frame(campaign: &Campaign, r: &SubsetResult) -> PolarsResult<DataFrame> {
    let dims = campaign.uncertainty().dimensions();
    let mut level = Vec::new();
    let mut threshold = Vec::new();
    let mut margin = Vec::new();
    let mut z: Vec<Vec<f64>> = vec![Vec::new(); dims];
    for (j, l) in r.levels.iter().enumerate() {
        for (point, g) in &l.samples {
            level.push(j as u32);
            threshold.push(l.threshold);
            margin.push(Some(*g).filter(|g| !g.is_nan()));
            for (k, v) in point.iter().enumerate() {
                z[k].push(*v);
            }
        }
    }
    let mut columns = vec![
        Column::new("level".into(), level),
        Column::new("threshold".into(), threshold),
        Column::new("margin".into(), margin),
    ];
    for (k, zk) in z.into_iter().enumerate() {
        let u: Vec<f64> = zk.iter().map(|&v| unit_coordinate(v)).collect();
        columns.push(Column::new(format!("z_{k}").into(), zk));
        columns.push(Column::new(format!("u_{k}").into(), u));
    }
    DataFrame::new_infer_height(columns)
}
