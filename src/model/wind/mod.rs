//! The air the vehicle flies in: a steady wind ([`steady`]), the discrete 1-cosine gust
//! ([`gust`]) and Dryden turbulence, exactly discretised ([`dryden`]). Each gives the wind
//! velocity over the ground in NED (m/s); the plant sees it only through the air-relative
//! velocity of its drag (`docs/model.md` §3.5).

pub mod dryden;
pub mod gust;
pub mod steady;

use std::fmt;

/// An invalid wind or sensor parameter: which one, its value, and what it must be. Campaign
/// validation rejects these values first, naming the campaign field; this is the models' own
/// guard.
#[derive(Clone, Debug, PartialEq)]
pub struct WindError {
    /// The parameter.
    pub what: &'static str,
    /// The value given.
    pub value: f64,
    /// What it must be.
    pub must: &'static str,
}

impl WindError {
    pub(crate) fn new(what: &'static str, value: f64, must: &'static str) -> Self {
        Self { what, value, must }
    }
}

impl fmt::Display for WindError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.what, self.value, self.must)
    }
}

impl std::error::Error for WindError {}
