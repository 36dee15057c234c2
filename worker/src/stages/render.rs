//! The render stage: front and back pictures of a garment on its body (SPEC B.7.8, B.11.1),
//! `<name>_camera_front.png` and `<name>_camera_back.png`, optionally coloured by segmentation label.
//!
//! The cameras are orthographic and framed on the body (with a 5 % margin), so every garment on one body is
//! drawn at the same place and scale, and a garment that fell off shows as missing rather than shrinking
//! the body to a dot; see gf-render.

use super::body::Body;
use super::garment_obj::{read_labels, read_obj};
use super::scan::garment_name;
use super::spec::output_dir;
use super::StageError;
use gf_dataset::atomic::write_atomic;
use gf_render::{Camera, Paint, RenderMesh, RenderOptions, Scene, SegmentationPalette, View};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use gf_render::settings::{parse_colour, RenderSettings};

/// What a render produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSummary {
    pub name: String,
    pub faces: usize,
    /// The files written: front, then back (none when it ran out of time).
    pub outputs: Vec<PathBuf>,
    pub seconds: f64,
    /// The render passed its wall-time budget: nothing was written.
    pub timed_out: bool,
}

/// The scene of a garment (painted with `paint`) on `body`.
pub fn scene(garment: gf_geom::TriMesh, paint: Paint, body: &Body) -> Scene {
    let body_mesh = gf_geom::TriMesh { positions: body.positions.clone(), triangles: body.triangles.clone() };
    Scene {
        meshes: vec![
            RenderMesh::new("body", body_mesh, Paint::Uniform(gf_render::BODY_COLOUR)),
            RenderMesh::new("garment", garment, paint),
        ],
    }
}

/// The box the cameras frame: the body's (mesh 0 of a [`scene`]), or everything if it has no triangles.
pub fn frame(scene: &Scene) -> gf_geom::Aabb {
    match scene.meshes.first().map(|m| m.mesh.aabb()) {
        Some(b) if !b.is_empty() => b,
        _ => scene.aabb(),
    }
}

/// Front and back PNG bytes of `scene`, framed on `frame`.
pub fn render_views(
    scene: &Scene,
    frame: &gf_geom::Aabb,
    options: &RenderOptions,
) -> Result<Vec<(View, Vec<u8>)>, gf_render::RenderError> {
    render_views_until(scene, frame, options, None)
}

/// [`render_views`] that stops past `deadline` ([`gf_render::RenderError::OutOfTime`]).
pub fn render_views_until(
    scene: &Scene,
    frame: &gf_geom::Aabb,
    options: &RenderOptions,
    deadline: Option<Instant>,
) -> Result<Vec<(View, Vec<u8>)>, gf_render::RenderError> {
    View::ALL
        .into_iter()
        .map(|view| {
            let camera = Camera::framing(view, frame, Camera::DEFAULT_MARGIN)
                .ok_or_else(|| gf_render::RenderError::Options("nothing to frame: the scene is empty".into()))?;
            Ok((view, gf_render::render_until(scene, &camera, options, deadline)?.to_png()?))
        })
        .collect()
}

/// Render `mesh` (an OBJ; coloured by `segmentation` labels if given) on `body` into `out_dir` (created if
/// missing). Everything is read, checked and rendered before anything is written.
pub fn render_files(
    mesh: &Path,
    segmentation: Option<&Path>,
    body: &Body,
    settings: &RenderSettings,
    out_dir: &Path,
) -> Result<RenderSummary, StageError> {
    let start = Instant::now();
    let name = garment_name(mesh);
    settings.options.validate().map_err(|e| StageError::input(e.to_string()))?;
    let obj = read_obj(mesh)?;
    let paint = match segmentation {
        None => Paint::Uniform(settings.garment_colour),
        Some(seg) => {
            let labels = read_labels(seg, obj.positions.len(), mesh)?;
            let palette = SegmentationPalette::from_first_appearance(labels.iter().map(String::as_str));
            Paint::PerVertex(labels.iter().map(|l| palette.colour(l)).collect())
        }
    };
    let faces = obj.triangles.len();
    let scene = scene(obj.tri_mesh(), paint, body);
    let deadline = start + std::time::Duration::from_secs_f64(settings.max_wall_seconds);
    let pictures = match render_views_until(&scene, &frame(&scene), &settings.options, Some(deadline)) {
        Ok(p) => p,
        Err(gf_render::RenderError::OutOfTime) => {
            let seconds = start.elapsed().as_secs_f64();
            return Ok(RenderSummary { name, faces, outputs: Vec::new(), seconds, timed_out: true });
        }
        Err(gf_render::RenderError::Mesh { mesh: m, message }) if m == "body" => {
            return Err(StageError::input(format!("{}: {message}", body.name)))
        }
        Err(gf_render::RenderError::Png(e)) => return Err(StageError::Other(format!("png encoding: {e}"))),
        Err(e) => return Err(StageError::input(format!("{}: {e}", mesh.display()))),
    };
    output_dir(out_dir)?;
    let mut outputs = Vec::new();
    for (view, bytes) in pictures {
        let path = out_dir.join(format!("{name}_{}.png", view.camera_name()));
        write_atomic(&path, &bytes, false)?;
        outputs.push(path);
    }
    Ok(RenderSummary { name, faces, outputs, seconds: start.elapsed().as_secs_f64(), timed_out: false })
}
