//! Loading any OBJ body with `tobj`, in centimetres by the 2021 unit rule, with its defects reported.

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::error::{BodyError, BodyWarning};
use crate::mesh::BodyMesh;
use crate::mesh_validation::TopologyReport;
use crate::self_intersection;

/// A body read from an OBJ file, in centimetres, and what is wrong with it.
#[derive(Debug, Clone)]
pub struct LoadedBody {
    /// The file it came from.
    pub path: PathBuf,
    /// Positions already multiplied by `scale`, about the origin (never re-centred).
    pub mesh: BodyMesh,
    /// The factor applied to the file's coordinates: 100 (metres), 0.1 (millimetres) or 1 (centimetres).
    pub scale: f32,
    /// Every edge has exactly two faces.
    pub watertight: bool,
    /// Edge and vertex statistics behind `watertight` and the warnings.
    pub topology: TopologyReport,
    /// Defects we accept but report: like the original, any OBJ can be a collider.
    pub warnings: Vec<BodyWarning>,
}

/// Bounding-box height (along Y) below which a body is in metres, and above which (x 100) in millimetres:
/// the original's `scale_to_cm` with its 220 cm maximum body height (SPEC B.7.3).
const MAX_HEIGHT_CM: f32 = 220.0;

/// The unit factor for a body whose Y extent in file units is `height`: x100 below 2.2 (metres), x0.1 above
/// 220 (millimetres), else 1 (centimetres).
pub fn unit_scale(height: f32) -> f32 {
    if height < MAX_HEIGHT_CM / 100.0 {
        100.0
    } else if height > MAX_HEIGHT_CM {
        0.1
    } else {
        1.0
    }
}

/// Reads an OBJ body: polygons are triangulated (as fans), all objects and groups become one mesh, and the
/// coordinates are scaled to centimetres about the origin by [`unit_scale`].
///
/// Positions follow their first use by a face (tobj's order); vertices no face uses are dropped. We read the
/// position index of each face corner only (tobj's `single_index` would split vertices along texture seams
/// and make a closed body look open). Vertices shared between objects or groups of one file are welded back
/// together (tobj numbers each object on its own) when their coordinates are bitwise equal.
///
/// Fails on a file that cannot be read or parsed, that has no vertices or no faces, with a non-finite
/// coordinate, or with a face index out of range; every error names the file. A body that is open,
/// misoriented, inside out or self-intersecting loads with [`LoadedBody::warnings`].
pub fn load_obj(path: impl AsRef<Path>) -> Result<LoadedBody, BodyError> {
    let path = path.as_ref().to_path_buf();
    let text = std::fs::read_to_string(&path).map_err(|source| BodyError::Read { path: path.clone(), source })?;
    prescan(&path, &text)?;
    let options = tobj::LoadOptions { single_index: false, triangulate: true, ignore_points: true, ignore_lines: true };
    // Materials do not matter for a collider: `mtllib` lines load nothing.
    let (models, _materials) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| Ok(Default::default()))
        .map_err(|source| BodyError::Obj { path: path.clone(), source })?;
    let mut mesh = merge_models(&models);
    if mesh.triangles.is_empty() {
        return Err(BodyError::NoFaces { path });
    }
    let (lo, hi) = mesh.bounds().ok_or_else(|| BodyError::NoVertices { path: path.clone() })?;
    let scale = unit_scale(hi.y - lo.y);
    if scale != 1.0 {
        for p in &mut mesh.positions {
            *p *= scale;
        }
    }
    let topology = mesh.topology();
    let warnings = warnings(&mesh, &topology);
    Ok(LoadedBody { path, watertight: topology.is_watertight(), mesh, scale, topology, warnings })
}

/// The checks tobj does not make, or makes without saying where: vertex and face counts, finite coordinates,
/// face indices in range (OBJ indices are 1-based, negative ones count back from the last vertex so far).
fn prescan(path: &Path, text: &str) -> Result<(), BodyError> {
    let total = text.lines().filter(|l| l.split_whitespace().next() == Some("v")).count();
    if total == 0 {
        return Err(BodyError::NoVertices { path: path.to_path_buf() });
    }
    let mut seen = 0;
    let mut faces = 0;
    for (k, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                seen += 1;
                // Unparsable numbers are left to tobj's parser; here only values that parse but are not finite.
                if words.take(3).filter_map(|w| w.parse::<f32>().ok()).any(|c| !c.is_finite()) {
                    return Err(BodyError::NonFiniteVertex { path: path.to_path_buf(), vertex: seen, line: k + 1 });
                }
            }
            Some("f") => {
                faces += 1;
                for corner in words {
                    let Some(Ok(index)) = corner.split('/').next().map(str::parse::<i64>) else {
                        continue;
                    };
                    let resolved = if index < 0 { seen as i64 + index + 1 } else { index };
                    if resolved < 1 || resolved > total as i64 {
                        let (line, count) = (k + 1, total);
                        return Err(BodyError::FaceIndexOutOfRange { path: path.to_path_buf(), line, index, count });
                    }
                }
            }
            _ => {}
        }
    }
    if faces == 0 {
        return Err(BodyError::NoFaces { path: path.to_path_buf() });
    }
    Ok(())
}

