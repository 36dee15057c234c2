//! The farm's pull worker: a library, so that `garmentfarm worker`, `garmentfarm run` and the tests run the
//! same loop.
//!
//! [`run_worker`] keeps `jobs` slots busy: each slot leases a task from the coordinator (a unary long poll),
//! fetches its input artifacts into a scratch folder, runs the stage's [`gf_task::StageExecutor`] from the
//! [`Registry`] on a blocking thread while heartbeating, uploads the files it wrote, and completes the
//! attempt. Transport errors are retried with jittered exponential backoff; a stale attempt (the lease was
//! lost) drops the task; a shutdown signal abandons running leases (or lets them finish) and stops leasing.
//!
//! The stage code lives here too: [`stages`] drapes, scans and renders files (the `drape`, `scan` and
//! `render` commands call it as well), and [`register_stage_executors`] puts the real drape, scan and render
//! executors behind [`executors`] for every stage an embedding program left without one.

// tonic's interceptor and client signatures return `tonic::Status` (large) by design.
#![allow(clippy::result_large_err)]

mod client;
mod registry;
mod stage_executors;
pub mod stages;
mod transfer;
mod worker;

pub use client::{connect, ClientOptions, FarmClient};
pub use registry::{executors, register_global, Registry};
pub use stage_executors::register_stage_executors;
pub use transfer::sha256_file;
pub use worker::{run_worker, Shutdown, TermMode, WorkerError, WorkerOptions, WorkerReport};
