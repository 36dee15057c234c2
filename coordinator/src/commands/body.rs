//! `garmentfarm body` and the one place commands get a body from: a file (2021 unit rule) or our own.

use crate::cli::{BodyArgs, BodyMeasurementArgs};
use crate::dataset::atomic::write_atomic;
use crate::CommandError;
use glam::DVec3;
use std::path::Path;

/// A body ready for the solver and the checks: positions in cm (f64) and outward triangles.
#[derive(Debug, Clone)]
pub struct Body {
    /// Where it came from (a path, or `default body`), for messages and stats.
    pub name: String,
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl Body {
    fn from_mesh(name: String, m: &gf_body::BodyMesh) -> Self {
        Self { name, positions: m.positions.iter().map(|p| p.as_dvec3()).collect(), triangles: m.triangles.clone() }
    }
}

/// The measurements asked for on the command line over the default ones.
pub fn measurements(a: &BodyMeasurementArgs) -> gf_body::BodyMeasurements {
    let mut m = gf_body::BodyMeasurements::default();
    let set = |dst: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *dst = v;
        }
    };
    set(&mut m.height_cm, a.height);
    set(&mut m.bust_cm, a.bust);
    set(&mut m.waist_cm, a.waist);
    set(&mut m.hips_cm, a.hips);
    set(&mut m.shoulder_width_cm, a.shoulder_width);
    set(&mut m.arm_length_cm, a.arm_length);
    set(&mut m.inseam_cm, a.inseam);
    m
}

/// Load `path` (any OBJ; x100 below 2.2 units tall, x0.1 above 220) or build our default body.
pub fn load(path: Option<&Path>) -> Result<Body, CommandError> {
    match path {
        None => Ok(Body::from_mesh("default body".into(), &gf_body::default_body())),
        Some(p) => {
            let b = gf_body::load_obj(p).map_err(|e| CommandError::input(e.to_string()))?;
            for w in &b.warnings {
                tracing::warn!(body = %p.display(), "{w}");
            }
            Ok(Body::from_mesh(p.display().to_string(), &b.mesh))
        }
    }
}

pub fn run(args: &BodyArgs) -> Result<(), CommandError> {
    let m = measurements(&args.measurements);
    let mesh = gf_body::generate(&m).map_err(|e| CommandError::input(format!("body measurements: {e}")))?;
    write_atomic(&args.output, mesh.to_obj_string().as_bytes(), true)?;
    println!("wrote {} ({} vertices, {} triangles)", args.output.display(), mesh.positions.len(), mesh.triangles.len());
    Ok(())
}