/// One mesh from all of tobj's models, welding vertices that two models share.
fn merge_models(models: &[tobj::Model]) -> BodyMesh {
    let mut mesh = BodyMesh::default();
    let mut first_of: std::collections::HashMap<[u32; 3], u32> = Default::default();
    for model in models {
        let m = &model.mesh;
        let base = mesh.positions.len();
        let remap: Vec<u32> = m
            .positions
            .chunks_exact(3)
            .map(|c| {
                let p = Vec3::new(c[0], c[1], c[2]);
                let key = p.to_array().map(f32::to_bits);
                match first_of.get(&key) {
                    // Only weld across models: duplicates within one are the file's own topology.
                    Some(&v) if (v as usize) < base => v,
                    _ => {
                        let v = mesh.positions.len() as u32;
                        first_of.entry(key).or_insert(v);
                        mesh.positions.push(p);
                        v
                    }
                }
            })
            .collect();
        // tobj has checked every index against its model's positions.
        mesh.triangles.extend(
            m.indices.chunks_exact(3).map(|t| [remap[t[0] as usize], remap[t[1] as usize], remap[t[2] as usize]]),
        );
    }
    mesh
}

fn warnings(mesh: &BodyMesh, topology: &TopologyReport) -> Vec<BodyWarning> {
    let mut w = Vec::new();
    if !topology.is_watertight() {
        w.push(BodyWarning::NotWatertight {
            boundary_edges: topology.boundary_edges,
            non_manifold_edges: topology.non_manifold_edges,
        });
    }
    if topology.misoriented_edges > 0 {
        w.push(BodyWarning::Misoriented { edges: topology.misoriented_edges });
    }
    if topology.degenerate_triangles > 0 {
        w.push(BodyWarning::Degenerate { triangles: topology.degenerate_triangles });
    }
    let volume = mesh.volume();
    if volume <= 0.0 {
        w.push(BodyWarning::InsideOut { volume_cm3: volume });
    }
    let pairs = self_intersection::intersecting_pairs(mesh, usize::MAX).len();
    if pairs > 0 {
        w.push(BodyWarning::SelfIntersecting { pairs });
    }
    w
}

/// The planes GarmentCodeData's simulator attaches labelled edges to (GARMENTCODE.md 4), from a GarmentCode
/// body's measurements (cm, feet at y = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GarmentCodeLevels {
    /// `height - head_l - waist_line`: where `lower_interface` edges (waistbands) are held.
    pub waist_cm: f64,
    /// `height - head_l - armscye_depth`: where `strapless_top` edges are held.
    pub strapless_cm: f64,
}

/// The attachment levels of the body in `obj`, from GarmentCode's measurement file beside it (`mean_all.yaml`
/// for `mean_all.obj`, GarmentCode's convention). `None` when there is no such file; an error (naming the
/// file and the field) when it is there but unreadable or incomplete.
pub fn garmentcode_levels(obj: &Path) -> Result<Option<GarmentCodeLevels>, BodyError> {
    let path = obj.with_extension("yaml");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(BodyError::Measurements { path, message: e.to_string() }),
    };
    let bad = |message: String| BodyError::Measurements { path: path.clone(), message };
    let v: serde_yaml::Value = serde_yaml::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let num = |key: &str| {
        v.get("body")
            .and_then(|b| b.get(key))
            .and_then(serde_yaml::Value::as_f64)
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(format!("body.{key}: missing or not a number (cm)")))
    };
    let head = num("height")? - num("head_l")?;
    Ok(Some(GarmentCodeLevels { waist_cm: head - num("waist_line")?, strapless_cm: head - num("armscye_depth")? }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_garmentcode_levels_come_from_the_measurement_file_beside_the_obj() {
        let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/reference/garmentcode/bodies");
        let levels = garmentcode_levels(&shared.join("mean_all.obj")).unwrap().unwrap();
        assert!((levels.waist_cm - (171.99 - 26.3262 - 36.8913)).abs() < 1e-9, "{levels:?}");
        assert!((levels.strapless_cm - (171.99 - 26.3262 - 12.8679)).abs() < 1e-9, "{levels:?}");
        let dir = tempfile::tempdir().unwrap();
        let obj = dir.path().join("body.obj");
        assert!(garmentcode_levels(&obj).unwrap().is_none(), "no measurement file, no level");
        std::fs::write(dir.path().join("body.yaml"), "body:\n  height: 170\n  head_l: 25\n").unwrap();
        let e = garmentcode_levels(&obj).unwrap_err().to_string();
        assert!(e.contains("body.yaml") && e.contains("body.waist_line"), "{e}");
        std::fs::write(dir.path().join("body.yaml"), "body:\n  height: 170\n  head_l: 25\n  waist_line: 30\n").unwrap();
        let e = garmentcode_levels(&obj).unwrap_err().to_string();
        assert!(e.contains("body.yaml") && e.contains("body.armscye_depth"), "{e}");
        std::fs::write(dir.path().join("body.yaml"), "body: [1, 2\n").unwrap();
        let e = garmentcode_levels(&obj).unwrap_err().to_string();
        assert!(e.contains("body.yaml"), "{e}");
    }
}
