//! A campaign's results as tables and files: the per-sample table built from flown samples
//! ([`samples`]) and read back typed ([`table`], through the one column reader [`columns`]), the
//! statistics over it ([`summary`]), envelope and time-series tables ([`envelopes`], [`frames`]),
//! Parquet with provenance metadata ([`parquet`], [`provenance`]), the [`manifest`], atomic file
//! writes ([`files`]) and the output folder's [`lock`], how numbers are written
//! ([`format`](mod@format)), the campaign's [`verdict`] in sentences, and what a search or an
//! estimate found ([`analyses`]). Nothing here simulates or draws.

pub mod analyses;
pub mod columns;
pub mod envelopes;
pub mod files;
pub mod format;
pub mod frames;
pub mod lock;
pub mod manifest;
pub mod parquet;
pub mod provenance;
pub mod samples;
pub mod summary;
pub mod table;
pub mod verdict;
