//! Synthetic scenes for the tests: subdivided closed boxes, flat sheets and a Z-folded sheet.

use std::collections::HashMap;

use gf_geom::math::Vec3;
use gf_geom::TriMesh;

/// The closed box `[min, max]` with every face split into `n x n` quads (two triangles each), outward,
/// vertices shared along the box edges (keyed by lattice coordinates, so no cracks).
pub fn grid_box(min: Vec3, max: Vec3, n: u32) -> TriMesh {
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let mut mesh = TriMesh::default();
    let mut vertex = |lat: [u32; 3], mesh: &mut TriMesh| -> u32 {
        *ids.entry(lat).or_insert_with(|| {
            let f = Vec3::new(lat[0] as f64, lat[1] as f64, lat[2] as f64) / n as f64;
            mesh.positions.push(min + (max - min) * f);
            (mesh.positions.len() - 1) as u32
        })
    };
    for axis in 0..3 {
        let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0, n] {
            for i in 0..n {
                for j in 0..n {
                    let lat = |di: u32, dj: u32| {
                        let mut l = [0u32; 3];
                        l[axis] = side;
                        l[b] = i + di;
                        l[c] = j + dj;
                        l
                    };
                    let q = [lat(0, 0), lat(1, 0), lat(1, 1), lat(0, 1)].map(|l| vertex(l, &mut mesh));
                    // (b, c) is right-handed with the axis, so this order faces +axis.
                    let (t1, t2) = ([q[0], q[1], q[2]], [q[0], q[2], q[3]]);
                    if side == 0 {
                        mesh.triangles.extend([[t1[0], t1[2], t1[1]], [t2[0], t2[2], t2[1]]]);
                    } else {
                        mesh.triangles.extend([t1, t2]);
                    }
                }
            }
        }
    }
    mesh
}

/// A flat sheet from `origin` spanned by `u` and `v`, `nu x nv` quads.
pub fn sheet(origin: Vec3, u: Vec3, v: Vec3, nu: u32, nv: u32) -> TriMesh {
    let mut mesh = TriMesh::default();
    for j in 0..=nv {
        for i in 0..=nu {
            mesh.positions.push(origin + u * (i as f64 / nu as f64) + v * (j as f64 / nv as f64));
        }
    }
    let id = |i: u32, j: u32| j * (nu + 1) + i;
    for j in 0..nv {
        for i in 0..nu {
            mesh.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            mesh.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    mesh
}

/// Which part of the Z-fold a face belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FoldPart {
    /// The outer layer at z = 0 or z = 2 gap.
    Outer,
    /// The layer in the middle, at z = gap.
    Middle,
    /// The narrow strips joining the layers (top: 0-1, bottom: 1-2).
    Bend,
}

/// A sheet folded like a Z (an accordion): three `width x height` layers `gap` apart in z, the first two
/// joined along the top edge, the last two along the bottom edge, `n x n` quads per layer. The middle layer
/// is the inside of the fold. Returns the mesh and the part of every triangle.
pub fn z_fold(width: f64, height: f64, gap: f64, n: u32) -> (TriMesh, Vec<FoldPart>) {
    // The (y, z) profile, extruded along x.
    let mut profile: Vec<(f64, f64, FoldPart)> = Vec::new();
    let up = |k: u32| height * k as f64 / n as f64;
    profile.extend((0..=n).map(|k| (up(k), 0.0, FoldPart::Outer)));
    profile.push((height, gap, FoldPart::Bend));
    profile.extend((0..n).rev().map(|k| (up(k), gap, FoldPart::Middle)));
    profile.push((0.0, 2.0 * gap, FoldPart::Bend));
    profile.extend((1..=n).map(|k| (up(k), 2.0 * gap, FoldPart::Outer)));
    let mut mesh = TriMesh::default();
    for &(y, z, _) in &profile {
        for i in 0..=n {
            mesh.positions.push(Vec3::new(width * (i as f64 / n as f64 - 0.5), y, z));
        }
    }
    let id = |p: usize, i: u32| p as u32 * (n + 1) + i;
    let mut parts = Vec::new();
    for p in 0..profile.len() - 1 {
        // A segment belongs to the part of its end point: the bend points start the next layer.
        let part = profile[p + 1].2;
        for i in 0..n {
            mesh.triangles.push([id(p, i), id(p, i + 1), id(p + 1, i + 1)]);
            mesh.triangles.push([id(p, i), id(p + 1, i + 1), id(p + 1, i)]);
            parts.extend([part, part]);
        }
    }
    (mesh, parts)
}

/// Both meshes in one (the second's vertices after the first's).
pub fn merged(a: &TriMesh, b: &TriMesh) -> TriMesh {
    let base = a.positions.len() as u32;
    let mut m = a.clone();
    m.positions.extend_from_slice(&b.positions);
    m.triangles.extend(b.triangles.iter().map(|t| t.map(|v| v + base)));
    m
}
