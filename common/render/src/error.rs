//! The error type of the crate: bad scenes and options, named by the data that is wrong.

use thiserror::Error;

/// Why a render could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RenderError {
    /// A mesh of the scene cannot be drawn safely.
    #[error("mesh `{mesh}`: {message}")]
    Mesh { mesh: String, message: String },
    /// An option is out of range.
    #[error("render options: {0}")]
    Options(String),
    /// The render passed its deadline (the caller's wall-time budget).
    #[error("the render passed its wall-time budget")]
    OutOfTime,
    /// The PNG encoder failed (it does not for valid images; kept so nothing panics).
    #[error("png encoding: {0}")]
    Png(String),
}
