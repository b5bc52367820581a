//! The probability that a controller fails (margin <= 0) over a campaign's uncertainty, by subset
//! simulation or by cross-entropy importance sampling in standard-normal space
//! (docs/analysis.md): a point z maps to the unit cube by u = Phi(z), coordinate by coordinate,
//! and u to a vehicle and scenario through each distribution's quantile function
//! (`sampling::case_at`), so bounded distributions stay inside their support and the choice of
//! failing motors is a coordinate like the others (piecewise constant in it). Writes
//! `estimate.parquet`: every sample of every level (and of importance sampling's final stage).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use polars::prelude::*;

use super::folders::Destination;
use super::input::Input;
use super::{PipelineError, Study};
use crate::campaign::Campaign;
use crate::results::analyses::EstimateSummary;
use crate::results::files::OutputError;
use crate::results::parquet;
use crate::results::provenance::Provenance;
use crate::sampling::unit_coordinate;
use crate::simulation::kernel::Kernel;
use crate::stats::importance::{ImportanceResult, ImportanceSettings, importance_sampling};
use crate::stats::subset::{SubsetResult, SubsetSettings, subset_simulation};

/// Which estimator, with its settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Estimator {
    Subset(SubsetSettings),
    Importance(ImportanceSettings),
}

impl Estimator {
    fn check(&self, dim: usize) -> Result<(), crate::stats::SettingError> {
        match self {
            Estimator::Subset(s) => crate::stats::subset::check(s),
            Estimator::Importance(s) => crate::stats::importance::check(s, dim),
        }
    }
}

/// The points of one call of g and their margins.
type Level = (Vec<Vec<f64>>, Vec<f64>);

/// One evaluated point of `estimate.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// 0-based level; importance sampling's final stage is one more.
    pub level: u32,
    /// Whether the point is of importance sampling's final stage (the estimate's points).
    pub final_stage: bool,
    pub threshold: f64,
    pub z: Vec<f64>,
    pub margin: f64,
    /// phi / h of a final-stage point (importance sampling), none otherwise.
    pub weight: Option<f64>,
}

/// The unit-cube point of a standard-normal one.
pub fn to_unit_cube(z: &[f64]) -> Vec<f64> {
    z.iter().map(|&z| unit_coordinate(z)).collect()
}

/// How an estimate runs besides the estimator's settings.
#[derive(Debug, Clone)]
pub struct EstimateOptions {
    /// The controller whose failure probability is estimated.
    pub controller: String,
    /// Seed of the chains.
    pub seed: u64,
    /// The kernel that flies each level (every kernel gives the same bits).
    pub kernel: Kernel,
    pub threads: usize,
    /// No spinner on stderr.
    pub quiet: bool,
    /// Write into a non-empty folder quadmc did not write before.
    pub force: bool,
}

/// An estimate ready to run: every setting checked.
pub struct EstimatePlan {
    pub campaign: Campaign,
    pub controller: usize,
    pub estimator: Estimator,
    pub options: EstimateOptions,
    pub folder: PathBuf,
    /// The campaign folder whose report the estimate joins, when it was written into it.
    pub campaign_report: Option<PathBuf>,
    /// Of the campaign file read: `estimate.parquet` carries it like every other output.
    pub provenance: Provenance,
}

/// What an estimate found.
pub struct EstimateOutcome {
    pub rows: Vec<Row>,
    pub summary: EstimateSummary,
}

/// The estimate of `options.controller`'s failure probability over `input`'s campaign, or why it
/// cannot run (before anything flies).
pub fn plan(
    input: Input,
    estimator: Estimator,
    options: EstimateOptions,
    destination: &Destination,
) -> Result<EstimatePlan, PipelineError> {
    let (campaign, provenance) = (input.campaign, input.provenance);
    let controller = campaign
        .controller_index(&options.controller)
        .map_err(|allowed| PipelineError::setting("controller", &options.controller, allowed))?;
    if campaign.uncertainty().dimensions() == 0 {
        return Err(PipelineError::Input(
            "the campaign has no random uncertainty: [uncertainty] must sample at least one parameter".into(),
        ));
    }
    estimator.check(campaign.uncertainty().dimensions())?;
    let subfolder = super::folders::study_subfolder("estimate", &options.controller);
    Ok(EstimatePlan {
        folder: destination.study_checked(&campaign, &subfolder, options.force)?,
        campaign_report: destination.campaign_report(&campaign),
        campaign,
        controller,
        estimator,
        options,
        provenance,
    })
}

impl Study for EstimatePlan {
    type Outcome = EstimateOutcome;

    fn folder(&self) -> &Path {
        &self.folder
    }

    fn threads(&self) -> usize {
        self.options.threads
    }

