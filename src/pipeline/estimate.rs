//! The probability that a controller fails (margin <= 0) over a campaign's uncertainty, by subset
//! simulation in standard-normal space (docs/analysis.md): a point z maps to the unit cube by
//! u = Phi(z), coordinate by coordinate, and u to a vehicle and scenario through each
//! distribution's quantile function (`sampling::case_at`), so bounded distributions stay inside
//! their support and the choice of failing motors is a coordinate like the others (piecewise
//! constant in it). Writes `estimate.parquet`: every sample of every level.

use std::path::{Path, PathBuf};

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
use crate::stats::subset::{SubsetResult, SubsetSettings, subset_simulation};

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
    pub settings: SubsetSettings,
    pub options: EstimateOptions,
    pub folder: PathBuf,
    /// The campaign folder whose report the estimate joins, when it was written into it.
    pub campaign_report: Option<PathBuf>,
    /// Of the campaign file read: `estimate.parquet` carries it like every other output.
    pub provenance: Provenance,
}

/// What an estimate found.
pub struct EstimateOutcome {
    pub result: SubsetResult,
    pub summary: EstimateSummary,
}

/// The estimate of `options.controller`'s failure probability over `input`'s campaign, or why it
/// cannot run (before anything flies).
pub fn plan(
    input: Input,
    settings: SubsetSettings,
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
    crate::stats::subset::check(&settings)?;
    let subfolder = super::folders::study_subfolder("estimate", &options.controller);
    Ok(EstimatePlan {
        folder: destination.study_checked(&campaign, &subfolder, options.force)?,
        campaign_report: destination.campaign_report(&campaign),
        campaign,
        controller,
        settings,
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
        let (campaign, index, settings) = (&self.campaign, self.controller, &self.settings);
        let o = &self.options;
        let dims = campaign.uncertainty().dimensions();
        let progress = super::progress::Progress::counting(None, 1, o.quiet, "simulations");
        let g = |zs: &[Vec<f64>]| {
            let us: Vec<Vec<f64>> = zs.iter().map(|z| to_unit_cube(z)).collect();
            crate::runner::margins_at(campaign, index, &us, o.kernel, &|| progress.inc())
        };
        let result = subset_simulation(g, dims, settings, o.seed).map_err(PipelineError::Input);
        progress.finish();
        let result = result?;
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
            seed: o.seed,
            kernel: o.kernel.name().to_string(),
            lanes: o.kernel.lanes(),
        };
        Ok(EstimateOutcome { result, summary })
    }

    /// `estimate.parquet`, and the campaign's report updated when the estimate went into its
    /// folder.
    fn write(&self, outcome: &EstimateOutcome) -> Result<Vec<PathBuf>, PipelineError> {
        let (campaign, summary) = (&self.campaign, &outcome.summary);
        let path = self.folder.join("estimate.parquet");
        let mut df = levels_frame(campaign, &outcome.result).map_err(|e| OutputError::polars(&path, e))?;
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

/// One row per sample of every level: level, its threshold, the sample's margin, its point
/// (standard-normal `z_<key>` and unit-cube `u_<key>` per dimension of the campaign, `.` written
/// `_`) and the values the vehicle flew, in the columns of `samples.parquet`.
fn levels_frame(campaign: &Campaign, r: &SubsetResult) -> PolarsResult<DataFrame> {
    let coordinates = crate::sampling::coordinates(campaign);
    let mut level = Vec::new();
    let mut threshold = Vec::new();
    let mut margin = Vec::new();
    let mut z: Vec<Vec<f64>> = vec![Vec::new(); coordinates.len()];
    let mut cases = Vec::new();
    for (j, l) in r.levels.iter().enumerate() {
        for (point, g) in &l.samples {
            level.push(j as u32);
            threshold.push(l.threshold);
            margin.push(Some(*g).filter(|g| !g.is_nan()));
            for (k, v) in point.iter().enumerate() {
                z[k].push(*v);
            }
            let u: Vec<f64> = point.iter().map(|&v| unit_coordinate(v)).collect();
            cases.push(crate::sampling::case_at(campaign, &u));
        }
    }
    let mut columns = vec![
        Column::new("level".into(), level),
        Column::new("threshold".into(), threshold),
        Column::new("margin".into(), margin),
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
