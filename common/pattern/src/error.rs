//! Errors of the pattern crate: every message names the JSON path of the offending data.

use std::path::PathBuf;

/// An invalid template or spec, or an operation that cannot be carried out on it.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The text is not JSON.
    #[error("malformed JSON at line {line}, column {column}: {message}")]
    Json { line: usize, column: usize, message: String },
    /// The JSON is well formed but some value is wrong; `path` is a JSON path such as `pattern.stitches[3][0].edge`.
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

impl SpecError {
    pub fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid { path: path.into(), message: message.into() }
    }
}

impl From<serde_json::Error> for SpecError {
    fn from(e: serde_json::Error) -> Self {
        let message = e.to_string();
        // serde_json appends " at line L column C"; keep only the reason.
        let message = message.split(" at line ").next().unwrap_or(&message).to_owned();
        Self::Json { line: e.line(), column: e.column(), message }
    }
}

/// An error tied to the file it came from.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: {source}", path.display())]
    Spec { path: PathBuf, source: SpecError },
}

impl FileError {
    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            Self::Io { path, .. } | Self::Spec { path, .. } => path,
        }
    }
}
