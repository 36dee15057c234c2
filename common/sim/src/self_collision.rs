//! Cloth self-collision by proximity repulsion (Bridson, Fedkiw & Anderson 2002, section 7.2): every node
//! closer than the self thickness to a cloth triangle outside its one-ring gets an impulse, shared between the
//! node and the triangle's corners by their masses and barycentric weights, that makes the pair separate at a
//! tenth of the missing distance per step; a pair farther apart that would come closer than the thickness
//! during the step is slowed to arrive at it (a look-ahead over the step's motion: layers pulled together
//! faster than the thickness per step, as in sewing, used to pass through each other). Candidates come from
//! a uniform spatial hash of the triangles' swept boxes, rebuilt every step. Pairs are found in parallel and
//! resolved one after the other in node order, so the result does not depend on the thread count; impulses
//! are equal and opposite, so momentum is kept. Each impulse carries Coulomb friction: the pair's relative
//! tangential velocity drops by at most mu times its normal velocity change, never reversing.

use crate::math::Vec3;
use crate::model::Model;
use gf_geom::{closest_point_on_triangle, closest_points_on_segments, Aabb, SpatialHash};
use rayon::prelude::*;

/// Sweeps over the pairs: a node between several layers needs a few to settle its impulses.
const SWEEPS: usize = 4;

/// One close pair, a node and a triangle or two edges: the pair's four nodes with their weights, the first
/// `split` on the first feature (the node, or the first edge) and the rest on the second (the pair's
/// relative velocity is the first feature's point's minus the second's), the unit normal from the second
/// feature's point to the first's, and the separation speed wanted.
struct Repulsion {
    nodes: [u32; 4],
    w: [f64; 4],
    split: usize,
    n: Vec3,
    target: f64,
    /// Closer than the thickness (else only approaching).
    close: bool,
}

impl Repulsion {
    /// The pair at distance vector `gap` (second point to first) whose nodes move at most `reach` minus the
    /// thickness towards each other this step, if it is within reach.
    fn new(nodes: [u32; 4], w: [f64; 4], split: usize, gap: Vec3, reach: f64, thickness: f64, h: f64) -> Option<Self> {
        let d = gap.length();
        if d >= reach || d <= 1e-12 {
            return None;
        }
        // Inside the thickness: separate at a tenth of the missing distance per step; outside: approach at
        // most down to the thickness.
        let target = if d < thickness { 0.1 * (thickness - d) / h } else { -(d - thickness) / h };
        Some(Repulsion { nodes, w, split, n: gap / d, target, close: d < thickness })
    }

    /// The weight of node `k` with the sign of its side: an impulse `imp` on the pair changes the node's
    /// velocity by `imp * signed(k) / mass`.
    fn signed(&self, k: usize) -> f64 {
        if k < self.split {
            self.w[k]
        } else {
            -self.w[k]
        }
    }

    /// The sums over each side of the pair, first and second, of `f(node, weight)`.
    fn sides<T: std::iter::Sum>(&self, f: impl Fn(u32, f64) -> T) -> (T, T) {
        let side = |r: std::ops::Range<usize>| r.map(|k| f(self.nodes[k], self.w[k])).sum::<T>();
        (side(0..self.split), side(self.split..4))
    }
}

/// Largest motion per step (cm) that the search for approaching pairs covers: faster nodes may still pass
/// through (the sewing speed clamp keeps them well under it).
const MAX_LOOKAHEAD_CM: f64 = 1.5;

