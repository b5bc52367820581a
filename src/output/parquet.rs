//! Parquet files through polars-io: ZSTD-compressed, with string key-value metadata (tool version,
//! campaign hash, seed, git revision) that pyarrow, DuckDB and polars all expose.

use std::path::Path;

use polars::prelude::*;
use polars_io::SerReader;
use polars_io::parquet::read::ParquetReader;
use polars_io::parquet::write::{KeyValueMetadata, ParquetCompression, ParquetWriter};

use super::{OutputError, write_bytes_atomic};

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
