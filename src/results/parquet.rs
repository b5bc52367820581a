//! Parquet files through polars-io: ZSTD-compressed, with string key-value metadata (tool version,
//! campaign hash, seed, git revision) that pyarrow, DuckDB and polars all expose.

use std::path::Path;

use polars::prelude::*;
use polars_io::SerReader;
use polars_io::parquet::read::ParquetReader;
use polars_io::parquet::write::{KeyValueMetadata, ParquetCompression, ParquetWriter};

use super::files::{OutputError, write_bytes_atomic};

/// Encodes `df` as Parquet with the given key-value metadata.
pub fn encode(df: &mut DataFrame, metadata: &[(String, String)]) -> PolarsResult<Vec<u8>> {
    let mut bytes = Vec::new();
    ParquetWriter::new(&mut bytes)
        .with_compression(ParquetCompression::Zstd(None))
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(metadata.to_vec())))
        .finish(df)?;
    Ok(bytes)
}

/// Writes `df` to `path` atomically with the given key-value metadata.
pub fn write(path: &Path, df: &mut DataFrame, metadata: &[(String, String)]) -> Result<(), OutputError> {
    let bytes = encode(df, metadata).map_err(|e| OutputError::polars(path, e))?;
    write_bytes_atomic(path, &bytes)
}

/// Rows per row group when concatenating: the Parquet writer keeps per-row-group metadata until
/// the footer, so row groups must not multiply with the number of inputs.
const CONCAT_ROW_GROUP_ROWS: usize = 8_192;

/// Concatenates Parquet files with the same schema into one, atomically. Inputs are read one at a
/// time and written in row groups of about [`CONCAT_ROW_GROUP_ROWS`] rows, so memory stays flat in
/// the number and size of the inputs.
pub fn concat_files(
    inputs: &[std::path::PathBuf],
    out: &Path,
    metadata: &[(String, String)],
) -> Result<u64, OutputError> {
    let dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| OutputError::io(dir, e))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".concat.")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| OutputError::io(out, e))?;
    let mut rows = 0u64;
    {
        let mut writer = None;
        let mut pending: Option<DataFrame> = None;
        let flush = |pending: &mut Option<DataFrame>,
                     writer: &mut Option<polars_io::parquet::write::BatchedWriter<&mut std::fs::File>>|
         -> Result<(), OutputError> {
            if let (Some(mut df), Some(w)) = (pending.take(), writer.as_mut()) {
                df.rechunk_mut();
                w.write_batch(&df).map_err(|e| OutputError::polars(out, e))?;
            }
            Ok(())
        };
        for input in inputs {
            let df = read(input)?;
            rows += df.height() as u64;
            if writer.is_none() {
                writer = Some(
                    ParquetWriter::new(tmp.as_file_mut())
                        .with_compression(ParquetCompression::Zstd(None))
                        .with_key_value_metadata(Some(KeyValueMetadata::from_static(metadata.to_vec())))
                        .batched(df.schema())
                        .map_err(|e| OutputError::polars(out, e))?,
                );
            }
            match pending.as_mut() {
                Some(p) => {
                    p.vstack_mut_owned(df).map_err(|e| OutputError::polars(input, e))?;
                }
                None => pending = Some(df),
            }
            if pending.as_ref().is_some_and(|p| p.height() >= CONCAT_ROW_GROUP_ROWS) {
                flush(&mut pending, &mut writer)?;
            }
        }
        flush(&mut pending, &mut writer)?;
        match writer {
            Some(w) => {
                w.finish().map_err(|e| OutputError::polars(out, e))?;
            }
            None => return Err(OutputError::format(out, "nothing to concatenate")),
        }
    }
    tmp.as_file().sync_all().map_err(|e| OutputError::io(out, e))?;
    tmp.persist(out).map_err(|e| OutputError::io(out, e.error))?;
    super::files::make_readable(out)?;
    Ok(rows)
}

/// Reads a whole Parquet file.
pub fn read(path: &Path) -> Result<DataFrame, OutputError> {
    let file = std::fs::File::open(path).map_err(|e| OutputError::io(path, e))?;
    ParquetReader::new(file)
        .finish()
        .map_err(|e| OutputError::polars(path, e))
}

/// Reads the key-value metadata of a Parquet file.
pub fn read_metadata(path: &Path) -> Result<Vec<(String, String)>, OutputError> {
    let file = std::fs::File::open(path).map_err(|e| OutputError::io(path, e))?;
    let mut reader = ParquetReader::new(file);
    let md = reader.get_metadata().map_err(|e| OutputError::polars(path, e))?;
    Ok(md
        .key_value_metadata()
        .as_ref()
        .map(|kv| {
            kv.iter()
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_with_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let mut df = df!("a" => [1.0f64, 2.0, 3.0], "b" => ["x", "y", "z"]).unwrap();
        write(&path, &mut df, &[("quadmc_version".into(), "0.1.0".into())]).unwrap();
        let back = read(&path).unwrap();
        assert!(back.equals(&df));
        let md = read_metadata(&path).unwrap();
        assert!(
            md.contains(&("quadmc_version".to_string(), "0.1.0".to_string())),
            "{md:?}"
        );
    }
}
