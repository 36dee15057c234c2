//! The seam between the farm and the stage code: a [`StageExecutor`] turns a task's inputs into files and
//! stats. Executors are synchronous library code; the worker runs them on a blocking thread.

use crate::{Stage, StageStats};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Everything a stage needs to run one task.
#[derive(Debug, Clone)]
pub struct TaskInput {
    pub stage: Stage,
    /// The datapoint's name, `<template>_<10 chars>`; output files are named after it.
    pub garment: String,
    /// The stage's seed for this garment (`stage_seed`): same garment, same numbers, on any worker.
    pub seed: u64,
    /// The stage's section of the dataset config (`sim`, `scan`, `render`), `{}` when absent.
    pub config: serde_json::Value,
    /// Input artifacts fetched from the coordinator: file name -> local path (e.g. `specification.json`,
    /// `<garment>_sim.obj`, and `body.obj` when the dataset uses an OBJ body).
    pub inputs: BTreeMap<String, PathBuf>,
}

/// What a successful task produced: files written into the scratch folder, and stats.
#[derive(Debug, Clone, Default)]
pub struct StageOutput {
    /// File names relative to the scratch folder; each must be on the stage's allow-list
    /// (`Stage::artifact_names`).
    pub files: Vec<String>,
    pub stats: StageStats,
}

/// How a failed task should be treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FailureClass {
    /// Try again later (with backoff), up to the dataset's `max_attempts`.
    Retryable,
    /// Will fail again: the task goes to the dead letters at once.
    Permanent,
    /// The worker gave the task back (shutting down); it is requeued at once and the attempt is not held
    /// against the task.
    Abandoned,
}

impl FailureClass {
    pub fn as_str(self) -> &'static str {
        match self {
            FailureClass::Retryable => "retryable",
            FailureClass::Permanent => "permanent",
            FailureClass::Abandoned => "abandoned",
        }
    }
}

/// A task that could not produce its result (a crash or an error, not a quality failure).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{class:?}: {message}")]
pub struct StageFailure {
    pub class: FailureClass,
    pub message: String,
}

impl StageFailure {
    pub fn retryable(message: impl Into<String>) -> Self {
        Self { class: FailureClass::Retryable, message: message.into() }
    }

    pub fn permanent(message: impl Into<String>) -> Self {
        Self { class: FailureClass::Permanent, message: message.into() }
    }
}

/// One stage's library code, as the worker calls it.
pub trait StageExecutor: Send + Sync + std::fmt::Debug {
    /// Run `task`, writing output files into `scratch` (an empty folder owned by this task). Call `progress`
    /// now and then during long work (the worker heartbeats on it; it is cheap). Must be deterministic in
    /// (task inputs, seed, config): the dataset is the same bytes whichever worker ran which task.
    fn execute(&self, task: &TaskInput, scratch: &Path, progress: &dyn Fn()) -> Result<StageOutput, StageFailure>;
}
