//! `validate --deep`: measure every saved drape again on its body (`gf_sim::quality::contact_measures`: the
//! body and self intersections, which depend only on where the cloth ended) and compare with what the
//! datapoint's stats file and the failure lists recorded; and the stretch of the cloth at the seams (the
//! `vt` lines are the rest shape, the `stitch` labels the seam vertices). Sliding off, rest and open seam
//! pairs need the solver's history, which a saved mesh does not keep, so they are not measured again.

use super::validate::{DatapointFiles, Expect, Problem};
use crate::dataset::index::{DatasetIndex, Origin};
use crate::dataset::layout::{self, PROPERTIES_FILE};
use crate::CommandError;
use gf_sim::body_collider::MeshCollider;
use gf_sim::config::SimConfig;
use gf_sim::quality::{contact_failures, contact_measures, Measures};
use gf_worker::stages::body::{self, Body};
use std::collections::BTreeSet;
use std::path::Path;

/// A body ready for the checks.
struct CheckBody {
    body: Body,
    collider: MeshCollider,
    edges: Vec<[u32; 2]>,
}

impl CheckBody {
    fn new(body: Body, floor: bool) -> Result<Self, String> {
        let collider =
            MeshCollider::new(&body.positions, &body.triangles).map_err(|e| format!("{}: {e}", body.name))?;
        let collider = if floor { collider.with_floor() } else { collider };
        let edges = gf_geom::unique_edges(&body.triangles);
        Ok(Self { body, collider, edges })
    }
}

pub(super) struct DeepContext {
    cfg: SimConfig,
    /// The run's one body; none when every garment has its own (`<name>_body.json`).
    shared: Option<CheckBody>,
}

/// The flags that the contact measures decide.
const CONTACT_FLAGS: [&str; 2] = ["intersect_colliders", "intersect_self"];

impl DeepContext {
    pub fn new(ix: &DatasetIndex, body_override: Option<&Path>) -> Result<Self, CommandError> {
        let file = ix.root.join(PROPERTIES_FILE);
        let cfg_json = &ix.props["sim"]["config"];
        let cfg = if cfg_json.as_object().is_none_or(|m| m.is_empty()) {
            SimConfig::default()
        } else {
            SimConfig::from_json_str(&cfg_json.to_string())
                .map_err(|e| CommandError::input(format!("{}: `sim.config`: {e}", file.display())))?
        };
        let body_field = &ix.props["body"];
        let shared = match (body_override, body_field) {
            (Some(p), _) => Some(body::load(Some(p))?),
            (None, v) if v.get("sample").is_some() => None,
            (None, v) if v.is_null() || v == "default" => Some(body::load(None)?),
            (None, v) => {
                return Err(CommandError::input(format!(
                    "{}: `body`: the garments were draped on {v}; give that body with --body for the deep checks",
                    file.display()
                )))
            }
        };
        let shared = shared.map(|b| CheckBody::new(b, cfg.floor)).transpose().map_err(CommandError::input)?;
        Ok(Self { cfg, shared })
    }

