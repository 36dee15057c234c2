//! Errors of the commands, split by exit code: bad input (2) versus everything else (1).

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// The user's input is wrong (a file, a field, a flag): exit code 2, nothing written.
    #[error("{0}")]
    Input(String),
    /// Reading or writing failed.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// Anything else.
    #[error(transparent)]
    Other(#[from] anyhow::Error),
}

impl CommandError {
    pub fn input(msg: impl Into<String>) -> Self {
        Self::Input(msg.into())
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    /// Process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Self::Input(_) => 2,
            Self::Io { .. } | Self::Other(_) => 1,
        }
    }
}

impl From<gf_pattern::FileError> for CommandError {
    fn from(e: gf_pattern::FileError) -> Self {
        gf_dataset::Error::from(e).into()
    }
}

impl From<gf_dataset::Error> for CommandError {
    fn from(e: gf_dataset::Error) -> Self {
        match e {
            gf_dataset::Error::Input(m) => Self::Input(m),
            gf_dataset::Error::Io { path, source } => Self::Io { path, source },
            gf_dataset::Error::Other(m) => Self::Other(anyhow::anyhow!(m)),
        }
    }
}

impl From<crate::templates::TemplateError> for CommandError {
    fn from(e: crate::templates::TemplateError) -> Self {
        Self::Input(e.0)
    }
}

impl From<gf_scan::SettingsError> for CommandError {
    fn from(e: gf_scan::SettingsError) -> Self {
        Self::Input(e.0)
    }
}

impl From<gf_render::SettingsError> for CommandError {
    fn from(e: gf_render::SettingsError) -> Self {
        Self::Input(e.0)
    }
}
