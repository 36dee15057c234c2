//! What the store holds: one record per task (`t/<garment>/<stage>`) and the run's meta record (`meta`).
//! Records are JSON, so a database can be inspected with any sled tool.

use gf_task::{ArtifactEntry, StageStats, TaskId};
use serde::{Deserialize, Serialize};

pub const META_KEY: &[u8] = b"meta";
pub const TASK_PREFIX: &[u8] = b"t/";

pub fn task_key(id: &TaskId) -> Vec<u8> {
    format!("t/{}/{}", id.garment, id.stage).into_bytes()
}

/// The durable state of a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum TaskState {
    /// Its upstream stage is not done yet.
    Waiting,
    /// Can be leased from `not_before_ms` (Unix milliseconds; 0 = at once).
    Ready { not_before_ms: u64 },
    /// Attempt `attempt` is held by `worker`. The deadline is not stored: a restarted coordinator gives every
    /// lease in flight a fresh one.
    Leased { attempt: u32, worker: String },
    /// Attempt `attempt` was accepted, with these files and stats. Exactly one attempt is ever accepted.
    /// (The stats are boxed: a task's state is in memory for every task of a run, most of them not done.)
    Done { attempt: u32, artifacts: Vec<ArtifactEntry>, stats: Box<StageStats> },
    /// Out of attempts, or failed permanently: a dead letter.
    Dead,
    /// Will not run: its upstream stage failed or produced nothing to work on.
    Skipped,
}

impl TaskState {
    pub fn is_terminal(&self) -> bool {
        matches!(self, TaskState::Done { .. } | TaskState::Dead | TaskState::Skipped)
    }

    pub fn name(&self) -> &'static str {
        match self {
            TaskState::Waiting => "waiting",
            TaskState::Ready { .. } => "ready",
            TaskState::Leased { .. } => "leased",
            TaskState::Done { .. } => "done",
            TaskState::Dead => "dead",
            TaskState::Skipped => "skipped",
        }
    }
}

/// One failed attempt, kept as the task's error history.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ErrorEntry {
    pub attempt: u32,
    /// `retryable`, `permanent`, `abandoned` or `expired`.
    pub class: String,
    pub message: String,
    pub worker: String,
}

/// A finished result put back in the queue (`garmentfarm dataset requeue`): what it was, kept as history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Requeued {
    /// When (Unix milliseconds).
    pub at_ms: u64,
    /// Why: `flag <name>`, `dead`, `failed`, or `upstream <stage> requeued` for a later stage.
    pub reason: String,
    /// The state it left: `done`, `dead` or `skipped`.
    pub state: String,
    /// The accepted attempt (0 when none was).
    pub attempt: u32,
    /// Its failure flags.
    pub fails: Vec<String>,
    /// The stage settings it ran with.
    pub settings: serde_json::Value,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskRecord {
    pub state: TaskState,
    /// The number of the last attempt handed out (0 = never leased).
    pub attempts: u32,
    /// Attempts held against the task (abandoned ones are not).
    pub held: u32,
    pub errors: Vec<ErrorEntry>,
    /// The task's own stage settings, when a requeue gave it new ones (none: the run config's section).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<serde_json::Value>,
    /// Earlier results of the task that were put back in the queue, oldest first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub requeued: Vec<Requeued>,
}

impl TaskRecord {
    pub fn new(state: TaskState) -> Self {
        Self { state, attempts: 0, held: 0, errors: Vec::new(), settings: None, requeued: Vec::new() }
    }

    pub fn encode(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("record serialises")
    }

    pub fn decode(bytes: &[u8]) -> Result<Self, String> {
        serde_json::from_slice(bytes).map_err(|e| e.to_string())
    }
}

/// The run: its resolved config, stored once at creation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    pub version: u32,
    pub config: super::config::RunConfig,
    /// The dataset folder's name (`data_folder` in the properties).
    pub folder: String,
}
