//! Pictures of every garment (SPEC B.7.8, B.11.1): front and back renders of the draped garment on its body,
//! made on the CPU in a fraction of a second, the same bytes for any thread count.
//!
//! The principal types and how data flows between them:
//!
//! * [`Scene`] (`scene.rs`): the meshes to draw, each a [`RenderMesh`] (positions in cm, triangles) with its
//!   [`Paint`]: one colour (the body, a plain garment) or a colour per vertex (a garment coloured by its
//!   segmentation labels with [`SegmentationPalette`], the palette of SPEC B.9.3). [`Scene::validate`]
//!   checks indices, finiteness and colour counts; [`render`] calls it first.
//! * [`Camera`] (`camera.rs`): an **orthographic** camera looking at the scene from the front (+Z, the way the
//!   body faces) or the back, framed on a box with a margin (the `render` command frames the body, so every
//!   garment on one body is drawn at the same place and scale). Orthographic because the renders are for
//!   inspecting and comparing garments, not for realism: no perspective distortion, exact framing.
//! * [`render`] (`raster.rs`, `shade.rs`): a z-buffer rasteriser at `supersample x supersample` samples per
//!   pixel (anti-aliased edges), horizontal bands rendered in parallel with rayon and stitched in order;
//!   each sample is shaded once, after visibility: per-pixel Lambert with three lights fixed to the camera
//!   plus ambient, two-sided (the inside of a skirt is lit like its outside), in linear light, averaged per
//!   pixel and encoded as sRGB.
//! * [`RgbImage`] (`image.rs`): 8-bit RGB pixels; [`RgbImage::to_png`] gives the PNG bytes (the `png` crate,
//!   fixed settings, so the bytes are deterministic). Writing them to a file is the caller's job.
//!
//! Colours ([`Rgb`], `colour.rs`) are linear RGB in 0..=1 like a renderer's shader colours; the defaults
//! are the 2021 simple scene's Lambert colours (B.7.8): body (0.5, 0.5, 0.7), cloth (0.8, 0.2, 0.2).
//!
//! ```
//! use gf_geom::{math::Vec3, TriMesh};
//! use gf_render::{render, Camera, Paint, RenderMesh, RenderOptions, Scene, View, GARMENT_COLOUR};
//! let cube = TriMesh::cuboid(Vec3::splat(-1.0), Vec3::splat(1.0));
//! let frame = cube.aabb();
//! let scene = Scene { meshes: vec![RenderMesh::new("garment", cube, Paint::Uniform(GARMENT_COLOUR))] };
//! let camera = Camera::framing(View::Front, &frame, 0.5).unwrap();
//! let image = render(&scene, &camera, &RenderOptions { size: 64, ..RenderOptions::default() }).unwrap();
//! assert_eq!(image.pixel(0, 0), [255; 3]); // background in the margin
//! assert!(image.pixel(32, 32)[0] > image.pixel(32, 32)[1]); // red cloth in the middle
//! let png: Vec<u8> = image.to_png().unwrap();
//! ```

mod camera;
mod colour;
mod error;
mod image;
mod raster;
mod scene;
pub mod settings;
mod shade;

#[cfg(test)]
mod render_tests;

pub use camera::{Camera, View};
pub use colour::{linear_to_srgb8, srgb8_to_linear, Rgb, SegmentationPalette, BODY_COLOUR, GARMENT_COLOUR};
pub use error::RenderError;
pub use image::RgbImage;
pub use raster::{render, render_until};
pub use scene::{Paint, RenderMesh, Scene};
pub use settings::{parse_colour, RenderSettings, SettingsError};

/// Image size in pixels (square) of the renders.
pub const DEFAULT_SIZE: u32 = 800;
/// Samples per pixel along each axis: 3 x 3 = 9 samples per pixel give edges nine levels of coverage.
pub const DEFAULT_SUPERSAMPLE: u32 = 3;

/// How to render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Width and height in pixels, 1..=8192.
    pub size: u32,
    /// Samples per pixel along each axis, 1..=8.
    pub supersample: u32,
    /// What no mesh covers.
    pub background: Rgb,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { size: DEFAULT_SIZE, supersample: DEFAULT_SUPERSAMPLE, background: Rgb::WHITE }
    }
}

impl RenderOptions {
    /// Size within 1..=8192 and supersampling within 1..=8 (beyond that a render would need gigabytes).
    pub fn validate(&self) -> Result<(), RenderError> {
        if !(1..=8192).contains(&self.size) {
            return Err(RenderError::Options(format!("image size {} is not within 1..=8192", self.size)));
        }
        if !(1..=8).contains(&self.supersample) {
            return Err(RenderError::Options(format!("supersample {} is not within 1..=8", self.supersample)));
        }
        self.background.validate().map_err(|e| RenderError::Options(format!("background: {e}")))
    }
}
