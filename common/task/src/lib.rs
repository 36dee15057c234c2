//! The farm's task vocabulary, shared by the coordinator, the workers and the stage code.
//!
//! A garment of a dataset goes through a DAG of [`Stage`]s (sample -> drape -> scan, drape -> render). One
//! execution of one stage for one garment is a task, named by a [`TaskId`]; each lease of it is an attempt,
//! whose number is the fencing token ([`Attempt`]). Stages other than sampling run on workers through a
//! [`StageExecutor`]: it gets a [`TaskInput`] (the garment, its seed, the stage config and the input files)
//! and returns a [`StageOutput`] (the files it wrote and its [`StageStats`]) or a [`StageFailure`].
//! File names that cross the network are [`ArtifactName`]s, checked against an allow-list.
//!
//! Architecture Invariant: no network, no async, no protobuf, no storage engine here; `gf-proto` converts
//! messages into these types and the coordinator persists them.

mod executor;
mod names;
mod requests;
mod stage;
mod stats;

pub use executor::{FailureClass, StageExecutor, StageFailure, StageOutput, TaskInput};
pub use names::{check_component, ArtifactName, NameError, MAX_NAME_LEN};
pub use requests::{
    ArtifactEntry, AttemptRef, Completion, FailReport, LeaseRequest, LeasedTask, RequeueRequest, RequeueSelect,
    UploadHeader,
};
pub use stage::{stage_seed, Attempt, Stage, TaskId, UnknownStage};
pub use stats::{StageStats, StatsError};
