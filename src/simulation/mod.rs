//! One simulation: plant, controller and mixer composed by one RK4 loop ([`flight`]), the per-run
//! metrics and outcome accumulated while it flies ([`metrics`]), and the envelope histograms a
//! campaign accumulates across runs ([`envelope`]).

pub mod envelope;
pub mod flight;
pub mod kernel;
pub mod margin;
pub mod metrics;
