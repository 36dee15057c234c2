//! The discrete cloth: nodes (3D unknowns), lumped masses, triangles with their flat rest shapes, bending
//! stencils over interior edges, sewing springs, and the fixed sparsity pattern with precomputed block
//! indices so that assembly is a scatter without searches.

use crate::bending::BendingStencil;
use crate::math::Vec2;
use crate::membrane::TriangleRest;
use crate::sparse::BlockPattern;
use gf_mesh::{Garment, WeldMap};
use std::collections::HashMap;

#[derive(Debug, Clone)]
pub struct Model {
    pub n: usize,
    /// Node of every garment vertex.
    pub node_of_vertex: Vec<u32>,
    pub mass: Vec<f64>,
    pub tris: Vec<[u32; 3]>,
    pub rest: Vec<TriangleRest>,
    pub bend: Vec<BendingStencil>,
    /// Sewing springs between nodes (empty once welded).
    pub springs: Vec<[u32; 2]>,
    /// Per spring, the midpoint of its two ends where the spec placed them (the side of the body the seam
    /// was drawn on: see `step::sewing_detour`).
    pub spring_anchors: Vec<crate::math::Vec3>,
    pub pattern: BlockPattern,
    pub tri_blocks: Vec<[usize; 9]>,
    /// The bending Hessian for a unit stiffness, one scalar per block (block = scalar * I): it is constant.
    pub bend_hessian: Vec<f64>,
    pub spring_blocks: Vec<[usize; 4]>,
    pub diag_blocks: Vec<usize>,
    /// The order the sweeps of SSOR and multigrid take the nodes in ([`crate::cg::sweep_order`]), and where
    /// the blocks of the filtered matrix go in it.
    pub sweep: crate::cg::SweepLayout,
    /// Undirected unique node edges (for checks and self-collision exclusion).
    pub edges: Vec<[u32; 2]>,
    /// Per node, its neighbours along `edges`, increasing.
    pub neighbours: Vec<Vec<u32>>,
    /// Per node, the nodes whose triangles self-collision ignores, increasing: the node, its neighbours, and
    /// for a sewing spring its partner with the partner's neighbours (the seam being closed is not a
    /// collision).
    pub self_exclude: Vec<Vec<u32>>,
    /// Per node: it ignores the body's arms ([`crate::collider::Collider::proximity_without_arms`]). Nodes of
    /// GarmentCode's lower-body panels (label `leg`: skirts, trousers) do, as in GarmentCodeData's simulator:
    /// their panels are placed around the hips with the A-pose hands between front and back, and the side
    /// seams must close through them.
    pub ignores_arms: Vec<bool>,
    /// Per [`Attached`] edge label, the nodes on edges with that label, increasing, each with the height the
    /// spec placed it at: what its attachment holds ([`crate::step::Attachment`]).
    pub attached: [Vec<(u32, f64)>; Attached::ALL.len()],
}

/// GarmentCode's panel label of lower-body panels, whose cloth passes through the arms.
pub const LOWER_BODY_LABEL: &str = "leg";

/// The GarmentCode edges that GarmentCodeData's simulator attaches to a horizontal plane of the body for its
/// first 400 frames (GARMENTCODE.md 4), each kept above its plane (see [`crate::step::Attachment`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Attached {
    /// `lower_interface`: the top of a waistband, or of a skirt or trousers without one; at the waist.
    Waist,
    /// `strapless_top`: the top edge of a strapless top; at the armpits.
    StraplessTop,
}

impl Attached {
    pub const ALL: [Attached; 2] = [Attached::Waist, Attached::StraplessTop];

    /// GarmentCode's edge label.
    pub fn label(self) -> &'static str {
        match self {
            Attached::Waist => "lower_interface",
            Attached::StraplessTop => "strapless_top",
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("triangle {0} has a degenerate rest shape")]
    DegenerateTriangle(usize),
}

