//! The table of judged checks, for the terminal and for Markdown.

use comfy_table::{Table, presets};

use crate::checks::result::{CheckResult, Verdict};

/// How the table is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    Terminal,
    Markdown,
}

pub fn render(results: &[CheckResult], style: Style) -> String {
    let mut t = Table::new();
    t.load_style(match style {
        Style::Markdown => presets::ASCII_MARKDOWN,
        Style::Terminal => presets::UTF8_FULL_CONDENSED,
    });
    t.set_header(vec![
        "check",
        "verdict",
        "estimate",
        "one-sided bounds",
        "bound",
        "runs",
    ]);
    for r in results {
        let verdict = match (style, r.verdict) {
            (Style::Markdown, Verdict::Pass) => "✅ pass",
            (Style::Markdown, Verdict::Fail) => "❌ fail",
            (Style::Markdown, Verdict::Inconclusive) => "⚠️ inconclusive",
            (Style::Terminal, v) => v.as_str(),
        };
        t.add_row(vec![
            r.name.clone(),
            verdict.to_string(),
            r.estimate_text.clone(),
            r.interval_text.clone(),
            r.bound_text.clone(),
            r.n.to_string(),
        ]);
    }
    t.to_string()
}
