//! Signed distance: the sign inside and outside closed meshes, near sharp features, and after a refit.

use crate::bvh::Bvh;
use crate::error::GeomError;
use crate::math::Vec3;
use crate::signed_distance::MeshSdf;
use crate::test_support::{random_point, rng};
use crate::tri_mesh::TriMesh;

fn sdf(mesh: TriMesh) -> MeshSdf {
    MeshSdf::new(Bvh::build(mesh).unwrap()).unwrap()
}

/// Inside a convex mesh means behind every face plane; `None` within `margin` of the surface.
fn convex_inside(mesh: &TriMesh, p: Vec3, margin: f64) -> Option<bool> {
    let mut max_plane = f64::NEG_INFINITY;
    for t in 0..mesh.triangle_count() as u32 {
        let [a, _, _] = mesh.corners(t);
        max_plane = max_plane.max((p - a).dot(mesh.face_normal(t)));
    }
    (max_plane.abs() > margin).then_some(max_plane < 0.0)
}

fn check_convex(mesh: TriMesh, seed: u64, half: f64) {
    let field = sdf(mesh.clone());
    let mut r = rng(seed);
    let mut counts = [0usize; 2];
    for _ in 0..3000 {
        let p = random_point(&mut r, half);
        let s = field.signed_distance(p, f64::INFINITY).unwrap();
        let unsigned = field.bvh().closest_point(p, f64::INFINITY).unwrap();
        assert_eq!(s.distance.abs(), unsigned.distance);
        if let Some(inside) = convex_inside(&mesh, p, 1e-9) {
            assert_eq!(s.is_inside(), inside, "{p:?}: {s:?}");
            assert_eq!(field.contains(p), inside);
            counts[inside as usize] += 1;
        }
    }
    assert!(counts[0] > 100 && counts[1] > 100, "{counts:?}");
}

#[test]
fn sign_inside_and_outside_a_sphere_and_boxes() {
    check_convex(TriMesh::icosphere(Vec3::new(0.1, 0.0, -0.2), 1.0, 3), 1, 1.6);
    check_convex(TriMesh::cuboid(Vec3::new(-1.0, -0.5, -0.2), Vec3::new(0.7, 0.9, 1.1)), 2, 1.6);
    // Close to the surface, where the closest feature is most often an edge or a vertex.
    check_convex(TriMesh::cuboid(Vec3::splat(-1.0), Vec3::ONE), 3, 1.05);
}

#[test]
fn sign_on_a_torus_matches_the_analytic_shape() {
    let (major, minor) = (1.0, 0.4);
    let field = sdf(TriMesh::torus(Vec3::ZERO, major, minor, 64, 32));
    let mut r = rng(4);
    let mut inside_seen = 0;
    for _ in 0..5000 {
        let p = random_point(&mut r, 1.5);
        let ring = (p.x * p.x + p.y * p.y).sqrt() - major;
        let analytic = (ring * ring + p.z * p.z).sqrt() - minor;
        // The mesh is within about 0.005 of the smooth torus at this resolution.
        if analytic.abs() < 0.02 {
            continue;
        }
        let s = field.signed_distance(p, f64::INFINITY).unwrap();
        assert_eq!(s.is_inside(), analytic < 0.0, "{p:?}");
        assert!((s.distance - analytic).abs() < 0.01, "{p:?}: {} vs {analytic}", s.distance);
        inside_seen += (analytic < 0.0) as usize;
    }
    assert!(inside_seen > 100);
}

#[test]
fn sign_next_to_cube_vertices_and_edges() {
    let field = sdf(TriMesh::cuboid(Vec3::splat(-1.0), Vec3::ONE));
    for eps in [1e-3, 1e-7, 1e-11] {
        for corner in [Vec3::ONE, Vec3::new(-1.0, 1.0, -1.0), Vec3::new(1.0, -1.0, 1.0)] {
            // Straight out from the corner the closest feature is the vertex itself.
            let out = field.signed_distance(corner * (1.0 + eps), f64::INFINITY).unwrap();
            assert!(!out.is_inside() && out.distance > 0.0, "{eps} {corner:?}: {out:?}");
            let inside = field.signed_distance(corner * (1.0 - eps), f64::INFINITY).unwrap();
            assert!(inside.is_inside(), "{eps} {corner:?}: {inside:?}");
            // Off an edge, diagonally between two faces.
            let edge_mid = Vec3::new(corner.x, corner.y, 0.3);
            let off = Vec3::new(corner.x, corner.y, 0.0) * eps;
            assert!(!field.signed_distance(edge_mid + off, f64::INFINITY).unwrap().is_inside());
            assert!(field.signed_distance(edge_mid - off, f64::INFINITY).unwrap().is_inside());
        }
    }
}

#[test]
fn gradient_points_outward_and_pushes_out() {
    // Convex, so stepping past the closest point along the gradient always leaves the mesh.
    let field = sdf(TriMesh::icosphere(Vec3::ZERO, 1.0, 3));
    let mut r = rng(10);
    for _ in 0..500 {
        let p = random_point(&mut r, 1.3);
        let s = field.signed_distance(p, f64::INFINITY).unwrap();
        assert!((s.gradient.length() - 1.0).abs() < 1e-12);
        // Moving along the gradient by a bit more than |d| crosses to the outside.
        let pushed = p + s.gradient * (s.distance.abs() + 1e-6);
        if s.is_inside() {
            assert!(!field.contains(pushed), "{p:?}");
        }
        if p.length() > 0.5 {
            assert!(s.gradient.dot(p) > 0.0, "outward on a sphere around the origin");
        }
    }
}

#[test]
fn open_or_flipped_meshes_are_rejected_by_the_strict_constructor() {
    let mut open = TriMesh::cuboid(Vec3::ZERO, Vec3::ONE);
    open.triangles.drain(4..6);
    let err = MeshSdf::new(Bvh::build(open.clone()).unwrap()).unwrap_err();
    assert!(matches!(err, GeomError::NotClosedOriented { .. }), "{err}");
    let lenient = MeshSdf::new_lenient(Bvh::build(open).unwrap());
    assert!(lenient.contains(Vec3::splat(0.5)), "far from the hole the sign is still right");
    let mut flipped = TriMesh::cuboid(Vec3::ZERO, Vec3::ONE);
    flipped.triangles[0].swap(1, 2);
    assert!(MeshSdf::new(Bvh::build(flipped).unwrap()).is_err());
}

#[test]
fn refit_moves_the_field() {
    let mesh = TriMesh::icosphere(Vec3::ZERO, 1.0, 2);
    let mut field = sdf(mesh.clone());
    let p = Vec3::new(3.0, 0.0, 0.0);
    assert!(!field.contains(p));
    let moved: Vec<Vec3> = mesh.positions.iter().map(|&q| q + p).collect();
    field.refit(&moved).unwrap();
    field.bvh().assert_well_formed();
    assert!(field.contains(p));
    assert!(!field.contains(Vec3::ZERO));
    let rebuilt = sdf(TriMesh { positions: moved, triangles: mesh.triangles });
    for (a, b) in field.pseudonormals().vertex.iter().zip(&rebuilt.pseudonormals().vertex) {
        assert!(a.abs_diff_eq(*b, 1e-12));
    }
    assert!(field.signed_distance(Vec3::ZERO, 1.0).is_none(), "beyond the limit");
    assert!(field.signed_distance(Vec3::splat(f64::NAN), f64::INFINITY).is_none());
}
