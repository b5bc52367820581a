//! JUnit XML: one test case per check. Failures, and inconclusive checks when they fail the job,
//! are failures; other inconclusive checks are skipped; the message carries estimate, interval and
//! bound.

use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};

use crate::checks::CheckReport;
use crate::checks::result::Verdict;

pub fn to_bytes(campaign: &str, report: &CheckReport) -> Result<Vec<u8>, quick_junit::SerializeError> {
    let mut suite = TestSuite::new(format!("quadmc checks: {campaign}"));
    for r in &report.checks {
        let message = format!(
            "{}: estimate {}, bounds {}, bound {}. {}",
            r.verdict.as_str(),
            r.estimate_text,
            r.interval_text,
            r.bound_text,
            r.message
        );
        let mut status = match r.verdict {
            Verdict::Pass => TestCaseStatus::success(),
            Verdict::Fail => TestCaseStatus::non_success(NonSuccessKind::Failure),
            Verdict::Inconclusive if report.fail_on_inconclusive => {
                TestCaseStatus::non_success(NonSuccessKind::Failure)
            }
            Verdict::Inconclusive => TestCaseStatus::skipped(),
        };
        if r.verdict != Verdict::Pass {
            status.set_message(message.clone());
            status.set_type(r.verdict.as_str());
        }
        let mut case = TestCase::new(r.name.clone(), status);
        case.set_classname(format!("quadmc.{campaign}.{}", r.controller));
        case.set_system_out(message);
        suite.add_test_case(case);
    }
    let mut junit = Report::new("quadmc");
    junit.add_test_suite(suite);
    Ok(junit.to_string()?.into_bytes())
}
