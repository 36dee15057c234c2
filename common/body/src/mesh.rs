//! The body triangle mesh: positions in centimetres (Y up, facing +Z), counter-clockwise triangles.

use std::io::Write;

use glam::Vec3;

use crate::error::BodyError;

/// A triangle mesh of a body in centimetres: Y up, the body facing +Z, triangles counter-clockwise seen from
/// outside (so their right-hand normals point out of the body).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BodyMesh {
    /// Vertex positions (cm).
    pub positions: Vec<Vec3>,
    /// Vertex indices of each triangle, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl BodyMesh {
    /// Writes plain `v x y z` and `f a b c` lines (1-based); floats are the shortest text that reads back to
    /// the same `f32`, so writing and reading the OBJ gives the same bytes again.
    pub fn write_obj<W: Write>(&self, writer: W) -> Result<(), BodyError> {
        let mut w = std::io::BufWriter::new(writer);
        for p in &self.positions {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        for t in &self.triangles {
            writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
        }
        w.flush()?;
        Ok(())
    }

    /// The OBJ text of [`BodyMesh::write_obj`] as a string.
    pub fn to_obj_string(&self) -> String {
        let mut buf = Vec::new();
        self.write_obj(&mut buf).expect("writing to a Vec cannot fail");
        String::from_utf8(buf).expect("OBJ text is ASCII")
    }

    /// Axis-aligned bounds (min, max); `None` for a mesh without vertices.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
    }

    /// Signed enclosed volume in cm^3 (divergence theorem, in f64); positive for outward-facing triangles.
    /// Indices must be in range (see [`BodyMesh::validate`]).
    pub fn volume(&self) -> f64 {
        let mut v = 0.0;
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
            v += a.dot(b.cross(c));
        }
        v / 6.0
    }

    /// Total surface area in cm^2.
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit tetrahedron with outward triangles.
    pub(crate) fn tetrahedron() -> BodyMesh {
        BodyMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    #[test]
    fn tetrahedron_volume_is_positive() {
        assert!((tetrahedron().volume() - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn obj_text_uses_shortest_round_trip_floats() {
        let m = BodyMesh { positions: vec![Vec3::new(0.1, -112.07, 1e-3)], triangles: vec![[0, 0, 0]] };
        assert_eq!(m.to_obj_string(), "v 0.1 -112.07 0.001\nf 1 1 1\n");
    }
}
