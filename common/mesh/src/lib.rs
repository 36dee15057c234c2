//! From a spec to a cloth mesh: every panel outline flattened at a target spacing and triangulated
//! (constrained Delaunay with refinement), placed in 3D, and every stitch turned into vertex pairs.
//!
//! Data flow: [`Spec`](gf_pattern::Spec) -> [`flatten`] (edge polylines; both edges of a stitch get the same
//! count) -> [`panel_mesh`] (one triangulated disk per panel, boundary first) -> [`Garment`] (all panels in
//! one vertex array: 2D pattern coordinates `uv` for the rest shape, 3D placed `positions`, per-vertex panel,
//! per-edge vertex chains, [`Seam`]s) -> [`weld::WeldMap`] (seam pairs merged into shared nodes) ->
//! [`obj`] (OBJ + segmentation files).
//!
//! A *vertex* belongs to exactly one panel and has a 2D material coordinate; a *node* is a 3D point that
//! may be shared by several vertices once seams are welded. Units are centimetres.

pub mod embed;
pub mod flatten;
pub mod garment;
pub mod obj;
pub mod panel_mesh;
pub mod quality;
pub mod weld;

pub use embed::Embedding;
pub use garment::{assemble, AssemblyOptions, Garment, PanelMesh, Seam, DEFAULT_MAX_NODES, DEFAULT_RESOLUTION_CM};
pub use weld::WeldMap;

/// Why a spec cannot be meshed.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("panel `{panel}`: {message}")]
    Panel { panel: String, message: String },
    #[error("stitch {stitch}: {message}")]
    Stitch { stitch: usize, message: String },
    #[error("invalid option: {0}")]
    Option(String),
}
