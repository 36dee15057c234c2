//! Build time and query throughput of the BVH on 10k and 40k triangle tori (and a 100k build), 1 and 2 threads.
//!
//! Run with `cargo run --release -p gf-geom --example bvh_bench`. Each number is the best of a few repetitions,
//! so that scheduling noise on a shared machine does not dominate. Not a test: timings are never asserted.

use std::hint::black_box;
use std::time::Instant;

use gf_geom::{Bvh, MeshSdf, Ray, TriMesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const REPEATS: usize = 5;
const QUERIES: usize = 200_000;

fn best_of<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..REPEATS {
        let start = Instant::now();
        let r = black_box(f());
        best = best.min(start.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("REPEATS > 0"))
}

fn direction(rng: &mut ChaCha8Rng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        if v.length_squared() > 1e-6 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // Half-lines from random points of the torus' box (about a third start inside the tube), and segments of
    // up to 0.5 (edge-length scale, as in the B.7.6 checks).
    let rays: Vec<Ray> = (0..QUERIES)
        .map(|_| {
            let o = Vec3::new(rng.gen_range(-4.0..4.0), rng.gen_range(-4.0..4.0), rng.gen_range(-1.5..1.5));
            Ray::new(o, direction(&mut rng))
        })
        .collect();
    let segments: Vec<Ray> =
        rays.iter().map(|r| Ray::segment(r.origin, r.origin + r.dir * rng.gen_range(0.0..0.5))).collect();
    let pools: Vec<_> =
        [1, 2].iter().map(|&n| (n, rayon::ThreadPoolBuilder::new().num_threads(n).build().expect("pool"))).collect();

    println!("queries: {QUERIES} per kind; M/s = million queries per second (wall clock, best of {REPEATS})");
    println!(
        "{:>9} {:>9} {:>9} {:>5} | {:>3} {:>8} {:>8} {:>8} {:>9} {:>9} {:>8}",
        "triangles", "build ms", "refit ms", "depth", "thr", "closest", "any", "segment", "near-pt", "far-pt", "sdf"
    );
    for (nu, nv) in [(100, 50), (200, 100), (500, 100)] {
        let mesh = TriMesh::torus(Vec3::ZERO, 3.0, 1.0, nu, nv);
        let n = mesh.triangle_count();
        let (build_s, bvh) = best_of(|| Bvh::build(mesh.clone()).expect("valid torus"));
        let mut refitted = bvh.clone();
        let (refit_s, _) = best_of(|| refitted.refit(&mesh.positions).expect("same vertex count"));
        let sdf = MeshSdf::new(bvh.clone()).expect("closed torus");
        // Contact-style queries (the solver's use): points within 0.1 of the surface (about half an edge
        // length here), limit 0.25.
        let near: Vec<Vec3> =
            mesh.positions.iter().cycle().take(QUERIES).map(|&p| p + direction(&mut rng) * 0.1).collect();
        let far: Vec<Vec3> = rays.iter().map(|r| r.origin).collect();
        if n > 50_000 {
            println!("{n:>9} {:>9.2} {:>9.2} {:>5} |", build_s * 1e3, refit_s * 1e3, bvh.depth());
            continue;
        }
        for (threads, pool) in &pools {
            let rate = |s: f64| QUERIES as f64 / s / 1e6;
            let (closest, _) = pool.install(|| best_of(|| bvh.ray_closest_batch(&rays, |_, _| true)));
            let (any, _) = pool.install(|| best_of(|| bvh.ray_any_batch(&rays, |_, _| true)));
            let (segment, _) = pool.install(|| best_of(|| bvh.ray_hits_count_batch(&segments, |_, _| true)));
            let (near_pt, _) = pool.install(|| best_of(|| bvh.closest_point_batch(&near, 0.25)));
            let (far_pt, _) = pool.install(|| best_of(|| bvh.closest_point_batch(&far, f64::INFINITY)));
            let (signed, _) = pool.install(|| best_of(|| sdf.signed_distance_batch(&near, 0.25)));
            println!(
                "{n:>9} {:>9.2} {:>9.2} {:>5} | {threads:>3} {:>8.2} {:>8.2} {:>8.2} {:>9.2} {:>9.2} {:>8.2}",
                build_s * 1e3,
                refit_s * 1e3,
                bvh.depth(),
                rate(closest),
                rate(any),
                rate(segment),
                rate(near_pt),
                rate(far_pt),
                rate(signed),
            );
        }
    }
}