    /// Flies each level's points with the plan's kernel; a spinner (or log lines) count the
    /// simulations unless quiet.
    fn execute(&self) -> Result<EstimateOutcome, PipelineError> {
        let (campaign, index) = (&self.campaign, self.controller);
        let o = &self.options;
        let dims = campaign.uncertainty().dimensions();
        let progress = super::progress::Progress::counting(None, 1, o.quiet, "simulations");
        // Importance sampling's calls of g are its levels (the last, its final stage): kept for
        // estimate.parquet (subset simulation keeps its own levels).
        let calls: Mutex<Vec<Level>> = Mutex::new(Vec::new());
        let g = |zs: &[Vec<f64>]| {
            let us: Vec<Vec<f64>> = zs.iter().map(|z| to_unit_cube(z)).collect();
            let margins = crate::runner::margins_at(campaign, index, &us, o.kernel, &|| progress.inc());
            if matches!(self.estimator, Estimator::Importance(_)) {
                calls
                    .lock()
                    .expect("no panic holds it")
                    .push((zs.to_vec(), margins.clone()));
            }
            margins
        };
        let outcome = match &self.estimator {
            Estimator::Subset(settings) => {
                let result = subset_simulation(g, dims, settings, o.seed).map_err(PipelineError::Input);
                progress.finish();
                let result = result?;
                EstimateOutcome {
                    summary: self.subset_summary(settings, &result),
                    rows: subset_rows(&result),
                }
            }
            Estimator::Importance(settings) => {
                let result = importance_sampling(g, dims, settings, &[], o.seed).map_err(PipelineError::Input);
                progress.finish();
                let result = result?;
                let calls = calls.into_inner().expect("no panic holds it");
                EstimateOutcome {
                    summary: self.importance_summary(settings, &result),
                    rows: importance_rows(&result, calls),
                }
            }
        };
        Ok(outcome)
    }

    /// `estimate.parquet`, and the campaign's report updated when the estimate went into its
    /// folder.
    fn write(&self, outcome: &EstimateOutcome) -> Result<Vec<PathBuf>, PipelineError> {
        let (campaign, summary) = (&self.campaign, &outcome.summary);
        let path = self.folder.join("estimate.parquet");
        let mut df = levels_frame(campaign, &outcome.rows).map_err(|e| OutputError::polars(&path, e))?;
        let json = serde_json::to_string(summary).map_err(|e| OutputError::format(&path, e.to_string()))?;
        let mut kv = self.provenance.key_values();
        kv.extend([
            (crate::results::analyses::SUMMARY_KEY.to_string(), json),
            ("quadmc_campaign".to_string(), campaign.name().to_string()),
            ("quadmc_controller".to_string(), summary.controller.clone()),
            ("quadmc_estimate".to_string(), format!("{:e}", summary.probability)),
            ("quadmc_seed".to_string(), summary.seed.to_string()),
        ]);
        parquet::write(&path, &mut df, &kv)?;
        let mut files = vec![path];
        if let Some(dir) = &self.campaign_report {
            files.extend(super::folders::add_to_report(dir, campaign)?);
        }
        Ok(files)
    }
}

impl EstimatePlan {
    /// The fields every estimate's summary shares.
    fn summary_base(&self, method: &str) -> EstimateSummary {
        let campaign = &self.campaign;
        EstimateSummary {
            campaign: campaign.name().to_string(),
            fingerprint: crate::results::analyses::fingerprint(campaign),
            controller: campaign.controller_names()[self.controller].clone(),
            method: method.to_string(),
            probability: f64::NAN,
            interval_low: f64::NAN,
            interval_high: f64::NAN,
            confidence: 0.0,
            cov: f64::NAN,
            cov_upper: f64::NAN,
            levels: 0,
            samples_per_level: 0,
            p0: 0.0,
            simulations: 0,
            converged: false,
            claim: "estimate".into(),
            upper_bound: None,
            bound_draws: 0,
            bound_failures: 0,
            stalled: false,
            cov_interval: None,
            final_samples: None,
            final_failures: None,
            ess: None,
            weight_cov: None,
            seed: self.options.seed,
            kernel: self.options.kernel.name().to_string(),
            lanes: self.options.kernel.lanes(),
        }
    }

    fn subset_summary(&self, settings: &SubsetSettings, r: &SubsetResult) -> EstimateSummary {
        let method = if r.levels.len() == 1 {
            "plain Monte Carlo (the first level decided)"
        } else {
            "subset simulation"
        };
        EstimateSummary {
            probability: r.probability,
            interval_low: r.interval.0,
            interval_high: r.interval.1,
            confidence: settings.confidence,
            cov: r.cov,
            cov_upper: r.cov_upper,
            cov_interval: Some(r.cov_interval).filter(|_| r.upper_bound.is_none()),
            levels: r.levels.len(),
            samples_per_level: settings.n,
            p0: settings.p0,
            simulations: r.evaluations as usize,
            converged: r.converged,
            stalled: r.stalled,
            claim: if r.upper_bound.is_some() {
                "upper_bound"
            } else {
                "estimate"
            }
            .into(),
            upper_bound: r.upper_bound,
            bound_draws: settings.n,
            ..self.summary_base(method)
        }
    }