/// Changes `v` so that close pairs, node-triangle and, with `edges`, edge-edge (Bridson et al. 2002 use
/// both: two edges can pass through each other with no node near a triangle), stop approaching and separate gently when
/// closer than `thickness`, and pairs farther apart approach no closer than `thickness` during the step
/// (the step's motion is looked ahead, so layers moving faster than the thickness per step do not pass
/// through each other); `x` are the positions at the start of the step, `h` the time step. Each impulse
/// also slows the pair's relative sliding by Coulomb friction with coefficient `friction`. Returns the
/// number of close pairs.
pub fn repel(m: &Model, x: &[Vec3], v: &mut [Vec3], thickness: f64, friction: f64, edges: bool, h: f64) -> usize {
    if thickness <= 0.0 || m.tris.is_empty() {
        return 0;
    }
    // Each node's motion this step (capped) and the boxes swept by triangles, edges and nodes: the broad
    // phase.
    let step: Vec<Vec3> = v.iter().map(|v| (*v * h).clamp_length_max(MAX_LOOKAHEAD_CM)).collect();
    let motion: Vec<f64> = step.iter().map(|d| d.length()).collect();
    let swept = |nodes: &[u32]| {
        nodes
            .iter()
            .map(|&k| Aabb::from_point(x[k as usize]).union(&Aabb::from_point(x[k as usize] + step[k as usize])))
            .fold(Aabb::from_point(x[nodes[0] as usize]), |a, b| a.union(&b))
    };
    let tri_boxes: Vec<Aabb> = m.tris.iter().map(|t| swept(t).inflated(thickness)).collect();
    // Two edge boxes overlap when the edges may come within the thickness.
    let edge_boxes: Vec<Aabb> =
        if edges { m.edges.iter().map(|e| swept(e).inflated(0.5 * thickness)).collect() } else { Vec::new() };
    // Cells twice the size of a triangle (the mean length of each triangle's first edge): a box then
    // touches a few cells and a cell holds a few dozen boxes, the fastest balance on draped garments.
    let mean_edge =
        m.tris.iter().map(|t| (x[t[0] as usize] - x[t[1] as usize]).length()).sum::<f64>() / m.tris.len() as f64;
    let cell = 2.0 * mean_edge.max(thickness);
    // Each build is serial: the two run side by side.
    let (Ok(tri_hash), Ok(edge_hash)) =
        rayon::join(|| SpatialHash::from_aabbs(cell, &tri_boxes), || SpatialHash::from_aabbs(cell, &edge_boxes))
    else {
        return 0;
    };
    let fastest = |nodes: &[u32]| nodes.iter().map(|&k| motion[k as usize]).fold(0.0, f64::max);
    // Triangles touching a node or its neighbours are its own surface, folded or not; those at its sewing
    // partner are the seam closing. Edges go further (two steps, below), after this cheap first test.
    let excluded = |i: u32, k: u32| m.self_exclude[i as usize].binary_search(&k).is_ok();
    let node_pairs = (0..m.n as u32).into_par_iter().map_init(Vec::new, |cand, i| {
        let p = x[i as usize];
        tri_hash.query(&swept(&[i]), cand);
        let mi = motion[i as usize];
        cand.iter()
            .filter_map(|&t| {
                let tri = m.tris[t as usize];
                if tri.iter().any(|&k| excluded(i, k)) {
                    return None;
                }
                let [a, b, c] = tri.map(|k| x[k as usize]);
                let q = closest_point_on_triangle(p, a, b, c);
                let w = q.barycentric;
                let reach = thickness + mi + fastest(&tri);
                Repulsion::new(
                    [i, tri[0], tri[1], tri[2]],
                    [1.0, w[0], w[1], w[2]],
                    1,
                    p - q.point,
                    reach,
                    thickness,
                    h,
                )
            })
            .collect::<Vec<_>>()
    });
    let edge_pairs = edge_hash.overlapping_pairs().into_par_iter().filter_map(|[e, f]| {
        let ([a, b], [c, d]) = (m.edges[e as usize], m.edges[f as usize]);
        if [c, d].iter().any(|&k| excluded(a, k) || excluded(b, k)) {
            return None;
        }
        let q = closest_points_on_segments(x[a as usize], x[b as usize], x[c as usize], x[d as usize]);
        let reach = thickness + fastest(&[a, b]) + fastest(&[c, d]);
        let w = [1.0 - q.s, q.s, 1.0 - q.t, q.t];
        let r = Repulsion::new([a, b, c, d], w, 2, q.on_first - q.on_second, reach, thickness, h)?;
        // Only for pairs within reach (few): edges two steps apart along the mesh are its own surface too: on both sides of a seam folded flat
        // (the inner leg seam of trousers between the thighs), the edges along the seam lie within the
        // thickness of each other, and pushing them apart stretched the short edges at the seam's end
        // fivefold. (A node and a triangle two steps apart are still kept apart.)
        let near = |i: u32| m.self_exclude[i as usize].iter().any(|&k| excluded(k, c) || excluded(k, d));
        (!near(a) && !near(b)).then_some(r)
    });
    let node_pairs: Vec<Vec<Repulsion>> = node_pairs.collect();
    let edge_pairs: Vec<Repulsion> = edge_pairs.collect();
    let pairs: Vec<Repulsion> = node_pairs.into_iter().flatten().chain(edge_pairs).collect();
    let inv_m = |k: u32| 1.0 / m.mass[k as usize];
    // Gauss-Seidel over the pairs in their (deterministic) order: each impulse resolves its pair given the
    // velocities so far, so a node between several layers is not flung, and every impulse is equal and
    // opposite (the weights of each side sum to one), so the cloth's momentum is kept.
    for _ in 0..SWEEPS {
        let mut active = false;
        for r in &pairs {
            let (va, vb) = r.sides(|k, w| v[k as usize] * w);
            let vrel: Vec3 = va - vb;
            let vn = vrel.dot(r.n);
            if vn >= r.target {
                continue;
            }
            active = true;
            let (da, db): (f64, f64) = r.sides(|k, w| w * w * inv_m(k));
            let denom = da + db;
            let j = (r.target - vn) / denom;
            // Friction (Bridson et al. 2002): the relative tangential velocity drops by at most mu times the
            // normal velocity change, never reversing.
            let vt = vrel - r.n * vn;
            let st = vt.length();
            let drag = if st > 1e-12 { vt * ((friction * (r.target - vn)).min(st) / denom / st) } else { Vec3::ZERO };
            let imp = r.n * j - drag;
            for k in 0..4 {
                v[r.nodes[k] as usize] += imp * (r.signed(k) * inv_m(r.nodes[k]));
            }
        }
        if !active {
            break;
        }
    }
    pairs.iter().filter(|r| r.close).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use gf_mesh::{assemble, AssemblyOptions, WeldMap};

    /// Two horizontal 4 cm squares `gap` apart, the upper one moving down at `speed`.
    fn two_sheets(gap: f64, speed: f64) -> (Model, Vec<Vec3>, Vec<Vec3>) {
        let panel = |name: &str, y: f64| {
            format!(
                r#""{name}": {{"vertices": [[0, 0], [4, 0], [4, 4], [0, 4]],
                "edges": [{{"endpoints": [0, 1]}}, {{"endpoints": [1, 2]}}, {{"endpoints": [2, 3]}}, {{"endpoints": [3, 0]}}],
                "translation": [-2, {y}, 2], "rotation": [-90, 0, 0]}}"#
            )
        };
        let text = format!(
            r#"{{"pattern": {{"panels": {{{}, {}}}, "stitches": []}},
            "properties": {{"units_in_meter": 100, "normalized_edge_loops": true}}}}"#,
            panel("low", 0.0),
            panel("up", gap)
        );
        let (spec, _) = gf_pattern::load_spec_str(&text).unwrap();
        let g = assemble(&spec, &AssemblyOptions { resolution_cm: 1.0, ..Default::default() }).unwrap();
        let m = Model::new(&g, &WeldMap::identity(g.uv.len()), Vec::new(), 1e-4).unwrap();
        let x = g.positions.clone();
        let v = x.iter().map(|p| if p.y > 0.5 * gap { Vec3::new(0.0, -speed, 0.0) } else { Vec3::ZERO }).collect();
        (m, x, v)
    }

    /// Two vertical 4 cm squares crossed like a `+` seen from above, one `gap` above the other: the lower
    /// one's top edge runs along z, the upper one's bottom edge along x, and their nodes sit half a centimetre
    /// off the crossing, so only the edges come close.
    fn crossed_sheets(gap: f64) -> (Model, Vec<Vec3>) {
        let text = format!(
            r#"{{"pattern": {{"panels": {{
                "low": {{"vertices": [[0, 0], [4, 0], [4, 4], [0, 4]],
                    "edges": [{{"endpoints": [0, 1]}}, {{"endpoints": [1, 2]}}, {{"endpoints": [2, 3]}}, {{"endpoints": [3, 0]}}],
                    "translation": [0, 0, 1.5], "rotation": [0, 90, 0]}},
                "up": {{"vertices": [[0, 0], [4, 0], [4, 4], [0, 4]],
                    "edges": [{{"endpoints": [0, 1]}}, {{"endpoints": [1, 2]}}, {{"endpoints": [2, 3]}}, {{"endpoints": [3, 0]}}],
                    "translation": [-1.5, {}, 0], "rotation": [0, 0, 0]}}}},
                "stitches": []}},
            "properties": {{"units_in_meter": 100, "normalized_edge_loops": true}}}}"#,
            4.0 + gap
        );
        let (spec, _) = gf_pattern::load_spec_str(&text).unwrap();
        let g = assemble(&spec, &AssemblyOptions { resolution_cm: 1.0, ..Default::default() }).unwrap();
        let m = Model::new(&g, &WeldMap::identity(g.uv.len()), Vec::new(), 1e-4).unwrap();
        (m, g.positions.clone())
    }

    #[test]
    fn crossing_edges_repel_each_other_with_no_node_near_a_triangle() {
        let (h, thickness, gap) = (1.0 / 30.0, 0.25, 0.1);
        let (m, x) = crossed_sheets(gap);
        let (low, up): (Vec<usize>, Vec<usize>) = (0..m.n).partition(|&i| x[i].y < 4.0 + 0.5 * gap);
        assert!(low.iter().all(|&i| x[i].x.abs() < 1e-9) && up.iter().all(|&i| x[i].z.abs() < 1e-9), "layout");
        // No node of one sheet is within the thickness of the other sheet's plane strip.
        let nearest = |from: &[usize], to: &[usize]| {
            from.iter()
                .flat_map(|&i| to.iter().map(move |&j| (i, j)))
                .map(|(i, j)| (x[i] - x[j]).length())
                .fold(f64::MAX, f64::min)
        };
        assert!(nearest(&up, &low) > 0.5, "a node sits at the crossing");
        let mut v = vec![Vec3::ZERO; m.n];
        assert_eq!(repel(&m, &x, &mut v, thickness, 0.0, false, h), 0, "nodes and triangles alone find them");
        assert!(repel(&m, &x, &mut v, thickness, 0.0, true, h) > 0, "the crossing edges are not found");
        // The upper edge's nodes next to the crossing are pushed up, the lower edge's down.
        let moved: Vec<usize> = (0..m.n).filter(|&i| v[i] != Vec3::ZERO).collect();
        assert_eq!(moved.len(), 4, "{moved:?}");
        for &i in &moved {
            assert!((x[i].y - (4.0 + gap)).abs() < 1e-9 || (x[i].y - 4.0).abs() < 1e-9);
            assert_eq!(v[i].y > 0.0, x[i].y > 4.0, "node {i} at {:?} moves {:?}", x[i], v[i]);
        }
        let momentum: Vec3 = (0..m.n).map(|i| v[i] * m.mass[i]).sum();
        assert!(momentum.length() < 1e-15, "momentum {momentum:?}");
        // Separating at a tenth of the missing distance per step.
        // (the pair's relative velocity: half of each upper node's, minus half of each lower node's).
        let sep: f64 = moved.iter().map(|&i| if x[i].y > 4.0 { 0.5 * v[i].y } else { -0.5 * v[i].y }).sum();
        assert!((sep - 0.1 * (thickness - gap) / h).abs() < 1e-9, "separation speed {sep}");
    }

    /// Two 4 cm squares sewn along a side (welded), the second folded over the first to `angle` degrees
    /// between them, like a book nearly closed.
    fn folded_seam(angle: f64) -> (Model, Vec<Vec3>) {
        let text = r#"{"pattern": {"panels": {
            "a": {"vertices": [[-4, 0], [0, 0], [0, 4], [-4, 4]],
                "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]}, {"endpoints": [2, 3]}, {"endpoints": [3, 0]}],
                "translation": [0, 0, 0], "rotation": [0, 0, 0]},
            "b": {"vertices": [[0, 0], [4, 0], [4, 4], [0, 4]],
                "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]}, {"endpoints": [2, 3]}, {"endpoints": [3, 0]}],
                "translation": [0, 0, 0], "rotation": [0, 0, 0]}},
            "stitches": [[{"panel": "a", "edge": 1}, {"panel": "b", "edge": 3}]]},
            "properties": {"units_in_meter": 100, "normalized_edge_loops": true}}"#;
        let (spec, _) = gf_pattern::load_spec_str(text).unwrap();
        let g = assemble(&spec, &AssemblyOptions { resolution_cm: 1.0, ..Default::default() }).unwrap();
        let weld = WeldMap::from_seams(&g);
        let placed = weld.node_positions(&g.positions);
        for (v, &node) in weld.node_of_vertex.iter().enumerate() {
            assert!((g.positions[v] - placed[node as usize]).length() < 1e-9, "the seam pairs meet");
        }
        let m = Model::new(&g, &weld, Vec::new(), 1e-4).unwrap();
        let (c, s) = (angle.to_radians().cos(), angle.to_radians().sin());
        let x = placed.iter().map(|p| if p.x > 0.0 { Vec3::new(-p.x * c, p.y, p.x * s) } else { *p }).collect();
        (m, x)
    }

    #[test]
    fn edges_two_steps_apart_along_a_folded_seam_are_left_alone() {
        let (h, thickness) = (1.0 / 30.0, 0.25);
        // At 12 degrees the two sides are within the thickness up to 1.2 cm from the seam: the edges of the
        // first row of nodes on each side, two steps apart through the seam.
        let (m, x) = folded_seam(12.0);
        let (mut by_nodes, mut by_edges) = (vec![Vec3::ZERO; m.n], vec![Vec3::ZERO; m.n]);
        let close = repel(&m, &x, &mut by_nodes, thickness, 0.0, false, h);
        assert!(close > 0, "nodes and triangles of the two sides are apart");
        assert_eq!(repel(&m, &x, &mut by_edges, thickness, 0.0, true, h), close, "edges along the seam repel");
        assert_eq!(by_edges, by_nodes);
        // Farther from the seam, edges are repelled again: the same fold, the second square 2 cm off the seam.
        let (m, mut x) = folded_seam(2.0);
        let shifted: Vec<usize> = (0..m.n).filter(|&i| x[i].z > 1e-12).collect();
        shifted.iter().for_each(|&i| x[i].x -= 2.0);
        let (mut by_nodes, mut by_edges) = (vec![Vec3::ZERO; m.n], vec![Vec3::ZERO; m.n]);
        let close = repel(&m, &x, &mut by_nodes, thickness, 0.0, false, h);
        assert!(repel(&m, &x, &mut by_edges, thickness, 0.0, true, h) > close, "layers' edges are not repelled");
    }

    #[test]
    fn approaching_layers_stop_and_separate() {
        let (h, thickness) = (1.0 / 30.0, 0.25);
        let (m, x, mut v) = two_sheets(0.1, 30.0);
        assert!(repel(&m, &x, &mut v, thickness, 0.0, true, h) > 0);
        for (p, v) in x.iter().zip(&v) {
            if p.y > 0.05 {
                // The upper layer no longer moves down through the lower one ...
                assert!(v.y > -30.0 && v.y < 0.1 * thickness / h, "upper node velocity {v:?}");
            } else {
                // ... which is pushed down, not up.
                assert!(v.y <= 0.0, "lower node velocity {v:?}");
            }
        }
        let momentum: Vec3 = (0..m.n).map(|i| v[i] * m.mass[i]).sum();
        let before: f64 = (0..m.n).filter(|&i| x[i].y > 0.05).map(|i| -30.0 * m.mass[i]).sum();
        assert!((momentum - Vec3::new(0.0, before, 0.0)).length() < 1e-12, "momentum {momentum:?} vs {before}");
        let (up, low): (Vec<_>, Vec<_>) = x.iter().zip(&v).partition(|(p, _)| p.y > 0.05);
        let mean = |s: &[(&Vec3, &Vec3)]| s.iter().map(|(_, v)| v.y).sum::<f64>() / s.len() as f64;
        assert!(mean(&up) > mean(&low), "the layers still approach");
    }

    #[test]
    fn fast_layers_approach_no_closer_than_the_thickness() {
        // 0.5 cm apart at 30 cm/s: 1 cm in a step, through the lower layer without the look-ahead.
        let (h, thickness) = (1.0 / 30.0, 0.25);
        let (m, x, mut v) = two_sheets(0.5, 30.0);
        assert_eq!(repel(&m, &x, &mut v, thickness, 0.0, true, h), 0, "no pair is closer than the thickness yet");
        let gap_after = |x: &[Vec3], v: &[Vec3]| {
            let (up, low): (Vec<_>, Vec<_>) = x.iter().zip(v).partition(|(p, _)| p.y > 0.25);
            let lowest_up = up.iter().map(|(p, v)| p.y + v.y * h).fold(f64::INFINITY, f64::min);
            let highest_low = low.iter().map(|(p, v)| p.y + v.y * h).fold(f64::NEG_INFINITY, f64::max);
            lowest_up - highest_low
        };
        let gap = gap_after(&x, &v);
        assert!(gap > 0.9 * thickness && gap < 0.5, "layers end {gap} cm apart");
        let momentum: Vec3 = (0..m.n).map(|i| v[i] * m.mass[i]).sum();
        let before: f64 = (0..m.n).filter(|&i| x[i].y > 0.25).map(|i| -30.0 * m.mass[i]).sum();
        assert!((momentum - Vec3::new(0.0, before, 0.0)).length() < 1e-12, "momentum {momentum:?} vs {before}");
    }

    #[test]
    fn far_or_separating_layers_are_left_alone() {
        let (h, thickness) = (1.0 / 30.0, 0.25);
        // 0.5 cm apart at 3 cm/s: 0.1 cm in a step, still outside the thickness.
        let (m, x, mut v) = two_sheets(0.5, 3.0);
        let before = v.clone();
        assert_eq!(repel(&m, &x, &mut v, thickness, 0.0, true, h), 0);
        assert_eq!(v, before);
        // Close but already separating fast enough: pairs are found, velocities kept.
        let (m, x, mut v) = two_sheets(0.1, -30.0);
        let before = v.clone();
        assert!(repel(&m, &x, &mut v, thickness, 0.0, true, h) > 0);
        assert_eq!(v, before);
    }

    #[test]
    fn friction_slows_layers_sliding_over_each_other() {
        let (h, thickness) = (1.0 / 30.0, 0.25);
        // The upper layer presses down at 30 cm/s and slides along x at 20 cm/s.
        let (m, x, v0) = two_sheets(0.1, 30.0);
        let upper = |i: usize| x[i].y > 0.05;
        let v0: Vec<Vec3> =
            (0..m.n).map(|i| if upper(i) { v0[i] + Vec3::new(20.0, 0.0, 0.0) } else { v0[i] }).collect();
        let momentum = |v: &[Vec3]| (0..m.n).map(|i| v[i] * m.mass[i]).sum::<Vec3>();
        let mean_x = |v: &[Vec3], up: bool| {
            let s: Vec<f64> = (0..m.n).filter(|&i| upper(i) == up).map(|i| v[i].x).collect();
            s.iter().sum::<f64>() / s.len() as f64
        };
        let mut free = v0.clone();
        repel(&m, &x, &mut free, thickness, 0.0, true, h);
        let mut v = v0.clone();
        assert!(repel(&m, &x, &mut v, thickness, 0.5, true, h) > 0);
        let (up, low) = (mean_x(&v, true), mean_x(&v, false));
        let (up_free, low_free) = (mean_x(&free, true), mean_x(&free, false));
        assert!(
            up < up_free - 1.0 && low > low_free + 0.5,
            "no drag: upper {up} vs {up_free}, lower {low} vs {low_free}"
        );
        assert!(up >= low, "friction never reverses the sliding: upper {up}, lower {low}");
        assert!((momentum(&free) - momentum(&v0)).length() < 1e-12, "momentum kept without friction");
        assert!((momentum(&v) - momentum(&v0)).length() < 1e-12, "momentum kept");
    }

    #[test]
    fn a_flat_sheet_does_not_repel_itself() {
        let (m, x, mut v) = two_sheets(10.0, 5.0);
        assert_eq!(repel(&m, &x, &mut v, 0.25, 0.0, true, 1.0 / 30.0), 0);
    }
}
