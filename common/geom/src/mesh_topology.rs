//! Connectivity of triangle meshes: unique edges, edge use counts, boundary edges, vertex-triangle adjacency.
//!
//! Everything here is index-only (no positions) and deterministic: edges come out sorted by their vertex
//! pair, adjacency lists in increasing triangle order, so the same mesh gives the same ids on every run.

use crate::error::GeomError;

/// How often the triangles run an edge `[a, b]` (with `a <= b`) in each direction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EdgeUses {
    /// Triangles with the directed edge `a -> b`.
    pub forward: u32,
    /// Triangles with the directed edge `b -> a`.
    pub backward: u32,
}

impl EdgeUses {
    pub fn triangles(&self) -> u32 {
        self.forward + self.backward
    }
}

/// The unique undirected edges of a triangle mesh and how triangles use them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MeshEdges {
    /// Vertex pairs `[a, b]` with `a <= b`, sorted; `a == b` only for a triangle with a repeated corner.
    pub edges: Vec<[u32; 2]>,
    /// Per triangle, the edge id of each side: side `k` joins corners `k` and `(k + 1) % 3`.
    pub triangle_edges: Vec<[u32; 3]>,
    /// Per edge, the triangles running it each way.
    pub uses: Vec<EdgeUses>,
}

impl MeshEdges {
    pub fn new(triangles: &[[u32; 3]]) -> Self {
        // Sorting (pair, side slot) groups the sides of each edge; the slot makes the order total.
        let mut sides: Vec<(u64, usize)> = Vec::with_capacity(triangles.len() * 3);
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = ((a.min(b) as u64) << 32) | a.max(b) as u64;
                sides.push((key, t * 3 + k));
            }
        }
        sides.sort_unstable();
        let mut edges = Vec::new();
        let mut uses: Vec<EdgeUses> = Vec::new();
        let mut triangle_edges = vec![[0u32; 3]; triangles.len()];
        let mut previous = None;
        for &(key, slot) in &sides {
            if previous != Some(key) {
                edges.push([(key >> 32) as u32, key as u32]);
                uses.push(EdgeUses::default());
                previous = Some(key);
            }
            let e = edges.len() - 1;
            let (t, k) = (slot / 3, slot % 3);
            triangle_edges[t][k] = e as u32;
            if triangles[t][k] <= triangles[t][(k + 1) % 3] {
                uses[e].forward += 1;
            } else {
                uses[e].backward += 1;
            }
        }
        Self { edges, triangle_edges, uses }
    }

    pub fn len(&self) -> usize {
        self.edges.len()
    }

    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Ids of edges used by exactly one triangle (the rims of holes and of open cloth panels).
    pub fn boundary_edges(&self) -> Vec<u32> {
        (0..self.edges.len() as u32).filter(|&e| self.uses[e as usize].triangles() == 1).collect()
    }

    /// The first edge that is not run exactly once in each direction, if any.
    pub fn first_not_closed_oriented(&self) -> Option<usize> {
        self.uses.iter().position(|u| u.forward != 1 || u.backward != 1)
    }

    /// Every edge is shared by exactly two triangles running it in opposite directions: the mesh is closed
    /// and consistently oriented, which signed distance requires.
    pub fn is_closed_oriented(&self) -> bool {
        self.first_not_closed_oriented().is_none()
    }
}

/// Unique undirected edges `[a, b]`, `a <= b`, sorted.
pub fn unique_edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    MeshEdges::new(triangles).edges
}

/// Edges used by exactly one triangle, sorted.
pub fn boundary_edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let me = MeshEdges::new(triangles);
    me.boundary_edges().into_iter().map(|e| me.edges[e as usize]).collect()
}

/// Whether triangle `t` has `v` as a corner.
pub fn triangle_has_vertex(t: [u32; 3], v: u32) -> bool {
    t[0] == v || t[1] == v || t[2] == v
}

/// Whether two triangles have a corner in common: the pairs that self-collision and the B.7.6 self check
/// skip, because adjacent faces touch by construction.
pub fn triangles_share_vertex(a: [u32; 3], b: [u32; 3]) -> bool {
    a.iter().any(|&v| triangle_has_vertex(b, v))
}

