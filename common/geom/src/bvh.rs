//! The triangle BVH: a flat array of nodes over a mesh it owns, and read access to its parts.
//!
//! Built by [`Bvh::build`] (`bvh_build.rs`), kept current by [`Bvh::refit`] (`bvh_refit.rs`), queried in
//! `bvh_queries.rs` (rays and segments), `bvh_closest_point.rs` and `bvh_batch.rs`, and checked by
//! [`Bvh::validate`] (`bvh_validation.rs`).

use std::ops::Range;

use crate::aabb::Aabb;
use crate::tri_mesh::TriMesh;

/// Most triangles in one leaf. Four keeps leaves small enough that a ray tests few triangles, while the
/// node count (about n/2) stays low.
pub const MAX_LEAF_SIZE: usize = 4;

/// One node of the flat tree: an internal node with two children or a leaf with a run of triangles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhNode {
    pub(crate) aabb: Aabb,
    /// Internal: index of the left child, the right child is `first + 1`. Leaf: first slot in `primitives`.
    pub(crate) first: u32,
    /// Zero for an internal node, the number of triangles (1..=MAX_LEAF_SIZE) for a leaf.
    pub(crate) count: u32,
}

impl BvhNode {
    pub(crate) const PLACEHOLDER: BvhNode = BvhNode { aabb: Aabb::EMPTY, first: 0, count: 0 };

    pub fn aabb(&self) -> &Aabb {
        &self.aabb
    }

    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }

    /// Indices of the two children of an internal node; children always come after their parent in the
    /// array, which is what lets a refit run as one backward sweep.
    pub fn children(&self) -> Option<[u32; 2]> {
        (!self.is_leaf()).then_some([self.first, self.first + 1])
    }

    /// Slots of [`Bvh::primitives`] held by a leaf.
    pub fn primitive_range(&self) -> Option<Range<usize>> {
        self.is_leaf().then(|| self.first as usize..(self.first + self.count) as usize)
    }
}

/// A bounding volume hierarchy over the triangles of a [`TriMesh`] it owns.
///
/// Node 0 is the root (no nodes for a mesh without triangles). `primitives` is a permutation of the triangle
/// ids: leaf slots index into it, and queries report the original triangle ids.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    pub(crate) mesh: TriMesh,
    pub(crate) nodes: Vec<BvhNode>,
    pub(crate) primitives: Vec<u32>,
}

impl Bvh {
    /// The mesh the tree is built over, with the positions of the last refit.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Gives the mesh back.
    pub fn into_mesh(self) -> TriMesh {
        self.mesh
    }

    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    /// The triangle id of each leaf slot.
    pub fn primitives(&self) -> &[u32] {
        &self.primitives
    }

    pub fn triangle_count(&self) -> usize {
        self.mesh.triangles.len()
    }

    /// Box of all triangles (empty for an empty mesh).
    pub fn aabb(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, |n| n.aabb)
    }

    /// Number of nodes on the longest root-to-leaf path (0 for an empty tree).
    pub fn depth(&self) -> usize {
        if self.nodes.is_empty() {
            return 0;
        }
        // Parents precede children, so one forward sweep sees every parent's depth before its children.
        let mut depth = vec![0usize; self.nodes.len()];
        depth[0] = 1;
        for i in 0..self.nodes.len() {
            if let Some([l, r]) = self.nodes[i].children() {
                depth[l as usize] = depth[i] + 1;
                depth[r as usize] = depth[i] + 1;
            }
        }
        depth.into_iter().max().unwrap_or(0)
    }
}

/// Entries a traversal keeps on the call stack; deeper trees (only degenerate inputs make them) spill to
/// the heap, so no query allocates in practice.
const INLINE_STACK: usize = 64;

/// The depth-first stack of BVH traversals: inline storage, heap spill beyond it, strictly LIFO.
pub(crate) struct TraversalStack<T: Copy> {
    inline: [T; INLINE_STACK],
    len: usize,
    spill: Vec<T>,
}

impl<T: Copy> TraversalStack<T> {
    /// `fill` initialises the inline slots; it is never returned.
    pub(crate) fn new(fill: T) -> Self {
        Self { inline: [fill; INLINE_STACK], len: 0, spill: Vec::new() }
    }

    #[inline(always)]
    pub(crate) fn push(&mut self, v: T) {
        if self.len < INLINE_STACK {
            self.inline[self.len] = v;
            self.len += 1;
        } else {
            self.spill.push(v);
        }
    }

    /// The spill only holds entries while the inline part is full, so taking it first keeps LIFO order.
    #[inline(always)]
    pub(crate) fn pop(&mut self) -> Option<T> {
        if let Some(v) = self.spill.pop() {
            return Some(v);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.inline[self.len])
    }
}

#[cfg(test)]
mod tests {
    use super::TraversalStack;

    #[test]
    fn traversal_stack_is_lifo_across_the_spill() {
        let mut s = TraversalStack::new(0usize);
        for i in 0..200 {
            s.push(i);
        }
        for i in (100..200).rev() {
            assert_eq!(s.pop(), Some(i));
        }
        s.push(7);
        assert_eq!(s.pop(), Some(7));
        for i in (0..100).rev() {
            assert_eq!(s.pop(), Some(i));
        }
        assert_eq!(s.pop(), None);
    }
}
