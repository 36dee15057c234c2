//! Errors of body generation, loading, validation and measuring.

use std::path::PathBuf;

/// Everything that can go wrong in this crate; messages name the data that is wrong.
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    /// A measurement is NaN or infinite.
    #[error("measurement `{name}` is {value}, not a finite number of centimetres")]
    NonFiniteMeasurement { name: &'static str, value: f64 },
    /// A measurement lies outside what the generator can build as a plausible adult body.
    #[error("measurement `{name}` is {value} cm, outside the plausible range {min}..={max} cm")]
    ImplausibleMeasurement { name: &'static str, value: f64, min: f64, max: f64 },
    /// Two measurements are each plausible but not together (for example an inseam too long for the height).
    #[error(
        "measurements `{a}` = {a_value} cm and `{b}` = {b_value} cm do not fit together: \
         their ratio {:.4} is outside {min_ratio}..={max_ratio}",
        a_value / b_value
    )]
    InconsistentMeasurements {
        a: &'static str,
        a_value: f64,
        b: &'static str,
        b_value: f64,
        min_ratio: f64,
        max_ratio: f64,
    },
    /// The OBJ file cannot be read.
    #[error("body `{}`: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    /// The OBJ reader failed on the text (an unparsable line, for example).
    #[error("body `{}`: {source}", path.display())]
    Obj { path: PathBuf, source: tobj::LoadError },
    /// The OBJ has no vertices.
    #[error("body `{}`: no vertices", path.display())]
    NoVertices { path: PathBuf },
    /// The OBJ has vertices but no faces.
    #[error("body `{}`: no faces", path.display())]
    NoFaces { path: PathBuf },
    /// A GarmentCode measurement file beside the OBJ cannot be read or lacks a field it needs.
    #[error("body measurements `{}`: {message}", path.display())]
    Measurements { path: PathBuf, message: String },
    /// A vertex coordinate is NaN or infinite (`vertex` is 1-based, as OBJ faces count).
    #[error("body `{}`: vertex {vertex} (line {line}) has a non-finite coordinate", path.display())]
    NonFiniteVertex { path: PathBuf, vertex: usize, line: usize },
    /// A face refers to a vertex that does not exist (`index` as written, 1-based or negative).
    #[error("body `{}`: face on line {line} refers to vertex {index}, but the file has {count} vertices", path.display())]
    FaceIndexOutOfRange { path: PathBuf, line: usize, index: i64, count: usize },
    /// A mesh breaks one of the invariants of [`crate::BodyMesh::validate`].
    #[error("body mesh: {0}")]
    Mesh(#[from] MeshDefect),
    /// A tape-measure landmark could not be found (the mesh is not a T-pose body facing +Z with Y up).
    #[error("tape measure: cannot find the {landmark}")]
    Landmark { landmark: &'static str },
    /// Writing an OBJ failed.
    #[error("write body obj: {0}")]
    Io(#[from] std::io::Error),
}

/// A broken invariant of a closed body mesh.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshDefect {
    #[error("triangle {triangle} refers to vertex {index}, but there are {vertex_count} vertices")]
    IndexOutOfRange { triangle: usize, index: u32, vertex_count: usize },
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFinite { vertex: usize },
    #[error("no triangles")]
    Empty,
    #[error("{count} degenerate triangles (repeated vertex or zero area), the first is {first}")]
    Degenerate { count: usize, first: usize },
    #[error("not watertight: {boundary_edges} boundary edges, {non_manifold_edges} edges with more than two faces")]
    NotWatertight { boundary_edges: usize, non_manifold_edges: usize },
    #[error("not consistently oriented: {count} edges run the same way in both faces")]
    Misoriented { count: usize },
    #[error("{count} non-manifold vertices (faces around them form more than one fan), the first is {first}")]
    NonManifoldVertex { count: usize, first: usize },
    #[error("{count} connected components, expected one")]
    Components { count: usize },
    #[error("encloses volume {volume} cm^3; normals point inwards or the surface is inside out")]
    NonPositiveVolume { volume: f64 },
    #[error("{count} pairs of triangles intersect, e.g. triangles {a} and {b}")]
    SelfIntersecting { count: usize, a: u32, b: u32 },
}

/// Something a loaded body does that we accept but report (the original accepted any OBJ too).
#[derive(Debug, Clone, PartialEq)]
pub enum BodyWarning {
    /// Boundary or non-manifold edges: a collider with holes.
    NotWatertight { boundary_edges: usize, non_manifold_edges: usize },
    /// Some edges run the same way in both of their faces.
    Misoriented { edges: usize },
    /// The enclosed volume is not positive: normals point inwards.
    InsideOut { volume_cm3: f64 },
    /// Triangles of the body cross each other (the SMPL template's inner thighs touch, for example).
    SelfIntersecting { pairs: usize },
    /// Triangles with a repeated vertex or zero area.
    Degenerate { triangles: usize },
}

impl std::fmt::Display for BodyWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BodyWarning::NotWatertight { boundary_edges, non_manifold_edges } => write!(
                f,
                "not watertight: {boundary_edges} boundary edges, {non_manifold_edges} edges with more than two faces"
            ),
            BodyWarning::Misoriented { edges } => write!(f, "{edges} edges are not consistently oriented"),
            BodyWarning::InsideOut { volume_cm3 } => {
                write!(f, "encloses volume {volume_cm3} cm^3: normals point inwards")
            }
            BodyWarning::SelfIntersecting { pairs } => write!(f, "{pairs} pairs of triangles intersect"),
            BodyWarning::Degenerate { triangles } => write!(f, "{triangles} degenerate triangles"),
        }
    }
}
