//! The indexed triangle mesh every query runs on, and the checks that make it safe to index.

use crate::aabb::Aabb;
use crate::error::GeomError;
use crate::math::Vec3;

/// Vertex positions and triangles as corner indices into them.
///
/// Orientation matters only for signed distance, which wants counter-clockwise triangles seen from outside
/// (right-hand normals pointing out). Fields are public for easy construction; everything that indexes with
/// them ([`crate::Bvh::build`], [`crate::MeshSdf`]) calls [`TriMesh::validate`] first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// A mesh that has passed [`TriMesh::validate`].
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self, GeomError> {
        let mesh = Self { positions, triangles };
        mesh.validate()?;
        Ok(mesh)
    }

    /// Counts fit `u32` ids, every corner index is in range and every position is finite.
    pub fn validate(&self) -> Result<(), GeomError> {
        check_count("vertex", self.positions.len())?;
        check_count("triangle", self.triangles.len())?;
        check_positions(&self.positions)?;
        let n = self.positions.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(GeomError::VertexIndexOutOfRange { triangle: t, index, vertex_count: n });
            }
        }
        Ok(())
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Corner positions of triangle `t`. Panics if `t` or a corner index is out of range.
    #[inline]
    pub fn corners(&self, t: u32) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[t as usize];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }

    pub fn triangle_aabb(&self, t: u32) -> Aabb {
        let [a, b, c] = self.corners(t);
        Aabb::from_triangle(a, b, c)
    }

    /// Box of the vertices that triangles use (unused vertices are not queried, so they do not count).
    pub fn aabb(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for t in 0..self.triangles.len() as u32 {
            b.merge(&self.triangle_aabb(t));
        }
        b
    }

    /// Unit right-hand normal of triangle `t`, or zero for a degenerate triangle.
    pub fn face_normal(&self, t: u32) -> Vec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// Enclosed volume by the divergence theorem; positive for a closed mesh with outward orientation.
    pub fn signed_volume(&self) -> f64 {
        let mut six_v = 0.0;
        for t in 0..self.triangles.len() as u32 {
            let [a, b, c] = self.corners(t);
            six_v += a.dot(b.cross(c));
        }
        six_v / 6.0
    }
}

pub(crate) fn check_count(what: &'static str, count: usize) -> Result<(), GeomError> {
    if count > u32::MAX as usize {
        return Err(GeomError::TooMany { what, count });
    }
    Ok(())
}

pub(crate) fn check_positions(positions: &[Vec3]) -> Result<(), GeomError> {
    match positions.iter().position(|p| !p.is_finite()) {
        Some(vertex) => Err(GeomError::NonFinitePosition { vertex, position: positions[vertex].to_array() }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_names_the_bad_triangle_and_vertex() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        assert_eq!(
            TriMesh::new(p.clone(), vec![[0, 1, 2], [0, 3, 1]]),
            Err(GeomError::VertexIndexOutOfRange { triangle: 1, index: 3, vertex_count: 3 })
        );
        let mut bad = p.clone();
        bad[1].y = f64::NAN;
        let err = TriMesh::new(bad, vec![[0, 1, 2]]).unwrap_err();
        assert!(matches!(err, GeomError::NonFinitePosition { vertex: 1, .. }));
        assert_eq!(err.to_string(), "vertex 1: position [1.0, NaN, 0.0] is not finite");
        let m = TriMesh::new(p, vec![[0, 1, 2]]).unwrap();
        assert_eq!(m.face_normal(0), Vec3::Z);
        assert_eq!(m.aabb(), Aabb::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)));
    }
}
