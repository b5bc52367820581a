//! Where studies write: a campaign's folder under the reports root, the subfolder of a study of
//! one controller (`search-<controller>/`, `estimate-<controller>/`) or of one vehicle
//! (`simulate/`, `rerun/sample-N/`), or exactly the folder asked for; and adding a search or an
//! estimate to the report of the campaign folder it was written into.

use std::path::{Path, PathBuf};

use super::PipelineError;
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

    /// The campaign's folder, checked to be one quadmc may write ([`may_write`]).
    pub fn campaign_checked(&self, campaign: &Campaign, force: bool) -> Result<PathBuf, PipelineError> {
        let dir = self.campaign(campaign);
        may_write(&dir, force)?;
        Ok(dir)
    }

    /// A study's folder, checked to be one quadmc may write ([`may_write`]).
    pub fn study_checked(&self, campaign: &Campaign, subfolder: &str, force: bool) -> Result<PathBuf, PipelineError> {
        let dir = self.study(campaign, subfolder);
        may_write(&dir, force)?;
        Ok(dir)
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

/// Whether quadmc may write into `dir`: it does not exist or is empty, or quadmc wrote there before
/// (it holds quadmc's lock file), or the user forces it. A non-empty folder without the lock file
/// is someone else's (a website's folder, a symlinked report folder): writing there would
/// overwrite files quadmc does not own, so it is refused before anything is created.
pub fn may_write(dir: &Path, force: bool) -> Result<(), PipelineError> {
    let mut entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(PipelineError::Input(format!("cannot read {}: {e}", dir.display()))),
    };
    if force || entries.next().is_none() || dir.join(crate::results::lock::LOCK_FILE).is_file() {
        return Ok(());
    }
    Err(PipelineError::Input(format!(
        "{} is not empty and holds no quadmc output (no {}): quadmc writes only into a new or empty folder or one it wrote before; choose another folder, or force writing into this one (files quadmc does not write are left alone)",
        dir.display(),
        crate::results::lock::LOCK_FILE
    )))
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
    let checks = match super::checks::read_report(dir) {
        Ok(checks) => checks,
        Err(e) => {
            log::warn!("{e}: its report was not updated");
            return Ok(None);
        }
    };
    crate::report::rebuild_html(dir, checks.as_ref()).map(Some)
}
