//! Files of a run: the error of an output that cannot be read or written, and atomic writes (a
//! temporary file in the same folder, synced and renamed), so an interrupted run never leaves a
//! truncated file under a final name.

use std::io::Write;
use std::path::Path;

/// An output that could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: {source}")]
    Polars {
        path: String,
        source: polars::prelude::PolarsError,
    },
    #[error("{path}: {message}")]
    Format { path: String, message: String },
}

impl OutputError {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.display().to_string(),
            source,
        }
    }
    pub fn polars(path: &Path, source: polars::prelude::PolarsError) -> Self {
        Self::Polars {
            path: path.display().to_string(),
            source,
        }
    }
    pub fn format(path: &Path, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.display().to_string(),
            message: message.into(),
        }
    }
}

/// Writes a file atomically: the content goes to a temporary file in the same directory, which is
/// flushed, synced and renamed over `path`. An interrupted run leaves either the old file or none,
/// never a truncated one under the final name.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| OutputError::io(dir, e))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(
            ".{}.",
            path.file_name().and_then(|n| n.to_str()).unwrap_or("out")
        ))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| OutputError::io(path, e))?;
    write(tmp.as_file_mut()).map_err(|e| OutputError::io(path, e))?;
    tmp.as_file_mut().flush().map_err(|e| OutputError::io(path, e))?;
    tmp.as_file().sync_all().map_err(|e| OutputError::io(path, e))?;
    tmp.persist(path).map_err(|e| OutputError::io(path, e.error))?;
    log::debug!("wrote {}", path.display());
    make_readable(path)
}

/// Temporary files are created private (0600); outputs are ordinary files (0644).
pub fn make_readable(path: &Path) -> Result<(), OutputError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o644)).map_err(|e| OutputError::io(path, e))?;
    }
    Ok(())
}

/// Writes bytes atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic(path, |f| f.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_leaves_no_partial_file_on_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.txt");
        write_bytes_atomic(&path, b"first").unwrap();
        let failed = write_atomic(&path, |f| {
            f.write_all(b"partial")?;
            Err(std::io::Error::other("interrupted"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(leftovers.len(), 1, "temporary file removed: {leftovers:?}");
    }
}
