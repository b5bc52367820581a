//! Where studies write: a campaign's folder under the reports root, the subfolder of a study of
//! one controller (`search-<controller>/`, `estimate-<controller>/`) or of one vehicle
//! (`simulate/`, `rerun/sample-N/`), or exactly the folder asked for; and adding a search or an
//! estimate to the report of the campaign folder it was written into.

use std::path::{Path, PathBuf};

use crate::campaign::Campaign;
use crate::results::files::OutputError;
use crate::results::lock::FolderLock;

/// Where a study's outputs go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Destination {
    /// Under a reports root: `<root>/<campaign name>/...`.
    Reports(PathBuf),
    /// Exactly this folder.
    Exactly(PathBuf),
}

impl Destination {
    /// `--out` when given, else the reports root.
    pub fn new(reports: &Path, out: Option<&Path>) -> Self {
        match out {
            Some(out) => Destination::Exactly(out.to_path_buf()),
            None => Destination::Reports(reports.to_path_buf()),
        }
    }

    /// The folder of a whole campaign (`run`, `merge`).
    pub fn campaign(&self, campaign: &Campaign) -> PathBuf {
        match self {
            Destination::Reports(root) => root.join(campaign.name()),
            Destination::Exactly(dir) => dir.clone(),
        }
    }

    /// The folder of a study inside the campaign's folder: `subfolder` is a relative path.
    pub fn study(&self, campaign: &Campaign, subfolder: &str) -> PathBuf {
        match self {
            Destination::Reports(root) => root.join(campaign.name()).join(subfolder),
            Destination::Exactly(dir) => dir.clone(),
        }
    }

    /// The campaign folder whose report a study written here joins (none when the study went to
    /// a folder of its own).
    pub fn campaign_report(&self, campaign: &Campaign) -> Option<PathBuf> {
        match self {
            Destination::Reports(root) => Some(root.join(campaign.name())),
            Destination::Exactly(_) => None,
        }
    }
}

/// The subfolder of a study of one controller: `search-mrac`, with every character a folder name
/// cannot safely hold replaced.
pub fn study_subfolder(study: &str, controller: &str) -> String {
    format!("{study}-{}", crate::report::campaign_figures::file_safe(controller))
}

/// Rewrites a finished campaign folder's `index.html` so it shows the searches and estimates in
/// its subfolders; returns it, or None when the folder has no report, holds another model than
/// `campaign` (e.g. the study ran with overrides), or another quadmc is writing it.
pub fn add_to_report(dir: &Path, campaign: &Campaign) -> Result<Option<PathBuf>, OutputError> {
    if !(dir.join("index.html").is_file() && dir.join("plots").join("figures.json").is_file()) {
        return Ok(None);
    }
    let fingerprint = crate::results::analyses::fingerprint;
    let theirs = match super::input::Input::from_folder(dir) {
        Ok(input) => fingerprint(&input.campaign),
        Err(e) => {
            log::warn!(
                "{}: its campaign.toml cannot be read, so the report was not updated: {e}",
                dir.display()
            );
            return Ok(None);
        }
    };
    if theirs != fingerprint(campaign) {
        log::warn!(
            "{} holds a report of another model of the campaign (different parameters or overrides): not added to it",
            dir.display()
        );
        return Ok(None);
    }
    let Ok(_lock) = FolderLock::acquire(dir) else {
        log::warn!("{} is in use: its report was not updated", dir.display());
        return Ok(None);
    };
    let checks = super::checks::read_report(dir);
    crate::report::rebuild_html(dir, checks.as_ref()).map(Some)
}
