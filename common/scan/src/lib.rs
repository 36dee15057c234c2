//! Scan imitation (SPEC B.10): what an outside 3D scanner would see of a draped garment.
//!
//! Real scans miss the inside of folds and the cloth hidden by the body. We imitate that the way the 2021
//! original does, on the CPU and reproducibly:
//!
//! * [`CameraBox`] (`camera_box.rs`): the "camera surface", an axis-aligned box around garment + body,
//!   1.2x wider and 1.5x taller than their joint bounding box, **open at the floor** (the cuboid of
//!   [`gf_geom::TriMesh::cuboid`] without triangles 4 and 5).
//! * [`visible_faces`] (`visibility.rs`): from the centre of every garment face, `rays` random directions
//!   (default 30, uniform on the sphere, [`face_directions`] in `ray_directions.rs`); a ray *sees* the camera
//!   when it reaches a wall or the ceiling without hitting the body or the garment (the face it starts on is
//!   ignored); a face is visible when at least `visible` rays (default 4) see. One BVH over garment + body
//!   answers every ray; faces run in parallel with rayon, each from its own counter-based generator, so the
//!   result is the same for any thread count.
//! * [`remove_faces`] (`remove_invisible.rs`): drops the invisible faces and every vertex no kept face uses,
//!   keeping the order of what is left, and returns a [`Scan`] that maps new vertices to old ones, so
//!   per-vertex data (the segmentation labels) is carried over by [`Scan::carry`].
//!
//! [`scan`] runs the three in order. Inputs are checked first ([`ScanError`]); results are checked by
//! [`Scan::validate`], which the tests call after every scan.
//!
//! Where we differ from the original, on purpose: directions are seeded (a pure function of the sample seed
//! and the face index), rays are half-lines rather than segments of length `L` (B.16.10: `L` does not always
//! reach the box, which made some faces look occluded), and a face stops shooting as soon as its verdict is
//! certain (enough rays have seen the camera, or too few are left to get there), which changes no verdict.
//! Nothing here does I/O.
//!
//! ```
//! use gf_geom::{math::Vec3, TriMesh};
//! // A small box inside a big one (the "body"): no ray from the small box gets out.
//! let garment = TriMesh::cuboid(Vec3::splat(-1.0), Vec3::splat(1.0));
//! let body = TriMesh::cuboid(Vec3::splat(-3.0), Vec3::splat(3.0));
//! let scan = gf_scan::scan(&garment, Some(&body), &gf_scan::ScanOptions::default()).unwrap();
//! scan.assert_well_formed(&garment);
//! assert_eq!((scan.faces_removed(), scan.mesh.triangle_count()), (12, 0));
//! ```

mod camera_box;
mod error;
mod ray_directions;
mod remove_invisible;
pub mod settings;
mod visibility;

#[cfg(test)]
mod scan_tests;
#[cfg(test)]
mod test_scenes;

pub use camera_box::CameraBox;
pub use error::ScanError;
pub use ray_directions::{face_directions, DirectionStream};
pub use remove_invisible::{remove_faces, Scan};
pub use settings::{ScanSettings, SettingsError};
pub use visibility::{visible_faces, visible_faces_until, Visibility};

use gf_geom::TriMesh;

/// Rays shot per garment face (SPEC B.10 `test_rays_num`).
pub const DEFAULT_RAYS: u32 = 30;
/// Rays that must see the camera for a face to be kept (SPEC B.10 `visible_rays_num`).
pub const DEFAULT_VISIBLE: u32 = 4;

/// The knobs of a scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanOptions {
    /// Rays per face, at least 1.
    pub rays: u32,
    /// Rays that must see the camera, 1..=`rays`.
    pub visible: u32,
    /// The sample seed; ray directions are a pure function of it and the face index.
    pub seed: u64,
}

impl Default for ScanOptions {
    fn default() -> Self {
        Self { rays: DEFAULT_RAYS, visible: DEFAULT_VISIBLE, seed: 0 }
    }
}

impl ScanOptions {
    /// `rays >= 1` and `1 <= visible <= rays` (otherwise every face would be kept, or none).
    pub fn validate(&self) -> Result<(), ScanError> {
        if self.rays == 0 || self.visible == 0 || self.visible > self.rays {
            return Err(ScanError::Options { rays: self.rays, visible: self.visible });
        }
        Ok(())
    }
}

/// Removes the faces of `garment` an outside scanner cannot see, with `body` (if any) as the obstacle that
/// hides cloth behind it. Both meshes are in the same frame (cm, Y up).
pub fn scan(garment: &TriMesh, body: Option<&TriMesh>, options: &ScanOptions) -> Result<Scan, ScanError> {
    scan_until(garment, body, options, None)
}

/// [`scan`] that stops past `deadline` with [`ScanError::OutOfTime`] (a stage's wall-time budget).
pub fn scan_until(
    garment: &TriMesh,
    body: Option<&TriMesh>,
    options: &ScanOptions,
    deadline: Option<std::time::Instant>,
) -> Result<Scan, ScanError> {
    let visibility = visible_faces_until(garment, body, options, deadline)?;
    let mut scan = remove_faces(garment, &visibility.visible);
    scan.rays_cast = visibility.rays_cast;
    Ok(scan)
}