    /// Measure `name`'s saved drape again and compare.
    pub fn check(&self, e: &Expect, name: &str, files: &DatapointFiles, problems: &mut Vec<Problem>) {
        let Some(mesh) = &files.sim_mesh else { return };
        let rel = format!("{name}/{name}_sim.obj");
        let own;
        let b = match &self.shared {
            Some(b) => b,
            None => {
                let record = e.ix.root.join(name).join(layout::body_json(name));
                match body::load_record(&record)
                    .map_err(|e| e.to_string())
                    .and_then(|b| CheckBody::new(b, self.cfg.floor))
                {
                    Ok(b) => {
                        own = b;
                        &own
                    }
                    Err(m) => return problems.push(Problem::new(rel, format!("deep: its body cannot be built: {m}"))),
                }
            }
        };
        let tris: Vec<[u32; 3]> = mesh.triangles.iter().map(|t| t.v).collect();
        let th = &self.cfg.thresholds;
        let mut m = Measures::default();
        contact_measures(&mesh.positions, &tris, &b.collider, &b.body.positions, &b.edges, th.deep_cm, &mut m);
        let failures = contact_failures(&m, th);
        // Only our meshes carry the pattern coordinates as `vt` (Maya's are Qualoth's own UVs).
        let ours = e.ix.origin == Origin::Farm;
        let stretch = files.sim_stitch.as_deref().filter(|_| ours).and_then(|s| seam_max_stretch(mesh, s));
        if let Some(st) = stretch {
            m.seam_max_stretch = st;
            let listed = e.failures.get(name).is_some_and(|f| f.contains("seam_open"));
            if st > th.seam_stretch && !listed {
                problems.push(Problem::new(
                    rel.as_str(),
                    format!(
                        "deep: `seam_open` measured on the saved mesh (seam_max_stretch = {st} > {}) but not in `sim.stats.fails`",
                        th.seam_stretch
                    ),
                ));
            }
        }
        if let Some(stats) = &files.sim_stats {
            let recorded = &stats["measures"];
            let again = [
                ("body_edges_crossing_length_cm", m.body_edges_crossing_length_cm),
                ("cloth_edges_crossing_body", m.cloth_edges_crossing_body as f64),
                ("deep_node_fraction", m.deep_node_fraction),
                ("deepest_cm", m.deepest_cm),
                ("self_hits", m.self_hits as f64),
            ];
            let again = again.into_iter().chain(stretch.map(|_| ("seam_max_stretch", m.seam_max_stretch)));
            for (key, value) in again {
                match recorded[key].as_f64() {
                    // The saved positions are the solver's to the last bit (shortest round-trip decimals).
                    Some(r) if (r - value).abs() <= 1e-9 * r.abs().max(1.0) => {}
                    Some(r) => problems.push(Problem::new(
                        format!("{name}/{name}_sim_stats.json"),
                        format!("deep: `measures.{key}` records {r}, the saved mesh measures {value}"),
                    )),
                    None => problems.push(Problem::new(
                        format!("{name}/{name}_sim_stats.json"),
                        format!("deep: `measures.{key}` is missing"),
                    )),
                }
            }
        }
        let measured: BTreeSet<&str> = failures.iter().map(|f| f.reason).collect();
        let listed: BTreeSet<&str> = e.failures.get(name).map(|f| f.iter().copied().collect()).unwrap_or_default();
        for flag in CONTACT_FLAGS {
            match (measured.contains(flag), listed.contains(flag)) {
                (true, false) => {
                    let f = failures.iter().find(|f| f.reason == flag).expect("measured flag");
                    problems.push(Problem::new(
                        rel.as_str(),
                        format!(
                            "deep: `{flag}` measured on the saved mesh ({} = {} > {}) but not in `sim.stats.fails`",
                            f.measure, f.value, f.threshold
                        ),
                    ));
                }
                (false, true) => problems.push(Problem::new(
                    rel.as_str(),
                    format!("deep: `sim.stats.fails.{flag}` lists it, but the saved mesh passes that check"),
                )),
                _ => {}
            }
        }
    }
}

/// Largest stretch (3D length over pattern length) of the edges of triangles with a seam vertex, as
/// `gf_sim::quality` measures it: a triangle's `vt` corners are its garment vertices (pattern coordinates in
/// cm), its `v` corners the welded nodes; a garment vertex is on a seam exactly when its node is `stitch`.
/// None when the mesh has no texture coordinates on its faces.
fn seam_max_stretch(mesh: &gf_worker::stages::garment_obj::ObjMesh, stitch: &[bool]) -> Option<f64> {
    let mut worst: f64 = 0.0;
    for t in &mesh.triangles {
        let vt = t.vt?;
        if !t.v.iter().any(|&v| stitch[v as usize]) {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (k, (k + 1) % 3);
            let rest = (mesh.texcoords[vt[a] as usize] - mesh.texcoords[vt[b] as usize]).length();
            let now = (mesh.positions[t.v[a] as usize] - mesh.positions[t.v[b] as usize]).length();
            if rest > 0.0 {
                worst = worst.max(now / rest);
            }
        }
    }
    Some(worst)
}
