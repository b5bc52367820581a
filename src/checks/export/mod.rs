//! Judged checks as bytes, one file per format, each a pure function of a [`super::CheckReport`]
//! (hyperfine's exporters): `checks.json` ([`json`]), JUnit XML for CI test reports ([`junit`]),
//! a Markdown summary for job pages ([`markdown`]), and the terminal and Markdown table
//! ([`table`]).

pub mod json;
pub mod junit;
pub mod markdown;
pub mod table;
