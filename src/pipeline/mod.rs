//! The studies over a campaign, as library functions composed from the earlier stages. The front
//! door is [`input`]: a campaign file with its overrides (or a finished folder) loaded and
//! validated once into an [`input::Input`]. Every study then has one shape, the [`Study`] trait:
//! a `plan` function validates everything it needs before anything flies and returns a plan;
//! [`Study::execute`] computes the outcome, [`Study::write`] writes it into the study's folder,
//! and [`Study::conduct`] does both under the folder's lock on a pool of the plan's threads. The
//! terminal renders an outcome with [`crate::report::terminal`].
//!
//! The studies: a campaign [`run`] (its [`chunks`] store, resume and shards, [`progress`], the
//! outputs of a complete set of chunks in [`finalize`], with its judged [`checks`]), the [`merge`]
//! of shards, the worst-case [`search`], the rare-event [`estimate`] and the Sobol'
//! [`sensitivity`] study; [`single`] writes the
//! outputs of one vehicle's flights (`simulate`, `rerun`), and [`folders`] names the folders
//! studies write to and adds a study to a campaign folder's report. The commands of
//! [`crate::cli`] are short recipes over these.

pub mod checks;
pub mod chunks;
pub mod estimate;
pub mod finalize;
pub mod folders;
pub mod input;
pub mod merge;
pub mod progress;
pub mod run;
pub mod search;
pub mod sensitivity;
pub mod single;

use std::path::{Path, PathBuf};

use crate::results::files::OutputError;
use crate::results::lock::{FolderLock, LockError};

/// Why a pipeline step stopped.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// Its inputs cannot be used: an invalid campaign, a chunk of another campaign, missing
    /// chunks, an unreadable manifest or reference (exit code 2).
    #[error("{0}")]
    Input(String),
    /// A setting of the study is outside what it allows (exit code 2): its name (as the study's
    /// settings spell it, `budget`, `max_samples`), the value and what is allowed.
    #[error("{setting} = {value}: {allowed}")]
    Setting {
        setting: &'static str,
        value: String,
        allowed: String,
    },
    /// An output could not be written (exit code 3).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The run itself failed (exit code 3).
    #[error("{0}")]
    Runtime(String),
}

impl PipelineError {
    /// A setting outside its range.
    pub fn setting(setting: &'static str, value: impl ToString, allowed: impl Into<String>) -> Self {
        PipelineError::Setting {
            setting,
            value: crate::numerics::shown(value),
            allowed: allowed.into(),
        }
    }
}

impl From<crate::stats::SettingError> for PipelineError {
    fn from(e: crate::stats::SettingError) -> Self {
        PipelineError::Setting {
            setting: e.setting,
            value: e.value,
            allowed: e.allowed,
        }
    }
}

impl From<LockError> for PipelineError {
    fn from(e: LockError) -> Self {
        match e {
            LockError::Held { .. } | LockError::Symlink { .. } => PipelineError::Input(e.to_string()),
            LockError::Io(e) => PipelineError::Output(e),
        }
    }
}

/// What a study wrote and found.
pub struct Conducted<O> {
    pub outcome: O,
    pub files: Vec<PathBuf>,
}

/// The shape of every study, implemented by its plan: everything the study needs was validated
/// when the plan was made, so executing it fails only for what shows only then (an output that
/// cannot be written, a chunk of another run found at resume, a reproducibility defect).
pub trait Study {
    /// What the study found: values, for the terminal and for `write`.
    type Outcome;

    /// The folder the study owns: locked from before it executes until it has written.
    fn folder(&self) -> &Path;

    /// Worker threads of its simulations (and of drawing its figures).
    fn threads(&self) -> usize;

    /// Flies what the plan says and computes the outcome. A campaign run, a merge and a
    /// sensitivity study keep their rows in the folder, which they do not fit in memory
    /// otherwise: the run and the sensitivity study their chunk files as they fly (which
    /// `--resume` keeps), the run and the merge `samples.parquet` assembled from the chunks.
    /// Every other study writes nothing here.
    fn execute(&self) -> Result<Self::Outcome, PipelineError>;

    /// Writes the outcome's files into [`Study::folder`]; returns them.
    fn write(&self, outcome: &Self::Outcome) -> Result<Vec<PathBuf>, PipelineError>;

    /// Executes and writes the study, holding its folder's lock throughout, on a pool of
    /// [`Study::threads`] threads.
    fn conduct(&self) -> Result<Conducted<Self::Outcome>, PipelineError>
    where
        Self: Sync,
        Self::Outcome: Send,
    {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads())
            .build()
            .map_err(|e| PipelineError::Runtime(e.to_string()))?;
        let _lock = FolderLock::acquire(self.folder())?;
        pool.install(|| {
            let outcome = self.execute()?;
            let files = self.write(&outcome)?;
            Ok(Conducted { outcome, files })
        })
    }
}
