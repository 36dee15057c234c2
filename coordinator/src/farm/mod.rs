//! The farm: a coordinator that owns the task DAG of a run and leases its tasks to pull workers.
//!
//! Data flow: a dataset config (`config`) resolves into a `plan` (garments, tasks). `Farm` (`core`) holds the
//! state machine (`state`: DAG, ready queues, leases with fencing tokens, backoff, dead letters) over a
//! `Store` (`store`, with engines `store_sled` and `store_mem`) through group commit (`commit`). The gRPC
//! `service` validates calls with `gf-proto` and drives `Farm`; `server` runs it with the reaper, the sampler
//! and the writers of `dataset_properties.json` (`dataset_props`) and of the status file (`status`).
//! `metrics` counts dispatches in atomics and serves them to Prometheus. `artifacts` stages uploads and lands them in the 2021 layout. `run` is the one-machine pipeline (an
//! embedded coordinator and local workers). Errors are [`FarmError`].
//!
//! Architecture Invariant: the farm is a library under the command line: it never imports `commands`, `cli`,
//! `bench` or `CommandError` (the `farm_is_below_the_command_line` test reads these sources to keep it so).
//!
//! Architecture Invariant: the dataset folder holds only datapoint folders and files; the database, the
//! staged uploads and the status file live in the database folder beside it (`<DIR>.garmentfarm-db`), because
//! the 2021 loaders take every subfolder of a dataset for a datapoint.

pub mod artifacts;
pub mod commit;
pub mod config;
pub mod core;
pub mod dataset_props;
pub mod error;
pub mod metrics;
pub mod plan;
pub mod record;
pub mod run;
pub mod server;
pub mod service;
pub mod state;
pub mod status;
pub mod store;
pub mod store_mem;
pub mod store_sled;

pub use error::FarmError;

use std::path::{Path, PathBuf};

/// Where a run keeps its things.
#[derive(Debug, Clone)]
pub struct FarmPaths {
    /// The dataset folder (2021 layout).
    pub dataset: PathBuf,
    /// The database folder: the store, staged uploads, inputs, the status file.
    pub db: PathBuf,
}

impl FarmPaths {
    /// `db` or, by default, `<DIR>.garmentfarm-db` beside the dataset folder.
    pub fn new(dataset: &Path, db: Option<&Path>) -> Self {
        let db = db.map(Path::to_owned).unwrap_or_else(|| default_db(dataset));
        Self { dataset: dataset.to_owned(), db }
    }

    pub fn store(&self) -> PathBuf {
        self.db.join("store")
    }

    pub fn staging(&self) -> PathBuf {
        self.db.join("staging")
    }

    pub fn inputs(&self) -> PathBuf {
        self.db.join("inputs")
    }

    pub fn status_file(&self) -> PathBuf {
        self.db.join("status.json")
    }
}

/// `<parent>/<name>.garmentfarm-db`.
pub fn default_db(dataset: &Path) -> PathBuf {
    let name = dataset.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "dataset".into());
    dataset.with_file_name(format!("{name}.garmentfarm-db"))
}

#[cfg(test)]
mod tests {
    /// The farm's sources name nothing of the command line: the CLI converts from `FarmError`, never the
    /// other way round, so the farm can leave this crate without taking the CLI along.
    #[test]
    fn farm_is_below_the_command_line() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/farm");
        let banned = ["crate::commands", "crate::cli", "crate::bench", "crate::studio", "CommandError", "clap::"];
        let mut files = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            let text = std::fs::read_to_string(&p).unwrap();
            files += 1;
            for (n, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for b in banned {
                    // This test names them itself.
                    let here = p.file_name().is_some_and(|f| f == "mod.rs") && line.contains("let banned");
                    assert!(here || !code.contains(b), "{}:{}: the farm uses `{b}`: {line}", p.display(), n + 1);
                }
            }
        }
        assert!(files > 10, "read {files} files of {}", dir.display());
    }
}
