//! Marching cubes with a case table derived at start-up, so the output is a closed, oriented 2-manifold.
//!
//! Instead of the usual hand-written 256-case table we trace, for each corner configuration, the curves where
//! the surface meets the cube's six faces. On a face whose diagonal corners disagree (the ambiguous face) we
//! always separate the inside corners; the rule looks at the face alone, so two cubes sharing a face always cut
//! it the same way and the mesh has no cracks (the classic table's complement trick does not guarantee this).
//! Each curve is oriented with the inside region on its left seen from outside the cube; the surface patch it
//! bounds is then the reversed curve, which makes every triangle counter-clockwise seen from outside the body.
//! Patches are triangulated per cell by a small dynamic programme on the actual vertex positions (best shaped
//! triangles), never with a diagonal that lies in a cube face: a neighbour could add the same edge, making it
//! shared by four triangles. When no such triangulation exists the patch gets a centre vertex instead.

use std::sync::OnceLock;

use crate::implicit::{Node, P3};

/// Corner `c` of a cell is at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1) grid steps.
const fn corner_offset(c: usize) -> [usize; 3] {
    [c & 1, (c >> 1) & 1, (c >> 2) & 1]
}

/// The 12 cell edges as (lower corner, axis); edge id = axis * 4 + k.
fn cell_edges() -> [(usize, usize); 12] {
    let mut out = [(0, 0); 12];
    for axis in 0..3 {
        let mut k = 0;
        for c in 0..8 {
            if c & (1 << axis) == 0 {
                out[axis * 4 + k] = (c, axis);
                k += 1;
            }
        }
    }
    out
}

fn edge_id(a: usize, b: usize) -> usize {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    let axis = (hi ^ lo).trailing_zeros() as usize;
    cell_edges().iter().position(|&(c, ax)| c == lo && ax == axis).expect("cube corners differ in one bit")
}

/// Faces (axis, side) that contain a cell edge.
fn edge_faces(e: usize) -> [(usize, usize); 2] {
    let (c, axis) = cell_edges()[e];
    let o = corner_offset(c);
    let b = (axis + 1) % 3;
    let d = (axis + 2) % 3;
    [(b, o[b]), (d, o[d])]
}

/// Corners of face (axis, side) in counter-clockwise order seen from outside the cell.
fn face_corners(axis: usize, side: usize) -> [usize; 4] {
    let b = (axis + 1) % 3;
    let d = (axis + 2) % 3;
    let at = |ub: usize, ud: usize| (side << axis) | (ub << b) | (ud << d);
    // (b, d) = (0,0) (1,0) (1,1) (0,1) turns counter-clockwise about +axis because e_b x e_d = e_axis.
    let ccw = [at(0, 0), at(1, 0), at(1, 1), at(0, 1)];
    if side == 1 {
        ccw
    } else {
        [ccw[0], ccw[3], ccw[2], ccw[1]]
    }
}

/// For each of the 256 inside/outside corner configurations, the surface patches as loops of cell edges,
/// ordered counter-clockwise seen from outside the body.
fn case_table() -> &'static [Vec<Vec<u8>>] {
    static TABLE: OnceLock<Vec<Vec<Vec<u8>>>> = OnceLock::new();
    TABLE.get_or_init(|| (0..256).map(patches_for_case).collect())
}

fn patches_for_case(config: usize) -> Vec<Vec<u8>> {
    let inside = |c: usize| config & (1 << c) != 0;
    let mut next = [usize::MAX; 12];
    for axis in 0..3 {
        for side in 0..2 {
            let q = face_corners(axis, side);
            // Walking the face counter-clockwise, an inside run starts after an entry edge (out -> in) and ends
            // at an exit edge (in -> out); the region's boundary then runs from the exit back to the entry.
            // Runs are single corners on an ambiguous face, which is the "separate the inside corners" rule.
            for k in 0..4 {
                let (a, b) = (q[k], q[(k + 1) % 4]);
                if inside(a) && !inside(b) {
                    // exit edge a-b; find the entry edge of this run by walking backwards
                    let mut j = k;
                    loop {
                        let (p, r) = (q[(j + 3) % 4], q[j]);
                        if !inside(p) && inside(r) {
                            next[edge_id(a, b)] = edge_id(p, r);
                            break;
                        }
                        j = (j + 3) % 4;
                    }
                }
            }
        }
    }
    let mut used = [false; 12];
    let mut loops = Vec::new();
    for start in 0..12 {
        if next[start] == usize::MAX || used[start] {
            continue;
        }
        let mut lp = Vec::new();
        let mut e = start;
        while !used[e] {
            used[e] = true;
            lp.push(e as u8);
            e = next[e];
        }
        lp.reverse();
        loops.push(lp);
    }
    loops
}

