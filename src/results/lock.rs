//! An exclusive lock on an output folder for as long as a command writes into it, so two runs
//! cannot mix their chunks or outputs in one folder. The lock is the operating system's advisory
//! file lock (`flock` on Unix, `LockFileEx` on Windows, through `std::fs::File::try_lock`) on
//! `<dir>/.quadmc.lock`: the kernel releases it when the process ends in any way, kill -9
//! included, so a lock file left by a killed run is not held and the next run (a `--resume`)
//! simply takes it over. The file stays (removing it would let two runs lock two different
//! files); it holds who has the lock, for the message of a run that finds it taken.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::files::OutputError;

/// The lock file in an output folder.
pub const LOCK_FILE: &str = ".quadmc.lock";

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds it (an input error: choose another folder or wait).
    #[error("{} is in use by another quadmc ({holder}): wait for it to finish or write into another folder", dir.display())]
    Held { dir: PathBuf, holder: String },
    #[error(transparent)]
    Io(#[from] OutputError),
}

/// A held folder lock; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
}

impl FolderLock {
    /// Creates `dir` if needed and locks it, without waiting.
    pub fn acquire(dir: &Path) -> Result<Self, LockError> {
        std::fs::create_dir_all(dir).map_err(|e| OutputError::io(dir, e))?;
        Self::lock(dir, true).map(|l| l.expect("created"))
    }

    /// Locks a folder quadmc wrote before (it holds the lock file), creating nothing: None when
    /// there is no lock file, so a reader can take the folder before reading it and a folder
    /// that is not quadmc's stays as it was.
    pub fn existing(dir: &Path) -> Result<Option<Self>, LockError> {
        if !dir.join(LOCK_FILE).is_file() {
            return Ok(None);
        }
        Self::lock(dir, false)
    }

    fn lock(dir: &Path, create: bool) -> Result<Option<Self>, LockError> {
        let path = dir.join(LOCK_FILE);
        let mut file = match OpenOptions::new()
            .read(true)
            .write(true)
            .create(create)
            .truncate(false)
            .open(&path)
        {
            Ok(f) => f,
            Err(e) if !create && e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(OutputError::io(&path, e).into()),
        };
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                let holder = holder.trim();
                return Err(LockError::Held {
                    dir: dir.to_path_buf(),
                    holder: if holder.is_empty() {
                        "holder unknown".into()
                    } else {
                        holder.to_string()
                    },
                });
            }
            Err(TryLockError::Error(e)) => return Err(OutputError::io(&path, e).into()),
        }
        // Who holds it now, replacing a killed run's line.
        let command: Vec<String> = std::env::args().collect();
        let holder = format!(
            "pid {} since {}: {}",
            std::process::id(),
            humantime::format_rfc3339_seconds(std::time::SystemTime::now()),
            command.join(" ")
        );
        file.set_len(0)
            .and_then(|_| file.write_all(holder.as_bytes()))
            .and_then(|_| file.flush())
            .map_err(|e| OutputError::io(&path, e))?;
        log::debug!("locked {}", dir.display());
        Ok(Some(Self { _file: file }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_locked_folder_names_the_holder_and_a_released_one_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let first = FolderLock::acquire(dir.path()).unwrap();
        match FolderLock::acquire(dir.path()) {
            Err(LockError::Held { holder, .. }) => {
                assert!(holder.contains(&format!("pid {}", std::process::id())), "{holder}")
            }
            other => panic!("locked twice: {other:?}"),
        }
        drop(first);
        // The file stays, unlocked: the next one takes it over.
        assert!(dir.path().join(LOCK_FILE).exists());
        FolderLock::acquire(dir.path()).unwrap();
    }
}
