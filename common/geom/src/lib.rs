//! Geometry kernel of garmentfarm: math aliases, boxes, a triangle BVH and the queries the pipeline runs on it.
//!
//! Everything is `f64` ([`math`] is the one place that names the types). The principal types:
//!
//! * [`TriMesh`]: positions and triangles. [`TriMesh::icosphere`], [`TriMesh::torus`] and
//!   [`TriMesh::cuboid`] make closed test shapes (the cuboid is also the scan camera box of SPEC B.10).
//! * [`Bvh`]: a binned-SAH bounding volume hierarchy over a mesh it owns, built deterministically
//!   ([`Bvh::build`]) and refitted in place when the cloth moves ([`Bvh::refit`]). One structure answers all
//!   queries:
//!   - rays and segments ([`Ray`]): [`Bvh::ray_closest`], [`Bvh::ray_any`], [`Bvh::ray_all_hits_with`],
//!     [`Bvh::segment_hits_count`]; the triangle test is watertight, see `ray_triangle.rs` for the policy;
//!   - [`Bvh::closest_point`] with the feature (vertex, edge, face) it lies on;
//!   - [`Bvh::aabb_overlaps`], triangles whose boxes meet a query box;
//!   - batch forms (`*_batch`), parallel with rayon and identical for any thread count.
//! * [`MeshSdf`]: a BVH plus angle-weighted pseudonormals, giving signed distance to a closed mesh (body
//!   contact in the solver).
//! * [`edges_crossing_mesh`] and [`self_intersection_hits`]: the two penetration measures of SPEC B.7.6.
//! * [`MeshEdges`], [`VertexTriangles`]: connectivity (unique edges, boundary, adjacency).
//! * [`SpatialHash`]: a uniform grid over boxes for cloth self-collision candidates.
//!
//! Data flows one way: a mesh goes into a `Bvh` (optionally wrapped in a `MeshSdf`); each solver step refits
//! it with new positions and queries it; the quality checks and the scan imitation build their own BVHs over
//! the final meshes. Single queries do not allocate (the traversal stack lives on the call stack), and
//! nothing here does I/O or keeps global state.

mod aabb;
mod bvh;
mod bvh_batch;
mod bvh_build;
mod bvh_closest_point;
mod bvh_overlap;
mod bvh_queries;
mod bvh_refit;
mod bvh_validation;
mod error;
pub mod math;
mod mesh_topology;
mod point_triangle;
mod pseudonormals;
mod ray;
mod ray_triangle;
mod segment_checks;
mod segment_segment;
mod shapes;
mod signed_distance;
mod spatial_hash;
mod tri_mesh;

#[cfg(test)]
mod test_support;

#[cfg(test)]
mod bvh_build_tests;
#[cfg(test)]
mod bvh_closest_point_tests;
#[cfg(test)]
mod bvh_queries_tests;
#[cfg(test)]
mod determinism_tests;
#[cfg(test)]
mod robustness_tests;
#[cfg(test)]
mod segment_checks_tests;
#[cfg(test)]
mod signed_distance_tests;

pub use aabb::Aabb;
pub use bvh::{Bvh, BvhNode, MAX_LEAF_SIZE};
pub use bvh_closest_point::ClosestPoint;
pub use error::GeomError;
pub use math::{Mat3, Real, Vec2, Vec3};
pub use mesh_topology::{
    boundary_edges, triangle_has_vertex, triangles_share_vertex, unique_edges, EdgeUses, MeshEdges, VertexTriangles,
};
pub use point_triangle::{closest_point_on_triangle, TriangleFeature, TrianglePoint};
pub use pseudonormals::Pseudonormals;
pub use ray::{Ray, RayHit};
pub use ray_triangle::{ray_triangle, TriangleHit};
pub use segment_checks::{
    edges_crossing_mesh, edges_crossing_mesh_where, self_intersection_hits, EdgeCrossings, SelfHits,
};
pub use segment_segment::{closest_points_on_segments, SegmentPoints};
pub use signed_distance::{MeshSdf, SdfSample};
pub use spatial_hash::{SpatialHash, MAX_CELLS_PER_ITEM};
pub use tri_mesh::TriMesh;
