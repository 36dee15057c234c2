//! `garmentfarm bench ...`: every benchmark, one file per bench. They measure and report; they never
//! assert a speed (targets are read from their output, not from tests).
//!
//! `sample`, `mesh`, `drape`, `scenarios` (the design pipeline), `stages` (scan and render), `dispatch`
//! (lease + complete round trips through the farm's gRPC service), `crash` (the coordinator kill stress),
//! `studio` (the studio's redraw round trip and grid pages), `validate` (`dataset validate` throughput).
//! The benches sit above the libraries they measure (`farm`, `studio`, `commands`, `gf-worker`'s stages):
//! nothing below imports them.

pub mod crash;
pub mod dispatch;
pub mod drape;
pub mod mesh;
pub mod sample;
pub mod scenarios;
pub mod stages;
pub mod studio;
pub mod validate;

use crate::templates::{self, Template};
use crate::CommandError;
use std::path::PathBuf;

/// A rayon pool of `threads` threads for one measurement.
pub(crate) fn pool(threads: usize) -> Result<rayon::ThreadPool, CommandError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CommandError::Other(anyhow::anyhow!("thread pool: {e}")))
}

/// The reference templates (`../shared/reference/templates`) when present, else the built-in ones.
pub(crate) fn default_templates() -> Result<Vec<Template>, CommandError> {
    let reference = PathBuf::from("../shared/reference/templates");
    if reference.is_dir() {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&reference)
            .map_err(|e| CommandError::io(&reference, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        paths.sort();
        Ok(templates::load_all(&paths)?)
    } else {
        Ok(templates::builtin()?)
    }
}

/// The given template files, or [`default_templates`].
pub(crate) fn templates_or_default(paths: &[PathBuf]) -> Result<Vec<Template>, CommandError> {
    if paths.is_empty() {
        default_templates()
    } else {
        Ok(templates::load_all(paths)?)
    }
}

/// The median of `v` (NaN when empty).
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The `q` quantile of `v` (nearest rank).
pub(crate) fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}
