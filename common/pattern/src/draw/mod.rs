//! Pattern pictures (SPEC B.6): panels laid out left to right in panel order at a fixed pixel scale, drawn as
//! SVG text and rasterised to PNG from the same layout.

mod layout;
mod png_out;
mod svg_out;

pub use layout::{svg_scale, Drawing, Label, PanelDrawing, PathCmd};
pub use png_out::draw_text;
