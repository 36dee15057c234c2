//! The assembled garment: all panels meshed into one vertex array, placed in 3D (SPEC B.1.5), with the vertex
//! chain of every edge, the seam vertex pairs of every stitch, and per-vertex panel labels (SPEC B.9.2).

use crate::flatten::{edge_length, edge_points, segment_counts};
use crate::panel_mesh::triangulate;
use crate::MeshError;
use gf_pattern::math::{Vec2, Vec3};
use gf_pattern::{Format, PanelId, Spec};

/// Default target edge length of the cloth mesh (cm): a reference tee gets about 5k vertices, the size at
/// which the drape stays within seconds on two cores.
pub const DEFAULT_RESOLUTION_CM: f64 = 1.25;

/// Stitched edges whose lengths differ by more than this fraction produce a warning.
pub const SEAM_LENGTH_TOLERANCE: f64 = 0.05;

#[derive(Debug, Clone)]
pub struct AssemblyOptions {
    /// Target edge length (cm).
    pub resolution_cm: f64,
    /// Stitches (indices into `pattern.stitches`) to pair head-to-head (start of A with start of B) instead of
    /// the default head-to-tail, for templates whose two seam edges run the same way.
    pub head_to_head_stitches: Vec<usize>,
    /// Largest mesh accepted (vertices, estimated before meshing): a spec in the wrong units would otherwise
    /// mesh for hours.
    pub max_nodes: usize,
}

/// Default node budget of a garment mesh: about 15 times a reference dress at the default resolution.
pub const DEFAULT_MAX_NODES: usize = 100_000;

impl Default for AssemblyOptions {
    fn default() -> Self {
        Self { resolution_cm: DEFAULT_RESOLUTION_CM, head_to_head_stitches: Vec::new(), max_nodes: DEFAULT_MAX_NODES }
    }
}

/// Refuse a spec whose mesh would exceed the node budget, before any meshing: the estimate per panel is the
/// larger of its boundary vertices and its area over the area per vertex of an equilateral mesh.
fn check_node_budget(spec: &Spec, counts: &[Vec<usize>], opts: &AssemblyOptions) -> Result<(), MeshError> {
    let h = opts.resolution_cm;
    let per_panel: Vec<usize> = spec
        .panels
        .iter()
        .zip(counts)
        .map(|(p, c)| {
            let interior = p.area().abs() / (3f64.sqrt() / 2.0 * h * h);
            c.iter().sum::<usize>().max(interior.min(1e15) as usize)
        })
        .collect();
    let total: usize = per_panel.iter().sum();
    if total <= opts.max_nodes {
        return Ok(());
    }
    let (pi, &n) = per_panel.iter().enumerate().max_by_key(|(_, n)| **n).expect("a spec has panels");
    let p = &spec.panels[pi];
    let (lo, hi) = p
        .vertices
        .iter()
        .fold((Vec2::splat(f64::INFINITY), Vec2::splat(f64::NEG_INFINITY)), |(a, b), v| (a.min(*v), b.max(*v)));
    Err(MeshError::Panel {
        panel: p.name.clone(),
        message: format!(
            "the garment would mesh into about {total} vertices at {h} cm, above the budget of {} \
             (this panel is {:.1} x {:.1} cm, about {n} vertices): check the spec's units",
            opts.max_nodes,
            hi.x - lo.x,
            hi.y - lo.y
        ),
    })
}

/// The part of the garment's arrays that belongs to one panel.
#[derive(Debug, Clone)]
pub struct PanelMesh {
    pub name: String,
    /// The spec panel's GarmentCode label (`body`, `leg`, `arm`), if any.
    pub label: Option<String>,
    /// The spec edges' GarmentCode labels (`lower_interface`, `right_collar`, ...), in edge order.
    pub edge_labels: Vec<Option<String>>,
    pub first_vertex: usize,
    pub vertex_count: usize,
    /// The first `boundary_count` vertices of the panel form its outline, in loop order.
    pub boundary_count: usize,
    pub first_triangle: usize,
    pub triangle_count: usize,
}

