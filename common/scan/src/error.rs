//! The error type of the crate: bad meshes and options, named by the data that is wrong.

use gf_geom::GeomError;
use thiserror::Error;

/// Why a scan could not run, or per-vertex data could not be carried over.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScanError {
    /// `rays` must be at least 1 and `visible` within `1..=rays`.
    #[error("scan options: {visible} visible rays out of {rays} (need 1 <= visible <= rays)")]
    Options { rays: u32, visible: u32 },
    /// There is nothing to scan.
    #[error("garment mesh has no faces")]
    NoFaces,
    /// The garment mesh cannot be indexed safely (an index out of range, a non-finite position).
    #[error("garment mesh: {0}")]
    Garment(GeomError),
    /// The body mesh cannot be indexed safely.
    #[error("body mesh: {0}")]
    Body(GeomError),
    /// Every point of garment and body is the same point, so there is no camera box to build.
    #[error("garment and body have zero extent; no camera box can surround them")]
    ZeroExtent,
    /// The scan passed its deadline (the caller's wall-time budget) before every face was decided.
    #[error("the scan passed its wall-time budget")]
    OutOfTime,
    /// Per-vertex data must have one entry per vertex of the scanned mesh.
    #[error("{got} per-vertex entries (labels) for a mesh of {expected} vertices")]
    VertexDataCount { expected: usize, got: usize },
}
