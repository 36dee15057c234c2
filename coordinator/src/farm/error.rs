//! The farm's errors, split as the command line's exit codes are: bad input (a config field, a database of
//! another run, a missing executor) versus everything else. Messages name the file and the field.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum FarmError {
    /// The user's input is wrong (a config file and its JSON path, a dataset or database folder).
    #[error("{0}")]
    Input(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// Anything else (the store, the runtime, the local worker), with what failed named in the message.
    #[error("{0}")]
    Other(String),
}

impl FarmError {
    pub fn input(msg: impl Into<String>) -> Self {
        Self::Input(msg.into())
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    pub fn other(msg: impl std::fmt::Display) -> Self {
        Self::Other(msg.to_string())
    }
}

impl From<crate::dataset::DatasetError> for FarmError {
    fn from(e: crate::dataset::DatasetError) -> Self {
        match e {
            crate::dataset::DatasetError::Input(m) => Self::Input(m),
            crate::dataset::DatasetError::Io { path, source } => Self::Io { path, source },
        }
    }
}

impl From<crate::templates::TemplateError> for FarmError {
    fn from(e: crate::templates::TemplateError) -> Self {
        Self::Input(e.0)
    }
}
