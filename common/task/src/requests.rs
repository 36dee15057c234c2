//! The coordinator's requests in domain form, as `gf-proto` hands them over after validation.

use crate::{ArtifactName, Attempt, FailureClass, Stage, StageStats, TaskId};

/// A worker's request for work.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LeaseRequest {
    pub worker: String,
    /// Stages the worker can run (leased ones only).
    pub stages: Vec<Stage>,
    /// How long to wait for a task, in milliseconds.
    pub wait_ms: u32,
}

/// An attempt of a task, as named by a worker: the fencing token travels with the task id.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct AttemptRef {
    pub task: TaskId,
    pub attempt: Attempt,
}

/// One delivered file: its name and what its bytes must be.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ArtifactEntry {
    pub name: ArtifactName,
    pub size: u64,
    pub sha256: [u8; 32],
}

/// A worker delivers an attempt.
#[derive(Debug, Clone, PartialEq)]
pub struct Completion {
    pub at: AttemptRef,
    pub worker: String,
    pub artifacts: Vec<ArtifactEntry>,
    pub stats: StageStats,
}

/// A worker reports a failed attempt.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FailReport {
    pub at: AttemptRef,
    pub worker: String,
    pub class: FailureClass,
    pub message: String,
}

/// The header of an artifact upload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UploadHeader {
    pub at: AttemptRef,
    pub name: ArtifactName,
    pub size: u64,
}

/// A task as the coordinator hands it out with a lease.
#[derive(Debug, Clone, PartialEq)]
pub struct LeasedTask {
    pub at: AttemptRef,
    pub seed: u64,
    /// The stage's config section, a JSON object.
    pub config: serde_json::Value,
    /// Inputs to fetch before running.
    pub inputs: Vec<ArtifactEntry>,
    /// The lease lapses after this long without a heartbeat.
    pub lease_ms: u32,
}

/// Which finished tasks of a stage an operator puts back in the queue.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RequeueSelect {
    /// Done with this failure flag in its stats (`slid_off`, `static_equilibrium`, ...).
    Flag(String),
    /// Dead letters.
    Dead,
    /// Done with any failure flag, or dead.
    Failed,
}

/// An operator's request to run failed tasks of a stage again (`garmentfarm dataset requeue`), optionally
/// with new stage settings; the stages downstream of each task run again after it.
#[derive(Debug, Clone, PartialEq)]
pub struct RequeueRequest {
    /// A leased stage (drape, scan, render).
    pub stage: Stage,
    pub select: RequeueSelect,
    /// The stage's new settings section (a JSON object, checked by the coordinator), or none to keep each
    /// task's current settings.
    pub settings: Option<serde_json::Value>,
}
