//! Layout of a pattern drawing in pixel space (SPEC B.6.1, B.6.2), shared by the SVG and PNG writers.

use crate::curve::{Curve, DrawPiece};
use crate::math::{perp, Vec2};
use crate::spec::Spec;

/// Pixels per pattern unit (SPEC B.6.1), computed once from the template: average panel bbox width below 2
/// means metres (300), below 200 cm (3), else 1.
pub fn svg_scale(spec: &Spec) -> f64 {
    let widths: f64 = spec
        .panels
        .iter()
        .map(|p| {
            let (lo, hi) =
                p.vertices.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v.x), hi.max(v.x)));
            hi - lo
        })
        .sum();
    let avg = widths / spec.panels.len() as f64;
    if avg < 2.0 {
        300.0
    } else if avg < 200.0 {
        3.0
    } else {
        1.0
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum PathCmd {
    Move(Vec2),
    Line(Vec2),
    Quad(Vec2, Vec2),
    Cubic(Vec2, Vec2, Vec2),
}

/// Text anchored at its baseline start, as SVG `<text x y>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub text: String,
    pub at: Vec2,
    pub rgb: [u8; 3],
    pub size_px: u32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct PanelDrawing {
    pub path: Vec<PathCmd>,
    pub labels: Vec<Label>,
}

/// A laid-out drawing: canvas size and panels in pixel coordinates (y down).
#[derive(Debug, Clone, PartialEq)]
pub struct Drawing {
    pub width: f64,
    pub height: f64,
    pub panels: Vec<PanelDrawing>,
}

pub const PANEL_FILL: [u8; 3] = [255, 217, 194];
pub const NAME_RGB: [u8; 3] = [9, 33, 173];
pub const VERTEX_ID_RGB: [u8; 3] = [245, 96, 66];
pub const EDGE_ID_RGB: [u8; 3] = [50, 179, 101];
const MARGIN: f64 = 60.0;

fn unit_or_zero(v: Vec2) -> Vec2 {
    let l = v.length();
    if l > 0.0 {
        v / l
    } else {
        Vec2::ZERO
    }
}

impl Drawing {
    /// Lay out `spec` at `scale` px per cm; `with_ids` adds vertex and edge ids (template copies).
    pub fn new(spec: &Spec, scale: f64, with_ids: bool) -> Drawing {
        let mut panels = Vec::with_capacity(spec.panels.len());
        let mut right = 0.0f64;
        let mut height = 0.0f64;
        for &pid in &spec.panel_order {
            let p = spec.panel(pid);
            let (min_x, max_y) =
                p.vertices.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v.x), b.max(v.y)));
            let offset = Vec2::new(right + MARGIN, MARGIN);
            let px: Vec<Vec2> =
                p.vertices.iter().map(|v| Vec2::new(v.x - min_x, max_y - v.y) * scale + offset).collect();
            let to_px = |v: Vec2| Vec2::new(v.x - min_x, max_y - v.y) * scale + offset;
            let mut path = vec![PathCmd::Move(px[p.edges[0].start])];
            for (ei, e) in p.edges.iter().enumerate() {
                let (s, t) = (px[e.start], px[e.end]);
                // Bezier control points from the pixel chord: y is flipped, so the left offset flips sign.
                let d = t - s;
                let control = |c: Vec2| s + d * c.x - perp(d) * c.y;
                match e.curvature {
                    None => path.push(PathCmd::Line(t)),
                    Some(Curve::Quadratic(c)) => path.push(PathCmd::Quad(control(c), t)),
                    Some(Curve::Cubic([a, b])) => path.push(PathCmd::Cubic(control(a), control(b), t)),
                    Some(Curve::Circle { .. }) => {
                        let pieces = p.edge_shape(ei).drawing_pieces();
                        let last = pieces.len() - 1;
                        for (k, piece) in pieces.into_iter().enumerate() {
                            // The arc ends at the vertex's own pixel position, bit for bit.
                            let at = |v: Vec2| if k == last { t } else { to_px(v) };
                            path.push(match piece {
                                DrawPiece::Line(e) => PathCmd::Line(at(e)),
                                DrawPiece::Quad(c, e) => PathCmd::Quad(to_px(c), at(e)),
                                DrawPiece::Cubic(c1, c2, e) => PathCmd::Cubic(to_px(c1), to_px(c2), at(e)),
                            });
                        }
                    }
                }
            }
            let centre = px.iter().fold(Vec2::ZERO, |a, &v| a + v) / px.len() as f64;
            let name_at = centre + Vec2::new(-25.0, 3.0);
            let mut labels = vec![Label { text: p.name.clone(), at: name_at, rgb: NAME_RGB, size_px: 25 }];
            if with_ids {
                for (i, &v) in px.iter().enumerate() {
                    let at = v + unit_or_zero(v - centre) * 5.0 + Vec2::new(-5.0, 5.0);
                    labels.push(Label { text: i.to_string(), at, rgb: VERTEX_ID_RGB, size_px: 25 });
                }
                for (i, e) in p.edges.iter().enumerate() {
                    let mid = (px[e.start] + px[e.end]) * 0.5;
                    let at = mid + unit_or_zero(mid - centre) * 5.0 + Vec2::new(-5.0, 5.0);
                    labels.push(Label { text: i.to_string(), at, rgb: EDGE_ID_RGB, size_px: 20 });
                }
            }
            let max_vx = px.iter().fold(f64::NEG_INFINITY, |a, v| a.max(v.x));
            let name_right = name_at.x + 10.0 * p.name.chars().count() as f64;
            right = max_vx.max(name_right);
            height = height.max(px.iter().fold(f64::NEG_INFINITY, |a, v| a.max(v.y)));
            panels.push(PanelDrawing { path, labels });
        }
        Drawing { width: right + MARGIN, height: height + MARGIN, panels }
    }
}
