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
use gf_geom::{closest_point_on_triangle, Aabb, SpatialHash};
use rayon::prelude::*;

/// Sweeps over the pairs: a node between several layers needs a few to settle its impulses.
const SWEEPS: usize = 4;

/// One close pair: node, triangle, barycentric weights on it, unit normal (triangle point to node), and the
/// separation speed wanted.
struct Repulsion {
    node: u32,
    tri: u32,
    w: [f64; 3],
    n: Vec3,
    target: f64,
    /// Closer than the thickness (else only approaching).
    close: bool,
}

/// Largest motion per step (cm) that the search for approaching pairs covers: faster nodes may still pass
/// through (the sewing speed clamp keeps them well under it).
const MAX_LOOKAHEAD_CM: f64 = 1.5;

/// Changes `v` so that node-triangle pairs closer than `thickness` stop approaching and separate gently,
/// and pairs farther apart approach no closer than `thickness` during the step (the step's motion is
/// looked ahead, so layers moving faster than the thickness per step do not pass through each other);
/// `x` are the positions at the start of the step, `h` the time step. Each impulse also slows the pair's
/// relative sliding by Coulomb friction with coefficient `friction`. Returns the number of close pairs.
pub fn repel(m: &Model, x: &[Vec3], v: &mut [Vec3], thickness: f64, friction: f64, h: f64) -> usize {
    if thickness <= 0.0 || m.tris.is_empty() {
        return 0;
    }
    // Each node's motion this step (capped) and the boxes swept by triangles and nodes: the broad phase.
    let step: Vec<Vec3> = v.iter().map(|v| (*v * h).clamp_length_max(MAX_LOOKAHEAD_CM)).collect();
    let motion: Vec<f64> = step.iter().map(|d| d.length()).collect();
    let boxes: Vec<Aabb> = m
        .tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| k as usize);
            Aabb::from_triangle(x[a], x[b], x[c])
                .union(&Aabb::from_triangle(x[a] + step[a], x[b] + step[b], x[c] + step[c]))
                .inflated(thickness)
        })
        .collect();
    // Cells about the size of a triangle (the mean length of each triangle's first edge).
    let mean_edge =
        m.tris.iter().map(|t| (x[t[0] as usize] - x[t[1] as usize]).length()).sum::<f64>() / m.tris.len() as f64;
    let Ok(hash) = SpatialHash::from_aabbs(mean_edge.max(thickness), &boxes) else { return 0 };
    let found: Vec<Vec<Repulsion>> = (0..m.n as u32)
        .into_par_iter()
        .map_init(Vec::new, |cand, i| {
            let p = x[i as usize];
            let swept = Aabb::from_point(p).union(&Aabb::from_point(p + step[i as usize]));
            hash.query(&swept, cand);
            let mut out = Vec::new();
            let mi = motion[i as usize];
            for &t in cand.iter() {
                let tri = m.tris[t as usize];
                // Triangles touching the node or its neighbours are its own surface, folded or not; those at
                // its sewing partner are the seam closing.
                let ring = &m.self_exclude[i as usize];
                if tri.iter().any(|k| ring.binary_search(k).is_ok()) {
                    continue;
                }
                let [a, b, c] = tri.map(|k| x[k as usize]);
                let q = closest_point_on_triangle(p, a, b, c);
                let d = (p - q.point).length();
                let reach = thickness + mi + tri.iter().map(|&k| motion[k as usize]).fold(0.0, f64::max);
                if d >= reach || d <= 1e-12 {
                    continue;
                }
                let n = (p - q.point) / d;
                // Inside the thickness: separate at a tenth of the missing distance per step; outside: approach
                // at most down to the thickness.
                let target = if d < thickness { 0.1 * (thickness - d) / h } else { -(d - thickness) / h };
                out.push(Repulsion { node: i, tri: t, w: q.barycentric, n, target, close: d < thickness });
            }
            out
        })
        .collect();
    let pairs: Vec<Repulsion> = found.into_iter().flatten().collect();
    let inv_m = |k: u32| 1.0 / m.mass[k as usize];
    // Gauss-Seidel over the pairs in their (deterministic) order: each impulse resolves its pair given the
    // velocities so far, so a node between several layers is not flung, and every impulse is equal and
    // opposite, so the cloth's momentum is kept.
    for _ in 0..SWEEPS {
        let mut active = false;
        for r in &pairs {
            let tri = m.tris[r.tri as usize];
            let vq = v[tri[0] as usize] * r.w[0] + v[tri[1] as usize] * r.w[1] + v[tri[2] as usize] * r.w[2];
            let vn = (v[r.node as usize] - vq).dot(r.n);
            if vn >= r.target {
                continue;
            }
            active = true;
            let denom = inv_m(r.node) + (0..3).map(|k| r.w[k] * r.w[k] * inv_m(tri[k])).sum::<f64>();
            let j = (r.target - vn) / denom;
            // Friction (Bridson et al. 2002): the relative tangential velocity drops by at most mu times the
            // normal velocity change, never reversing.
            let vrel = v[r.node as usize] - vq;
            let vt = vrel - r.n * vrel.dot(r.n);
            let st = vt.length();
            let drag = if st > 1e-12 { vt * ((friction * (r.target - vn)).min(st) / denom / st) } else { Vec3::ZERO };
            let imp = r.n * j - drag;
            v[r.node as usize] += imp * inv_m(r.node);
            for k in 0..3 {
                v[tri[k] as usize] -= imp * (r.w[k] * inv_m(tri[k]));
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

    #[test]
    fn approaching_layers_stop_and_separate() {
        let (h, thickness) = (1.0 / 30.0, 0.25);
        let (m, x, mut v) = two_sheets(0.1, 30.0);
        assert!(repel(&m, &x, &mut v, thickness, 0.0, h) > 0);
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
        assert_eq!(repel(&m, &x, &mut v, thickness, 0.0, h), 0, "no pair is closer than the thickness yet");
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
        assert_eq!(repel(&m, &x, &mut v, thickness, 0.0, h), 0);
        assert_eq!(v, before);
        // Close but already separating fast enough: pairs are found, velocities kept.
        let (m, x, mut v) = two_sheets(0.1, -30.0);
        let before = v.clone();
        assert!(repel(&m, &x, &mut v, thickness, 0.0, h) > 0);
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
        repel(&m, &x, &mut free, thickness, 0.0, h);
        let mut v = v0.clone();
        assert!(repel(&m, &x, &mut v, thickness, 0.5, h) > 0);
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
        assert_eq!(repel(&m, &x, &mut v, 0.25, 0.0, 1.0 / 30.0), 0);
    }
}
