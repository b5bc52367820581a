//! quadmc: Monte Carlo robustness analysis of quadrotor flight controllers.
//!
//! Data flows one way through stages, each importing only earlier ones (`docs/architecture.md`,
//! enforced by `tests/guards/architecture.rs`):
//! [`numerics`] and [`stats`] -> the physical [`model`] -> [`control`] -> one [`simulation`] ->
//! the validated [`campaign`] -> [`sampling`] of cases -> the [`runner`] that flies them ->
//! [`results`] (tables, summary, Parquet) -> threshold [`checks`] -> the [`report`] -> the
//! [`pipeline`] of a campaign run (chunks, resume, shards, finalize) -> the [`cli`].
//!
//! The model is the one of "Closed-Loop MRAC Augmented LQR with Integral Action for Quadrotor UAV
//! under the Uncertainties", with the corrections documented in `docs/model.md`.

pub mod campaign;
pub mod checks;
pub mod cli;
pub mod control;
pub mod model;
pub mod numerics;
pub mod pipeline;
pub mod report;
pub mod results;
pub mod runner;
pub mod sampling;
pub mod simulation;
pub mod stats;
