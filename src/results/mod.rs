//! Writing results: atomic file writes, Parquet with provenance metadata, and the tables built from
//! simulation results (time series, metrics). Nothing here simulates or draws.

pub mod columns;
pub mod envelopes;
pub mod files;
pub mod format;
pub mod frames;
pub mod manifest;
pub mod parquet;
pub mod provenance;
pub mod samples;
pub mod summary;
pub mod table;
