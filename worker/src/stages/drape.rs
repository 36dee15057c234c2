//! The drape stage: sew and drape one spec on a body; outputs `<name>_sim.obj` (welded, normals, pattern
//! coordinates as `vt`), `<name>_sim_segmentation.txt` and `<name>_sim_stats.json` with the outcome and every
//! failure reason with its measured value. A failed drape is a result, not an error.

use super::body::Body;
use super::spec::{assemble_spec, load_spec, output_dir};
use super::StageError;
use gf_dataset::atomic::write_atomic;
use gf_mesh::obj::{garment_obj, segmentation_text, vertex_normals};
use gf_mesh::AssemblyOptions;
use gf_pattern::intersect::first_self_intersecting_panel;
use gf_sim::body_collider::MeshCollider;
use gf_sim::collider::Collider;
use gf_sim::config::SimConfig;
use gf_sim::fabric::FabricRecord;
use gf_sim::quality::{check, Failure};
use serde_json::json;
use std::ops::ControlFlow;
use std::path::Path;

/// Read a sim config (ours or 2021 sim-props); none = defaults.
pub fn load_config(path: Option<&Path>) -> Result<SimConfig, StageError> {
    match path {
        None => Ok(SimConfig::default()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| StageError::input(format!("{}: {e}", p.display())))?;
            SimConfig::from_json_str(&text).map_err(|e| StageError::input(format!("{}: {e}", p.display())))
        }
    }
}

/// What a drape produced, for the caller (CLI, farm worker, bench).
#[derive(Debug, Clone)]
pub struct DrapeSummary {
    pub name: String,
    pub failures: Vec<Failure>,
    pub nodes: usize,
    pub steps: usize,
    pub sewing_steps: usize,
    pub wall_seconds: f64,
    /// The fabric the garment was draped in (the config's fabric resolved for this garment).
    pub fabric: FabricRecord,
    /// Where the contact checks found problems (nodes of `<name>_sim.obj`); empty when not draped.
    pub locations: gf_sim::quality::Locations,
    pub stats: serde_json::Value,
}

/// Drape `spec_path` on `body` into `out_dir` (the library entry point behind the command). The fabric of a
/// config that samples one is drawn from `seed` (the farm's stage seed; none = from the garment's name).
pub fn drape_file(
    spec_path: &Path,
    body: &Body,
    cfg: &SimConfig,
    flip_seams: &[usize],
    seed: Option<u64>,
    out_dir: &Path,
) -> Result<DrapeSummary, StageError> {
    drape_file_observed(spec_path, body, cfg, flip_seams, seed, out_dir, &|_| ControlFlow::Continue(()))
}

