//! Closest point on the mesh to a query point, within a maximum distance (body contact, signed distance).
//!
//! Depth-first, nearer child first, pruning boxes farther than the best distance so far. The point on each
//! candidate triangle is exact (`point_triangle.rs`); among triangles at the same computed distance the smaller
//! id wins. Boxes are pruned only when strictly farther than the best so far, so the result is the brute-force
//! minimum up to the rounding of the distances themselves.

use crate::bvh::{Bvh, TraversalStack};
use crate::math::Vec3;
use crate::point_triangle::{closest_point_on_triangle, TriangleFeature};

/// The point of a mesh closest to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// Original triangle id.
    pub triangle: u32,
    pub point: Vec3,
    /// Euclidean distance from the query point.
    pub distance: f64,
    /// Weights of the triangle's corners 0, 1, 2 at `point`.
    pub barycentric: [f64; 3],
    /// Which vertex, edge or the face interior of `triangle` the point lies on.
    pub feature: TriangleFeature,
}

impl Bvh {
    /// The closest point of the mesh to `p` at distance at most `max_distance` (use `f64::INFINITY` for no
    /// limit). `None` for an empty mesh, nothing within range, a non-finite `p`, or a NaN or negative limit.
    pub fn closest_point(&self, p: Vec3, max_distance: f64) -> Option<ClosestPoint> {
        if self.nodes.is_empty() || !p.is_finite() || max_distance.is_nan() || max_distance < 0.0 {
            return None;
        }
        let mut best_d2 = max_distance * max_distance;
        let mut best: Option<(f64, ClosestPoint)> = None;
        let root_d2 = self.nodes[0].aabb.distance_squared(p);
        if root_d2 > best_d2 {
            return None;
        }
        let mut stack = TraversalStack::new((0u32, 0.0f64));
        stack.push((0, root_d2));
        while let Some((i, box_d2)) = stack.pop() {
            if box_d2 > best_d2 {
                continue;
            }
            let node = &self.nodes[i as usize];
            if let Some(slots) = node.primitive_range() {
                for &t in &self.primitives[slots] {
                    let [a, b, c] = self.mesh.corners(t);
                    let tp = closest_point_on_triangle(p, a, b, c);
                    let d2 = (p - tp.point).length_squared();
                    let better = match &best {
                        None => d2 <= best_d2,
                        Some((bd2, bp)) => d2 < *bd2 || (d2 == *bd2 && t < bp.triangle),
                    };
                    if better {
                        best_d2 = d2;
                        let cp = ClosestPoint {
                            triangle: t,
                            point: tp.point,
                            distance: d2.sqrt(),
                            barycentric: tp.barycentric,
                            feature: tp.feature,
                        };
                        best = Some((d2, cp));
                    }
                }
                continue;
            }
            let [l, r] = [node.first, node.first + 1];
            let dl = self.nodes[l as usize].aabb.distance_squared(p);
            let dr = self.nodes[r as usize].aabb.distance_squared(p);
            // Nearer child last, so it is popped first and tightens the bound for the other.
            let (near, far) = if dl <= dr { ((l, dl), (r, dr)) } else { ((r, dr), (l, dl)) };
            if far.1 <= best_d2 {
                stack.push(far);
            }
            if near.1 <= best_d2 {
                stack.push(near);
            }
        }
        best.map(|(_, cp)| cp)
    }
}
