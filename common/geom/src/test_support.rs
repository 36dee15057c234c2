//! Shared test fixtures: seeded random meshes and rays, and brute-force answers to compare the BVH with.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::bvh_closest_point::ClosestPoint;
use crate::math::Vec3;
use crate::point_triangle::closest_point_on_triangle;
use crate::ray::{Ray, RayHit};
use crate::ray_triangle::ray_triangle;
use crate::tri_mesh::TriMesh;

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn random_point(rng: &mut ChaCha8Rng, half: f64) -> Vec3 {
    Vec3::new(rng.gen_range(-half..half), rng.gen_range(-half..half), rng.gen_range(-half..half))
}

/// Uniform on the unit sphere (normalised Gaussian, as SPEC B.10 draws scan rays).
pub fn random_direction(rng: &mut ChaCha8Rng) -> Vec3 {
    loop {
        let v = random_point(rng, 1.0);
        let l2 = v.length_squared();
        if l2 > 1e-6 && l2 <= 1.0 {
            return v / l2.sqrt();
        }
    }
}

/// `n` independent triangles in the cube of half-side 1, each of size up to `size`, unshared vertices.
pub fn triangle_soup(seed: u64, n: usize, size: f64) -> TriMesh {
    let mut r = rng(seed);
    let mut positions = Vec::with_capacity(3 * n);
    for _ in 0..n {
        let c = random_point(&mut r, 1.0);
        for _ in 0..3 {
            positions.push(c + random_point(&mut r, size));
        }
    }
    let triangles = (0..n as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    TriMesh { positions, triangles }
}

/// A closed mesh with its vertices moved radially by up to `amount`, so that faces are not all alike.
pub fn jittered(mut mesh: TriMesh, seed: u64, amount: f64) -> TriMesh {
    let mut r = rng(seed);
    let c = mesh.positions.iter().copied().sum::<Vec3>() / mesh.positions.len() as f64;
    for p in &mut mesh.positions {
        let d = *p - c;
        *p = c + d * (1.0 + r.gen_range(-amount..amount));
    }
    mesh
}

/// Rays from random points in the cube of half-side `half`, random directions, with a random mix of
/// half-lines, segments and positive `t_min`.
pub fn random_rays(seed: u64, n: usize, half: f64) -> Vec<Ray> {
    let mut r = rng(seed);
    (0..n)
        .map(|i| {
            let o = random_point(&mut r, half);
            let d = random_direction(&mut r) * r.gen_range(0.1..3.0);
            match i % 3 {
                0 => Ray::new(o, d),
                1 => Ray::segment(o, o + d),
                _ => Ray::new(o, d).with_t_range(0.2, 1.5),
            }
        })
        .collect()
}

pub fn brute_all_hits(mesh: &TriMesh, ray: &Ray, accept: impl Fn(u32) -> bool) -> Vec<RayHit> {
    let mut hits: Vec<RayHit> = (0..mesh.triangles.len() as u32)
        .filter(|&t| accept(t))
        .filter_map(|t| {
            let [a, b, c] = mesh.corners(t);
            ray_triangle(ray, a, b, c).map(|h| RayHit { triangle: t, t: h.t, barycentric: h.barycentric })
        })
        .collect();
    hits.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.triangle.cmp(&b.triangle)));
    hits
}

pub fn brute_closest_hit(mesh: &TriMesh, ray: &Ray, accept: impl Fn(u32) -> bool) -> Option<RayHit> {
    brute_all_hits(mesh, ray, accept).first().copied()
}

pub fn brute_closest_point(mesh: &TriMesh, p: Vec3, max_distance: f64) -> Option<ClosestPoint> {
    let mut best: Option<ClosestPoint> = None;
    for t in 0..mesh.triangles.len() as u32 {
        let [a, b, c] = mesh.corners(t);
        let tp = closest_point_on_triangle(p, a, b, c);
        let distance = (p - tp.point).length();
        let better = match &best {
            None => true,
            Some(b) => distance < b.distance,
        };
        if distance <= max_distance && better {
            best = Some(ClosestPoint {
                triangle: t,
                point: tp.point,
                distance,
                barycentric: tp.barycentric,
                feature: tp.feature,
            });
        }
    }
    best
}

/// Both meshes in one, `b`'s vertex ids shifted after `a`'s (two separate shells that may intersect).
pub fn merged(a: &TriMesh, b: &TriMesh) -> TriMesh {
    let shift = a.positions.len() as u32;
    let mut out = a.clone();
    out.positions.extend_from_slice(&b.positions);
    out.triangles.extend(b.triangles.iter().map(|t| t.map(|v| v + shift)));
    out
}