/// [`drape_file`] calling `progress` after every solver step (the farm worker heartbeats on it, the studio
/// streams it); `Break` stops the drape, which is then an error (`cancelled`) and writes no mesh.
pub fn drape_file_observed(
    spec_path: &Path,
    body: &Body,
    cfg: &SimConfig,
    flip_seams: &[usize],
    seed: Option<u64>,
    out_dir: &Path,
    progress: &dyn Fn(&gf_sim::drape::Progress) -> ControlFlow<()>,
) -> Result<DrapeSummary, StageError> {
    let (name, spec) = load_spec(spec_path)?;
    body.check_fits(&spec, spec_path)?;
    output_dir(out_dir)?;
    let (mut cfg, fabric) = cfg.for_garment(seed.unwrap_or_else(|| super::scan::seed_from_name(&name)));
    if let Some(levels) = body.garmentcode_levels {
        cfg.waist_level_cm = cfg.waist_level_cm.or(Some(levels.waist_cm));
        cfg.strapless_level_cm = cfg.strapless_level_cm.or(Some(levels.strapless_cm));
    }
    let cfg = &cfg;
    let out = |suffix: &str| out_dir.join(format!("{name}_{suffix}"));
    let start = std::time::Instant::now();
    let finish = |failures: Vec<Failure>,
                  mut stats: serde_json::Value,
                  nodes,
                  steps,
                  sewing_steps,
                  locations|
     -> Result<DrapeSummary, StageError> {
        stats["fabric"] = json!(fabric);
        let text = gf_dataset::properties::to_text(&stats);
        write_atomic(&out("sim_stats.json"), text.as_bytes(), false)?;
        Ok(DrapeSummary {
            name: name.clone(),
            failures,
            nodes,
            steps,
            sewing_steps,
            wall_seconds: start.elapsed().as_secs_f64(),
            fabric: fabric.clone(),
            locations,
            stats,
        })
    };
    // SPEC B.7.4: a pattern that intersects itself is not simulated.
    if let Some(p) = first_self_intersecting_panel(&spec, gf_pattern::IntersectionTest::Curve) {
        let f = Failure {
            reason: "pattern_loading",
            measure: "self_intersecting_panel",
            value: p.0 as f64,
            threshold: 0.0,
        };
        let stats = json!({"name": name, "outcome": "failed", "fails": ["pattern_loading"], "failures": [&f],
            "panel": spec.panel(p).name});
        return finish(vec![f], stats, 0, 0, 0, Default::default());
    }
    let opts = AssemblyOptions {
        resolution_cm: cfg.resolution_cm,
        head_to_head_stitches: flip_seams.to_vec(),
        max_nodes: cfg.max_nodes,
    };
    let mut g = assemble_spec(spec_path, &spec, &opts)?;
    body.place(&mut g);
    // Sewing on a coarser mesh of the same spec (see `SimConfig::sewing_resolution`).
    let sewing_resolution = cfg.sewing_resolution(spec.format == gf_pattern::Format::GarmentCode);
    let coarse = if sewing_resolution > cfg.resolution_cm {
        let mut c =
            assemble_spec(spec_path, &spec, &AssemblyOptions { resolution_cm: sewing_resolution, ..opts.clone() })?;
        body.place(&mut c);
        let e =
            gf_mesh::Embedding::new(&g, &c).map_err(|e| StageError::input(format!("{}: {e}", spec_path.display())))?;
        Some((c, e))
    } else {
        None
    };
    let coarse = coarse.as_ref().map(|(garment, embedding)| gf_sim::drape::CoarseSewing {
        garment,
        embedding,
        resolution_cm: sewing_resolution,
    });
    let collider = MeshCollider::new(&body.positions, &body.triangles)
        .map_err(|e| StageError::input(format!("{}: {e}", body.name)))?;
    let collider = if cfg.floor { collider.with_floor() } else { collider };
    if let Some(floor) = collider.floor() {
        let lowest = g.positions.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        if lowest < floor {
            tracing::warn!(
                spec = %spec_path.display(),
                below_cm = floor - lowest,
                "the garment is placed through the floor the body stands on (its cloth there starts crumpled on \
                 it); GarmentCodeData drapes with no floor: \"floor\": false in the sim config"
            );
        }
    }
    let mut observe = |p: &gf_sim::drape::Progress| {
        tracing::debug!(
            sewing = p.sewing,
            step = p.step,
            measure = p.measure,
            cg = p.cg_iterations,
            contacts = p.contacts,
            self_contacts = p.self_contacts,
            kinetic = p.kinetic,
            "drape step"
        );
        progress(p)
    };
    let d = gf_sim::drape::drape_observed(&g, coarse, &collider, cfg, &mut observe).map_err(|e| {
        let gf_sim::model::ModelError::DegenerateTriangle(t) = e;
        let panel = g.panels.iter().find(|p| (p.first_triangle..p.first_triangle + p.triangle_count).contains(&t));
        let panel = panel.map_or("?", |p| p.name.as_str());
        StageError::input(format!(
            "{}: panel `{panel}`: {e} (a sliver: check the panel's vertices)",
            spec_path.display()
        ))
    })?;
    if d.log.cancelled {
        return Err(StageError::input(format!("{}: the drape was cancelled", spec_path.display())));
    }
    let body_edges = gf_geom::unique_edges(&body.triangles);
    let (measures, failures) = check(&g, &d, &collider, &body.positions, &body_edges, cfg);
    let normals = vertex_normals(&g, &d.weld, &d.positions);
    write_atomic(&out("sim.obj"), garment_obj(&g, &d.weld, &d.positions, Some(&normals)).as_bytes(), false)?;
    write_atomic(&out("sim_segmentation.txt"), segmentation_text(&d.weld.node_labels(&g)).as_bytes(), false)?;
    let reasons: Vec<&str> = failures.iter().map(|f| f.reason).collect();
    let l = &d.log;
    let stats = json!({
        "name": name,
        "body": body.name,
        "outcome": if failures.is_empty() { "ok" } else { "failed" },
        "fails": reasons,
        "failures": failures,
        "measures": &measures,
        "vertices": d.weld.node_count,
        "triangles": g.triangles.len(),
        "steps": l.steps,
        "sewing_steps": l.sewing_steps,
        "sewing_resolution_cm": l.sewing_resolution_cm,
        "reached_static": l.reached_static,
        "final_kinetic_energy": l.final_kinetic_energy,
        "final_moving_fraction": l.final_moving_fraction,
        "seam_max_gap_cm": l.seam_max_gap_cm,
        "sewing_gap_cm": l.sewing_gap_cm,
        "cg_iterations": l.cg_iterations,
        "cg_unconverged_steps": l.cg_unconverged_steps,
        "wall_time_s": l.wall_seconds,
        "attachments": attachments(&g, cfg),
    });
    finish(failures, stats, d.weld.node_count, l.steps, l.sewing_steps, measures.locations.clone())
}

/// What the attachments held (`null` when nothing): per attached label, the level and the vertices on its
/// edges within the attachment's reach, and for how long.
fn attachments(g: &gf_mesh::Garment, cfg: &SimConfig) -> serde_json::Value {
    let mut held = serde_json::Map::new();
    for (a, attachment) in gf_sim::model::Attached::ALL.iter().zip(cfg.attachments(0.0)) {
        let Some(attachment) = attachment else { continue };
        let on = g.on_edges_labelled(a.label());
        let vertices = on.iter().zip(&g.positions).filter(|(on, p)| **on && attachment.reaches(p.y)).count();
        if vertices > 0 {
            held.insert(a.label().into(), json!({"level_cm": attachment.level, "vertices": vertices}));
        }
    }
    if held.is_empty() {
        return serde_json::Value::Null;
    }
    held.insert("seconds".into(), json!(cfg.attachment_s));
    serde_json::Value::Object(held)
}
