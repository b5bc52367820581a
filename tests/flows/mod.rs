//! Library flows on real campaigns: campaign files, the runner and its kernels, searches, rare-event estimates, Sobol' sensitivity studies, failure-aware statistics and checks.

mod campaign_files;
mod campaign_runner;
mod checks;
pub(crate) mod environment;
mod failure_aware;
mod kernels;
mod rare_events;
mod search;
mod sensitivity;
