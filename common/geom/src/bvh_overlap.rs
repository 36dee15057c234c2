//! Box overlap query: the triangles whose boxes meet a query box (a broad phase, e.g. for cloth vertices
//! swept over a step against the body, or for cropping a mesh to a region).

use crate::aabb::Aabb;
use crate::bvh::{Bvh, TraversalStack};

impl Bvh {
    /// Ids of triangles whose bounding box meets the closed box `aabb`, increasing; `out` is cleared first.
    /// Candidates only: the triangle itself may miss the box. An empty or NaN box finds nothing.
    pub fn aabb_overlaps(&self, aabb: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        if self.nodes.is_empty() || aabb.is_empty() {
            return;
        }
        let mut stack = TraversalStack::new(0u32);
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i as usize];
            if !node.aabb.intersects(aabb) {
                continue;
            }
            match (node.primitive_range(), node.children()) {
                (Some(slots), _) => {
                    for &t in &self.primitives[slots] {
                        if self.mesh.triangle_aabb(t).intersects(aabb) {
                            out.push(t);
                        }
                    }
                }
                (None, Some([l, r])) => {
                    stack.push(r);
                    stack.push(l);
                }
                (None, None) => {}
            }
        }
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use crate::aabb::Aabb;
    use crate::bvh::Bvh;
    use crate::math::Vec3;
    use crate::test_support::{random_point, rng, triangle_soup};

    #[test]
    fn overlaps_match_brute_force() {
        let mesh = triangle_soup(5, 2000, 0.1);
        let bvh = Bvh::build(mesh.clone()).unwrap();
        let mut r = rng(6);
        let mut out = Vec::new();
        for _ in 0..300 {
            let c = random_point(&mut r, 1.2);
            let q = Aabb::new(c, c + random_point(&mut r, 0.3).abs());
            bvh.aabb_overlaps(&q, &mut out);
            let brute: Vec<u32> =
                (0..mesh.triangle_count() as u32).filter(|&t| mesh.triangle_aabb(t).intersects(&q)).collect();
            assert_eq!(out, brute);
        }
        bvh.aabb_overlaps(&Aabb::new(Vec3::NAN, Vec3::ONE), &mut out);
        assert!(out.is_empty());
    }
}
