//! Invariant checks of a body mesh: closed, oriented, manifold, outward, free of self-intersections.
//!
//! Tests call [`BodyMesh::assert_well_formed`] on every body they make (parry's BVH validation habit); the
//! loader uses [`BodyMesh::topology`] to report, not reject, an imperfect body.

use crate::error::{BodyError, MeshDefect};
use crate::mesh::BodyMesh;
use crate::self_intersection;

/// Edge and vertex statistics of a triangle mesh.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TopologyReport {
    /// Edges used by one triangle only (holes).
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges used by two triangles that run it the same way (inconsistent orientation).
    pub misoriented_edges: usize,
    /// Vertices whose triangles form more than one fan (two sheets touching at a point).
    pub non_manifold_vertices: usize,
    /// Triangles with a repeated vertex or zero area.
    pub degenerate_triangles: usize,
    /// Connected components of triangles (sharing vertices).
    pub components: usize,
    /// Vertices used by no triangle.
    pub unused_vertices: usize,
    first_non_manifold_vertex: Option<usize>,
    first_degenerate: Option<usize>,
}

impl TopologyReport {
    /// Every edge has exactly two triangles.
    pub fn is_watertight(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0
    }
    /// Watertight, consistently oriented, and a manifold at every vertex.
    pub fn is_closed_oriented_manifold(&self) -> bool {
        self.is_watertight() && self.misoriented_edges == 0 && self.non_manifold_vertices == 0
    }
}

