//! The Markdown summary of judged checks (`checks.md`, and `$GITHUB_STEP_SUMMARY` on GitHub).

use super::table::{Style, render};
use crate::checks::CheckReport;

pub fn to_bytes(campaign: &str, report: &CheckReport) -> Vec<u8> {
    format!(
        "## quadmc checks: {campaign}\n\n{}\n\n{}\n",
        report.summary,
        render(&report.checks, Style::Markdown)
    )
    .into_bytes()
}
