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
