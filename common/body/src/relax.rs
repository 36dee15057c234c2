//! Mesh clean-up after marching cubes: tangential relaxation with projection back onto the implicit surface.
//!
//! Marching cubes leaves slivers where the surface passes near grid points. Moving each vertex towards the
//! centroid of its neighbours evens the triangles out; projecting it back onto the zero set (Newton steps
//! along the field gradient) removes the shrinkage a plain Laplacian smoothing would cause, so the tape
//! measurements of the body stay those of the implicit shape.

use crate::implicit::{Node, P3};
use crate::marching_cubes::{cross, dot, sub};

/// Neighbour lists (compressed rows) of every vertex, sorted, without duplicates.
pub(crate) fn vertex_neighbours(vertex_count: usize, triangles: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(triangles.len() * 6);
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            pairs.push((a, b));
            pairs.push((b, a));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut start = vec![0u32; vertex_count + 1];
    for &(a, _) in &pairs {
        start[a as usize + 1] += 1;
    }
    for v in 0..vertex_count {
        start[v + 1] += start[v];
    }
    (start, pairs.into_iter().map(|(_, b)| b).collect())
}

/// Moves a point onto the zero set of `field` by up to `steps` Newton steps along the gradient; gives up (and
/// keeps the last point) where the gradient vanishes, which does not happen near the body's surface.
pub(crate) fn project(field: &Node, mut p: P3, steps: usize) -> P3 {
    // Forward differences: the step only needs a direction good to a fraction of a percent, and it saves
    // half of the field evaluations of central differences.
    const H: f64 = 1e-3;
    for _ in 0..steps {
        let f = field.eval(&p);
        if f.abs() < 1e-5 {
            break;
        }
        let g: P3 = std::array::from_fn(|i| {
            let mut q = p;
            q[i] += H;
            (field.eval(&q) - f) / H
        });
        let g2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
        if g2 < 1e-12 {
            break;
        }
        // A Newton step longer than a few millimetres would mean we are not near the surface; cap it.
        let s = (f / g2).clamp(-0.5 / g2.sqrt(), 0.5 / g2.sqrt());
        for i in 0..3 {
            p[i] -= s * g[i];
        }
    }
    p
}

/// `rounds` of: move every vertex halfway to its neighbours' centroid (Jacobi order, so the result does not
/// depend on the vertex order), then project it onto the surface. A round never turns a triangle over: where
/// one would flip (at a tip thinner than the grid the centroid can lie across the surface), its vertices keep
/// their previous positions, repeated until no triangle flips.
pub(crate) fn relax(field: &Node, positions: &mut [P3], triangles: &[[u32; 3]], rounds: usize) {
    let (start, nbr) = vertex_neighbours(positions.len(), triangles);
    for _ in 0..rounds {
        let before = positions.to_vec();
        let moved: Vec<P3> = (0..positions.len())
            .map(|v| {
                let ns = &nbr[start[v] as usize..start[v + 1] as usize];
                if ns.is_empty() {
                    return positions[v];
                }
                let mut c = [0.0; 3];
                for &n in ns {
                    for d in 0..3 {
                        c[d] += positions[n as usize][d];
                    }
                }
                let p = positions[v];
                let q: P3 = std::array::from_fn(|d| 0.5 * (p[d] + c[d] / ns.len() as f64));
                project(field, q, 2)
            })
            .collect();
        positions.copy_from_slice(&moved);
        let normal = |p: &[P3], t: &[u32; 3]| {
            let [a, b, c] = t.map(|i| p[i as usize]);
            cross(&sub(&b, &a), &sub(&c, &a))
        };
        loop {
            let mut reverted = false;
            for t in triangles {
                let (n0, n1) = (normal(&before, t), normal(positions, t));
                // Turned by more than about 80 degrees (or collapsed): undo this triangle's moves.
                if dot(&n0, &n1) <= 0.17 * (dot(&n0, &n0) * dot(&n1, &n1)).sqrt() {
                    for &v in t {
                        if positions[v as usize] != before[v as usize] {
                            positions[v as usize] = before[v as usize];
                            reverted = true;
                        }
                    }
                }
            }
            if !reverted {
                break;
            }
        }
    }
}
