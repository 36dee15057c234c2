//! Which garment faces an outside scanner sees (SPEC B.10 "removing invisible faces", steps 1-2).
//!
//! One BVH over garment + body triangles (garment first, so garment face `f` is triangle `f` of the tree)
//! answers "does this ray hit anything but its own face?"; the open [`CameraBox`] answers "does it reach a
//! wall or the ceiling?". Every obstacle lies strictly inside the box, so a half-line from a face centre that
//! hits no obstacle and meets the box has seen the camera, and one that hits an obstacle was blocked before
//! reaching it: the any-hit query is enough, no closest hit is needed.

use gf_geom::math::Vec3;
use gf_geom::{Bvh, Ray, TriMesh};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::camera_box::CameraBox;
use crate::error::ScanError;
use crate::ray_directions::DirectionStream;
use crate::ScanOptions;

/// Faces per rayon task: a face costs up to `rays` BVH queries (tens of microseconds), so small tasks
/// balance well while the scheduling stays negligible.
const MIN_FACES_PER_TASK: usize = 16;

/// The verdict for every garment face.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Visibility {
    /// One entry per garment triangle, in order: at least `visible` of its rays saw the camera.
    pub visible: Vec<bool>,
    /// Rays actually shot over all faces (fewer than faces x rays because of the early exit).
    pub rays_cast: u64,
}

/// Decides, for each face of `garment`, whether an outside scanner sees it past `body` and the garment
/// itself. The result is a pure function of the meshes and `options`, whatever the rayon thread count.
pub fn visible_faces(
    garment: &TriMesh,
    body: Option<&TriMesh>,
    options: &ScanOptions,
) -> Result<Visibility, ScanError> {
    visible_faces_until(garment, body, options, None)
}

/// [`visible_faces`] that gives up past `deadline` ([`ScanError::OutOfTime`]): every face looks at the clock
/// before it shoots (a clock read is tens of nanoseconds, a face tens of microseconds).
pub fn visible_faces_until(
    garment: &TriMesh,
    body: Option<&TriMesh>,
    options: &ScanOptions,
    deadline: Option<Instant>,
) -> Result<Visibility, ScanError> {
    options.validate()?;
    garment.validate().map_err(ScanError::Garment)?;
    if garment.triangles.is_empty() {
        return Err(ScanError::NoFaces);
    }
    let mut scene = garment.clone();
    if let Some(body) = body {
        body.validate().map_err(ScanError::Body)?;
        append(&mut scene, body);
    }
    let camera = CameraBox::around(&scene.aabb()).ok_or(ScanError::ZeroExtent)?;
    let bvh = Bvh::build(scene).map_err(ScanError::Garment)?;
    let stream = DirectionStream::new(options.seed);
    let late = AtomicBool::new(false);
    let verdicts: Vec<(bool, u32)> = (0..garment.triangles.len() as u32)
        .into_par_iter()
        .with_min_len(MIN_FACES_PER_TASK)
        .map(|f| {
            if late.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() > d) {
                late.store(true, Ordering::Relaxed);
                return (false, 0);
            }
            face_verdict(&bvh, &camera, &stream, f, options)
        })
        .collect();
    if late.load(Ordering::Relaxed) {
        return Err(ScanError::OutOfTime);
    }
    Ok(Visibility {
        visible: verdicts.iter().map(|v| v.0).collect(),
        rays_cast: verdicts.iter().map(|v| u64::from(v.1)).sum(),
    })
}

/// `body` appended to `scene`, its triangles renumbered after the scene's vertices.
fn append(scene: &mut TriMesh, body: &TriMesh) {
    let base = scene.positions.len() as u32;
    scene.positions.extend_from_slice(&body.positions);
    // `Bvh::build` rejects the combined mesh if the sum no longer fits u32 ids; wrapping here is harmless.
    scene.triangles.extend(body.triangles.iter().map(|t| t.map(|v| v.wrapping_add(base))));
}

/// The face centre: the mean of its corners, as the original's face-centre origin.
fn centre(bvh: &Bvh, face: u32) -> Vec3 {
    let [a, b, c] = bvh.mesh().corners(face);
    (a + b + c) / 3.0
}

/// Whether the ray from `origin` along `dir` reaches the camera: it meets a wall or the ceiling and hits
/// no triangle of the scene other than `face`, the one it starts on.
#[inline]
fn sees_camera(bvh: &Bvh, camera: &CameraBox, origin: Vec3, dir: Vec3, face: u32) -> bool {
    // The box test is a few divisions; rays out through the open floor skip the BVH query.
    camera.is_reached_by(origin, dir) && !bvh.ray_any_with(&Ray::new(origin, dir), |t| t != face)
}

/// The verdict of one face and the rays it took: stops once `visible` rays have seen the camera, or once the
/// rays left cannot get there any more. Either way the verdict is that of shooting all `rays`.
fn face_verdict(bvh: &Bvh, camera: &CameraBox, stream: &DirectionStream, face: u32, o: &ScanOptions) -> (bool, u32) {
    let origin = centre(bvh, face);
    let (mut seen, mut cast) = (0u32, 0u32);
    for dir in stream.face(face).take(o.rays as usize) {
        cast += 1;
        if sees_camera(bvh, camera, origin, dir, face) {
            seen += 1;
            if seen >= o.visible {
                return (true, cast);
            }
        } else if seen + (o.rays - cast) < o.visible {
            return (false, cast);
        }
    }
    (seen >= o.visible, cast)
}

/// Rays of each face that see the camera, all `rays` shot: the reference the early exit is tested against.
#[cfg(test)]
pub(crate) fn seeing_rays_exhaustive(garment: &TriMesh, body: Option<&TriMesh>, o: &ScanOptions) -> Vec<u32> {
    let mut scene = garment.clone();
    if let Some(body) = body {
        append(&mut scene, body);
    }
    let camera = CameraBox::around(&scene.aabb()).unwrap();
    let bvh = Bvh::build(scene).unwrap();
    let stream = DirectionStream::new(o.seed);
    (0..garment.triangles.len() as u32)
        .map(|f| {
            let origin = centre(&bvh, f);
            stream.face(f).take(o.rays as usize).filter(|&d| sees_camera(&bvh, &camera, origin, d, f)).count() as u32
        })
        .collect()
}