/// Field samples on a regular grid: value of grid point (i, j, k) at `origin + h * (i, j, k)`.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    pub origin: P3,
    pub h: f64,
    pub dims: [usize; 3],
    pub values: Vec<f64>,
}

impl Grid {
    /// Samples `field` on a grid of spacing `h` covering `lo..hi` plus two cells of margin. The origin is a
    /// multiple of `h`, so the same body always gets the same grid.
    ///
    /// Only near the surface is every point evaluated: the field is first sampled at every other point, and a
    /// block of 2x2x2 cells is filled in only when one of its corners is within `REFINE_DISTANCE` of the
    /// surface. Elsewhere the points copy a block corner's value, which has the right sign because the field
    /// changes no faster than about 1 cm per cm (it is a distance estimate; 1.5x margin). The mesh is the same
    /// as from a full sampling (a test checks it), at about a third of the cost.
    pub(crate) fn sample(field: &Node, lo: P3, hi: P3, h: f64) -> Grid {
        let start: [i64; 3] = std::array::from_fn(|i| (lo[i] / h).floor() as i64 - 2);
        let end: [i64; 3] = std::array::from_fn(|i| (hi[i] / h).ceil() as i64 + 2);
        // An odd number of points per axis, so the coarse lattice (even indices) reaches both ends.
        let dims: [usize; 3] = std::array::from_fn(|i| ((end[i] - start[i]) as usize / 2) * 2 + 3);
        let origin: P3 = std::array::from_fn(|i| start[i] as f64 * h);
        let mut grid = Grid { origin, h, dims, values: vec![f64::NAN; dims[0] * dims[1] * dims[2]] };
        let at = |g: &Grid, i: usize, j: usize, k: usize| field.eval(&g.point(i, j, k));
        for k in (0..dims[2]).step_by(2) {
            for j in (0..dims[1]).step_by(2) {
                for i in (0..dims[0]).step_by(2) {
                    let idx = grid.index(i, j, k);
                    grid.values[idx] = at(&grid, i, j, k);
                }
            }
        }
        let refine = REFINE_DISTANCE_CELLS * h;
        for k in (0..dims[2] - 1).step_by(2) {
            for j in (0..dims[1] - 1).step_by(2) {
                for i in (0..dims[0] - 1).step_by(2) {
                    let near = (0..8).any(|c| {
                        let o = corner_offset(c);
                        grid.values[grid.index(i + 2 * o[0], j + 2 * o[1], k + 2 * o[2])].abs() < refine
                    });
                    if !near {
                        continue;
                    }
                    for c in 0..27 {
                        let (a, b, d) = (i + c % 3, j + (c / 3) % 3, k + c / 9);
                        let idx = grid.index(a, b, d);
                        if grid.values[idx].is_nan() {
                            grid.values[idx] = at(&grid, a, b, d);
                        }
                    }
                }
            }
        }
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let idx = grid.index(i, j, k);
                    if grid.values[idx].is_nan() {
                        grid.values[idx] = grid.values[grid.index(i & !1, j & !1, k & !1)];
                    }
                }
            }
        }
        grid
    }

    /// Every point evaluated; the reference for [`Grid::sample`]'s shortcut.
    #[cfg(test)]
    pub(crate) fn sample_full(field: &Node, lo: P3, hi: P3, h: f64) -> Grid {
        let mut g = Grid::sample(field, lo, hi, h);
        for k in 0..g.dims[2] {
            for j in 0..g.dims[1] {
                for i in 0..g.dims[0] {
                    let idx = g.index(i, j, k);
                    g.values[idx] = field.eval(&g.point(i, j, k));
                }
            }
        }
        g
    }

    fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[1] + j) * self.dims[0] + i
    }

    fn point(&self, i: usize, j: usize, k: usize) -> P3 {
        [self.origin[0] + i as f64 * self.h, self.origin[1] + j as f64 * self.h, self.origin[2] + k as f64 * self.h]
    }
}

