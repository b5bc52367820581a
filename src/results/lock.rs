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
    /// A symbolic link where quadmc would write (an input error: quadmc never makes one, so it was
    /// placed there, and writing through it would change files elsewhere).
    #[error("{} is a symbolic link: quadmc writes only into real folders and files, never through a link (remove it, or give the folder it points to)", path.display())]
    Symlink { path: PathBuf },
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
        refuse_symlinks(dir)?;
        std::fs::create_dir_all(dir).map_err(|e| OutputError::io(dir, e))?;
        Self::lock(dir, true).map(|l| l.expect("created"))
    }

    /// Locks a folder quadmc wrote before (it holds the lock file), creating nothing: None when
    /// there is no lock file, so a reader can take the folder before reading it and a folder
    /// that is not quadmc's stays as it was.
    pub fn existing(dir: &Path) -> Result<Option<Self>, LockError> {
        refuse_symlinks(dir)?;
        if !dir.join(LOCK_FILE).is_file() {
            return Ok(None);
        }
        Self::lock(dir, false)
    }

    fn lock(dir: &Path, create: bool) -> Result<Option<Self>, LockError> {
        let path = dir.join(LOCK_FILE);
        let mut options = OpenOptions::new();
        options.read(true).write(true).create(create).truncate(false);
        // A link planted at the lock's name between the check and here is not followed either.
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NOFOLLOW);
        let mut file = match options.open(&path) {
            Err(e) if ELOOP.is_some() && e.raw_os_error() == ELOOP => return Err(LockError::Symlink { path }),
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

/// The error `open` gives for a link under `O_NOFOLLOW`.
#[cfg(unix)]
const ELOOP: Option<i32> = Some(libc::ELOOP);
#[cfg(not(unix))]
const ELOOP: Option<i32> = None;

/// Refuses `dir` if it, or anything inside it, is a symbolic link. quadmc never makes one, so a
/// link in a folder it writes was placed there; following it would write (or remove stale
/// outputs) in another folder. Links above `dir` (a reports root on another disk) are the
/// user's layout and are followed.
pub fn refuse_symlinks(dir: &Path) -> Result<(), LockError> {
    let mut pending = vec![dir.to_path_buf()];
    while let Some(path) = pending.pop() {
        let meta = match std::fs::symlink_metadata(&path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(OutputError::io(&path, e).into()),
        };
        if meta.file_type().is_symlink() {
            return Err(LockError::Symlink { path });
        }
        if meta.is_dir() {
            let entries = std::fs::read_dir(&path).map_err(|e| OutputError::io(&path, e))?;
            for entry in entries {
                pending.push(entry.map_err(|e| OutputError::io(&path, e))?.path());
            }
        }
    }
    Ok(())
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
