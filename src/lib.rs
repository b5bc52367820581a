//! quadmc: Monte Carlo robustness analysis of quadrotor flight controllers.
//!
//! Data flows one way, one module per step:
//! campaign file ([`campaign`]) -> sampled parameters ([`sampling`]) -> one simulation ([`sim`]:
//! [`plant`], [`control`], [`integrator`]) -> per-run [`metrics`] and [`envelope`]s -> parallel
//! samples ([`runner`]) -> outputs ([`output`]: Parquet, manifest) -> statistics ([`summary`],
//! [`stats`]) -> reports ([`report`]: analysis, PNG figures, HTML) -> threshold verdicts
//! ([`checks`]). [`cli`] and [`commands`] are the command line.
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
