//! One panel -> a triangulated disk: constrained Delaunay triangulation of the flattened outline, refined
//! (Ruppert-style, by spade) to a maximum area and a minimum angle without ever splitting a boundary segment,
//! so the boundary vertices stay exactly those of the flattened edges (seams depend on it).

use gf_pattern::math::Vec2;
use spade::handles::FixedVertexHandle;
use spade::{AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation};
use std::collections::HashSet;

/// Angle the refinement aims for (degrees). Corners of the outline sharper than this keep their angle.
pub const MIN_ANGLE_DEG: f64 = 30.0;

/// A meshed panel in its own 2D frame: boundary vertices first, in loop order, then interior vertices.
#[derive(Debug, Clone)]
pub struct PanelTriangulation {
    pub vertices: Vec<Vec2>,
    pub boundary_count: usize,
    /// Counter-clockwise triangles (indices into `vertices`).
    pub triangles: Vec<[u32; 3]>,
}

/// Triangulate the closed CCW polyline `boundary` with target edge length `spacing`.
pub fn triangulate(boundary: &[Vec2], spacing: f64) -> Result<PanelTriangulation, String> {
    let nb = boundary.len();
    if nb < 3 {
        return Err(format!("outline has only {nb} points"));
    }
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> = ConstrainedDelaunayTriangulation::new();
    let mut handles: Vec<FixedVertexHandle> = Vec::with_capacity(nb);
    for p in boundary {
        let h = cdt.insert(Point2::new(p.x, p.y)).map_err(|e| format!("outline point ({}, {}): {e:?}", p.x, p.y))?;
        handles.push(h);
    }
    if cdt.num_vertices() != nb {
        return Err("outline touches itself (two outline points coincide)".into());
    }
    for i in 0..nb {
        let (a, b) = (handles[i], handles[(i + 1) % nb]);
        if !cdt.can_add_constraint(a, b) {
            return Err(format!("outline crosses itself near ({:.3}, {:.3})", boundary[i].x, boundary[i].y));
        }
        cdt.add_constraint(a, b);
    }
    // Target: the area of an equilateral triangle of side `spacing`, with 30 % slack (SOLVER.md).
    let max_area = 1.3 * 3f64.sqrt() / 4.0 * spacing * spacing;
    let area = polygon_area(boundary).abs();
    let budget = (8.0 * area / max_area) as usize + 10 * nb + 1000;
    let params = RefinementParameters::<f64>::new()
        .with_angle_limit(AngleLimit::from_deg(MIN_ANGLE_DEG))
        .with_max_allowed_area(max_area)
        .keep_constraint_edges()
        .exclude_outer_faces(true)
        .with_max_additional_vertices(budget);
    let result = cdt.refine(params);
    let excluded: HashSet<_> = result.excluded_faces.into_iter().collect();

    // Keep only vertices used by inner faces; boundary vertices keep their indices 0..nb.
    let mut map = vec![u32::MAX; cdt.num_vertices()];
    let mut vertices: Vec<Vec2> = boundary.to_vec();
    for (i, h) in handles.iter().enumerate() {
        map[h.index()] = i as u32;
    }
    let mut triangles = Vec::with_capacity(cdt.num_inner_faces());
    for f in cdt.inner_faces() {
        if excluded.contains(&f.fix()) {
            continue;
        }
        let mut tri = [0u32; 3];
        for (k, v) in f.vertices().iter().enumerate() {
            let idx = v.fix().index();
            if map[idx] == u32::MAX {
                map[idx] = vertices.len() as u32;
                let p = v.position();
                vertices.push(Vec2::new(p.x, p.y));
            }
            tri[k] = map[idx];
        }
        triangles.push(tri);
    }
    if cdt.num_vertices() > nb + budget {
        return Err("refinement did not converge".into());
    }
    Ok(PanelTriangulation { vertices, boundary_count: nb, triangles })
}

/// Signed area of a closed polyline.
pub fn polygon_area(pts: &[Vec2]) -> f64 {
    let n = pts.len();
    (0..n).map(|i| gf_pattern::math::cross2(pts[i], pts[(i + 1) % n])).sum::<f64>() / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_keeps_its_boundary() {
        let mut b = Vec::new();
        for k in 0..10 {
            b.push(Vec2::new(k as f64, 0.0));
        }
        for k in 0..10 {
            b.push(Vec2::new(10.0, k as f64));
        }
        for k in 0..10 {
            b.push(Vec2::new(10.0 - k as f64, 10.0));
        }
        for k in 0..10 {
            b.push(Vec2::new(0.0, 10.0 - k as f64));
        }
        let t = triangulate(&b, 1.0).unwrap();
        assert_eq!(&t.vertices[..40], &b[..]);
        let area: f64 = t
            .triangles
            .iter()
            .map(|&[a, b, c]| {
                let (a, b, c) = (t.vertices[a as usize], t.vertices[b as usize], t.vertices[c as usize]);
                gf_pattern::math::cross2(b - a, c - a) / 2.0
            })
            .sum();
        assert!((area - 100.0).abs() < 1e-9);
        assert!(t.triangles.len() > 150);
    }
}
