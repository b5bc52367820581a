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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::spec::check::CheckKind;
    use crate::checks::result::{CheckResult, Verdict};

    #[test]
    fn a_report_with_infinite_and_missing_numbers_reads_back() {
        let result = CheckResult {
            name: "p95".into(),
            kind: CheckKind::Quantile,
            controller: "mrac".into(),
            metric: "rmse_z_m".into(),
            verdict: Verdict::Inconclusive,
            estimate: 0.3,
            low: f64::NEG_INFINITY,
            high: f64::INFINITY,
            bound: f64::NAN,
            n: 20,
            message: "too few runs".into(),
            samples_needed: None,
            bounds: None,
            estimate_text: "0.300".into(),
            interval_text: "[-inf, +inf]".into(),
            bound_text: "<= 0.5".into(),
            seconds: 0.25,
        };
        let report = CheckReport::new(vec![result], false);
        let bytes = to_bytes(&report);
        assert!(String::from_utf8_lossy(&bytes).contains("\"high\": null"));
        let back = from_bytes(&bytes).unwrap();
        assert_eq!(back.summary, report.summary);
        let r = &back.checks[0];
        assert_eq!(r.estimate, 0.3);
        assert!(r.low.is_nan() && r.high.is_nan() && r.bound.is_nan());
        assert_eq!(r.interval_text, "[-inf, +inf]");
    }
}
