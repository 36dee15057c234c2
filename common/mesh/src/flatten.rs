//! Edge flattening: each straight or quadratic-Bezier edge becomes points at (nearly) equal arc-length
//! spacing; stitched edges share one segment count so their vertices pair one to one.

use gf_pattern::math::{quad_bezier, Vec2};
use gf_pattern::{Panel, PanelId, Spec};

/// Samples used to tabulate a Bezier's arc length; the error of the table is far below any mesh spacing.
const ARC_TABLE: usize = 256;

/// Points of an edge at parameters chosen for equal arc length, from start to end inclusive.
pub fn edge_points(panel: &Panel, edge: usize, segments: usize) -> Vec<Vec2> {
    let e = &panel.edges[edge];
    let (s, t) = panel.edge_points(e);
    match e.control_point(s, t) {
        None => (0..=segments).map(|k| if k == segments { t } else { s.lerp(t, k as f64 / segments as f64) }).collect(),
        Some(c) => {
            let table = arc_table(s, c, t);
            let total = table[ARC_TABLE];
            (0..=segments)
                .map(|k| {
                    if k == 0 {
                        return s;
                    }
                    if k == segments {
                        return t;
                    }
                    let target = total * k as f64 / segments as f64;
                    let i = table.partition_point(|&l| l < target).clamp(1, ARC_TABLE);
                    let (l0, l1) = (table[i - 1], table[i]);
                    let f = if l1 > l0 { (target - l0) / (l1 - l0) } else { 0.0 };
                    quad_bezier(s, c, t, ((i - 1) as f64 + f) / ARC_TABLE as f64)
                })
                .collect()
        }
    }
}

fn arc_table(s: Vec2, c: Vec2, e: Vec2) -> Vec<f64> {
    let mut out = Vec::with_capacity(ARC_TABLE + 1);
    out.push(0.0);
    let mut prev = s;
    let mut acc = 0.0;
    for k in 1..=ARC_TABLE {
        let p = quad_bezier(s, c, e, k as f64 / ARC_TABLE as f64);
        acc += (p - prev).length();
        out.push(acc);
        prev = p;
    }
    out
}

/// Arc length of an edge (cm).
pub fn edge_length(panel: &Panel, edge: usize) -> f64 {
    let e = &panel.edges[edge];
    let (s, t) = panel.edge_points(e);
    match e.control_point(s, t) {
        None => (t - s).length(),
        Some(c) => arc_table(s, c, t)[ARC_TABLE],
    }
}

/// Segment count of every edge of every panel: ceil(length / spacing), at least 1, equal on both edges of a
/// stitch (the larger of the two; stitches that chain edges share one count).
pub fn segment_counts(spec: &Spec, spacing_cm: f64) -> Vec<Vec<usize>> {
    let mut counts: Vec<Vec<usize>> = spec
        .panels
        .iter()
        .map(|p| (0..p.edges.len()).map(|e| ((edge_length(p, e) / spacing_cm).ceil() as usize).max(1)).collect())
        .collect();
    // Stitches may share edges; iterate to a fixed point (at most one pass per stitch is ever needed).
    for _ in 0..=spec.stitches.len() {
        let mut changed = false;
        for st in &spec.stitches {
            let [a, b] = st.0;
            let m = counts[a.panel.0][a.edge].max(counts[b.panel.0][b.edge]);
            for r in [a, b] {
                if counts[r.panel.0][r.edge] != m {
                    counts[r.panel.0][r.edge] = m;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    counts
}

/// Exact signed area of a panel (straight edges and quadratic Beziers) by Green's theorem: a quadratic with
/// control points P0, P1, P2 contributes (2 P0xP1 + 2 P1xP2 + P0xP2) / 6.
pub fn exact_area(panel: &Panel) -> f64 {
    let cross = gf_pattern::math::cross2;
    panel
        .edges
        .iter()
        .map(|e| {
            let (s, t) = panel.edge_points(e);
            match e.control_point(s, t) {
                None => cross(s, t) / 2.0,
                Some(c) => (2.0 * cross(s, c) + 2.0 * cross(c, t) + cross(s, t)) / 6.0,
            }
        })
        .sum()
}

/// Panel ids in dict order (a convenience for callers iterating panels with their ids).
pub fn panel_ids(spec: &Spec) -> impl Iterator<Item = PanelId> {
    (0..spec.panels.len()).map(PanelId)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bezier_area_matches_fine_polygon() {
        let (s, c, e) = (Vec2::new(0.0, 0.0), Vec2::new(3.0, 4.0), Vec2::new(6.0, 0.0));
        let n = 20_000;
        let pts: Vec<Vec2> = (0..=n).map(|k| quad_bezier(s, c, e, k as f64 / n as f64)).collect();
        let poly: f64 = pts.windows(2).map(|w| gf_pattern::math::cross2(w[0], w[1])).sum::<f64>() / 2.0;
        let exact = (2.0 * gf_pattern::math::cross2(s, c)
            + 2.0 * gf_pattern::math::cross2(c, e)
            + gf_pattern::math::cross2(s, e))
            / 6.0;
        assert!((poly - exact).abs() < 1e-6, "{poly} vs {exact}");
    }
}
