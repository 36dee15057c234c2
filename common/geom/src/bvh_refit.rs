//! Refitting the BVH to moved vertices: same tree, new boxes. The cloth moves every step; rebuilding would
//! cost several times more than this one backward sweep.
//!
//! A refit tree answers every query exactly like a rebuilt one (the boxes are tight again after the sweep);
//! only its speed degrades as triangles drift away from the neighbours they were grouped with. Rebuild when
//! the shape has changed a lot (for example once per drape phase).

use crate::aabb::Aabb;
use crate::bvh::Bvh;
use crate::error::GeomError;
use crate::math::Vec3;
use crate::tri_mesh::check_positions;

impl Bvh {
    /// Replaces the vertex positions and recomputes every box, keeping triangles and tree topology.
    ///
    /// On error (wrong count, a non-finite position, which a diverged solver produces) the tree is unchanged.
    pub fn refit(&mut self, positions: &[Vec3]) -> Result<(), GeomError> {
        let expected = self.mesh.positions.len();
        if positions.len() != expected {
            return Err(GeomError::PositionCountMismatch { expected, got: positions.len() });
        }
        check_positions(positions)?;
        self.mesh.positions.copy_from_slice(positions);
        self.refit_boxes();
        Ok(())
    }

    /// Exact boxes for every node from the current positions. Children come after their parents in the
    /// array, so a backward sweep visits children first. Also the last step of the build.
    pub(crate) fn refit_boxes(&mut self) {
        for i in (0..self.nodes.len()).rev() {
            let node = self.nodes[i];
            let aabb = match (node.primitive_range(), node.children()) {
                (Some(slots), _) => {
                    let mut b = Aabb::EMPTY;
                    for &t in &self.primitives[slots] {
                        b.merge(&self.mesh.triangle_aabb(t));
                    }
                    b
                }
                (None, Some([l, r])) => self.nodes[l as usize].aabb.union(&self.nodes[r as usize].aabb),
                (None, None) => unreachable!("a node is a leaf or has children"),
            };
            self.nodes[i].aabb = aabb;
        }
    }
}
