//! Angle-weighted pseudonormals of a closed triangle mesh (Baerentzen & Aanaes 2005, "Signed Distance
//! Computation Using the Angle Weighted Pseudonormal").
//!
//! For a point p with closest point q on a closed, consistently oriented mesh, the sign of `(p - q) . n`
//! tells inside from outside exactly when n is the pseudonormal of the feature q lies on: the face normal in a
//! face, the sum of the two face normals on an edge, and on a vertex the sum of the incident face normals
//! weighted by the triangle's angle at that vertex. Plain averaged vertex normals get the sign wrong near
//! sharp vertices; the angle weights make the vertex normal independent of how the fan is triangulated.

use crate::math::Vec3;
use crate::mesh_topology::MeshEdges;
use crate::point_triangle::TriangleFeature;
use crate::tri_mesh::TriMesh;

/// Unit pseudonormals of every face, edge and vertex; zero where the feature has no defined normal
/// (degenerate triangles, unused vertices).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Pseudonormals {
    pub face: Vec<Vec3>,
    /// Indexed like [`MeshEdges::edges`].
    pub edge: Vec<Vec3>,
    pub vertex: Vec<Vec3>,
}

impl Pseudonormals {
    /// `edges` must be [`MeshEdges::new`] of `mesh.triangles`, and `mesh` valid; panics otherwise.
    pub fn new(mesh: &TriMesh, edges: &MeshEdges) -> Self {
        let face: Vec<Vec3> = (0..mesh.triangles.len() as u32).map(|t| mesh.face_normal(t)).collect();
        let mut edge = vec![Vec3::ZERO; edges.len()];
        let mut vertex = vec![Vec3::ZERO; mesh.positions.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let n = face[t];
            let corners = mesh.corners(t as u32);
            for k in 0..3 {
                edge[edges.triangle_edges[t][k] as usize] += n;
                let e1 = corners[(k + 1) % 3] - corners[k];
                let e2 = corners[(k + 2) % 3] - corners[k];
                // atan2 of |cross| and dot is accurate for angles near 0 and pi, unlike acos of the cosine.
                let angle = e1.cross(e2).length().atan2(e1.dot(e2));
                vertex[tri[k] as usize] += n * angle;
            }
        }
        // Summation order is the triangle order, so the normals are bit-for-bit reproducible.
        for n in edge.iter_mut().chain(vertex.iter_mut()) {
            *n = n.normalize_or_zero();
        }
        Self { face, edge, vertex }
    }

    /// The pseudonormal of `feature` of triangle `t`, with the `mesh` and `edges` these normals were made from.
    pub fn of_feature(&self, mesh: &TriMesh, edges: &MeshEdges, t: u32, feature: TriangleFeature) -> Vec3 {
        match feature {
            TriangleFeature::Face => self.face[t as usize],
            TriangleFeature::Edge(k) => self.edge[edges.triangle_edges[t as usize][k as usize] as usize],
            TriangleFeature::Vertex(k) => self.vertex[mesh.triangles[t as usize][k as usize] as usize],
        }
    }
}