/// The vertex pairs of one stitch.
#[derive(Debug, Clone)]
pub struct Seam {
    pub stitch: usize,
    /// (vertex on side 0, vertex on side 1), along side 0 from its start.
    pub pairs: Vec<[u32; 2]>,
    /// Arc lengths of the two edges (cm).
    pub lengths: [f64; 2],
    pub head_to_head: bool,
}

#[derive(Debug, Clone)]
pub struct Garment {
    pub panels: Vec<PanelMesh>,
    /// 2D pattern coordinates (cm) in the panel's own frame: the rest shape.
    pub uv: Vec<Vec2>,
    /// Placed 3D positions (cm).
    pub positions: Vec<Vec3>,
    pub vertex_panel: Vec<PanelId>,
    /// Counter-clockwise in `uv`, so the placed normal is the panel's local +Z (pointing away from the body).
    pub triangles: Vec<[u32; 3]>,
    /// `edge_vertices[panel][edge]`: vertex ids from the edge's start to its end, both included.
    pub edge_vertices: Vec<Vec<Vec<u32>>>,
    pub seams: Vec<Seam>,
    /// Vertices on a stitched edge (labelled `stitch`).
    pub on_seam: Vec<bool>,
    /// Non-fatal findings (seam length mismatches), for the user.
    pub warnings: Vec<String>,
}

impl Garment {
    /// Segmentation label of a vertex: its panel name, or `stitch` on a stitched edge (SPEC B.9.2).
    pub fn label(&self, v: usize) -> &str {
        if self.on_seam[v] {
            "stitch"
        } else {
            &self.panels[self.vertex_panel[v].0].name
        }
    }

    /// Per vertex: whether it lies on an edge labelled `label` (GarmentCode's edge labels, GARMENTCODE.md 4).
    pub fn on_edges_labelled(&self, label: &str) -> Vec<bool> {
        let mut on = vec![false; self.uv.len()];
        for (panel, edges) in self.panels.iter().zip(&self.edge_vertices) {
            for (l, vertices) in panel.edge_labels.iter().zip(edges) {
                if l.as_deref() == Some(label) {
                    vertices.iter().for_each(|&v| on[v as usize] = true);
                }
            }
        }
        on
    }

    pub fn seam_pair_count(&self) -> usize {
        self.seams.iter().map(|s| s.pairs.len()).sum()
    }
}

