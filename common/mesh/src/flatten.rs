//! Edge flattening: each straight, Bezier or arc edge becomes points at (nearly) equal arc-length
//! spacing; stitched edges share one segment count so their vertices pair one to one.

use gf_pattern::{Panel, PanelId, Spec};

/// Points of an edge at equal arc length, from start to end inclusive.
pub fn edge_points(panel: &Panel, edge: usize, segments: usize) -> Vec<gf_pattern::math::Vec2> {
    panel.edge_shape(edge).points_at_equal_length(segments)
}

/// Arc length of an edge (cm).
pub fn edge_length(panel: &Panel, edge: usize) -> f64 {
    panel.edge_shape(edge).length()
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
            let [a, b] = st.sides;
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

/// Panel ids in dict order (a convenience for callers iterating panels with their ids).
pub fn panel_ids(spec: &Spec) -> impl Iterator<Item = PanelId> {
    (0..spec.panels.len()).map(PanelId)
}
