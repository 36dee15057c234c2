//! 2D self-intersection test of panel outlines (SPEC B.5): strict segment-pair test within each panel, on the
//! true curve geometry (default) or on the control polygon (the original rule).

use crate::curve::EdgeShape;
use crate::math::Vec2;
use crate::spec::{Panel, PanelId, Spec};

/// Which outline the test looks at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntersectionTest {
    /// Each curved edge flattened into `CURVE_SEGMENTS` chords of equal parameter steps.
    #[default]
    Curve,
    /// A Bezier edge as its control polygon ([S, C], [C, E] for a quadratic: the 2021 rule, which reports false
    /// hits); arcs as their true curve.
    ControlPolygon,
}

/// Chords per curved edge in the `Curve` test: the deviation from the true curve is below 1/(8 * 24^2) of the
/// control offset, far below any real overlap.
pub const CURVE_SEGMENTS: usize = 24;

/// The outline of a panel as a closed polyline, in loop order.
pub fn outline(panel: &Panel, test: IntersectionTest, out: &mut Vec<Vec2>) {
    out.clear();
    for ei in 0..panel.edges.len() {
        let shape = panel.edge_shape(ei);
        out.push(shape.start());
        match (test, shape) {
            (_, EdgeShape::Line { .. }) => {}
            (IntersectionTest::ControlPolygon, EdgeShape::Quad { c, .. }) => out.push(c),
            (IntersectionTest::ControlPolygon, EdgeShape::Cubic { c1, c2, .. }) => out.extend([c1, c2]),
            // An arc has no control polygon: both rules test its true curve.
            _ => shape.interior_points(CURVE_SEGMENTS, out),
        }
    }
}

#[inline]
fn ccw(s: Vec2, e: Vec2, p: Vec2) -> f64 {
    (e.x - s.x) * (p.y - s.y) - (p.x - s.x) * (e.y - s.y)
}

/// Strict crossing test: touching, shared end points and collinear overlaps do not count.
#[inline]
pub fn segments_cross(a0: Vec2, a1: Vec2, b0: Vec2, b1: Vec2) -> bool {
    ccw(a0, a1, b0) * ccw(a0, a1, b1) < 0.0 && ccw(b0, b1, a0) * ccw(b0, b1, a1) < 0.0
}

/// Whether any two segments of the closed polyline cross (every pair, adjacent ones included).
pub fn polyline_self_intersects(pts: &[Vec2]) -> bool {
    let n = pts.len();
    // Segment bounding boxes first: most pairs are rejected without the orientation products.
    let seg = |i: usize| (pts[i], pts[(i + 1) % n]);
    let boxes: Vec<(Vec2, Vec2)> = (0..n)
        .map(|i| {
            let (a, b) = seg(i);
            (a.min(b), a.max(b))
        })
        .collect();
    for i in 0..n {
        let (a0, a1) = seg(i);
        let (amin, amax) = boxes[i];
        for (j, &(bmin, bmax)) in boxes.iter().enumerate().skip(i + 1) {
            if bmin.x > amax.x || bmax.x < amin.x || bmin.y > amax.y || bmax.y < amin.y {
                continue;
            }
            let (b0, b1) = seg(j);
            if segments_cross(a0, a1, b0, b1) {
                return true;
            }
        }
    }
    false
}

/// The first panel (in dict order) whose outline crosses itself.
pub fn first_self_intersecting_panel(spec: &Spec, test: IntersectionTest) -> Option<PanelId> {
    let mut buf = Vec::new();
    spec.panels.iter().enumerate().find_map(|(i, p)| {
        outline(p, test, &mut buf);
        polyline_self_intersects(&buf).then_some(PanelId(i))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strict_rules() {
        let p = |x, y| Vec2::new(x, y);
        assert!(segments_cross(p(0., 0.), p(2., 2.), p(0., 2.), p(2., 0.)));
        assert!(!segments_cross(p(0., 0.), p(1., 1.), p(1., 1.), p(2., 0.)), "shared end point");
        assert!(!segments_cross(p(0., 0.), p(2., 0.), p(1., 0.), p(3., 0.)), "collinear overlap");
        assert!(!segments_cross(p(0., 0.), p(2., 0.), p(1., 0.), p(1., 1.)), "touching");
        let bowtie = [p(0., 0.), p(2., 2.), p(2., 0.), p(0., 2.)];
        assert!(polyline_self_intersects(&bowtie));
        let square = [p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.)];
        assert!(!polyline_self_intersects(&square));
    }
}
