//! The one place the stages get a body from: a file (2021 unit rule), a `<name>_body.json` record, or our own.

use super::StageError;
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
    /// GarmentCode's attachment levels of a body read from a file, from its measurement file beside it
    /// ([`gf_body::garmentcode_levels`]): where the drape attaches GarmentCode's waistbands and strapless tops.
    pub garmentcode_levels: Option<gf_body::GarmentCodeLevels>,
}

impl Body {
    fn from_mesh(name: String, m: &gf_body::BodyMesh) -> Self {
        Self {
            name,
            positions: m.positions.iter().map(|p| p.as_dvec3()).collect(),
            triangles: m.triangles.clone(),
            measurements: None,
            ours: false,
            garmentcode_levels: None,
        }
    }

    /// A body we built from `m`.
    pub fn generated(name: &str, mesh: &gf_body::BodyMesh, m: gf_body::BodyMeasurements) -> Self {
        Self { measurements: Some(m), ours: true, ..Self::from_mesh(name.to_owned(), mesh) }
    }

    /// Refuse to dress a GarmentCode spec on our own body: GarmentCode places its panels around its A-pose
    /// bodies standing at y = 0, a metre away from ours (GARMENTCODE.md 2.7).
    pub fn check_fits(&self, spec: &gf_pattern::Spec, spec_path: &Path) -> Result<(), StageError> {
        if spec.format == gf_pattern::Format::GarmentCode && self.ours {
            return Err(StageError::input(format!(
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

/// Load `path` (any OBJ; x100 below 2.2 units tall, x0.1 above 220; or a `<name>_body.json` record, our body
/// rebuilt from it, which garments are placed by as the farm places them) or build our default body.
pub fn load(path: Option<&Path>) -> Result<Body, StageError> {
    match path {
        None => Ok(Body { ours: true, ..Body::from_mesh("default body".into(), &gf_body::default_body()) }),
        Some(p) if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) => load_record(p),
        Some(p) => {
            let b = gf_body::load_obj(p).map_err(|e| StageError::input(e.to_string()))?;
            for w in &b.warnings {
                tracing::warn!(body = %p.display(), "{w}");
            }
            let garmentcode_levels = gf_body::garmentcode_levels(p).map_err(|e| StageError::input(e.to_string()))?;
            Ok(Body { garmentcode_levels, ..Body::from_mesh(p.display().to_string(), &b.mesh) })
        }
    }
}

/// The measurements of a `<name>_body.json` record.
pub fn from_record(path: &Path) -> Result<gf_body::BodyMeasurements, StageError> {
    let text = std::fs::read_to_string(path).map_err(|e| StageError::input(format!("{}: {e}", path.display())))?;
    gf_body::BodyRecord::from_json(&text)
        .and_then(|r| r.measurements())
        .map_err(|e| StageError::input(format!("{}: {e}", path.display())))
}

/// Our body built from a `<name>_body.json` record.
pub fn load_record(path: &Path) -> Result<Body, StageError> {
    let m = from_record(path)?;
    let mesh = gf_body::generate(&m).map_err(|e| StageError::input(format!("{}: {e}", path.display())))?;
    Ok(Body::generated(&path.display().to_string(), &mesh, m))
}