impl Model {
    /// Build over `garment` with vertices merged by `weld`; `springs` are node pairs to sew.
    pub fn new(g: &Garment, weld: &WeldMap, springs: Vec<[u32; 2]>, density: f64) -> Result<Self, ModelError> {
        let n = weld.node_count;
        let map = |v: u32| weld.node_of_vertex[v as usize];
        let mut tris = Vec::with_capacity(g.triangles.len());
        let mut rest = Vec::with_capacity(g.triangles.len());
        let mut mass = vec![0.0; n];
        for (ti, t) in g.triangles.iter().enumerate() {
            let uv = t.map(|v| g.uv[v as usize]);
            let r = TriangleRest::new(uv[0], uv[1], uv[2]).ok_or(ModelError::DegenerateTriangle(ti))?;
            let nodes = t.map(map);
            for &nd in &nodes {
                mass[nd as usize] += density * r.area / 3.0;
            }
            tris.push(nodes);
            rest.push(r);
        }
        // Interior edges: (min, max) node pair -> (triangle, local index of the edge's first corner).
        let mut edge_tris: HashMap<(u32, u32), Vec<(usize, usize)>> = HashMap::new();
        for (ti, t) in tris.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edge_tris.entry((a.min(b), a.max(b))).or_default().push((ti, k));
            }
        }
        let mut keys: Vec<(u32, u32)> = edge_tris.keys().copied().collect();
        keys.sort_unstable();
        let mut bend = Vec::new();
        let uv_of = |ti: usize, k: usize| -> Vec2 { g.uv[g.triangles[ti][k] as usize] };
        for key in &keys {
            let list = &edge_tris[key];
            if list.len() != 2 {
                continue;
            }
            let (ta, ka) = list[0];
            let (tb, _) = list[1];
            // Triangle A: x0 = corner ka, x1 = corner ka+1, x2 = the third corner.
            let (a0, a1, a2) = (ka, (ka + 1) % 3, (ka + 2) % 3);
            let x0 = tris[ta][a0];
            let x1 = tris[ta][a1];
            let x2 = tris[ta][a2];
            // In triangle B find x0, x1 and its third corner.
            let b0 = (0..3).find(|&k| tris[tb][k] == x0).expect("shared edge");
            let b1 = (0..3).find(|&k| tris[tb][k] == x1).expect("shared edge");
            let b2 = 3 - b0 - b1;
            let x3 = tris[tb][b2];
            if x2 == x3 {
                continue;
            }
            bend.push(BendingStencil::new(
                [x0, x1, x2, x3],
                [uv_of(ta, a0), uv_of(ta, a1), uv_of(ta, a2)],
                [uv_of(tb, b0), uv_of(tb, b1), uv_of(tb, b2)],
            ));
        }
        let edges: Vec<[u32; 2]> = keys.iter().map(|&(a, b)| [a, b]).collect();
        let mut neighbours = vec![Vec::new(); n];
        for &[a, b] in &edges {
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
        neighbours.iter_mut().for_each(|l| l.sort_unstable());
        let mut self_exclude: Vec<Vec<u32>> =
            neighbours.iter().enumerate().map(|(i, l)| l.iter().copied().chain([i as u32]).collect()).collect();
        for &[a, b] in &springs {
            let (a, b) = (a as usize, b as usize);
            let (ra, rb) = (neighbours[a].clone(), neighbours[b].clone());
            self_exclude[a].extend(rb.into_iter().chain([b as u32]));
            self_exclude[b].extend(ra.into_iter().chain([a as u32]));
        }
        self_exclude.iter_mut().for_each(|l| {
            l.sort_unstable();
            l.dedup();
        });
        let pairs = tris
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[0], t[2])])
            .chain(bend.iter().map(|s| (s.nodes[2], s.nodes[3])))
            .chain(springs.iter().map(|s| (s[0], s[1])));
        let pattern = BlockPattern::new(n, pairs);
        let tri_blocks = tris.iter().map(|t| std::array::from_fn(|ij| pattern.index(t[ij / 3], t[ij % 3]))).collect();
        let mut bend_hessian = vec![0.0; pattern.cols.len()];
        for s in &bend {
            for ij in 0..16 {
                bend_hessian[pattern.index(s.nodes[ij / 4], s.nodes[ij % 4])] += s.hessian_scalar(1.0, ij / 4, ij % 4);
            }
        }
        let spring_blocks =
            springs.iter().map(|s| std::array::from_fn(|ij| pattern.index(s[ij / 2], s[ij % 2]))).collect();
        let diag_blocks = (0..n as u32).map(|i| pattern.index(i, i)).collect();
        let sweep = crate::cg::SweepLayout::new(&pattern);
        let placed = weld.node_positions(&g.positions);
        let spring_anchors = springs.iter().map(|s| (placed[s[0] as usize] + placed[s[1] as usize]) * 0.5).collect();
        let mut ignores_arms = vec![true; n];
        for (v, &node) in weld.node_of_vertex.iter().enumerate() {
            let panel = &g.panels[g.vertex_panel[v].0];
            ignores_arms[node as usize] &= panel.label.as_deref() == Some(LOWER_BODY_LABEL);
        }
        let attached = Attached::ALL.map(|a| {
            let mut nodes: Vec<u32> = g
                .on_edges_labelled(a.label())
                .iter()
                .zip(&weld.node_of_vertex)
                .filter(|(on, _)| **on)
                .map(|(_, &node)| node)
                .collect();
            nodes.sort_unstable();
            nodes.dedup();
            nodes.into_iter().map(|i| (i, placed[i as usize].y)).collect()
        });
        Ok(Self {
            n,
            node_of_vertex: weld.node_of_vertex.clone(),
            mass,
            tris,
            rest,
            bend,
            springs,
            spring_anchors,
            pattern,
            tri_blocks,
            bend_hessian,
            spring_blocks,
            diag_blocks,
            sweep,
            neighbours,
            self_exclude,
            edges,
            ignores_arms,
            attached,
        })
    }
}