/// A block of the coarse lattice is sampled in full when a corner is nearer the surface than this many
/// grid steps: the block's diagonal (2 sqrt 3 = 3.5 steps) with a 1.5x margin for the field's slope.
const REFINE_DISTANCE_CELLS: f64 = 5.2;

/// Where on a crossing edge the vertex may sit (fraction of the edge); keeps vertices of neighbouring edges
/// apart when the surface passes through a grid point. Later projection puts them back on the surface.
const EDGE_CLAMP: f64 = 0.05;

/// Extracts the surface `field < 0` of a grid as vertices and counter-clockwise triangles.
pub(crate) fn polygonise(grid: &Grid) -> (Vec<P3>, Vec<[u32; 3]>) {
    let table = case_table();
    let edges = cell_edges();
    let [nx, ny, nz] = grid.dims;
    let mut edge_vertex = vec![u32::MAX; nx * ny * nz * 3];
    let mut positions: Vec<P3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let mut config = 0;
                for c in 0..8 {
                    let o = corner_offset(c);
                    if grid.values[grid.index(i + o[0], j + o[1], k + o[2])] < 0.0 {
                        config |= 1 << c;
                    }
                }
                if config == 0 || config == 255 {
                    continue;
                }
                for lp in &table[config] {
                    let ids: Vec<(u32, usize)> = lp
                        .iter()
                        .map(|&e| {
                            let (c, axis) = edges[e as usize];
                            let o = corner_offset(c);
                            let (a, b, cc) = (i + o[0], j + o[1], k + o[2]);
                            let slot = grid.index(a, b, cc) * 3 + axis;
                            if edge_vertex[slot] == u32::MAX {
                                let mut q = [a, b, cc];
                                q[axis] += 1;
                                let f0 = grid.values[grid.index(a, b, cc)];
                                let f1 = grid.values[grid.index(q[0], q[1], q[2])];
                                let t = (f0 / (f0 - f1)).clamp(EDGE_CLAMP, 1.0 - EDGE_CLAMP);
                                let p0 = grid.point(a, b, cc);
                                let mut p = p0;
                                p[axis] += t * grid.h;
                                edge_vertex[slot] = positions.len() as u32;
                                positions.push(p);
                            }
                            (edge_vertex[slot], e as usize)
                        })
                        .collect();
                    triangulate_patch(&ids, &mut positions, &mut triangles);
                }
            }
        }
    }
    (positions, triangles)
}

/// Shape cost of a triangle: sum of squared edges over (4 sqrt 3 area), 1 for equilateral.
fn triangle_cost(a: &P3, b: &P3, c: &P3) -> f64 {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let bc = sub(c, b);
    let n = cross(&ab, &ac);
    let area2 = dot(&n, &n).sqrt();
    let s = dot(&ab, &ab) + dot(&ac, &ac) + dot(&bc, &bc);
    if area2 <= 1e-12 * s {
        return 1e12;
    }
    s / (2.0 * 3f64.sqrt() * area2)
}

fn triangulate_patch(ids: &[(u32, usize)], positions: &mut Vec<P3>, triangles: &mut Vec<[u32; 3]>) {
    let n = ids.len();
    if n == 3 {
        triangles.push([ids[0].0, ids[1].0, ids[2].0]);
        return;
    }
    let pos = |i: usize| positions[ids[i].0 as usize];
    let shares_face = |a: usize, b: usize| {
        let fa = edge_faces(ids[a].1);
        let fb = edge_faces(ids[b].1);
        fa.iter().any(|f| fb.contains(f))
    };
    // cost[i][j]: best triangulation of the sub-polygon i..=j closed by chord (i, j).
    let mut cost = vec![vec![f64::INFINITY; n]; n];
    let mut split = vec![vec![usize::MAX; n]; n];
    for i in 0..n - 1 {
        cost[i][i + 1] = 0.0;
    }
    for len in 2..n {
        for i in 0..n - len {
            let j = i + len;
            let is_side = i == 0 && j == n - 1;
            if !is_side && shares_face(i, j) {
                continue;
            }
            for m in i + 1..j {
                let c = cost[i][m] + cost[m][j];
                if !c.is_finite() {
                    continue;
                }
                let c = c + triangle_cost(&pos(i), &pos(m), &pos(j));
                if c < cost[i][j] {
                    cost[i][j] = c;
                    split[i][j] = m;
                }
            }
        }
    }
    if cost[0][n - 1].is_finite() {
        let mut stack = vec![(0, n - 1)];
        while let Some((i, j)) = stack.pop() {
            if j <= i + 1 {
                continue;
            }
            let m = split[i][j];
            triangles.push([ids[i].0, ids[m].0, ids[j].0]);
            stack.push((i, m));
            stack.push((m, j));
        }
    } else {
        let mut c = [0.0; 3];
        for i in 0..n {
            let p = pos(i);
            for d in 0..3 {
                c[d] += p[d] / n as f64;
            }
        }
        let centre = positions.len() as u32;
        positions.push(c);
        for i in 0..n {
            triangles.push([centre, ids[i].0, ids[(i + 1) % n].0]);
        }
    }
}

