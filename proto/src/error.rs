//! Errors of farm calls and their mapping to gRPC status codes. Internal details are logged, not sent.

/// Everything a farm call can fail with.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// No bearer token, or a wrong one.
    #[error("missing or invalid bearer token")]
    Unauthenticated,
    /// A per-worker token used under another worker id.
    #[error("{0}")]
    PermissionDenied(String),
    /// A malformed request: the message names the field.
    #[error("{0}")]
    InvalidArgument(String),
    /// The attempt is not the task's current lease (fencing): the caller lost its lease.
    #[error("task {task}: attempt {attempt} is stale ({current})")]
    StaleAttempt { task: String, attempt: u32, current: String },
    /// No such task or artifact.
    #[error("{0}")]
    NotFound(String),
    /// The same attempt is being completed by another call right now; retry.
    #[error("{0}")]
    Busy(String),
    /// A message or an upload beyond the limits.
    #[error("{0}")]
    TooLarge(String),
    /// The coordinator is shutting down.
    #[error("coordinator is shutting down")]
    ShuttingDown,
    /// The task store failed (details are logged by the coordinator).
    #[error("store: {0}")]
    Storage(String),
    /// A file operation failed (details are logged by the coordinator).
    #[error("io: {0}")]
    Io(String),
}

impl From<Error> for tonic::Status {
    fn from(e: Error) -> Self {
        match e {
            Error::Unauthenticated => tonic::Status::unauthenticated(e.to_string()),
            Error::PermissionDenied(m) => tonic::Status::permission_denied(m),
            Error::InvalidArgument(m) => tonic::Status::invalid_argument(m),
            Error::StaleAttempt { .. } => tonic::Status::failed_precondition(e.to_string()),
            Error::NotFound(m) => tonic::Status::not_found(m),
            Error::Busy(m) => tonic::Status::aborted(m),
            Error::TooLarge(m) => tonic::Status::resource_exhausted(m),
            Error::ShuttingDown => tonic::Status::unavailable(e.to_string()),
            Error::Storage(m) => {
                tracing::error!(error = %m, "task store failure");
                tonic::Status::internal("internal error (task store)")
            }
            Error::Io(m) => {
                tracing::error!(error = %m, "file failure");
                tonic::Status::internal("internal error (files)")
            }
        }
    }
}
