//! What to draw: meshes with their paint, and the checks that make them safe to rasterise.

use gf_geom::math::Vec3;
use gf_geom::{Aabb, TriMesh};

use crate::colour::Rgb;
use crate::error::RenderError;

/// How a mesh is coloured.
#[derive(Debug, Clone, PartialEq)]
pub enum Paint {
    /// One colour for the whole mesh.
    Uniform(Rgb),
    /// A colour per vertex; a sample takes the colour of the triangle corner nearest to it, so regions
    /// (segmentation labels) keep crisp borders instead of blending across a triangle.
    PerVertex(Vec<Rgb>),
}

/// One mesh of a scene: positions in cm, triangles (either winding: surfaces are drawn two-sided).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderMesh {
    /// For messages (`body`, `garment`).
    pub name: String,
    pub mesh: TriMesh,
    pub paint: Paint,
}

impl RenderMesh {
    pub fn new(name: impl Into<String>, mesh: TriMesh, paint: Paint) -> Self {
        Self { name: name.into(), mesh, paint }
    }

    /// The mesh is indexable ([`TriMesh::validate`]), every colour is within 0..=1, and a per-vertex paint
    /// has one colour per vertex.
    pub fn validate(&self) -> Result<(), RenderError> {
        let err = |message: String| RenderError::Mesh { mesh: self.name.clone(), message };
        self.mesh.validate().map_err(|e| err(e.to_string()))?;
        match &self.paint {
            Paint::Uniform(c) => c.validate().map_err(err)?,
            Paint::PerVertex(cs) => {
                if cs.len() != self.mesh.positions.len() {
                    return Err(err(format!("{} vertex colours for {} vertices", cs.len(), self.mesh.positions.len())));
                }
                if let Some((v, e)) = cs.iter().enumerate().find_map(|(v, c)| c.validate().err().map(|e| (v, e))) {
                    return Err(err(format!("vertex {v}: {e}")));
                }
            }
        }
        Ok(())
    }
}

/// Everything a render draws, in order (earlier meshes win exact depth ties).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scene {
    pub meshes: Vec<RenderMesh>,
}

impl Scene {
    /// Every mesh passes [`RenderMesh::validate`] and all triangles together fit `u32` ids.
    pub fn validate(&self) -> Result<(), RenderError> {
        let mut total = 0usize;
        for m in &self.meshes {
            m.validate()?;
            total += m.mesh.triangles.len();
        }
        if total > u32::MAX as usize - 1 {
            return Err(RenderError::Options(format!("{total} triangles in one scene are too many")));
        }
        Ok(())
    }

    /// Box of every triangle of every mesh (empty for an empty scene).
    pub fn aabb(&self) -> Aabb {
        self.meshes.iter().fold(Aabb::EMPTY, |b, m| b.union(&m.mesh.aabb()))
    }
}

/// Area-weighted vertex normals (unit, or zero for a vertex of degenerate triangles only).
pub(crate) fn vertex_normals(mesh: &TriMesh) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; mesh.positions.len()];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = mesh.corners(t as u32);
        let area_normal = (b - a).cross(c - a);
        for &v in tri {
            n[v as usize] += area_normal;
        }
    }
    n.into_iter().map(|v| v.normalize_or_zero()).collect()
}