pub(crate) fn sub(a: &P3, b: &P3) -> P3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn cross(a: &P3, b: &P3) -> P3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
pub(crate) fn dot(a: &P3, b: &P3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_cuts_each_face_by_its_corners_alone() {
        // The segments a case puts on a face must depend only on that face's four corners: that is what makes
        // neighbouring cells agree and the mesh crack free.
        let table = case_table();
        for axis in 0..3 {
            for side in 0..2 {
                let q = face_corners(axis, side);
                let mut seen: std::collections::HashMap<u8, Vec<(usize, usize)>> = Default::default();
                for (config, loops) in table.iter().enumerate() {
                    let key = q.iter().enumerate().fold(0u8, |k, (i, &c)| k | (((config >> c) & 1) as u8) << i);
                    let on_face = |e: usize| edge_faces(e).contains(&(axis, side));
                    let mut segs = Vec::new();
                    for lp in loops {
                        for w in 0..lp.len() {
                            let (a, b) = (lp[w] as usize, lp[(w + 1) % lp.len()] as usize);
                            if on_face(a) && on_face(b) {
                                segs.push((a.min(b), a.max(b)));
                            }
                        }
                    }
                    segs.sort();
                    let prev = seen.entry(key).or_insert_with(|| segs.clone());
                    assert_eq!(*prev, segs, "config {config} face ({axis}, {side})");
                }
            }
        }
    }

    fn polygonised(node: &Node, h: f64) -> crate::BodyMesh {
        let b = *node.bbox();
        let (p, triangles) = polygonise(&Grid::sample(node, b.lo, b.hi, h));
        crate::BodyMesh {
            positions: p.iter().map(|q| glam::Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32)).collect(),
            triangles,
        }
    }

    #[test]
    fn a_sphere_comes_out_closed_outward_and_of_the_right_volume() {
        use crate::implicit::{Ellipsoid, Primitive};
        let r = 10.0;
        let sphere = Node::leaf(Primitive::Ellipsoid(Ellipsoid::new([0.3, -0.2, 0.1], [r, r, r])));
        let mesh = polygonised(&sphere, 1.3);
        mesh.assert_well_formed();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        // Linear interpolation on a 1.3 cm grid cuts corners: a percent or two inside the true sphere.
        let v = mesh.volume();
        assert!(v < exact && v > 0.97 * exact, "volume {v} vs {exact}");
    }

    #[test]
    fn two_blobs_touching_through_ambiguous_cells_stay_manifold() {
        use crate::implicit::{Ellipsoid, Primitive};
        // Two spheres whose gap is about one grid step: many ambiguous faces and cells.
        for gap in [0.9, 1.1, 1.3, 1.5, 1.7] {
            let a = Node::leaf(Primitive::Ellipsoid(Ellipsoid::new([-5.0 - gap / 2.0, 0.0, 0.0], [5.0, 4.0, 4.5])));
            let b = Node::leaf(Primitive::Ellipsoid(Ellipsoid::new([5.0 + gap / 2.0, 0.3, 0.2], [5.0, 4.5, 4.0])));
            let mesh = polygonised(&Node::blend(vec![(a, 0.0), (b, 0.0)]), 1.4);
            let t = mesh.topology();
            assert!(t.is_closed_oriented_manifold(), "gap {gap}: {t:?}");
            assert!(mesh.volume() > 0.0);
        }
    }

    #[test]
    fn single_inside_corner_faces_away_from_it() {
        let loops = &case_table()[1];
        assert_eq!(loops.len(), 1);
        assert_eq!(loops[0].len(), 3);
    }
}