/// For each vertex, the triangles that use it (compressed rows, increasing triangle ids).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct VertexTriangles {
    offsets: Vec<usize>,
    triangles: Vec<u32>,
}

impl VertexTriangles {
    pub fn new(vertex_count: usize, triangles: &[[u32; 3]]) -> Result<Self, GeomError> {
        let mut counts = vec![0usize; vertex_count + 1];
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v as usize >= vertex_count {
                    return Err(GeomError::VertexIndexOutOfRange { triangle: t, index: v, vertex_count });
                }
                counts[v as usize + 1] += 1;
            }
        }
        for i in 0..vertex_count {
            counts[i + 1] += counts[i];
        }
        let offsets = counts;
        let mut fill = offsets.clone();
        let mut list = vec![0u32; offsets[vertex_count]];
        for (t, tri) in triangles.iter().enumerate() {
            for (k, &v) in tri.iter().enumerate() {
                // A repeated corner lists the triangle once.
                if tri[..k].contains(&v) {
                    continue;
                }
                list[fill[v as usize]] = t as u32;
                fill[v as usize] += 1;
            }
        }
        // Rows of vertices with a repeated corner end early; compact them so each row is exactly its fill.
        let mut compact = Vec::with_capacity(list.len());
        let mut new_offsets = Vec::with_capacity(vertex_count + 1);
        new_offsets.push(0);
        for v in 0..vertex_count {
            compact.extend_from_slice(&list[offsets[v]..fill[v]]);
            new_offsets.push(compact.len());
        }
        Ok(Self { offsets: new_offsets, triangles: compact })
    }

    pub fn vertex_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Triangles using vertex `v`, increasing; empty for an unused or out-of-range vertex.
    pub fn of(&self, v: u32) -> &[u32] {
        let v = v as usize;
        if v + 1 >= self.offsets.len() {
            return &[];
        }
        &self.triangles[self.offsets[v]..self.offsets[v + 1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles of a unit square sharing the diagonal 0-2.
    const SQUARE: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];

    #[test]
    fn square_edges_boundary_and_adjacency() {
        let me = MeshEdges::new(&SQUARE);
        assert_eq!(me.edges, vec![[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]);
        assert_eq!(me.triangle_edges, vec![[0, 3, 1], [1, 4, 2]]);
        assert_eq!(me.uses[1], EdgeUses { forward: 1, backward: 1 });
        assert_eq!(boundary_edges(&SQUARE), vec![[0, 1], [0, 3], [1, 2], [2, 3]]);
        assert!(!me.is_closed_oriented());
        let vt = VertexTriangles::new(4, &SQUARE).unwrap();
        assert_eq!(vt.of(0), &[0, 1]);
        assert_eq!(vt.of(1), &[0]);
        assert_eq!(vt.of(9), &[] as &[u32]);
        assert!(triangles_share_vertex(SQUARE[0], SQUARE[1]));
        assert!(!triangles_share_vertex([0, 1, 2], [3, 4, 5]));
    }

    #[test]
    fn tetrahedron_is_closed_and_a_flipped_face_is_caught() {
        let mut tet = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
        let me = MeshEdges::new(&tet);
        assert_eq!(me.len(), 6);
        assert!(me.is_closed_oriented());
        assert!(me.boundary_edges().is_empty());
        tet[0] = [0, 1, 2];
        assert!(!MeshEdges::new(&tet).is_closed_oriented());
    }

    #[test]
    fn repeated_corners_and_bad_indices() {
        let vt = VertexTriangles::new(3, &[[0, 0, 1], [1, 2, 0]]).unwrap();
        assert_eq!(vt.of(0), &[0, 1]);
        assert_eq!(vt.of(1), &[0, 1]);
        assert_eq!(vt.of(2), &[1]);
        assert_eq!(
            VertexTriangles::new(2, &[[0, 1, 2]]),
            Err(GeomError::VertexIndexOutOfRange { triangle: 0, index: 2, vertex_count: 2 })
        );
        assert_eq!(unique_edges(&[[0, 0, 1]]), vec![[0, 0], [0, 1]]);
    }
}
