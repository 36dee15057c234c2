//! Ray and segment queries against brute force, watertightness at shared edges and vertices, filters, refit.

use crate::bvh::Bvh;
use crate::math::Vec3;
use crate::mesh_topology::unique_edges;
use crate::ray::Ray;
use crate::test_support::{
    brute_all_hits, brute_closest_hit, jittered, random_direction, random_point, random_rays, rng, triangle_soup,
};
use crate::tri_mesh::TriMesh;

fn check_against_brute_force(mesh: &TriMesh, rays: &[Ray]) {
    let bvh = Bvh::build(mesh.clone()).unwrap();
    let filter = |t: u32| t % 3 != 1;
    let mut all = Vec::new();
    let mut hits = 0;
    for ray in rays {
        let brute = brute_all_hits(mesh, ray, |_| true);
        assert_eq!(bvh.ray_closest(ray), brute.first().copied(), "{ray:?}");
        assert_eq!(bvh.ray_any(ray), !brute.is_empty());
        bvh.ray_all_hits_with(ray, |_| true, &mut all);
        assert_eq!(all, brute);
        assert_eq!(bvh.ray_hits_count_with(ray, |_| true), brute.len());
        assert_eq!(bvh.ray_closest_with(ray, filter), brute_closest_hit(mesh, ray, filter));
        assert_eq!(bvh.ray_any_with(ray, filter), brute_closest_hit(mesh, ray, filter).is_some());
        assert_eq!(bvh.ray_hits_count_with(ray, filter), brute_all_hits(mesh, ray, filter).len());
        hits += brute.len();
    }
    assert!(hits > rays.len() / 50, "the fixture should hit often: {hits} hits for {} rays", rays.len());
}

#[test]
fn soups_match_brute_force() {
    for (seed, n, size) in [(1, 10, 0.5), (2, 300, 0.2), (3, 2000, 0.1), (4, 500, 1.0)] {
        check_against_brute_force(&triangle_soup(seed, n, size), &random_rays(seed + 100, 400, 1.2));
    }
}

#[test]
fn closed_meshes_match_brute_force() {
    let sphere = jittered(TriMesh::icosphere(Vec3::ZERO, 1.0, 3), 1, 0.03);
    check_against_brute_force(&sphere, &random_rays(7, 600, 1.3));
    let torus = TriMesh::torus(Vec3::ZERO, 0.8, 0.3, 40, 16);
    check_against_brute_force(&torus, &random_rays(8, 600, 1.2));
}

#[test]
fn hit_records_are_consistent() {
    let bvh = Bvh::build(TriMesh::icosphere(Vec3::ZERO, 2.0, 3)).unwrap();
    for ray in random_rays(3, 300, 1.0) {
        if let Some(h) = bvh.ray_closest(&ray) {
            let [a, b, c] = bvh.mesh().corners(h.triangle);
            let [wa, wb, wc] = h.barycentric;
            assert!((a * wa + b * wb + c * wc - h.point(&ray)).length() < 1e-12);
            assert!(h.t >= ray.t_min && h.t <= ray.t_max);
        }
    }
}

/// A ray from inside a closed mesh must leave it. Aimed exactly at vertices and at edge midpoints, these rays
/// pass through shared features, where a non-watertight test lets rays slip between triangles. For a convex
/// mesh the ray must also stop at the aimed-at feature; in a non-convex one it may only graze a reflex edge
/// (correctly missing it, as the midpoint is on the edge only up to rounding) and leave farther on.
fn assert_rays_escape(mesh: &TriMesh, origins: &[Vec3], convex: bool) {
    let bvh = Bvh::build(mesh.clone()).unwrap();
    let mut targets: Vec<Vec3> = mesh.positions.clone();
    targets.extend(
        unique_edges(&mesh.triangles)
            .iter()
            .map(|&[a, b]| (mesh.positions[a as usize] + mesh.positions[b as usize]) * 0.5),
    );
    for &o in origins {
        for &t in &targets {
            let ray = Ray::new(o, t - o);
            assert!(bvh.ray_closest(&ray).is_some(), "ray from {o:?} towards {t:?} escaped");
            assert!(bvh.ray_any(&ray));
            assert!(bvh.ray_hits_count_with(&ray, |_| true) >= 1);
            // A segment ending at the feature reaches it only up to rounding of t (the computed t may be
            // 1 + 1 ulp), so it overshoots by a hair, as Maya's 1e-6 tolerance would.
            if convex {
                assert!(bvh.segment_any_hit(o, o + (t - o) * (1.0 + 1e-9), |_| true), "segment {o:?} to {t:?}");
            }
        }
    }
}

#[test]
fn rays_through_vertices_and_edges_of_closed_meshes_always_hit() {
    let origins = [Vec3::ZERO, Vec3::new(0.1, -0.2, 0.3), Vec3::new(-0.31, 0.17, -0.05)];
    assert_rays_escape(&TriMesh::icosphere(Vec3::ZERO, 1.0, 2), &origins, true);
    assert_rays_escape(&jittered(TriMesh::icosphere(Vec3::ZERO, 1.0, 2), 4, 0.1), &origins, false);
    assert_rays_escape(&TriMesh::cuboid(Vec3::splat(-1.0), Vec3::ONE), &origins, true);
    assert_rays_escape(&TriMesh::cuboid(Vec3::new(-1.0, -0.5, -0.7), Vec3::new(0.9, 1.3, 0.4)), &origins, true);
    // The tube's core circle is inside the torus.
    let torus_origins: Vec<Vec3> =
        (0..5).map(|i| Vec3::new((i as f64).cos() * 2.0, (i as f64).sin() * 2.0, 0.0)).collect();
    assert_rays_escape(&TriMesh::torus(Vec3::ZERO, 2.0, 0.5, 24, 12), &torus_origins, false);
}

