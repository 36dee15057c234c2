//! Signed distance to a closed mesh: negative inside, positive outside (body contact in the cloth solver).
//!
//! The unsigned part is the BVH closest-point query; the sign is that of `(p - q) . n` with n the
//! angle-weighted pseudonormal of the feature the closest point q lies on (`pseudonormals.rs`). The sign is
//! meaningful only for a closed, consistently oriented mesh, which [`MeshSdf::new`] checks; SMPL bodies and our
//! own generated body are such meshes.

use crate::bvh::Bvh;
use crate::bvh_closest_point::ClosestPoint;
use crate::error::GeomError;
use crate::math::Vec3;
use crate::mesh_topology::MeshEdges;
use crate::pseudonormals::Pseudonormals;

/// A BVH with the face, edge and vertex pseudonormals needed to sign distances.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshSdf {
    bvh: Bvh,
    edges: MeshEdges,
    normals: Pseudonormals,
}

/// Signed distance at one query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SdfSample {
    /// Negative inside the mesh, positive outside, zero on it.
    pub distance: f64,
    pub closest: ClosestPoint,
    /// Unit pseudonormal of the closest feature (outward for an outward-oriented mesh).
    pub pseudonormal: Vec3,
    /// Unit gradient of the signed distance: the direction that moves the point outward fastest, i.e. the
    /// push-out direction for a penetrating cloth vertex. The pseudonormal stands in on the surface itself.
    pub gradient: Vec3,
}

impl SdfSample {
    pub fn is_inside(&self) -> bool {
        self.distance < 0.0
    }
}

impl MeshSdf {
    /// Requires every edge to be shared by two oppositely oriented triangles.
    pub fn new(bvh: Bvh) -> Result<Self, GeomError> {
        let edges = MeshEdges::new(&bvh.mesh().triangles);
        if let Some(e) = edges.first_not_closed_oriented() {
            let [a, b] = edges.edges[e];
            let u = edges.uses[e];
            return Err(GeomError::NotClosedOriented { a, b, forward: u.forward, backward: u.backward });
        }
        Ok(Self::with_edges(bvh, edges))
    }

    /// Skips the closedness check, for meshes with small holes where a mostly-right sign beats none. Near a
    /// boundary edge the sign comes from the one face there and may be wrong.
    pub fn new_lenient(bvh: Bvh) -> Self {
        let edges = MeshEdges::new(&bvh.mesh().triangles);
        Self::with_edges(bvh, edges)
    }

    fn with_edges(bvh: Bvh, edges: MeshEdges) -> Self {
        let normals = Pseudonormals::new(bvh.mesh(), &edges);
        Self { bvh, edges, normals }
    }

    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    pub fn edges(&self) -> &MeshEdges {
        &self.edges
    }

    pub fn pseudonormals(&self) -> &Pseudonormals {
        &self.normals
    }

    /// Moves the vertices (see [`Bvh::refit`]) and recomputes the pseudonormals; topology stays.
    pub fn refit(&mut self, positions: &[Vec3]) -> Result<(), GeomError> {
        self.bvh.refit(positions)?;
        self.normals = Pseudonormals::new(self.bvh.mesh(), &self.edges);
        Ok(())
    }

    /// Signed distance at `p` if the mesh comes within `max_distance` of it (`f64::INFINITY` for no limit).
    pub fn signed_distance(&self, p: Vec3, max_distance: f64) -> Option<SdfSample> {
        let closest = self.bvh.closest_point(p, max_distance)?;
        let n = self.normals.of_feature(self.bvh.mesh(), &self.edges, closest.triangle, closest.feature);
        let offset = p - closest.point;
        // Zero counts as outside: a point on the surface is not penetrating.
        let sign = if offset.dot(n) < 0.0 { -1.0 } else { 1.0 };
        let gradient = match offset.try_normalize() {
            Some(dir) if closest.distance > 0.0 => dir * sign,
            _ => n,
        };
        Some(SdfSample { distance: sign * closest.distance, closest, pseudonormal: n, gradient })
    }

    /// Whether `p` is strictly inside the mesh.
    pub fn contains(&self, p: Vec3) -> bool {
        self.signed_distance(p, f64::INFINITY).is_some_and(|s| s.is_inside())
    }
}
