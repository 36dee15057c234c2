//! Batch queries give the same bytes for 1 and 2 threads, and equal the one-at-a-time queries
//! (rapier's `thread_count_determinism.rs`, written for our queries).

use crate::bvh::Bvh;
use crate::math::Vec3;
use crate::mesh_topology::unique_edges;
use crate::segment_checks::{edges_crossing_mesh, self_intersection_hits};
use crate::signed_distance::MeshSdf;
use crate::test_support::{jittered, merged, random_point, random_rays, rng};
use crate::tri_mesh::TriMesh;

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

#[test]
fn batch_queries_are_identical_for_one_and_two_threads() {
    let mesh = jittered(TriMesh::icosphere(Vec3::ZERO, 1.0, 4), 1, 0.03);
    let field = MeshSdf::new(Bvh::build(mesh).unwrap()).unwrap();
    let bvh = field.bvh();
    let rays = random_rays(2, 5000, 1.5);
    let mut r = rng(3);
    let points: Vec<Vec3> = (0..5000).map(|_| random_point(&mut r, 1.5)).collect();
    let accept = |i: usize, t: u32| (i + t as usize) % 5 != 3;
    let run = || {
        (
            bvh.ray_closest_batch(&rays, accept),
            bvh.ray_any_batch(&rays, accept),
            bvh.ray_hits_count_batch(&rays, accept),
            bvh.closest_point_batch(&points, 0.4),
            field.signed_distance_batch(&points, f64::INFINITY),
        )
    };
    let one = in_pool(1, run);
    let two = in_pool(2, run);
    assert_eq!(one, two);
    // And each entry is what the single query gives.
    for (i, ray) in rays.iter().enumerate() {
        assert_eq!(one.0[i], bvh.ray_closest_with(ray, |t| accept(i, t)));
        assert_eq!(one.1[i], bvh.ray_any_with(ray, |t| accept(i, t)));
        assert_eq!(one.2[i], bvh.ray_hits_count_with(ray, |t| accept(i, t)));
    }
    for (i, &p) in points.iter().enumerate() {
        assert_eq!(one.3[i], bvh.closest_point(p, 0.4));
        assert_eq!(one.4[i], field.signed_distance(p, f64::INFINITY));
    }
    let hits = one.0.iter().filter(|h| h.is_some()).count();
    assert!(hits > 500, "the fixture should hit often: {hits}");
}

#[test]
fn segment_checks_are_identical_for_one_and_two_threads() {
    let body = TriMesh::icosphere(Vec3::ZERO, 1.0, 4);
    // Two overlapping shells in one mesh: it intersects itself and the body.
    let garment = merged(
        &jittered(TriMesh::icosphere(Vec3::new(0.3, 0.0, 0.0), 1.0, 3), 4, 0.1),
        &TriMesh::torus(Vec3::new(0.0, 0.5, 0.0), 1.0, 0.3, 40, 12),
    );
    let garment_bvh = Bvh::build(garment.clone()).unwrap();
    let body_edges = unique_edges(&body.triangles);
    let garment_edges = unique_edges(&garment.triangles);
    let run = || {
        (
            edges_crossing_mesh(&garment_bvh, &body.positions, &body_edges).unwrap(),
            self_intersection_hits(&garment_bvh, &garment_edges).unwrap(),
        )
    };
    let one = in_pool(1, run);
    let two = in_pool(2, run);
    assert_eq!(one, two);
    assert_eq!(one.0.total_length.to_bits(), two.0.total_length.to_bits());
    assert!(
        !one.0.edges.is_empty() && one.1.hits > 0,
        "the fixture should intersect: {:?}",
        (one.0.edges.len(), one.1.hits)
    );
}
