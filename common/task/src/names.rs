//! Names that cross the network: garment names and artifact file names, checked against an allow-list so
//! that no name can reach outside its folder (no `/`, `\`, `..`, absolute paths, NUL, control characters).

use serde::{Deserialize, Serialize};
use std::fmt;

/// Longest accepted name, in bytes (below every file system's component limit of 255).
pub const MAX_NAME_LEN: usize = 200;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    #[error("empty name")]
    Empty,
    #[error("name of {0} bytes is longer than {MAX_NAME_LEN}")]
    TooLong(usize),
    #[error("name `{0}` has a character outside [A-Za-z0-9._-]")]
    BadChar(String),
    #[error("name `{0}` starts with a dot or contains `..`")]
    Dots(String),
    #[error("`{name}` is not a file a {stage} task may deliver")]
    NotAllowed { name: String, stage: String },
}

/// Check a single path component: `[A-Za-z0-9._-]{1,200}`, no leading dot, no `..`. Garment names,
/// template names and artifact names all obey it.
pub fn check_component(name: &str) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(NameError::Empty);
    }
    if name.len() > MAX_NAME_LEN {
        return Err(NameError::TooLong(name.len()));
    }
    if !name.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-')) {
        return Err(NameError::BadChar(name.escape_default().to_string()));
    }
    if name.starts_with('.') || name.contains("..") {
        return Err(NameError::Dots(name.to_owned()));
    }
    Ok(())
}

/// A file name inside a datapoint folder, valid as a single path component.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct ArtifactName(String);

impl ArtifactName {
    pub fn new(name: impl Into<String>) -> Result<Self, NameError> {
        let name = name.into();
        check_component(&name)?;
        Ok(Self(name))
    }

    /// A name that a task of `stage` for `garment` may deliver (the stage's allow-list).
    pub fn for_stage(name: impl Into<String>, stage: crate::Stage, garment: &str) -> Result<Self, NameError> {
        let n = Self::new(name)?;
        if !stage.artifact_names(garment).contains(&n.0) {
            return Err(NameError::NotAllowed { name: n.0, stage: stage.to_string() });
        }
        Ok(n)
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl TryFrom<String> for ArtifactName {
    type Error = NameError;
    fn try_from(s: String) -> Result<Self, NameError> {
        Self::new(s)
    }
}

impl From<ArtifactName> for String {
    fn from(n: ArtifactName) -> String {
        n.0
    }
}

impl fmt::Display for ArtifactName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Stage;

    #[test]
    fn traversal_and_odd_names_are_refused() {
        for bad in ["", "..", "../x", "a/b", "/etc/passwd", "a\0b", ".hidden", "a..b", "a b", "c:\\x", "é"] {
            assert!(ArtifactName::new(bad).is_err(), "{bad:?} accepted");
        }
        assert!(ArtifactName::new("x".repeat(MAX_NAME_LEN + 1)).is_err());
        assert!(ArtifactName::new("tee_ABC_sim.obj").is_ok());
    }

    #[test]
    fn stage_allow_list() {
        assert!(ArtifactName::for_stage("tee_A_sim.obj", Stage::Drape, "tee_A").is_ok());
        assert!(ArtifactName::for_stage("tee_B_sim.obj", Stage::Drape, "tee_A").is_err());
        assert!(ArtifactName::for_stage("specification.json", Stage::Drape, "tee_A").is_err());
        assert!(ArtifactName::for_stage("tee_A_camera_back.png", Stage::Render, "tee_A").is_ok());
    }
}
