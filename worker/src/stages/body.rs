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
    /// The measurements of a body we built (none for a body read from a file, or our default one): garments,
    /// made around the default body, are placed by them.
    pub measurements: Option<gf_body::BodyMeasurements>,
    /// Our own body (the default or one we built): T-pose in the 2021 frame, origin near the pelvis.
    pub ours: bool,
}

impl Body {
    fn from_mesh(name: String, m: &gf_body::BodyMesh) -> Self {
        Self {
            name,
            positions: m.positions.iter().map(|p| p.as_dvec3()).collect(),
            triangles: m.triangles.clone(),
            measurements: None,
            ours: false,
        }
    }

    /// A body we built from `m`.
    pub fn generated(name: &str, mesh: &gf_body::BodyMesh, m: gf_body::BodyMeasurements) -> Self {
        Self { measurements: Some(m), ours: true, ..Self::from_mesh(name.to_owned(), mesh) }
    }

    /// Refuse to dress a GarmentCode spec on our own body: GarmentCode places its panels around its A-pose
    /// bodies standing at y = 0, a metre away from ours (GARMENTCODE.md 2.7).
    pub fn check_fits(&self, spec: &gf_pattern::Spec, spec_path: &Path) -> Result<(), CommandError> {
        if spec.format == gf_pattern::Format::GarmentCode && self.ours {
            return Err(CommandError::input(format!(
                "{}: a GarmentCode spec is placed for GarmentCode's A-pose bodies (feet at y = 0), not for {}; \
                 give the body it was made for, e.g. --body mean_all.obj",
                spec_path.display(),
                self.name
            )));
        }
        Ok(())
    }

    /// Move each panel of `g` (placed around the default body) as a whole to where its centroid goes on this
    /// body, so it starts as clear of it as of the default one. Nothing moves on the default body or on a
    /// body read from a file.
    pub fn place(&self, g: &mut gf_mesh::Garment) {
        let Some(m) = self.measurements.filter(|m| *m != gf_body::BodyMeasurements::default()) else {
            return;
        };
        let mut sums = vec![(DVec3::ZERO, 0usize); g.panels.len()];
        for (p, k) in g.positions.iter().zip(&g.vertex_panel) {
            sums[k.0].0 += *p;
            sums[k.0].1 += 1;
        }
        let shifts: Vec<DVec3> = sums
            .iter()
            .map(|&(sum, n)| {
                let c = sum / n.max(1) as f64;
                DVec3::from(gf_body::place_for(&m, c.to_array())) - c
            })
            .collect();
        for (p, k) in g.positions.iter_mut().zip(&g.vertex_panel) {
            *p += shifts[k.0];
        }
    }
}

/// The measurements asked for on the command line over the default ones.
pub fn measurements(a: &BodyMeasurementArgs) -> gf_body::BodyMeasurements {
    let sex = a.sex.as_deref().and_then(gf_body::Sex::parse).unwrap_or_default();
    let mut m = gf_body::BodyMeasurements::defaults(sex);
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
        None => Ok(Body { ours: true, ..Body::from_mesh("default body".into(), &gf_body::default_body()) }),
        Some(p) => {
            let b = gf_body::load_obj(p).map_err(|e| CommandError::input(e.to_string()))?;
            for w in &b.warnings {
                tracing::warn!(body = %p.display(), "{w}");
            }
            Ok(Body::from_mesh(p.display().to_string(), &b.mesh))
        }
    }
}

/// The measurements of a `<name>_body.json` record.
pub fn from_record(path: &Path) -> Result<gf_body::BodyMeasurements, CommandError> {
    let text = std::fs::read_to_string(path).map_err(|e| CommandError::input(format!("{}: {e}", path.display())))?;
    gf_body::BodyRecord::from_json(&text)
        .and_then(|r| r.measurements())
        .map_err(|e| CommandError::input(format!("{}: {e}", path.display())))
}

/// Our body built from a `<name>_body.json` record.
pub fn load_record(path: &Path) -> Result<Body, CommandError> {
    let m = from_record(path)?;
    let mesh = gf_body::generate(&m).map_err(|e| CommandError::input(format!("{}: {e}", path.display())))?;
    Ok(Body::generated(&path.display().to_string(), &mesh, m))
}

pub fn run(args: &BodyArgs) -> Result<(), CommandError> {
    let m = match &args.from {
        Some(p) => from_record(p)?,
        None => measurements(&args.measurements),
    };
    let mesh = gf_body::generate(&m).map_err(|e| CommandError::input(format!("body measurements: {e}")))?;
    write_atomic(&args.output, mesh.to_obj_string().as_bytes(), true)?;
    println!("wrote {} ({} vertices, {} triangles)", args.output.display(), mesh.positions.len(), mesh.triangles.len());
    Ok(())
}