    fn importance_summary(&self, settings: &ImportanceSettings, r: &ImportanceResult) -> EstimateSummary {
        // No final point failed: the weights bound nothing, but level 0 is N(0, I), n independent
        // draws of the campaign's own distribution, whose failures give a one-sided bound.
        let upper_bound = (r.failures == 0)
            .then_some(r.level0_failures)
            .flatten()
            .map(|k| crate::stats::clopper_pearson_upper(k, settings.n as u64, settings.confidence));
        let none = r.failures == 0;
        let claim = match upper_bound {
            Some(_) => "upper_bound",
            None if none => "not_estimated",
            None => "estimate",
        };
        EstimateSummary {
            probability: if none { f64::NAN } else { r.probability },
            interval_low: if none { f64::NAN } else { r.interval.0 },
            interval_high: if none { f64::NAN } else { r.interval.1 },
            confidence: settings.confidence,
            cov: r.cov,
            cov_upper: r.cov,
            cov_interval: Some(r.cov).filter(|c| c.is_finite()),
            levels: r.levels.len(),
            samples_per_level: settings.n,
            p0: settings.rho,
            simulations: r.evaluations as usize,
            converged: r.converged,
            // Stopped early with points below every threshold: not an all-NaN level.
            stalled: !r.converged
                && r.levels.len() < settings.max_levels
                && r.levels.last().is_some_and(|l| l.samples > 0),
            bound_failures: r.level0_failures.unwrap_or(0) as usize,
            claim: claim.into(),
            upper_bound,
            bound_draws: settings.n,
            final_samples: Some(settings.n_final),
            final_failures: Some(r.failures as usize),
            ess: Some(r.ess),
            weight_cov: Some(r.weight_cov).filter(|c| c.is_finite()),
            ..self.summary_base("importance sampling (cross-entropy, Gaussian mixture)")
        }
    }
}

/// Subset simulation's rows: every sample of every level.
fn subset_rows(r: &SubsetResult) -> Vec<Row> {
    r.levels
        .iter()
        .enumerate()
        .flat_map(|(j, l)| {
            l.samples.iter().map(move |(z, g)| Row {
                level: j as u32,
                final_stage: false,
                threshold: l.threshold,
                z: z.clone(),
                margin: *g,
                weight: None,
            })
        })
        .collect()
}

/// Importance sampling's rows: each call of g was a level, the last one the final stage, whose
/// points carry their weights phi / h.
fn importance_rows(r: &ImportanceResult, calls: Vec<Level>) -> Vec<Row> {
    let last = calls.len().saturating_sub(1);
    calls
        .into_iter()
        .enumerate()
        .flat_map(|(j, (zs, gs))| {
            let threshold = r.levels.get(j).map_or(0.0, |l| l.threshold);
            zs.into_iter().zip(gs).enumerate().map(move |(i, (z, g))| Row {
                level: j as u32,
                final_stage: j == last,
                threshold,
                z,
                margin: g,
                weight: (j == last).then(|| r.final_weights[i]),
            })
        })
        .collect()
}

/// One row per evaluated point: level, whether it is of the final stage, the level's threshold,
/// the margin, the weight (final stage only), the point (standard-normal `z_<key>` and unit-cube
/// `u_<key>` per dimension of the campaign, `.` written `_`) and the values the vehicle flew, in
/// the columns of `samples.parquet`.
fn levels_frame(campaign: &Campaign, rows: &[Row]) -> PolarsResult<DataFrame> {
    let coordinates = crate::sampling::coordinates(campaign);
    let mut z: Vec<Vec<f64>> = vec![Vec::new(); coordinates.len()];
    let mut cases = Vec::with_capacity(rows.len());
    for row in rows {
        for (k, v) in row.z.iter().enumerate() {
            z[k].push(*v);
        }
        let u: Vec<f64> = row.z.iter().map(|&v| unit_coordinate(v)).collect();
        cases.push(crate::sampling::case_at(campaign, &u));
    }
    let mut columns = vec![
        Column::new("level".into(), rows.iter().map(|r| r.level).collect::<Vec<_>>()),
        Column::new(
            "final_stage".into(),
            rows.iter().map(|r| r.final_stage).collect::<Vec<_>>(),
        ),
        Column::new("threshold".into(), rows.iter().map(|r| r.threshold).collect::<Vec<_>>()),
        Column::new(
            "margin".into(),
            rows.iter()
                .map(|r| Some(r.margin).filter(|g| !g.is_nan()))
                .collect::<Vec<_>>(),
        ),
        Column::new("weight".into(), rows.iter().map(|r| r.weight).collect::<Vec<_>>()),
    ];
    for (coord, zk) in coordinates.iter().zip(z) {
        let u: Vec<f64> = zk.iter().map(|&v| unit_coordinate(v)).collect();
        columns.push(Column::new(format!("z_{}", coord.column()).into(), zk));
        columns.push(Column::new(format!("u_{}", coord.column()).into(), u));
    }
    let mut df = DataFrame::new_infer_height(columns)?;
    df.hstack_mut(crate::results::samples::parameter_frame(&cases)?.columns())?;
    Ok(df)
}
