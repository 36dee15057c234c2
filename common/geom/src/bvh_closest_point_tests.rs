//! Closest-point queries against brute force, with and without a distance limit.

use crate::bvh::Bvh;
use crate::math::Vec3;
use crate::point_triangle::TriangleFeature;
use crate::test_support::{brute_closest_point, jittered, random_point, rng, triangle_soup};
use crate::tri_mesh::TriMesh;

fn check(mesh: &TriMesh, seed: u64, half: f64) {
    let bvh = Bvh::build(mesh.clone()).unwrap();
    let mut r = rng(seed);
    for i in 0..500 {
        let p = random_point(&mut r, half);
        let brute = brute_closest_point(mesh, p, f64::INFINITY).unwrap();
        let got = bvh.closest_point(p, f64::INFINITY).unwrap();
        assert!((got.distance - brute.distance).abs() <= 1e-12 * (1.0 + brute.distance), "{p:?}: {got:?} vs {brute:?}");
        assert!((got.point - p).length() - got.distance <= 1e-12);
        let [a, b, c] = mesh.corners(got.triangle);
        let [wa, wb, wc] = got.barycentric;
        assert!((a * wa + b * wb + c * wc - got.point).length() < 1e-12);
        // A limit just under / over the true distance.
        let limit = brute.distance * if i & 1 == 0 { 0.999 } else { 1.001 };
        let limited = bvh.closest_point(p, limit);
        assert_eq!(limited.is_some(), brute_closest_point(mesh, p, limit).is_some(), "limit {limit}");
    }
}

#[test]
fn soups_match_brute_force() {
    check(&triangle_soup(1, 50, 0.3), 2, 1.5);
    check(&triangle_soup(3, 3000, 0.05), 4, 1.5);
}

#[test]
fn closed_meshes_match_brute_force() {
    check(&jittered(TriMesh::icosphere(Vec3::ZERO, 1.0, 3), 5, 0.05), 6, 2.0);
    check(&TriMesh::torus(Vec3::ZERO, 1.0, 0.3, 40, 16), 7, 1.5);
    check(&TriMesh::cuboid(Vec3::splat(-1.0), Vec3::ONE), 8, 3.0);
}

#[test]
fn features_on_a_cube() {
    let bvh = Bvh::build(TriMesh::cuboid(Vec3::splat(-1.0), Vec3::ONE)).unwrap();
    let corner = bvh.closest_point(Vec3::splat(2.0), f64::INFINITY).unwrap();
    assert_eq!(corner.point, Vec3::ONE);
    assert!(matches!(corner.feature, TriangleFeature::Vertex(_)));
    assert!((corner.distance - 3f64.sqrt()).abs() < 1e-15);
    let edge = bvh.closest_point(Vec3::new(2.0, 2.0, 0.3), f64::INFINITY).unwrap();
    assert!(edge.point.abs_diff_eq(Vec3::new(1.0, 1.0, 0.3), 1e-15));
    assert!(matches!(edge.feature, TriangleFeature::Edge(_)));
    let face = bvh.closest_point(Vec3::new(0.2, 0.6, 5.0), f64::INFINITY).unwrap();
    assert!(face.point.abs_diff_eq(Vec3::new(0.2, 0.6, 1.0), 1e-15));
    assert_eq!(face.feature, TriangleFeature::Face);
    assert!(bvh.closest_point(Vec3::splat(2.0), 1.7).is_none());
    assert!(bvh.closest_point(Vec3::splat(2.0), 1.74).is_some());
}

#[test]
fn invalid_queries_find_nothing() {
    let bvh = Bvh::build(TriMesh::cuboid(Vec3::splat(-1.0), Vec3::ONE)).unwrap();
    assert!(bvh.closest_point(Vec3::new(f64::NAN, 0.0, 0.0), f64::INFINITY).is_none());
    assert!(bvh.closest_point(Vec3::ZERO, f64::NAN).is_none());
    assert!(bvh.closest_point(Vec3::ZERO, -1.0).is_none());
    assert!(Bvh::build(TriMesh::default()).unwrap().closest_point(Vec3::ZERO, f64::INFINITY).is_none());
}
