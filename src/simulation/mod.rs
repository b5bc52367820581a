//! One simulation: plant, controller and mixer composed by one RK4 loop ([`flight`]), the per-run
//! metrics registry and outcome accumulated while it flies ([`metrics`]), the robustness
//! [`margin`] of a run against its requirement, which [`kernel`] flies a set of runs on this CPU,
//! and the envelope histograms a campaign accumulates across runs ([`envelope`]).

pub mod envelope;
pub mod flight;
pub mod kernel;
pub mod margin;
pub mod metrics;
