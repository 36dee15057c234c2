//! `garmentfarm bench drape`: every template draped on a body for each resolution and thread count.

use super::{median, pool, templates_or_default};
use crate::cli::BenchDrapeArgs;
use crate::CommandError;
use std::path::PathBuf;

/// The body a drape bench uses: the given one, else the reference SMPL body if present, else ours.
pub(crate) fn bench_body(given: Option<&PathBuf>) -> Result<gf_worker::stages::body::Body, CommandError> {
    let reference_body = PathBuf::from("../shared/reference/bodies/f_smpl_template.obj");
    let body_path = given.cloned().or_else(|| reference_body.is_file().then_some(reference_body));
    let body = gf_worker::stages::body::load(body_path.as_deref())?;
    println!("body: {}", body.name);
    Ok(body)
}

/// Failure reasons of a drape, or "ok".
pub(crate) fn outcome(s: &gf_worker::stages::drape::DrapeSummary) -> String {
    if s.failures.is_empty() {
        "ok".to_owned()
    } else {
        s.failures.iter().map(|f| f.reason).collect::<Vec<_>>().join(",")
    }
}

/// Drape every template on a body for each resolution and thread count.
pub fn drape(args: &BenchDrapeArgs) -> Result<(), CommandError> {
    let ts = templates_or_default(&args.templates)?;
    let body = bench_body(args.body.as_ref())?;
    println!(
        "{:<30} {:>6} {:>4} {:>7} {:>6} {:>6} {:>8} {:>8}  outcome",
        "template", "res", "thr", "nodes", "sew", "steps", "ms/step", "wall s"
    );
    let scratch = std::env::temp_dir().join(format!("gf-bench-drape-{}", std::process::id()));
    let mut walls = Vec::new();
    for t in &ts {
        let spec_path = scratch.join(format!("{}.json", t.name));
        std::fs::create_dir_all(&scratch).map_err(|e| CommandError::io(&scratch, e))?;
        crate::dataset::atomic::write_atomic(&spec_path, t.spec.to_json_string().as_bytes(), false)?;
        for &res in &args.resolutions {
            for &threads in &args.threads {
                let cfg = gf_sim::config::SimConfig { resolution_cm: res, ..Default::default() };
                let s = pool(threads)?
                    .install(|| gf_worker::stages::drape::drape_file(&spec_path, &body, &cfg, &[], None, &scratch))?;
                let outcome = outcome(&s);
                let steps = s.steps + s.sewing_steps;
                println!(
                    "{:<30} {:>6.2} {:>4} {:>7} {:>6} {:>6} {:>8.1} {:>8.2}  {outcome}",
                    t.name,
                    res,
                    threads,
                    s.nodes,
                    s.sewing_steps,
                    s.steps,
                    s.wall_seconds * 1e3 / steps.max(1) as f64,
                    s.wall_seconds
                );
                if (res - gf_mesh::DEFAULT_RESOLUTION_CM).abs() < 1e-9
                    && threads == *args.threads.iter().max().unwrap_or(&1)
                {
                    walls.push(s.wall_seconds);
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    if !walls.is_empty() {
        println!("median wall time at the default resolution, most threads: {:.2} s (target < 10 s)", median(walls));
    }
    Ok(())
}
