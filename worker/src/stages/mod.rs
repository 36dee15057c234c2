//! The stages a worker runs, as file-level library calls: a spec file draped on a body into a folder
//! (`drape`), a draped mesh scanned (`scan`) or rendered (`render`), each writing the 2021 file names with
//! atomic writes. The `drape`, `scan` and `render` commands, the studio, the benches and the farm's stage
//! executors (`crate::stage_executors`) all call these, so a garment comes out the same bytes whichever ran it.
//!
//! `body` is the one place a stage gets its body from (an OBJ, a `<name>_body.json` record, or our default);
//! `garment_obj` reads garment OBJs keeping their vertex order (the segmentation files depend on it).

pub mod body;
pub mod drape;
pub mod garment_obj;
pub mod render;
pub mod scan;
pub mod spec;

use std::path::PathBuf;

/// Why a stage could not run: bad input (`Input`: the same input fails the same way anywhere; the message
/// names the file and the field), a file that could not be read or written (`Io`), or anything else.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error("{0}")]
    Input(String),
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{0}")]
    Other(String),
}

impl StageError {
    pub fn input(msg: impl Into<String>) -> Self {
        Self::Input(msg.into())
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }
}

impl From<gf_dataset::DatasetError> for StageError {
    fn from(e: gf_dataset::DatasetError) -> Self {
        match e {
            gf_dataset::DatasetError::Input(m) => Self::Input(m),
            gf_dataset::DatasetError::Io { path, source } => Self::Io { path, source },
        }
    }
}

impl From<gf_pattern::FileError> for StageError {
    fn from(e: gf_pattern::FileError) -> Self {
        match e {
            gf_pattern::FileError::Io { path, source } if source.kind() != std::io::ErrorKind::InvalidData => {
                Self::Input(format!("{}: {}", path.display(), source))
            }
            other => Self::Input(other.to_string()),
        }
    }
}

impl From<gf_scan::SettingsError> for StageError {
    fn from(e: gf_scan::SettingsError) -> Self {
        Self::Input(e.0)
    }
}

impl From<gf_render::SettingsError> for StageError {
    fn from(e: gf_render::SettingsError) -> Self {
        Self::Input(e.0)
    }
}
