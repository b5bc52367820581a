//! The one integration-test binary (each test binary links polars; one keeps the build small),
//! its tests grouped by level: the model and statistics against references ([`models`]), library
//! flows ([`flows`]), the binary end to end ([`binary`]), the cluster ([`cluster`]) and guards of
//! the code ([`guards`]); [`support`] is what they share.

mod binary;
mod cluster;
mod flows;
mod guards;
mod models;
mod support;
