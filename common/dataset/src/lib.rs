//! The dataset folder in the 2021 layout (SPEC B.11): file names, atomic writes, `dataset_properties.json`,
//! and the index of a finished dataset that the dataset tools read.

pub mod atomic;
pub mod index;
pub mod layout;
pub mod properties;
pub mod scratch;

use std::path::PathBuf;

/// Why a file-level job failed: a dataset tool, a worker's stage or the farm (they share this one type;
/// `DatasetError`, `StageError` and `FarmError` name it where it is used). `Input`: the user's input is
/// wrong, and the same input fails the same way anywhere (the message names the file and the JSON path or
/// field); `Io`: a file could not be read or written; `Other`: anything else, with what failed in the message.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{0}")]
    Input(String),
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{0}")]
    Other(String),
}

/// The dataset tools' name for [`Error`].
pub type DatasetError = Error;

impl Error {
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

/// A spec file that cannot be read is the user's input (a missing or unreadable path), as is one that does
/// not parse.
impl From<gf_pattern::FileError> for Error {
    fn from(e: gf_pattern::FileError) -> Self {
        match e {
            gf_pattern::FileError::Io { path, source } if source.kind() != std::io::ErrorKind::InvalidData => {
                Self::Input(format!("{}: {}", path.display(), source))
            }
            other => Self::Input(other.to_string()),
        }
    }
}
