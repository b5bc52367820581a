//! The one integration-test binary (each test binary links polars; one keeps the build small).

mod architecture;
mod campaign_files;
mod campaign_runner;
mod checks;
mod cli;
mod closed_loop;
mod deploy;
mod design;
mod failure_aware;
mod fuzz;
mod golden;
mod hardening;
mod kernels;
mod physics;
mod rare_events;
mod report;
mod robust_laws;
mod search;
mod sequential;
mod slurm;
