//! Closed, outward-oriented primitive meshes: test and benchmark geometry, and the camera box of SPEC B.10.

use std::collections::HashMap;
use std::f64::consts::TAU;

use crate::math::Vec3;
use crate::tri_mesh::TriMesh;

impl TriMesh {
    /// A geodesic sphere: the icosahedron with each triangle split into four `subdivisions` times
    /// (`20 * 4^subdivisions` triangles), new vertices pushed onto the sphere. Shared vertices are welded, so
    /// the mesh is closed.
    pub fn icosphere(center: Vec3, radius: f64, subdivisions: u32) -> TriMesh {
        let g = (1.0 + 5f64.sqrt()) / 2.0;
        let mut unit: Vec<Vec3> = [
            (-1.0, g, 0.0),
            (1.0, g, 0.0),
            (-1.0, -g, 0.0),
            (1.0, -g, 0.0),
            (0.0, -1.0, g),
            (0.0, 1.0, g),
            (0.0, -1.0, -g),
            (0.0, 1.0, -g),
            (g, 0.0, -1.0),
            (g, 0.0, 1.0),
            (-g, 0.0, -1.0),
            (-g, 0.0, 1.0),
        ]
        .iter()
        .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
        .collect();
        let mut triangles: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..subdivisions {
            // Keyed by the sorted corner pair so both triangles of an edge get the same midpoint.
            let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
            let mut midpoint = |i: u32, j: u32, unit: &mut Vec<Vec3>| -> u32 {
                *midpoints.entry((i.min(j), i.max(j))).or_insert_with(|| {
                    unit.push(((unit[i as usize] + unit[j as usize]) * 0.5).normalize());
                    (unit.len() - 1) as u32
                })
            };
            let mut next = Vec::with_capacity(triangles.len() * 4);
            for &[a, b, c] in &triangles {
                let ab = midpoint(a, b, &mut unit);
                let bc = midpoint(b, c, &mut unit);
                let ca = midpoint(c, a, &mut unit);
                next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            triangles = next;
        }
        let positions = unit.into_iter().map(|u| center + u * radius).collect();
        TriMesh { positions, triangles }
    }

    /// A torus around the z axis through `center`: tube radius `minor` swept along a circle of radius `major`,
    /// `major_segments * minor_segments` quads split into two triangles each.
    pub fn torus(center: Vec3, major: f64, minor: f64, major_segments: u32, minor_segments: u32) -> TriMesh {
        let (nu, nv) = (major_segments.max(3), minor_segments.max(3));
        let mut positions = Vec::with_capacity((nu * nv) as usize);
        for i in 0..nu {
            let u = TAU * i as f64 / nu as f64;
            for j in 0..nv {
                let v = TAU * j as f64 / nv as f64;
                let ring = major + minor * v.cos();
                positions.push(center + Vec3::new(ring * u.cos(), ring * u.sin(), minor * v.sin()));
            }
        }
        let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
        let mut triangles = Vec::with_capacity((2 * nu * nv) as usize);
        for i in 0..nu {
            for j in 0..nv {
                // dP/du x dP/dv points out of the tube, so (i,j) -> (i+1,j) -> (i+1,j+1) is counter-clockwise
                // seen from outside.
                let (p00, p10, p11, p01) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                triangles.push([p00, p10, p11]);
                triangles.push([p00, p11, p01]);
            }
        }
        TriMesh { positions, triangles }
    }

    /// The box `[min, max]` as 8 vertices and 12 triangles. Faces come in the order -x, +x, -y, +y, -z, +z,
    /// two triangles each, so the open-floor camera box of SPEC B.10 is this mesh without triangles 4 and 5.
    pub fn cuboid(min: Vec3, max: Vec3) -> TriMesh {
        // Vertex i has x from bit 0, y from bit 1, z from bit 2.
        let positions: Vec<Vec3> = (0..8u32)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                )
            })
            .collect();
        let mut triangles = Vec::with_capacity(12);
        for axis in 0..3u32 {
            for side in 0..2u32 {
                // The four corners with the fixed bit, in cyclic order around the face.
                let (b1, b2) = (1 << ((axis + 1) % 3), 1 << ((axis + 2) % 3));
                let base = side << axis;
                let mut quad = [base, base | b1, base | b1 | b2, base | b2];
                // (axis+1, axis+2) is a right-handed pair with the axis, so this order faces +axis.
                if side == 0 {
                    quad.reverse();
                }
                triangles.push([quad[0], quad[1], quad[2]]);
                triangles.push([quad[0], quad[2], quad[3]]);
            }
        }
        TriMesh { positions, triangles }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh_topology::MeshEdges;
    use std::f64::consts::PI;

    fn assert_closed_outward(m: &TriMesh, volume: f64, rel: f64) {
        m.validate().unwrap();
        assert!(MeshEdges::new(&m.triangles).is_closed_oriented());
        let v = m.signed_volume();
        assert!((v - volume).abs() <= rel * volume, "volume {v}, expected about {volume}");
    }

    #[test]
    fn primitives_are_closed_and_outward() {
        let s = TriMesh::icosphere(Vec3::new(1.0, 2.0, 3.0), 2.0, 4);
        assert_eq!(s.triangle_count(), 20 * 256);
        assert_closed_outward(&s, 4.0 / 3.0 * PI * 8.0, 0.01);
        let t = TriMesh::torus(Vec3::ZERO, 3.0, 1.0, 64, 32);
        assert_eq!(t.triangle_count(), 2 * 64 * 32);
        assert_closed_outward(&t, 2.0 * PI * PI * 3.0, 0.01);
        let c = TriMesh::cuboid(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        assert_closed_outward(&c, 6.0, 1e-12);
        // Triangles 4 and 5 are the floor (-y).
        assert!(c.face_normal(4).abs_diff_eq(-Vec3::Y, 1e-15) && c.face_normal(5).abs_diff_eq(-Vec3::Y, 1e-15));
    }
}
