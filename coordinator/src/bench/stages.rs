//! `garmentfarm bench scan` and `bench render`: seconds per garment for the scan imitation and the two
//! renders, in memory (files are a few milliseconds more), on synthetic skirts of 10k and 40k faces around
//! the body and on any draped garments given, with 1 and 2 threads. Never asserted in tests.

use super::pool;
use crate::cli::BenchStageArgs;
use crate::CommandError;
use gf_geom::math::Vec3;
use gf_geom::TriMesh;
use gf_render::{Paint, RenderOptions};
use gf_scan::ScanOptions;
use gf_worker::stages::body::{self, Body};
use gf_worker::stages::garment_obj::read_obj;
use gf_worker::stages::render::{frame, render_views, scene};
use gf_worker::stages::scan::garment_name;
use std::f64::consts::TAU;
use std::time::Instant;

/// Faces of the synthetic garments: about the size of a draped 2021 garment, and four times that.
const SYNTHETIC_FACES: [u32; 2] = [10_000, 40_000];
const THREADS: [usize; 2] = [1, 2];
/// The targets for a 10k-face garment on a 2-core machine.
const TARGET_SECONDS: f64 = 0.5;

/// A skirt-like tube of about `faces` triangles around the body's hips and legs: open at both ends, with
/// twelve deep folds, so the scan has cloth to hide (the inside of the folds, behind the legs) and the
/// render has curvature to shade.
pub fn synthetic_skirt(body: &Body, faces: u32) -> TriMesh {
    let (lo, hi) = body.positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), p| (l.min(*p), h.max(*p)));
    let (height, centre) = (hi.y - lo.y, (lo + hi) * 0.5);
    let (top, bottom) = (lo.y + 0.58 * height, lo.y + 0.25 * height);
    // around : along = 2 : 1, 2 * around * along triangles.
    let along = ((faces as f64 / 4.0).sqrt().round() as u32).max(2);
    let around = (faces / (2 * along)).max(3);
    let mut m = TriMesh::default();
    for j in 0..=along {
        let s = j as f64 / along as f64;
        let y = top + (bottom - top) * s;
        // Flares from 19 cm at the waist to 32 cm at the hem; the folds deepen towards the hem.
        let (r, fold) = (19.0 + 13.0 * s, 0.3 + 3.7 * s);
        for i in 0..around {
            let a = TAU * i as f64 / around as f64;
            let rr = r + fold * (12.0 * a).sin();
            m.positions.push(Vec3::new(centre.x + rr * a.cos(), y, centre.z + rr * a.sin()));
        }
    }
    let id = |i: u32, j: u32| j * around + i % around;
    for j in 0..along {
        for i in 0..around {
            m.triangles.push([id(i, j), id(i + 1, j + 1), id(i + 1, j)]);
            m.triangles.push([id(i, j), id(i, j + 1), id(i + 1, j + 1)]);
        }
    }
    m
}

/// Median seconds of `repeat` runs of `f` on `threads` threads, and what the last run said.
fn time(
    threads: usize,
    repeat: u32,
    f: impl Fn() -> Result<String, CommandError> + Sync,
) -> Result<(f64, String), CommandError> {
    let pool = pool(threads)?;
    let (mut t, mut note) = (Vec::new(), String::new());
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        note = pool.install(&f)?;
        t.push(start.elapsed().as_secs_f64());
    }
    t.sort_by(f64::total_cmp);
    Ok((t[t.len() / 2], note))
}

/// The garments to measure: the synthetic skirts, then every given OBJ.
fn garments(args: &BenchStageArgs, body: &Body) -> Result<Vec<(String, TriMesh)>, CommandError> {
    let mut out: Vec<(String, TriMesh)> =
        SYNTHETIC_FACES.iter().map(|&f| (format!("synthetic skirt {}k", f / 1000), synthetic_skirt(body, f))).collect();
    for p in &args.meshes {
        out.push((garment_name(p), read_obj(p)?.tri_mesh()));
    }
    Ok(out)
}

fn report(
    what: &str,
    args: &BenchStageArgs,
    body: &Body,
    run: impl Fn(&TriMesh) -> Result<String, CommandError> + Sync,
) -> Result<(), CommandError> {
    let gs = garments(args, body)?;
    println!(
        "{what}: seconds per garment (median of {}), body {} ({} triangles)",
        args.repeat,
        body.name,
        body.triangles.len()
    );
    println!("{:<36} {:>8} {:>10} {:>10}  note", "garment", "faces", "1 thread", "2 threads");
    for (name, g) in &gs {
        let t: Vec<(f64, String)> =
            THREADS.iter().map(|&n| time(n, args.repeat, || run(g))).collect::<Result<_, _>>()?;
        println!("{name:<36} {:>8} {:>10.3} {:>10.3}  {}", g.triangle_count(), t[0].0, t[1].0, t[1].1);
    }
    println!("target: under {TARGET_SECONDS} s for a 10k-face garment");
    Ok(())
}

pub fn scan(args: &BenchStageArgs) -> Result<(), CommandError> {
    let body = body::load(args.body.as_deref())?;
    let body_mesh = TriMesh { positions: body.positions.clone(), triangles: body.triangles.clone() };
    report("scan imitation (30 rays, 4 visible)", args, &body, |g| {
        let s = gf_scan::scan(g, Some(&body_mesh), &ScanOptions { seed: 1, ..ScanOptions::default() })
            .map_err(|e| CommandError::input(e.to_string()))?;
        Ok(format!(
            "{} faces removed, {:.1} rays per face",
            s.faces_removed(),
            s.rays_cast as f64 / s.original_faces as f64
        ))
    })
}

pub fn render(args: &BenchStageArgs) -> Result<(), CommandError> {
    let body = body::load(args.body.as_deref())?;
    let options = RenderOptions::default();
    report("renders (front + back, 800 x 800, 3 x 3 samples, PNG encoded)", args, &body, |g| {
        let s = scene(g.clone(), Paint::Uniform(gf_render::GARMENT_COLOUR), &body);
        let png = render_views(&s, &frame(&s), &options).map_err(|e| CommandError::input(e.to_string()))?;
        Ok(format!("{} PNG bytes", png.iter().map(|(_, b)| b.len()).sum::<usize>()))
    })
}
