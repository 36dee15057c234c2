//! Property tests: no query panics on any finite input, and NaN inputs give "no hit" instead of a panic.

use proptest::prelude::*;

use crate::aabb::Aabb;
use crate::bvh::Bvh;
use crate::math::Vec3;
use crate::ray::Ray;
use crate::signed_distance::MeshSdf;
use crate::spatial_hash::SpatialHash;
use crate::tri_mesh::TriMesh;

/// Finite values across the whole range, with plenty of zeros, repeats and huge magnitudes.
fn finite() -> BoxedStrategy<f64> {
    prop_oneof![
        4 => -10.0..10.0f64,
        1 => Just(0.0),
        1 => Just(1.0),
        1 => any::<f64>().prop_filter("finite", |x| x.is_finite()),
        1 => prop::sample::select(vec![1e-300, -1e-300, 1e300, -1e300, f64::MAX, f64::MIN, f64::MIN_POSITIVE]),
    ]
    .boxed()
}

/// Anything, NaN and infinities included.
fn any_f64() -> BoxedStrategy<f64> {
    prop_oneof![3 => finite(), 1 => Just(f64::NAN), 1 => Just(f64::INFINITY), 1 => Just(f64::NEG_INFINITY)].boxed()
}

fn vec3(s: BoxedStrategy<f64>) -> impl Strategy<Value = Vec3> {
    (s.clone(), s.clone(), s).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn mesh() -> impl Strategy<Value = TriMesh> {
    (prop::collection::vec(vec3(finite()), 1..40), prop::collection::vec(any::<[u32; 3]>(), 0..60)).prop_map(
        |(positions, raw)| {
            let n = positions.len() as u32;
            let triangles = raw.into_iter().map(|t| t.map(|v| v % n)).collect();
            TriMesh { positions, triangles }
        },
    )
}

fn has_nan(v: Vec3) -> bool {
    v.is_nan()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn build_refit_and_queries_never_panic(
        mesh in mesh(),
        origin in vec3(any_f64()),
        dir in vec3(any_f64()),
        t_min in any_f64(),
        t_max in any_f64(),
        p in vec3(any_f64()),
        max_distance in any_f64(),
        shift in vec3(finite()),
    ) {
        let mut bvh = Bvh::build(mesh.clone()).unwrap();
        bvh.assert_well_formed();
        let ray = Ray { origin, dir, t_min, t_max };
        let closest = bvh.ray_closest(&ray);
        let any = bvh.ray_any(&ray);
        let mut all = Vec::new();
        bvh.ray_all_hits_with(&ray, |t| t & 1 == 0, &mut all);
        let count = bvh.ray_hits_count_with(&ray, |_| true);
        prop_assert_eq!(closest.is_some(), any);
        prop_assert_eq!(count > 0, any);
        if let Some(h) = closest {
            prop_assert!(h.t >= t_min && h.t <= t_max);
        }
        if !ray.is_valid() {
            prop_assert!(closest.is_none() && !any && all.is_empty() && count == 0);
        }
        let cp = bvh.closest_point(p, max_distance);
        if has_nan(p) || max_distance.is_nan() {
            prop_assert!(cp.is_none());
        }
        let _ = bvh.segment_hits_count(origin, dir, |_| true);
        let _ = bvh.closest_point_batch(&[p, origin], max_distance);
        let _ = MeshSdf::new_lenient(bvh.clone()).signed_distance(p, max_distance);
        let moved: Vec<Vec3> = mesh.positions.iter().map(|&q| q + shift).collect();
        if bvh.refit(&moved).is_ok() {
            bvh.assert_well_formed();
        }
    }

    #[test]
    fn nan_rays_and_points_find_nothing(
        mesh in mesh(),
        origin in vec3(finite()),
        dir in vec3(finite()),
        which in 0usize..8,
    ) {
        let bvh = Bvh::build(mesh).unwrap();
        let mut ray = Ray::new(origin, dir);
        match which {
            0 => ray.origin.x = f64::NAN,
            1 => ray.origin.z = f64::NAN,
            2 => ray.dir.y = f64::NAN,
            3 => ray.dir = Vec3::NAN,
            4 => ray.t_min = f64::NAN,
            5 => ray.t_max = f64::NAN,
            6 => ray.dir = Vec3::ZERO,
            _ => ray.origin = Vec3::NAN,
        }
        prop_assert!(bvh.ray_closest(&ray).is_none());
        prop_assert!(!bvh.ray_any(&ray));
        prop_assert_eq!(bvh.ray_hits_count_with(&ray, |_| true), 0);
        prop_assert!(bvh.ray_closest_batch(&[ray], |_, _| true)[0].is_none());
        prop_assert!(bvh.closest_point(ray.origin * f64::NAN, f64::INFINITY).is_none());
    }

    #[test]
    fn spatial_hash_never_panics(
        cell in any_f64(),
        boxes in prop::collection::vec((vec3(any_f64()), vec3(any_f64())), 0..30),
        query in (vec3(any_f64()), vec3(any_f64())),
    ) {
        let boxes: Vec<Aabb> = boxes.into_iter().map(|(a, b)| Aabb::new(a.min(b), a.max(b))).collect();
        if let Ok(hash) = SpatialHash::from_aabbs(cell, &boxes) {
            let q = Aabb::new(query.0, query.1);
            let mut out = Vec::new();
            hash.query(&q, &mut out);
            for &id in &out {
                prop_assert!(boxes[id as usize].intersects(&q));
            }
            let _ = hash.overlapping_pairs();
        }
    }
}
