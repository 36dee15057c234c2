//! The farm's gRPC boundary. The only crate that knows protobuf.
//!
//! - [`pb`]: the messages and the tonic client/server of `proto/farm.proto`, generated at build time.
//! - [`convert`]: `TryFrom<pb::X>` into the `gf-task` domain types; every field is checked here (names on the
//!   allow-list, known stages, attempts from 1, sizes, hashes, stats), so the coordinator only ever sees
//!   valid requests.
//! - [`Error`]: what a farm call can fail with, and its one exhaustive mapping to `tonic::Status`.
//! - [`auth`]: bearer tokens, compared in constant time, with optional per-worker tokens.

// tonic's interceptor and client signatures return `tonic::Status` (large) by design.
#![allow(clippy::result_large_err)]

pub mod auth;
pub mod convert;
mod error;

pub use error::Error;

/// Generated protobuf messages and gRPC stubs (package `garmentfarm.v1`).
#[allow(missing_debug_implementations, clippy::all, clippy::pedantic)]
pub mod pb {
    tonic::include_proto!("garmentfarm.v1");
}

/// Largest message the service accepts or sends (a 1 MiB upload chunk plus headers fits many times).
pub const MAX_MESSAGE_BYTES: usize = 4 * 1024 * 1024;
/// Chunk size of uploads and downloads.
pub const CHUNK_BYTES: usize = 1024 * 1024;
