//! OBJ and segmentation writers: positions (cm), optional normals, and the 2D pattern coordinates (cm) as
//! `vt`, so another simulator or a texture can use the rest shape. One segmentation label per OBJ vertex.

use crate::{Garment, WeldMap};
use gf_pattern::math::Vec3;
use std::fmt::Write;

/// OBJ text of the garment with vertices merged by `weld` (identity = the unwelded, assembled mesh). Every
/// face corner carries its own vertex's pattern coordinate, so welded seams keep both panels' rest shapes.
pub fn garment_obj(g: &Garment, weld: &WeldMap, positions: &[Vec3], normals: Option<&[Vec3]>) -> String {
    let mut s = String::with_capacity(64 * (positions.len() + g.uv.len() + g.triangles.len()));
    s.push_str("# garmentfarm: units cm; vt = pattern coordinates in cm\n");
    for p in positions {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    if let Some(ns) = normals {
        for n in ns {
            let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
        }
    }
    for uv in &g.uv {
        let _ = writeln!(s, "vt {} {}", uv.x, uv.y);
    }
    for t in &g.triangles {
        s.push('f');
        for &v in t {
            let nd = weld.node_of_vertex[v as usize] + 1;
            let vt = v + 1;
            if normals.is_some() {
                let _ = write!(s, " {nd}/{vt}/{nd}");
            } else {
                let _ = write!(s, " {nd}/{vt}");
            }
        }
        s.push('\n');
    }
    s
}

/// One label per line, `\n` terminated (SPEC B.9.2).
pub fn segmentation_text(labels: &[&str]) -> String {
    let mut s = String::with_capacity(labels.len() * 8);
    for l in labels {
        s.push_str(l);
        s.push('\n');
    }
    s
}

/// Area-weighted vertex normals of a triangle mesh over `positions` (indices through `weld`).
pub fn vertex_normals(g: &Garment, weld: &WeldMap, positions: &[Vec3]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in &g.triangles {
        let [a, b, c] = t.map(|v| weld.node_of_vertex[v as usize] as usize);
        let fnrm = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        n[a] += fnrm;
        n[b] += fnrm;
        n[c] += fnrm;
    }
    n.into_iter().map(|v| v.normalize_or_zero()).collect()
}
