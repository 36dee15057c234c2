//! The farm's stage executors for drape, scan and render: the same library code as the `drape`, `scan` and
//! `render` commands, behind `gf_task::StageExecutor`. A drape that fails its quality checks is a successful
//! task whose stats carry the failure lists; only errors (bad input, I/O) fail the task.

use crate::stages::body::{self, Body};
use crate::stages::StageError;
use gf_task::{Stage, StageExecutor, StageFailure, StageOutput, StageStats, TaskInput};
use std::path::Path;
use std::sync::Arc;

fn failure(e: impl Into<StageError>) -> StageFailure {
    match e.into() {
        // The same input fails the same way on any worker.
        StageError::Input(m) => StageFailure::permanent(m),
        other => StageFailure::retryable(other.to_string()),
    }
}

fn input<'a>(task: &'a TaskInput, name: &str) -> Result<&'a Path, StageFailure> {
    task.inputs
        .get(name)
        .map(|p| p.as_path())
        .ok_or_else(|| StageFailure::permanent(format!("{}: input `{name}` missing", task.garment)))
}

/// The task's body: the garment's own (`<name>_body.json`, when the run samples bodies), the run's OBJ, or
/// our default body.
fn task_body(task: &TaskInput) -> Result<Body, StageFailure> {
    let record = task.inputs.get(&gf_dataset::layout::body_json(&task.garment));
    let obj = task.inputs.get(gf_dataset::layout::BODY_INPUT);
    let mut b = match record {
        Some(r) => body::load_record(r),
        None => body::load(obj.map(|p| p.as_path())),
    }
    .map_err(failure)?;
    // Named by file, not by where this worker keeps it: the stats are the same bytes on any worker.
    if let Some(name) = record.or(obj).and_then(|p| p.file_name()) {
        b.name = name.to_string_lossy().into_owned();
    }
    Ok(b)
}

#[derive(Debug)]
struct DrapeExecutor;

impl StageExecutor for DrapeExecutor {
    fn execute(&self, task: &TaskInput, scratch: &Path, progress: &dyn Fn()) -> Result<StageOutput, StageFailure> {
        // The spec under the garment's name, so outputs are named after it.
        let spec = scratch.join(format!("{}.json", task.garment));
        std::fs::copy(input(task, gf_dataset::layout::SPEC_FILE)?, &spec)
            .map_err(|e| StageFailure::retryable(e.to_string()))?;
        let cfg = if task.config.as_object().is_none_or(|m| m.is_empty()) {
            gf_sim::config::SimConfig::default()
        } else {
            gf_sim::config::SimConfig::from_json_str(&task.config.to_string())
                .map_err(|e| StageFailure::permanent(format!("sim settings: {e}")))?
        };
        let body = task_body(task)?;
        let s = crate::stages::drape::drape_file_observed(&spec, &body, &cfg, &[], Some(task.seed), scratch, &|_| {
            progress();
            std::ops::ControlFlow::Continue(())
        })
        .map_err(failure)?;
        let _ = std::fs::remove_file(&spec);
        // The stats file without its wall-clock time (that is `sim_time` in the properties): a dataset is the
        // same bytes however often it was run.
        let mut file_stats = s.stats.clone();
        if let Some(o) = file_stats.as_object_mut() {
            o.remove("wall_time_s");
        }
        let stats_file = scratch.join(format!("{}_sim_stats.json", task.garment));
        gf_dataset::atomic::write_atomic(&stats_file, gf_dataset::properties::to_text(&file_stats).as_bytes(), false)
            .map_err(failure)?;
        let mut stats =
            StageStats { fails: s.failures.iter().map(|f| f.reason.to_owned()).collect(), ..Default::default() };
        stats.fails.dedup();
        stats.values.insert("fin_frame".into(), (s.steps as u64).into());
        stats.values.insert("vertices".into(), (s.nodes as u64).into());
        stats.timings.insert("sim_time".into(), s.wall_seconds);
        stats.records.insert("fabric".into(), serde_json::json!(s.fabric));
        if let Some(m) = &body.measurements {
            stats.records.insert("body".into(), serde_json::json!(gf_body::BodyRecord::new(m)));
        }
        let names = Stage::Drape.artifact_names(&task.garment);
        // A pattern that could not be meshed has no mesh, only its stats.
        let files = if s.nodes > 0 { names } else { names[2..].to_vec() };
        Ok(StageOutput { files, stats })
    }
}

/// A stage cut short by its wall-time budget: a finished task with no files and the `timeout` flag (as a
/// drape's), so the garment joins its stage's failure list and the worker goes on with the next task.
/// Its wall time is the stage's timing, as for any task.
fn timed_out() -> StageOutput {
    StageOutput { files: Vec::new(), stats: StageStats { fails: vec!["timeout".into()], ..Default::default() } }
}

#[derive(Debug)]
struct ScanExecutor;

impl StageExecutor for ScanExecutor {
    fn execute(&self, task: &TaskInput, scratch: &Path, progress: &dyn Fn()) -> Result<StageOutput, StageFailure> {
        let g = &task.garment;
        let mesh = input(task, &format!("{g}_sim.obj"))?;
        let seg = input(task, &format!("{g}_sim_segmentation.txt"))?;
        let settings = gf_scan::ScanSettings::from_json(&task.config, Some(task.seed))
            .map_err(|e| StageFailure::permanent(e.to_string()))?;
        let body = task_body(task)?;
        progress();
        let s = crate::stages::scan::scan_files(mesh, seg, &body, &settings, scratch).map_err(failure)?;
        if s.timed_out {
            return Ok(timed_out());
        }
        let mut stats = StageStats::default();
        stats.values.insert("faces_removed".into(), (s.faces_removed as u64).into());
        Ok(StageOutput { files: Stage::Scan.artifact_names(g), stats })
    }
}

#[derive(Debug)]
struct RenderExecutor;

impl StageExecutor for RenderExecutor {
    fn execute(&self, task: &TaskInput, scratch: &Path, progress: &dyn Fn()) -> Result<StageOutput, StageFailure> {
        let g = &task.garment;
        let mesh = input(task, &format!("{g}_sim.obj"))?;
        let settings =
            gf_render::RenderSettings::from_json(&task.config).map_err(|e| StageFailure::permanent(e.to_string()))?;
        let body = task_body(task)?;
        progress();
        let s = crate::stages::render::render_files(mesh, None, &body, &settings, scratch).map_err(failure)?;
        if s.timed_out {
            return Ok(timed_out());
        }
        let mut stats = StageStats::default();
        stats.timings.insert("render_time".into(), s.seconds);
        let files = s.outputs.iter().filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
        Ok(StageOutput { files, stats })
    }
}

/// Register the real executors for every leased stage that has none yet (an embedding program, such as the
/// test binary, may have registered its own first).
pub fn register_stage_executors() {
    let have = crate::executors();
    let ours: [(Stage, Arc<dyn StageExecutor>); 3] = [
        (Stage::Drape, Arc::new(DrapeExecutor)),
        (Stage::Scan, Arc::new(ScanExecutor)),
        (Stage::Render, Arc::new(RenderExecutor)),
    ];
    for (stage, e) in ours {
        if have.get(stage).is_none() {
            crate::register_global(stage, e);
        }
    }
}