impl BodyMesh {
    /// Index and coordinate checks that must hold before any geometry is computed.
    pub fn check_indices(&self) -> Result<(), MeshDefect> {
        if let Some(v) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(MeshDefect::NonFinite { vertex: v });
        }
        let n = self.positions.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(MeshDefect::IndexOutOfRange { triangle: t, index: i, vertex_count: n });
            }
        }
        Ok(())
    }

    /// Edge, vertex and component statistics; indices must be in range ([`BodyMesh::check_indices`]).
    pub fn topology(&self) -> TopologyReport {
        let mut r = TopologyReport::default();
        // Directed edges keyed by their undirected pair; sorting makes the grouping deterministic.
        let mut edges: Vec<(u32, u32, bool)> = Vec::with_capacity(self.triangles.len() * 3);
        for (t, tri) in self.triangles.iter().enumerate() {
            let [a, b, c] = *tri;
            let degenerate_area = {
                let [p, q, s] = tri.map(|i| self.positions[i as usize].as_dvec3());
                let n = (q - p).cross(s - p);
                let scale = (q - p).length_squared().max((s - p).length_squared());
                n.length_squared() <= 1e-24 * scale * scale
            };
            if a == b || b == c || a == c || degenerate_area {
                r.degenerate_triangles += 1;
                r.first_degenerate.get_or_insert(t);
            }
            for (u, v) in [(a, b), (b, c), (c, a)] {
                edges.push((u.min(v), u.max(v), u < v));
            }
        }
        edges.sort_unstable();
        let mut i = 0;
        while i < edges.len() {
            let mut j = i;
            while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
                j += 1;
            }
            match j - i {
                1 => r.boundary_edges += 1,
                2 => {
                    if edges[i].2 == edges[i + 1].2 {
                        r.misoriented_edges += 1;
                    }
                }
                _ => r.non_manifold_edges += 1,
            }
            i = j;
        }
        self.vertex_fans(&mut r);
        r.components = self.components();
        r
    }

    /// Counts vertices whose incident triangles do not form a single fan.
    fn vertex_fans(&self, r: &mut TopologyReport) {
        let n = self.positions.len();
        let mut count = vec![0u32; n + 1];
        for tri in &self.triangles {
            for &v in tri {
                count[v as usize + 1] += 1;
            }
        }
        for v in 0..n {
            count[v + 1] += count[v];
        }
        // For triangle (v, a, b) around v, record the link a -> b; a single fan is one chain or one cycle.
        let mut links = vec![(0u32, 0u32); count[n] as usize];
        let mut fill = count.clone();
        for tri in &self.triangles {
            for k in 0..3 {
                let v = tri[k] as usize;
                links[fill[v] as usize] = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                fill[v] += 1;
            }
        }
        for v in 0..n {
            let fan = &mut links[count[v] as usize..count[v + 1] as usize];
            if fan.is_empty() {
                r.unused_vertices += 1;
                continue;
            }
            fan.sort_unstable();
            // Walk a -> b from the first link; a single fan visits every link.
            let start = fan[0].0;
            let mut at = start;
            let mut visited = 0;
            while visited < fan.len() {
                match fan.binary_search_by(|l| l.0.cmp(&at)) {
                    Ok(k) => {
                        at = fan[k].1;
                        visited += 1;
                        if at == start {
                            break;
                        }
                    }
                    Err(_) => break,
                }
            }
            if visited != fan.len() {
                r.non_manifold_vertices += 1;
                r.first_non_manifold_vertex.get_or_insert(v);
            }
        }
    }

    fn components(&self) -> usize {
        let mut parent: Vec<u32> = (0..self.positions.len() as u32).collect();
        fn find(parent: &mut [u32], mut a: u32) -> u32 {
            while parent[a as usize] != a {
                parent[a as usize] = parent[parent[a as usize] as usize];
                a = parent[a as usize];
            }
            a
        }
        for tri in &self.triangles {
            let r0 = find(&mut parent, tri[0]);
            for &v in &tri[1..] {
                let rv = find(&mut parent, v);
                if rv != r0 {
                    parent[rv as usize] = r0;
                }
            }
        }
        let mut used = vec![false; self.positions.len()];
        for tri in &self.triangles {
            for &v in tri {
                used[v as usize] = true;
            }
        }
        (0..self.positions.len() as u32).filter(|&v| used[v as usize] && find(&mut parent, v) == v).count()
    }

    /// Checks every invariant of a body collider: indices in range, finite, no degenerate triangles,
    /// watertight (each edge in exactly two triangles), consistently oriented (they run it opposite ways),
    /// manifold at every vertex, one component, positive volume (outward normals), no two triangles crossing.
    pub fn validate(&self) -> Result<(), BodyError> {
        self.check_indices()?;
        if self.triangles.is_empty() {
            return Err(MeshDefect::Empty.into());
        }
        let r = self.topology();
        if r.degenerate_triangles > 0 {
            let first = r.first_degenerate.unwrap_or(0);
            return Err(MeshDefect::Degenerate { count: r.degenerate_triangles, first }.into());
        }
        if !r.is_watertight() {
            let (boundary_edges, non_manifold_edges) = (r.boundary_edges, r.non_manifold_edges);
            return Err(MeshDefect::NotWatertight { boundary_edges, non_manifold_edges }.into());
        }
        if r.misoriented_edges > 0 {
            return Err(MeshDefect::Misoriented { count: r.misoriented_edges }.into());
        }
        if r.non_manifold_vertices > 0 {
            let first = r.first_non_manifold_vertex.unwrap_or(0);
            return Err(MeshDefect::NonManifoldVertex { count: r.non_manifold_vertices, first }.into());
        }
        if r.components != 1 {
            return Err(MeshDefect::Components { count: r.components }.into());
        }
        let volume = self.volume();
        if volume <= 0.0 {
            return Err(MeshDefect::NonPositiveVolume { volume }.into());
        }
        let pairs = self_intersection::intersecting_pairs(self, usize::MAX);
        if let Some(&(a, b)) = pairs.first() {
            return Err(MeshDefect::SelfIntersecting { count: pairs.len(), a, b }.into());
        }
        Ok(())
    }

    /// Panics with the broken invariant if [`BodyMesh::validate`] fails; for tests.
    #[track_caller]
    pub fn assert_well_formed(&self) {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;

    fn tetrahedron() -> BodyMesh {
        BodyMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    #[test]
    fn tetrahedron_is_well_formed() {
        tetrahedron().assert_well_formed();
    }

    #[test]
    fn defects_are_named() {
        let mut open = tetrahedron();
        open.triangles.pop();
        assert!(matches!(
            open.validate(),
            Err(BodyError::Mesh(MeshDefect::NotWatertight { boundary_edges: 3, non_manifold_edges: 0 }))
        ));
        let mut flipped = tetrahedron();
        flipped.triangles[0] = [0, 1, 2];
        assert!(matches!(flipped.validate(), Err(BodyError::Mesh(MeshDefect::Misoriented { count: 3 }))));
        let mut inside_out = tetrahedron();
        for t in &mut inside_out.triangles {
            t.swap(1, 2);
        }
        assert!(matches!(inside_out.validate(), Err(BodyError::Mesh(MeshDefect::NonPositiveVolume { .. }))));
        let mut bad = tetrahedron();
        bad.triangles[1][2] = 9;
        let msg = bad.validate().unwrap_err().to_string();
        assert_eq!(msg, "body mesh: triangle 1 refers to vertex 9, but there are 4 vertices");
    }

    #[test]
    fn two_tetrahedra_touching_at_a_vertex_are_not_a_manifold() {
        // a second tetrahedron, the first reflected through the origin, sharing vertex 0
        let mut m = tetrahedron();
        m.positions.extend([-Vec3::X, -Vec3::Y, -Vec3::Z]);
        m.triangles.extend([[0, 4, 5], [0, 6, 4], [0, 5, 6], [4, 6, 5]]);
        let r = m.topology();
        assert!(r.is_watertight());
        assert_eq!(r.non_manifold_vertices, 1);
    }
}
