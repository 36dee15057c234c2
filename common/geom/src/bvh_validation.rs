//! Structural checks of a BVH, called by tests after every build and refit (parry's `bvh_validation.rs`).

use crate::bvh::{Bvh, MAX_LEAF_SIZE};

impl Bvh {
    /// Panics with the first violated invariant; see [`Bvh::validate`].
    #[track_caller]
    pub fn assert_well_formed(&self) {
        if let Err(e) = self.validate() {
            panic!("BVH is not well formed: {e}");
        }
    }

    /// Checks every invariant the queries rely on:
    /// - the tree is empty exactly when the mesh has no triangles;
    /// - `primitives` is a permutation of the triangle ids;
    /// - every node is reached exactly once from the root, children come after their parent;
    /// - every leaf holds 1..=`MAX_LEAF_SIZE` slots, and the leaves cover every slot exactly once;
    /// - every node's box contains its children's boxes, every leaf's box contains its triangles' corners.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.mesh.triangles.len();
        if self.primitives.len() != n {
            return Err(format!("{} primitive slots for {n} triangles", self.primitives.len()));
        }
        let mut seen = vec![false; n];
        for (slot, &t) in self.primitives.iter().enumerate() {
            let Some(s) = seen.get_mut(t as usize) else {
                return Err(format!("slot {slot}: triangle {t} out of range for {n} triangles"));
            };
            if std::mem::replace(s, true) {
                return Err(format!("slot {slot}: triangle {t} appears twice"));
            }
        }
        if n == 0 {
            return if self.nodes.is_empty() { Ok(()) } else { Err("nodes without triangles".into()) };
        }
        if self.nodes.is_empty() {
            return Err(format!("no nodes for {n} triangles"));
        }
        let mut reached = vec![false; self.nodes.len()];
        let mut covered = vec![false; n];
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut reached[i], true) {
                return Err(format!("node {i} is reached twice"));
            }
            let node = &self.nodes[i];
            if let Some(slots) = node.primitive_range() {
                if slots.len() > MAX_LEAF_SIZE || slots.end > n {
                    return Err(format!("leaf {i}: slots {slots:?} (at most {MAX_LEAF_SIZE}, within {n})"));
                }
                for slot in slots {
                    if std::mem::replace(&mut covered[slot], true) {
                        return Err(format!("leaf {i}: slot {slot} is in another leaf too"));
                    }
                    let t = self.primitives[slot];
                    for (k, p) in self.mesh.corners(t).iter().enumerate() {
                        if !node.aabb.contains_point(*p) {
                            return Err(format!(
                                "leaf {i}: box {:?} does not contain corner {k} {p:?} of triangle {t}",
                                node.aabb
                            ));
                        }
                    }
                }
            } else if let Some(children) = node.children() {
                for c in children.map(|c| c as usize) {
                    if c <= i || c >= self.nodes.len() {
                        return Err(format!("node {i}: child {c} not after it within {} nodes", self.nodes.len()));
                    }
                    if !node.aabb.contains_aabb(&self.nodes[c].aabb) {
                        return Err(format!(
                            "node {i}: box {:?} does not contain child {c} box {:?}",
                            node.aabb, self.nodes[c].aabb
                        ));
                    }
                    stack.push(c);
                }
            }
        }
        if let Some(i) = reached.iter().position(|r| !r) {
            return Err(format!("node {i} is not reachable from the root"));
        }
        if let Some(slot) = covered.iter().position(|c| !c) {
            return Err(format!("slot {slot} is in no leaf"));
        }
        Ok(())
    }
}
