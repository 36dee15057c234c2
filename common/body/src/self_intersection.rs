//! Self-intersection test of a triangle mesh: uniform-grid broad phase, exact-sign narrow phase in f64.
//!
//! Triangles that share an edge are never tested (they meet along it by construction); triangles that share
//! one vertex are tested on their opposite edges only, which is where a fold would cross the other triangle.
//! Touching and coplanar contacts are not counted: a body collider only cares about surfaces passing through
//! each other.

use glam::DVec3;

use crate::mesh::BodyMesh;

/// Pairs (a < b) of triangles that cross each other, at most `limit` of them, in a deterministic order.
/// Indices must be in range; triangles with a non-finite vertex are skipped.
pub fn intersecting_pairs(mesh: &BodyMesh, limit: usize) -> Vec<(u32, u32)> {
    let tris = &mesh.triangles;
    let pos: Vec<DVec3> = mesh.positions.iter().map(|p| p.as_dvec3()).collect();
    let boxes: Vec<Option<(DVec3, DVec3)>> = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| pos[i as usize]);
            let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
            (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
        })
        .collect();
    let finite: Vec<&(DVec3, DVec3)> = boxes.iter().flatten().collect();
    if finite.len() < 2 {
        return Vec::new();
    }
    let (lo, hi) = finite.iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), b| (l.min(b.0), h.max(b.1)));
    // Cells about twice the mean triangle size keep each triangle in a few cells and each cell short; never
    // finer than 1/256 of the mesh, so that cell numbers fit in 21 bits and a stray huge triangle stays cheap.
    let mean = finite.iter().map(|b| (b.1 - b.0).max_element()).sum::<f64>() / finite.len() as f64;
    let cell = (2.0 * mean).max((hi - lo).max_element() / 256.0).max(1e-9);
    let cell_of = |p: DVec3| {
        let c = ((p - lo) / cell).floor();
        (c.x as u64, c.y as u64, c.z as u64)
    };
    // (cell, triangle) for every cell a triangle's box touches, sorted so that each cell is one run.
    let mut entries: Vec<(u64, u32)> = Vec::new();
    for (t, b) in boxes.iter().enumerate() {
        let Some(b) = b else { continue };
        let (x0, y0, z0) = cell_of(b.0);
        let (x1, y1, z1) = cell_of(b.1);
        for z in z0..=z1 {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    entries.push(((z << 42) | (y << 21) | x, t as u32));
                }
            }
        }
    }
    entries.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < entries.len() {
        let key = entries[i].0;
        let mut j = i;
        while j < entries.len() && entries[j].0 == key {
            j += 1;
        }
        let here = (key & 0x1f_ffff, (key >> 21) & 0x1f_ffff, key >> 42);
        for (k, &(_, a)) in entries[i..j].iter().enumerate() {
            for &(_, b) in &entries[i + k + 1..j] {
                let (Some(ba), Some(bb)) = (&boxes[a as usize], &boxes[b as usize]) else { continue };
                if (ba.0.cmpgt(bb.1) | bb.0.cmpgt(ba.1)).any() {
                    continue;
                }
                // Test each pair once: in the cell holding the low corner of the boxes' overlap.
                if cell_of(ba.0.max(bb.0)) != here {
                    continue;
                }
                if triangles_cross(tris[a as usize], tris[b as usize], &pos) {
                    out.push((a.min(b), a.max(b)));
                }
            }
        }
        i = j;
    }
    out.sort_unstable();
    out.truncate(limit);
    out
}

fn triangles_cross(ta: [u32; 3], tb: [u32; 3], pos: &[DVec3]) -> bool {
    let shared: Vec<u32> = ta.iter().copied().filter(|v| tb.contains(v)).collect();
    let p = |i: u32| pos[i as usize];
    match shared.len() {
        0 => {
            let (a, b) = (ta.map(p), tb.map(p));
            (0..3).any(|k| segment_crosses_triangle(a[k], a[(k + 1) % 3], &b))
                || (0..3).any(|k| segment_crosses_triangle(b[k], b[(k + 1) % 3], &a))
        }
        1 => {
            let v = shared[0];
            let opposite = |t: [u32; 3]| {
                let k = t.iter().position(|&x| x == v).expect("shared vertex is in the triangle");
                (p(t[(k + 1) % 3]), p(t[(k + 2) % 3]))
            };
            let (a0, a1) = opposite(ta);
            let (b0, b1) = opposite(tb);
            segment_crosses_triangle(a0, a1, &tb.map(p)) || segment_crosses_triangle(b0, b1, &ta.map(p))
        }
        _ => false,
    }
}

fn orient(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    (b - a).cross(c - a).dot(d - a)
}

/// The open segment p-q passes strictly through the interior of triangle t.
fn segment_crosses_triangle(p: DVec3, q: DVec3, t: &[DVec3; 3]) -> bool {
    let s1 = orient(t[0], t[1], t[2], p);
    let s2 = orient(t[0], t[1], t[2], q);
    if !((s1 > 0.0 && s2 < 0.0) || (s1 < 0.0 && s2 > 0.0)) {
        return false;
    }
    let e0 = orient(p, q, t[0], t[1]);
    let e1 = orient(p, q, t[1], t[2]);
    let e2 = orient(p, q, t[2], t[0]);
    (e0 > 0.0 && e1 > 0.0 && e2 > 0.0) || (e0 < 0.0 && e1 < 0.0 && e2 < 0.0)
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;

    #[test]
    fn crossing_triangles_are_found_and_separate_ones_are_not() {
        let mesh = BodyMesh {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
                // pierces the first triangle
                Vec3::new(0.5, 0.5, -1.0),
                Vec3::new(0.5, 0.5, 1.0),
                Vec3::new(0.6, 0.4, 1.0),
                // far away
                Vec3::new(10.0, 0.0, 0.0),
                Vec3::new(11.0, 0.0, 0.0),
                Vec3::new(10.0, 1.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [3, 4, 5], [6, 7, 8]],
        };
        assert_eq!(intersecting_pairs(&mesh, 10), vec![(0, 1)]);
    }

    #[test]
    fn non_finite_and_huge_coordinates_do_not_break_the_grid() {
        let mesh = BodyMesh {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(f32::NAN, 0.0, 0.0),
                Vec3::new(1e30, 0.0, 0.0),
                Vec3::new(0.0, -1e30, 3.0),
            ],
            triangles: vec![[0, 1, 2], [3, 1, 2], [4, 5, 0], [0, 4, 5]],
        };
        let _ = intersecting_pairs(&mesh, 10);
    }
}
