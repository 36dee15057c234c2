//! Seam welding: stitched vertex pairs merged into shared nodes (union-find, so seam corners where several
//! stitches meet become one node). Node ids follow the first vertex of each node, so they are deterministic.

use crate::Garment;
use gf_pattern::math::Vec3;

#[derive(Debug, Clone)]
pub struct WeldMap {
    /// Node of every vertex.
    pub node_of_vertex: Vec<u32>,
    pub node_count: usize,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

impl WeldMap {
    /// One node per vertex (nothing welded).
    pub fn identity(vertices: usize) -> Self {
        Self { node_of_vertex: (0..vertices as u32).collect(), node_count: vertices }
    }

    /// Weld every seam pair of the garment.
    pub fn from_seams(g: &Garment) -> Self {
        Self::from_pairs(g.uv.len(), g.seams.iter().flat_map(|s| s.pairs.iter().copied()))
    }

    /// Weld the given vertex pairs of `n` vertices.
    pub fn from_pairs(n: usize, pairs: impl IntoIterator<Item = [u32; 2]>) -> Self {
        let mut parent: Vec<u32> = (0..n as u32).collect();
        {
            for [a, b] in pairs {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if ra != rb {
                    // Smaller id as root keeps the result independent of pair order.
                    let (lo, hi) = (ra.min(rb), ra.max(rb));
                    parent[hi as usize] = lo;
                }
            }
        }
        let mut node_of_root = vec![u32::MAX; n];
        let mut node_of_vertex = vec![0u32; n];
        let mut count = 0u32;
        for v in 0..n as u32 {
            let r = find(&mut parent, v) as usize;
            if node_of_root[r] == u32::MAX {
                node_of_root[r] = count;
                count += 1;
            }
            node_of_vertex[v as usize] = node_of_root[r];
        }
        Self { node_of_vertex, node_count: count as usize }
    }

    /// Node positions as the mean of their vertices' positions (the midpoint of a seam pair).
    pub fn node_positions(&self, positions: &[Vec3]) -> Vec<Vec3> {
        let mut sum = vec![Vec3::ZERO; self.node_count];
        let mut cnt = vec![0u32; self.node_count];
        for (v, &nd) in self.node_of_vertex.iter().enumerate() {
            sum[nd as usize] += positions[v];
            cnt[nd as usize] += 1;
        }
        sum.iter().zip(&cnt).map(|(s, &c)| *s / c as f64).collect()
    }

    /// Node label: `stitch` if any of its vertices is on a seam, else its panel.
    pub fn node_labels<'a>(&self, g: &'a Garment) -> Vec<&'a str> {
        let mut labels: Vec<Option<&str>> = vec![None; self.node_count];
        for v in 0..g.uv.len() {
            let nd = self.node_of_vertex[v] as usize;
            if labels[nd].is_none() || g.on_seam[v] {
                labels[nd] = Some(g.label(v));
            }
        }
        labels.into_iter().map(|l| l.unwrap_or("None")).collect()
    }
}
