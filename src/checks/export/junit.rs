//! JUnit XML: one test case per check. Failures, and inconclusive checks when they fail the job,
//! are failures; other inconclusive checks are skipped; the message carries estimate, interval and
//! bound; each test case's time is how long judging it took. The document is valid against the Jenkins xUnit JUnit schema (junit-10.xsd), which
//! the strictest CI consumers validate with.

use std::time::Duration;

use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
use quick_xml::events::{BytesStart, Event};

use crate::checks::CheckReport;
use crate::checks::result::Verdict;

pub fn to_bytes(campaign: &str, report: &CheckReport) -> Result<Vec<u8>, quick_junit::SerializeError> {
    let mut suite = TestSuite::new(format!("quadmc checks: {campaign}"));
    for r in &report.checks {
        let message = format!("{}: {}", r.verdict.as_str(), r.reason());
        let mut status = match r.verdict {
            Verdict::Pass => TestCaseStatus::success(),
            Verdict::Fail => TestCaseStatus::non_success(NonSuccessKind::Failure),
            Verdict::Inconclusive if report.fail_on_inconclusive => {
                TestCaseStatus::non_success(NonSuccessKind::Failure)
            }
            Verdict::Inconclusive => TestCaseStatus::skipped(),
        };
        if r.verdict != Verdict::Pass {
            // In the attribute for the one-line views, and in the body for those (GitLab's
            // among them) that show only an element's text.
            status.set_message(message.clone());
            status.set_type(r.verdict.as_str());
            status.set_description(message.clone());
        }
        let mut case = TestCase::new(r.name.clone(), status);
        case.set_classname(format!("quadmc.{campaign}.{}", r.controller));
        case.set_time(Duration::from_secs_f64(r.seconds));
        case.set_system_out(message);
        suite.add_test_case(case);
    }
    let total = Duration::from_secs_f64(report.checks.iter().map(|r| r.seconds).sum());
    suite.set_time(total);
    let mut junit = Report::new("quadmc");
    junit.set_time(total);
    junit.add_test_suite(suite);
    Ok(without_testsuites_skipped(&junit.to_string()?))
}

/// quick-junit writes a `skipped` count on `<testsuites>`, an attribute junit-10.xsd does not
/// allow there (it stays on `<testsuite>`); the document is re-emitted event by event without it.
fn without_testsuites_skipped(xml: &str) -> Vec<u8> {
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut writer = quick_xml::Writer::new(Vec::new());
    loop {
        let event = reader.read_event().expect("quick-junit writes well-formed XML");
        let event = match event {
            Event::Eof => break,
            Event::Start(start) if start.name().as_ref() == b"testsuites" => {
                let mut kept = BytesStart::new("testsuites");
                kept.extend_attributes(
                    start
                        .attributes()
                        .map(|a| a.expect("well-formed attributes"))
                        .filter(|a| a.key.as_ref() != b"skipped"),
                );
                Event::Start(kept)
            }
            other => other,
        };
        writer.write_event(event).expect("writing to a Vec cannot fail");
    }
    writer.into_inner()
}
