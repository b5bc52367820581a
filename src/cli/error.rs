//! A command's failure and the exit code it maps to: 2 bad input, 3 an output could not be
//! written. A setting the library refuses is worded as the option that set it.

use std::process::ExitCode;

use crate::pipeline::PipelineError;

/// A failure and the exit code it maps to.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad arguments or input files: exit code 2.
    #[error("{}", chain(.0))]
    Input(anyhow::Error),
    /// Outputs could not be produced: exit code 3.
    #[error("{}", chain(.0))]
    Runtime(anyhow::Error),
}

/// The error and its causes, each said once: most messages already quote their cause ("file:
/// reason"), and repeating it made errors read twice.
fn chain(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
    }
    out
}

impl CliError {
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Input(_) => ExitCode::from(2),
            CliError::Runtime(_) => ExitCode::from(3),
        }
    }
}

pub fn input(e: impl Into<anyhow::Error>) -> CliError {
    CliError::Input(e.into())
}

pub fn runtime(e: impl Into<anyhow::Error>) -> CliError {
    CliError::Runtime(e.into())
}

impl From<PipelineError> for CliError {
    fn from(e: PipelineError) -> Self {
        match e {
            // The library names its settings; on the command line each is the option of that
            // name (`max_samples` is `--max-samples`).
            PipelineError::Setting {
                setting,
                value,
                allowed,
            } => input(anyhow::anyhow!("--{} {value}: {allowed}", setting.replace('_', "-"))),
            PipelineError::Input(_) => input(e),
            PipelineError::Output(_) | PipelineError::Runtime(_) => runtime(e),
        }
    }
}

impl From<crate::results::files::OutputError> for CliError {
    fn from(e: crate::results::files::OutputError) -> Self {
        runtime(e)
    }
}