#[test]
fn axis_aligned_rays_through_the_cube_diagonals_hit() {
    // Every face of the cube is split along a diagonal through its centre, so these rays hit a shared edge,
    // with two direction components exactly zero (the parallel-slab case of the box test).
    let bvh = Bvh::build(TriMesh::cuboid(Vec3::splat(-1.0), Vec3::ONE)).unwrap();
    for axis in [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z] {
        let h = bvh.ray_closest(&Ray::new(Vec3::ZERO, axis)).expect("hit");
        assert_eq!(h.t, 1.0);
        assert_eq!(bvh.ray_hits_count_with(&Ray::new(Vec3::ZERO, axis), |_| true), 2, "both triangles of the face");
    }
    // A ray running inside the plane of a face does not see that face (edge-on), but hits the faces it meets.
    assert!(bvh.ray_any(&Ray::new(Vec3::new(-3.0, 0.0, 1.0), Vec3::X)));
}

#[test]
fn random_rays_from_inside_never_escape() {
    let sphere = jittered(TriMesh::icosphere(Vec3::ZERO, 1.0, 4), 2, 0.02);
    let bvh = Bvh::build(sphere).unwrap();
    let mut r = rng(5);
    for _ in 0..20_000 {
        let o = random_point(&mut r, 0.5);
        assert!(bvh.ray_any(&Ray::new(o, random_direction(&mut r))));
    }
}

#[test]
fn start_face_is_skipped_by_filter_or_t_min() {
    // A convex mesh: a ray leaving a face outward meets nothing but the face it starts on.
    let mesh = TriMesh::icosphere(Vec3::ZERO, 1.0, 2);
    let bvh = Bvh::build(mesh.clone()).unwrap();
    for t in 0..mesh.triangle_count() as u32 {
        let [a, b, c] = mesh.corners(t);
        let start = (a + b + c) / 3.0;
        let out = Ray::new(start, mesh.face_normal(t) + Vec3::new(0.1, 0.05, 0.0));
        // The centroid is on the plane only up to rounding, so allow a slightly negative t to see the face.
        let touching = out.with_t_range(-1e-9, f64::INFINITY);
        assert_eq!(bvh.ray_closest(&touching).map(|h| h.triangle), Some(t), "without a filter it hits its own face");
        assert!(!bvh.ray_any_with(&out, |f| f != t));
        assert!(!bvh.ray_any(&out.with_t_range(1e-5, f64::INFINITY)));
        // Inward, skipping the start face, it crosses the sphere and leaves through the far side.
        let inward = Ray::new(start, -mesh.face_normal(t));
        let far = bvh.ray_closest_with(&inward, |f| f != t).expect("far side");
        assert!(far.t > 1.5);
    }
}

#[test]
fn segment_counts_match_brute_force() {
    let mesh = jittered(TriMesh::torus(Vec3::ZERO, 1.0, 0.4, 30, 12), 6, 0.05);
    let bvh = Bvh::build(mesh.clone()).unwrap();
    let mut r = rng(12);
    for _ in 0..500 {
        let (a, b) = (random_point(&mut r, 1.6), random_point(&mut r, 1.6));
        let accept = |t: u32| t & 1 == 0;
        assert_eq!(bvh.segment_hits_count(a, b, accept), brute_all_hits(&mesh, &Ray::segment(a, b), accept).len());
        assert_eq!(
            bvh.segment_any_hit(a, b, |_| true),
            brute_closest_hit(&mesh, &Ray::segment(a, b), |_| true).is_some()
        );
    }
    assert_eq!(bvh.segment_hits_count(Vec3::X, Vec3::X, |_| true), 0, "a zero-length segment hits nothing");
}

#[test]
fn refit_answers_like_a_rebuild() {
    let mesh = TriMesh::torus(Vec3::ZERO, 1.0, 0.35, 48, 16);
    let mut refitted = Bvh::build(mesh.clone()).unwrap();
    // A twist about z growing with height and a bend: every triangle moves, topology stays.
    let moved: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| {
            let (s, c) = (3.0 * p.z).sin_cos();
            Vec3::new(c * p.x - s * p.y, s * p.x + c * p.y + 0.3 * p.x * p.x, p.z * 1.4)
        })
        .collect();
    refitted.refit(&moved).unwrap();
    refitted.assert_well_formed();
    let rebuilt = Bvh::from_slices(&moved, &mesh.triangles).unwrap();
    let mut all_a = Vec::new();
    let mut all_b = Vec::new();
    for ray in random_rays(21, 1500, 1.5) {
        assert_eq!(refitted.ray_closest(&ray), rebuilt.ray_closest(&ray));
        assert_eq!(refitted.ray_any(&ray), rebuilt.ray_any(&ray));
        refitted.ray_all_hits_with(&ray, |_| true, &mut all_a);
        rebuilt.ray_all_hits_with(&ray, |_| true, &mut all_b);
        assert_eq!(all_a, all_b);
    }
    let mut r = rng(22);
    for _ in 0..1500 {
        let p = random_point(&mut r, 2.0);
        let (a, b) =
            (refitted.closest_point(p, f64::INFINITY).unwrap(), rebuilt.closest_point(p, f64::INFINITY).unwrap());
        assert!((a.distance - b.distance).abs() <= 1e-12 * (1.0 + b.distance));
    }
}
