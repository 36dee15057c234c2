//! The two penetration measures of SPEC B.7.6, as the 2021 system computes them with Maya's
//! `allIntersections`: every mesh edge cast as a segment (parameter limited to 1, one direction) against a mesh.
//!
//! * `intersect_colliders` casts every **body** edge against the garment and sums the lengths of the edges that
//!   hit: [`edges_crossing_mesh`].
//! * `intersect_self` casts every **garment** edge against the garment and counts hit faces that contain
//!   neither endpoint of the edge: [`self_intersection_hits`].
//!
//! Thresholds are the caller's (sim config). Both run in parallel over edges and reduce in edge order, so the
//! float sum is identical for any thread count.

use rayon::prelude::*;

use crate::bvh::Bvh;
use crate::error::GeomError;
use crate::math::Vec3;
use crate::mesh_topology::triangle_has_vertex;

/// The edges of one mesh that touch another mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EdgeCrossings {
    /// Indices into the edge list, increasing.
    pub edges: Vec<u32>,
    /// Summed length of those edges, in mesh units (cm in the pipeline).
    pub total_length: f64,
}

/// Edges of a mesh that touch faces of the same mesh away from their own endpoints.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SelfHits {
    /// Hit faces summed over all edges; the number B.7.6 compares with `self_intersect_hit_threshold`.
    pub hits: usize,
    /// Indices into the edge list of edges with at least one hit, increasing.
    pub edges: Vec<u32>,
}

/// Casts each edge `[i, j]` of a mesh with vertices `positions` from `positions[i]` to `positions[j]` against
/// `target`, and collects the edges that touch it. Pass the body's edges and the garment's BVH for B.7.6
/// `intersect_colliders`.
pub fn edges_crossing_mesh(target: &Bvh, positions: &[Vec3], edges: &[[u32; 2]]) -> Result<EdgeCrossings, GeomError> {
    edges_crossing_mesh_where(target, positions, edges, |_| true)
}

/// [`edges_crossing_mesh`] counting only hits on the target triangles `accept` keeps.
pub fn edges_crossing_mesh_where(
    target: &Bvh,
    positions: &[Vec3],
    edges: &[[u32; 2]],
    accept: impl Fn(u32) -> bool + Sync,
) -> Result<EdgeCrossings, GeomError> {
    check_edges(edges, positions.len())?;
    let lengths: Vec<Option<f64>> = edges
        .par_iter()
        .with_min_len(256)
        .map(|&[i, j]| {
            let (a, b) = (positions[i as usize], positions[j as usize]);
            target.segment_any_hit(a, b, &accept).then(|| (b - a).length())
        })
        .collect();
    let mut out = EdgeCrossings::default();
    for (e, len) in lengths.into_iter().enumerate() {
        if let Some(len) = len {
            out.edges.push(e as u32);
            out.total_length += len;
        }
    }
    Ok(out)
}

/// Casts each edge of the BVH's own mesh against that mesh and counts the faces hit that contain neither
/// endpoint (B.7.6 `intersect_self`). The count is per hit face, not per edge.
pub fn self_intersection_hits(bvh: &Bvh, edges: &[[u32; 2]]) -> Result<SelfHits, GeomError> {
    let mesh = bvh.mesh();
    check_edges(edges, mesh.positions.len())?;
    let counts: Vec<usize> = edges
        .par_iter()
        .with_min_len(256)
        .map(|&[i, j]| {
            let (a, b) = (mesh.positions[i as usize], mesh.positions[j as usize]);
            bvh.segment_hits_count(a, b, |t| {
                let tri = mesh.triangles[t as usize];
                !triangle_has_vertex(tri, i) && !triangle_has_vertex(tri, j)
            })
        })
        .collect();
    let mut out = SelfHits::default();
    for (e, n) in counts.into_iter().enumerate() {
        if n > 0 {
            out.hits += n;
            out.edges.push(e as u32);
        }
    }
    Ok(out)
}

fn check_edges(edges: &[[u32; 2]], vertex_count: usize) -> Result<(), GeomError> {
    for (e, edge) in edges.iter().enumerate() {
        if let Some(&index) = edge.iter().find(|&&v| v as usize >= vertex_count) {
            return Err(GeomError::EdgeIndexOutOfRange { edge: e, index, vertex_count });
        }
    }
    if edges.len() > u32::MAX as usize {
        return Err(GeomError::TooMany { what: "edge", count: edges.len() });
    }
    Ok(())
}
