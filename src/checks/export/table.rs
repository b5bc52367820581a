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
        Style::Terminal => crate::results::format::terminal_table_preset(),
    });
    t.set_header(vec![
        "check",
        "verdict",
        "estimate",
        "one-sided bounds",
        "bound",
        "runs",
        "judged by",
    ]);
    for r in results {
        let verdict = match (style, r.verdict) {
            (Style::Markdown, Verdict::Pass) => "✅ pass",
            (Style::Markdown, Verdict::Fail) => "❌ fail",
            (Style::Markdown, Verdict::Inconclusive) => "⚠️ inconclusive",
            (Style::Terminal, v) => v.as_str(),
        };
        let name = match style {
            Style::Markdown => markdown_code(&r.name),
            Style::Terminal => r.name.clone(),
        };
        t.add_row(vec![
            name,
            verdict.to_string(),
            r.estimate_text.clone(),
            r.interval_text.clone(),
            r.bound_text.clone(),
            r.n.to_string(),
            r.bounds.map_or("", |b| b.short()).to_string(),
        ]);
    }
    t.to_string()
}

/// `text` as a Markdown code span inside a table cell: shown literally (no `<b>`, `*` or `&`
/// markup), with `|` escaped so it cannot end the cell.
fn markdown_code(text: &str) -> String {
    code_span(&text.replace('|', "\\|"))
}

/// `text` as a Markdown code span: the fence is one backtick longer than any run of backticks in
/// the text.
pub fn code_span(text: &str) -> String {
    let longest_run = text.split(|ch| ch != '`').map(str::len).max().unwrap_or(0);
    let fence = "`".repeat(longest_run + 1);
    let pad = if text.starts_with('`') || text.ends_with('`') {
        " "
    } else {
        ""
    };
    format!("{fence}{pad}{text}{pad}{fence}")
}

#[cfg(test)]
mod tests {
    use super::markdown_code;

    #[test]
    fn names_become_code_spans_that_cannot_break_the_table() {
        assert_eq!(markdown_code("mrac: p95 <= 0.3"), "`mrac: p95 <= 0.3`");
        assert_eq!(markdown_code("a | b"), "`a \\| b`");
        assert_eq!(markdown_code("x `y` z"), "``x `y` z``");
        assert_eq!(markdown_code("`edge"), "`` `edge ``");
    }
}
