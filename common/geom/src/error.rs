//! The error type of the crate: invalid meshes and parameters, named by the data that is wrong.

use thiserror::Error;

/// Why a mesh, a refit or a spatial hash could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeomError {
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle}: vertex index {index} out of range for {vertex_count} vertices")]
    VertexIndexOutOfRange { triangle: usize, index: u32, vertex_count: usize },
    /// An edge refers to a vertex that does not exist.
    #[error("edge {edge}: vertex index {index} out of range for {vertex_count} vertices")]
    EdgeIndexOutOfRange { edge: usize, index: u32, vertex_count: usize },
    /// A vertex position has a NaN or infinite coordinate.
    #[error("vertex {vertex}: position {position:?} is not finite")]
    NonFinitePosition { vertex: usize, position: [f64; 3] },
    /// Ids are `u32`; a mesh this large cannot be indexed.
    #[error("{what} count {count} exceeds the u32 index range")]
    TooMany { what: &'static str, count: usize },
    /// A refit must keep the vertex count of the mesh the tree was built on.
    #[error("refit got {got} positions for a mesh of {expected} vertices")]
    PositionCountMismatch { expected: usize, got: usize },
    /// Signed distance needs every edge shared by exactly two triangles that run it in opposite directions.
    #[error(
        "edge {a}-{b} is used {forward} time(s) as {a}->{b} and {backward} time(s) as {b}->{a}; \
         signed distance needs a closed, consistently oriented mesh"
    )]
    NotClosedOriented { a: u32, b: u32, forward: u32, backward: u32 },
    /// The spatial hash cell size must be a positive finite length.
    #[error("spatial hash cell size {0} is not finite and positive")]
    InvalidCellSize(f64),
    /// A spatial hash item has a NaN or infinite bound.
    #[error("spatial hash item {index}: box {min:?}..{max:?} is not finite")]
    NonFiniteAabb { index: usize, min: [f64; 3], max: [f64; 3] },
    /// A spatial hash item covers too many cells, which means the cell size is far too small for the data.
    #[error("spatial hash item {index} covers {cells} cells, more than the limit {limit}; use a larger cell size")]
    TooManyCells { index: usize, cells: u128, limit: u128 },
}
