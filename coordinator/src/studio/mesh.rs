//! Meshes for the page's WebGL viewer: flat position, triangle and sRGB colour arrays, coloured by
//! segmentation label with the renders' own palette (`gf_render::SegmentationPalette`).

use crate::CommandError;
use gf_render::{linear_to_srgb8, Rgb, SegmentationPalette, BODY_COLOUR, GARMENT_COLOUR};
use gf_worker::stages::body::Body;
use gf_worker::stages::garment_obj::{read_labels, read_obj};
use serde_json::{json, Value};
use std::path::Path;

fn srgb(c: Rgb) -> [u8; 3] {
    c.0.map(linear_to_srgb8)
}

/// The JSON the viewer draws. `labels` (one per vertex) colour by panel; without them, one colour.
pub fn mesh_json(positions: &[[f64; 3]], triangles: &[[u32; 3]], labels: Option<&[String]>, plain: Rgb) -> Value {
    let pos: Vec<f32> = positions.iter().flat_map(|p| p.map(|x| x as f32)).collect();
    let tri: Vec<u32> = triangles.iter().flatten().copied().collect();
    let (colours, legend): (Vec<u8>, Vec<Value>) = match labels {
        Some(l) => {
            let palette = SegmentationPalette::from_first_appearance(l.iter().map(String::as_str));
            let legend =
                palette.panel_order().iter().map(|p| json!({"label": p, "rgb": srgb(palette.colour(p))})).collect();
            (l.iter().flat_map(|x| srgb(palette.colour(x))).collect(), legend)
        }
        None => {
            let c = srgb(plain);
            (positions.iter().flat_map(|_| c).collect(), Vec::new())
        }
    };
    json!({"positions": pos, "triangles": tri, "colours": colours, "legend": legend})
}

/// A garment OBJ with its segmentation file when there is one (labels must match the vertex count).
pub fn garment_file(obj: &Path, segmentation: Option<&Path>) -> Result<Value, CommandError> {
    let m = read_obj(obj)?;
    let labels = match segmentation {
        Some(s) if s.is_file() => Some(read_labels(s, m.positions.len(), obj)?),
        _ => None,
    };
    let pos: Vec<[f64; 3]> = m.positions.iter().map(|p| p.to_array()).collect();
    let tri: Vec<[u32; 3]> = m.triangles.iter().map(|t| t.v).collect();
    Ok(mesh_json(&pos, &tri, labels.as_deref(), GARMENT_COLOUR))
}

/// A body in the renders' body colour.
pub fn body(b: &Body) -> Value {
    let pos: Vec<[f64; 3]> = b.positions.iter().map(|p| p.to_array()).collect();
    mesh_json(&pos, &b.triangles, None, BODY_COLOUR)
}
