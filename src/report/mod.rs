//! Reports: figures and (later) the HTML report, drawn from result tables only.

pub mod figures;
pub mod plot;
