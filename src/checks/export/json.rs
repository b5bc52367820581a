//! `checks.json`: the report with every number and text, keys sorted, NaN as null.

use crate::checks::CheckReport;

/// The pretty-printed JSON of a report.
pub fn to_bytes(report: &CheckReport) -> Vec<u8> {
    // Through a `Value`, whose maps sort their keys: the file does not depend on field order.
    let value = serde_json::to_value(report).expect("a check report serialises");
    serde_json::to_string_pretty(&value)
        .expect("a JSON value prints")
        .into_bytes()
}

/// A report read back from `checks.json`.
pub fn from_bytes(bytes: &[u8]) -> serde_json::Result<CheckReport> {
    serde_json::from_slice(bytes)
}
