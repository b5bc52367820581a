//! Why a campaign file cannot be used: [`CampaignError`] for a file, [`Invalid`] for one value
//! before it is located in the file.

/// A campaign file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    #[error("cannot read {path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// Syntax, type, unknown or missing keys (the message carries the TOML location).
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    /// A value outside what the model allows.
    #[error("{file}{location}: {path}{}: {allowed}", equals(value))]
    Invalid {
        file: String,
        location: String,
        path: String,
        value: String,
        allowed: String,
    },
}

/// " = value" for an error message, or nothing when the value is part of the explanation.
fn equals(value: &str) -> String {
    if value.is_empty() {
        String::new()
    } else {
        format!(" = {value}")
    }
}

/// A semantic error before it is located in a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    pub path: String,
    pub value: String,
    pub allowed: String,
}

impl Invalid {
    pub fn new(path: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            value: crate::numerics::shown(value),
            allowed: allowed.into(),
        }
    }
}

impl CampaignError {
    /// An invalid value of `file`, located in its `text` by the value's field path.
    pub fn invalid(file: &str, text: &str, inv: Invalid) -> Self {
        CampaignError::Invalid {
            file: file.into(),
            location: super::paths::locate(text, &inv.path)
                .map(|(l, c)| format!(":{l}:{c}"))
                .unwrap_or_default(),
            path: inv.path,
            value: inv.value,
            allowed: inv.allowed,
        }
    }
}

/// A finite number > 0, or an error naming the path and unit.
pub fn finite_positive(path: &str, v: f64, unit: &str) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(path, v, format!("must be a finite number > 0 ({unit})")))
    }
}

/// serde's words for a whole-number field (`expected u64`) as a user reads them.
pub fn plain(message: &str) -> String {
    let whole = ["expected u64", "expected usize", "expected u32", "expected u8"];
    match whole.iter().find(|w| message.ends_with(*w)) {
        Some(_) => format!("{message} (a whole number >= 0)"),
        None => message.to_string(),
    }
}

/// A TOML error of `text` (the file `file`) as `file:line:column` and a message that begins with
/// the field being written there: toml's own text is a header naming only the line, the line with
/// a caret, and the message.
pub fn located(file: &str, text: &str, e: &toml::de::Error) -> (String, String) {
    let Some(span) = e.span() else {
        return (file.to_string(), e.to_string().trim_end().to_string());
    };
    let (line, column, field) = syntax_location(text, span.start);
    let full = e.to_string();
    let lines: Vec<&str> = full.trim_end().lines().collect();
    let snippet = lines
        .get(1..lines.len().saturating_sub(1))
        .unwrap_or_default()
        .join("\n");
    let field = field.map(|f| format!("{f}: ")).unwrap_or_default();
    (
        format!("{file}:{line}:{column}"),
        format!("{field}{}\n{snippet}", plain(e.message().trim_end())),
    )
}

/// Where a TOML syntax error at byte `offset` of `text` is: its line and column (1-based) and the
/// field being written there, as a field path (`campaign.samples`, `controller[1].gamma`) from
/// the table header in effect and the key on that line, when there is one.
pub fn syntax_location(text: &str, offset: usize) -> (usize, usize, Option<String>) {
    let offset = offset.min(text.len());
    let before = &text[..text.floor_char_boundary(offset)];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    let mut table = String::new();
    let mut arrays: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for l in before[..line_start].lines() {
        let l = l.trim();
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let i = arrays.entry(name.clone()).and_modify(|i| *i += 1).or_insert(0);
            table = format!("{name}[{i}]");
        } else if let Some(name) = l.strip_prefix('[').and_then(|r| r.split(']').next()) {
            table = name.trim().to_string();
        }
    }
    let this_line = text[line_start..].lines().next().unwrap_or("");
    let key = this_line
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('[') && !k.starts_with('#'));
    let field = match (table.is_empty(), key) {
        (true, key) => key,
        (false, Some(key)) => Some(format!("{table}.{key}")),
        (false, None) => Some(table),
    };
    (line, column, field)
}

#[cfg(test)]
mod tests {
    use super::{plain, syntax_location};

    #[test]
    fn a_syntax_error_is_located_at_its_field() {
        let text = "[campaign]\nname = \"x\"\nsamples = \n[[controller]]\nname = \"a\"\n[[controller]]\ngain = [1, 2\n";
        let at = |needle: &str| text.find(needle).unwrap() + needle.len();
        assert_eq!(
            syntax_location(text, at("samples = ")),
            (3, 11, Some("campaign.samples".into()))
        );
        assert_eq!(
            syntax_location(text, at("[1, 2")),
            (7, 13, Some("controller[1].gain".into()))
        );
        assert_eq!(syntax_location("x = ", 4), (1, 5, Some("x".into())));
        assert_eq!(
            plain("invalid value: integer `-5`, expected u64"),
            "invalid value: integer `-5`, expected u64 (a whole number >= 0)"
        );
        assert_eq!(plain("missing field `name`"), "missing field `name`");
    }
}