/// Mesh, place and pair a spec.
pub fn assemble(spec: &Spec, opts: &AssemblyOptions) -> Result<Garment, MeshError> {
    if !(opts.resolution_cm.is_finite() && opts.resolution_cm > 0.01) {
        return Err(MeshError::Option(format!("resolution {} cm: must be a number above 0.01", opts.resolution_cm)));
    }
    if let Some(&s) = opts.head_to_head_stitches.iter().find(|&&s| s >= spec.stitches.len()) {
        return Err(MeshError::Option(format!("stitch {s} does not exist (the spec has {})", spec.stitches.len())));
    }
    let counts = segment_counts(spec, opts.resolution_cm);
    check_node_budget(spec, &counts, opts)?;
    let mut g = Garment {
        panels: Vec::new(),
        uv: Vec::new(),
        positions: Vec::new(),
        vertex_panel: Vec::new(),
        triangles: Vec::new(),
        edge_vertices: Vec::new(),
        seams: Vec::new(),
        on_seam: Vec::new(),
        warnings: Vec::new(),
    };
    for (pi, panel) in spec.panels.iter().enumerate() {
        let err = |message: String| MeshError::Panel { panel: panel.name.clone(), message };
        // The outline: each edge's points without its last one (the next edge's first).
        let mut outline = Vec::new();
        let mut starts = Vec::with_capacity(panel.edges.len());
        for (ei, &n) in counts[pi].iter().enumerate() {
            starts.push(outline.len());
            let pts = edge_points(panel, ei, n);
            outline.extend_from_slice(&pts[..n]);
        }
        // 2021 loops are counter-clockwise once normalised; GarmentCode's run either way, with the loop's
        // right-hand normal pointing out of the body (GARMENTCODE.md 2.5). Triangles follow the loop.
        let clockwise = match spec.format {
            Format::GarmentCode => crate::panel_mesh::polygon_area(&outline) < 0.0,
            Format::Pattern2021 => false,
        };
        if clockwise {
            outline.reverse();
        }
        if crate::panel_mesh::polygon_area(&outline) <= 0.0 {
            return Err(err("outline is not counter-clockwise (normalise the spec first)".into()));
        }
        let mut tri = triangulate(&outline, opts.resolution_cm).map_err(err)?;
        if clockwise {
            // Back to loop order: boundary vertex i of the reversed outline is nb - 1 - i of the loop.
            let nb = outline.len();
            outline.reverse();
            tri.vertices[..nb].reverse();
            let remap = |v: u32| if (v as usize) < nb { (nb - 1 - v as usize) as u32 } else { v };
            for t in &mut tri.triangles {
                *t = [remap(t[0]), remap(t[2]), remap(t[1])];
            }
        }
        let base = g.uv.len();
        let nb = outline.len();
        let edge_vertices = counts[pi]
            .iter()
            .enumerate()
            .map(|(ei, &n)| (0..=n).map(|k| (base + (starts[ei] + k) % nb) as u32).collect())
            .collect();
        g.edge_vertices.push(edge_vertices);
        g.panels.push(PanelMesh {
            name: panel.name.clone(),
            label: panel.label.clone(),
            edge_labels: panel.edges.iter().map(|e| e.label.clone()).collect(),
            first_vertex: base,
            vertex_count: tri.vertices.len(),
            boundary_count: nb,
            first_triangle: g.triangles.len(),
            triangle_count: tri.triangles.len(),
        });
        for &uv in &tri.vertices {
            g.uv.push(uv);
            g.positions.push(panel.to_world(uv));
            g.vertex_panel.push(PanelId(pi));
        }
        g.triangles.extend(tri.triangles.iter().map(|t| t.map(|v| v + base as u32)));
    }
    g.on_seam = vec![false; g.uv.len()];
    for (si, st) in spec.stitches.iter().enumerate() {
        let [a, b] = st.sides;
        let va = &g.edge_vertices[a.panel.0][a.edge];
        let vb = &g.edge_vertices[b.panel.0][b.edge];
        if va.len() != vb.len() {
            return Err(MeshError::Stitch { stitch: si, message: "edges got different vertex counts".into() });
        }
        // `--flip-seam` turns a stitch's pairing over, whichever way the spec sews it.
        let head_to_head = st.right_wrong != opts.head_to_head_stitches.contains(&si);
        let n = va.len();
        let pairs: Vec<[u32; 2]> = (0..n).map(|k| [va[k], if head_to_head { vb[k] } else { vb[n - 1 - k] }]).collect();
        let lengths = [edge_length(spec.panel(a.panel), a.edge), edge_length(spec.panel(b.panel), b.edge)];
        let (lo, hi) = (lengths[0].min(lengths[1]), lengths[0].max(lengths[1]));
        if hi > lo * (1.0 + SEAM_LENGTH_TOLERANCE) {
            g.warnings.push(format!(
                "stitch {si} ({} edge {} ~ {} edge {}): edge lengths {:.2} and {:.2} cm differ by {:.1} %",
                spec.panel(a.panel).name,
                a.edge,
                spec.panel(b.panel).name,
                b.edge,
                lengths[0],
                lengths[1],
                (hi / lo - 1.0) * 100.0
            ));
        }
        for p in &pairs {
            g.on_seam[p[0] as usize] = true;
            g.on_seam[p[1] as usize] = true;
        }
        g.seams.push(Seam { stitch: si, pairs, lengths, head_to_head });
    }
    Ok(g)
}
