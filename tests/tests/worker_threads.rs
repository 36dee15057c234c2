//! `--threads` holds for the stage executors of a worker: they run in the worker's own rayon pool, not in
//! rayon's global one. (A test process of its own: it replaces the drape executor with a probe.)

use gf_task::{Stage, StageExecutor, StageFailure, StageOutput, StageStats, TaskInput};
use gf_tests::{garmentfarm, read_json};
use serde_json::json;
use std::path::Path;
use std::sync::Arc;

/// A drape stand-in that writes the size of the rayon pool it runs on.
#[derive(Debug)]
struct ThreadsProbe;

impl StageExecutor for ThreadsProbe {
    fn execute(&self, task: &TaskInput, scratch: &Path, _progress: &dyn Fn()) -> Result<StageOutput, StageFailure> {
        let g = &task.garment;
        let name = format!("{g}_sim.obj");
        let text = format!("# threads {}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", rayon::current_num_threads());
        std::fs::write(scratch.join(&name), text).map_err(|e| StageFailure::retryable(e.to_string()))?;
        let seg = format!("{g}_sim_segmentation.txt");
        std::fs::write(scratch.join(&seg), "a\na\na\n").map_err(|e| StageFailure::retryable(e.to_string()))?;
        Ok(StageOutput { files: vec![name, seg], stats: StageStats::default() })
    }
}

#[test]
fn the_executors_of_a_run_use_the_threads_asked_for() {
    gf_worker::register_global(Stage::Drape, Arc::new(ThreadsProbe));
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.json");
    std::fs::write(
        &cfg,
        json!({"seed": 2, "templates": [{"builtin": "tee_basic", "count": 2}], "stages": ["sample", "drape"]})
            .to_string(),
    )
    .unwrap();
    // Rayon's global pool has one thread per core; ask for a number no machine's global pool has here.
    for threads in ["1", "3"] {
        let out = dir.path().join(format!("t{threads}"));
        let args = ["--threads", threads, "run", cfg.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
        assert_eq!(garmentfarm(&args), 0);
        let props = read_json(&out.join("dataset_properties.json"));
        assert_eq!(props["size"], 2);
        for e in std::fs::read_dir(&out).unwrap().filter_map(|e| e.ok()).filter(|e| e.path().is_dir()) {
            let name = e.file_name().to_string_lossy().into_owned();
            let obj = std::fs::read_to_string(e.path().join(format!("{name}_sim.obj"))).unwrap();
            assert!(obj.starts_with(&format!("# threads {threads}\n")), "{name}: {}", obj.lines().next().unwrap());
        }
    }
}
