//! The Markdown summary of judged checks (`checks.md`, and `$GITHUB_STEP_SUMMARY` on GitHub):
//! the verdicts, why each check that did not pass did not, and where the report is.

use super::table::{Style, code_span, render};
use crate::checks::CheckReport;
use crate::checks::result::Verdict;

pub fn to_bytes(campaign: &str, report: &CheckReport) -> Vec<u8> {
    let mut out = format!(
        "## quadmc checks: {campaign}\n\n{}\n\n{}\n",
        report.summary,
        render(&report.checks, Style::Markdown)
    );
    let not_passed: Vec<_> = report.checks.iter().filter(|r| r.verdict != Verdict::Pass).collect();
    if !not_passed.is_empty() {
        out.push_str("\nWhy:\n\n");
        for r in not_passed {
            // One list item: a message never holds a newline, a name is a code span.
            let message = r.reason().replace('\n', " ");
            out.push_str(&format!(
                "- {} ({}): {message}\n",
                code_span(&r.name),
                r.verdict.as_str()
            ));
        }
    }
    out.push_str("\nThe figures and numbers behind these verdicts: `index.html` in the campaign's output folder.\n");
    out.into_bytes()
}
