//! Judged checks as bytes, one file per format, each a pure function of a [`super::CheckReport`]
//! (hyperfine's exporters): `checks.json`, JUnit XML for CI test reports, a Markdown summary for
//! job pages, and the terminal table.

pub mod json;
pub mod junit;
pub mod markdown;
pub mod table;
