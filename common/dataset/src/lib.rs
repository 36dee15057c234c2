//! The dataset folder in the 2021 layout (SPEC B.11): file names, atomic writes, `dataset_properties.json`,
//! and the index of a finished dataset that the dataset tools read.

pub mod atomic;
pub mod index;
pub mod layout;
pub mod properties;
pub mod scratch;

use std::path::PathBuf;

/// A dataset file or folder that cannot be used (`Input`: the message names the file and the field) or
/// that could not be read or written (`Io`).
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{0}")]
    Input(String),
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
}

impl DatasetError {
    pub fn input(msg: impl Into<String>) -> Self {
        Self::Input(msg.into())
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }
}
