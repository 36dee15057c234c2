//! Edge shapes: the curvature kinds of the 2021 format (one quadratic control point) and of GarmentCode
//! (quadratic, cubic, circular arc; GARMENTCODE.md 2.1-2.4), and their evaluation in a panel's 2D frame:
//! points, arc length, resampling at equal arc length, polylines and the Green's-theorem area term.

use crate::math::{cross2, perp, Vec2};
use std::f64::consts::{FRAC_PI_2, TAU};

/// The curvature of an edge, in the edge-relative frame: a point (u, v) is `start + u d + v perp(d)` with
/// d = end - start and perp(x, y) = (-y, x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curve {
    /// A quadratic Bezier with one relative control point (the 2021 curvature).
    Quadratic(Vec2),
    /// A cubic Bezier with two relative control points, the first nearer the start.
    Cubic([Vec2; 2]),
    /// A circular arc of `radius` cm (absolute), spanning more than 180 degrees with `large_arc`, bulging to
    /// the right of start -> end (y up) with `right`: the SVG arc with sweep flag = `right`.
    Circle { radius: f64, large_arc: bool, right: bool },
}

impl Curve {
    /// The same curve on the mirrored panel (x -> -x): every relative v negates and an arc bulges the other
    /// way; the point order is kept (a mirror is not a reversal).
    pub fn mirrored(self) -> Curve {
        match self {
            Curve::Quadratic(c) => Curve::Quadratic(Vec2::new(c.x, -c.y)),
            Curve::Cubic([a, b]) => Curve::Cubic([Vec2::new(a.x, -a.y), Vec2::new(b.x, -b.y)]),
            Curve::Circle { radius, large_arc, right } => Curve::Circle { radius, large_arc, right: !right },
        }
    }

    /// Name of the kind as GarmentCode writes it.
    pub fn kind(&self) -> &'static str {
        match self {
            Curve::Quadratic(_) => "quadratic",
            Curve::Cubic(_) => "cubic",
            Curve::Circle { .. } => "circle",
        }
    }
}

/// An edge in absolute panel coordinates, ready to evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EdgeShape {
    Line {
        s: Vec2,
        e: Vec2,
    },
    Quad {
        s: Vec2,
        c: Vec2,
        e: Vec2,
    },
    Cubic {
        s: Vec2,
        c1: Vec2,
        c2: Vec2,
        e: Vec2,
    },
    /// Angle `a0 + t sweep` around `centre` (sweep > 0: counter-clockwise), exact end points kept.
    Arc {
        s: Vec2,
        e: Vec2,
        centre: Vec2,
        radius: f64,
        a0: f64,
        sweep: f64,
    },
}

/// Intervals of the arc-length table of a Bezier; each is integrated by 3-point Gauss-Legendre, exact for the
/// polynomial speed-squared pieces to far below 1e-9 relative on any real edge.
const ARC_TABLE: usize = 256;

/// 3-point Gauss-Legendre nodes on [-1, 1] and their weights (exact for polynomials up to degree 5).
const GAUSS3: [(f64, f64); 3] =
    [(-0.774_596_669_241_483_4, 5.0 / 9.0), (0.0, 8.0 / 9.0), (0.774_596_669_241_483_4, 5.0 / 9.0)];

fn relative(s: Vec2, d: Vec2, c: Vec2) -> Vec2 {
    s + d * c.x + perp(d) * c.y
}

impl EdgeShape {
    /// The edge from `s` to `e` with `curve` (none: straight).
    pub fn new(s: Vec2, e: Vec2, curve: Option<&Curve>) -> EdgeShape {
        let d = e - s;
        match curve {
            None => EdgeShape::Line { s, e },
            Some(Curve::Quadratic(c)) => EdgeShape::Quad { s, c: relative(s, d, *c), e },
            Some(Curve::Cubic([a, b])) => EdgeShape::Cubic { s, c1: relative(s, d, *a), c2: relative(s, d, *b), e },
            Some(&Curve::Circle { radius, large_arc, right }) => {
                let l = d.length();
                // As SVG: a radius too small to reach is scaled up to half the chord.
                let r = radius.abs().max(l / 2.0);
                // A half circle written with a radius a rounding error above half the chord is a half circle.
                let h = if r - l / 2.0 <= 1e-9 * r { 0.0 } else { (r * r - l * l / 4.0).sqrt() };
                let n = if l > 0.0 { perp(d) / l } else { Vec2::ZERO };
                let bulge = if right { -1.0 } else { 1.0 };
                let m = (s + e) * 0.5;
                let centre = if large_arc { m + n * (bulge * h) } else { m - n * (bulge * h) };
                let a0 = (s - centre).y.atan2((s - centre).x);
                let a1 = (e - centre).y.atan2((e - centre).x);
                // Counter-clockwise iff `right` (sweep flag 1 in the y-up frame).
                let sweep = if right { (a1 - a0).rem_euclid(TAU) } else { -(a0 - a1).rem_euclid(TAU) };
                EdgeShape::Arc { s, e, centre, radius: r, a0, sweep }
            }
        }
    }

    pub fn start(&self) -> Vec2 {
        match *self {
            EdgeShape::Line { s, .. }
            | EdgeShape::Quad { s, .. }
            | EdgeShape::Cubic { s, .. }
            | EdgeShape::Arc { s, .. } => s,
        }
    }

    pub fn end(&self) -> Vec2 {
        match *self {
            EdgeShape::Line { e, .. }
            | EdgeShape::Quad { e, .. }
            | EdgeShape::Cubic { e, .. }
            | EdgeShape::Arc { e, .. } => e,
        }
    }

    pub fn is_straight(&self) -> bool {
        matches!(self, EdgeShape::Line { .. })
    }

    /// The point at the curve's own parameter t in [0, 1] (Bezier parameter; angle for an arc); exact at the
    /// end points.
    pub fn point(&self, t: f64) -> Vec2 {
        if t <= 0.0 {
            return self.start();
        }
        if t >= 1.0 {
            return self.end();
        }
        let u = 1.0 - t;
        match *self {
            EdgeShape::Line { s, e } => s.lerp(e, t),
            EdgeShape::Quad { s, c, e } => s * (u * u) + c * (2.0 * u * t) + e * (t * t),
            EdgeShape::Cubic { s, c1, c2, e } => {
                s * (u * u * u) + c1 * (3.0 * u * u * t) + c2 * (3.0 * u * t * t) + e * (t * t * t)
            }
            EdgeShape::Arc { centre, radius, a0, sweep, .. } => {
                let a = a0 + t * sweep;
                centre + Vec2::new(a.cos(), a.sin()) * radius
            }
        }
    }

    /// d point / dt.
    pub fn derivative(&self, t: f64) -> Vec2 {
        let u = 1.0 - t;
        match *self {
            EdgeShape::Line { s, e } => e - s,
            EdgeShape::Quad { s, c, e } => (c - s) * (2.0 * u) + (e - c) * (2.0 * t),
            EdgeShape::Cubic { s, c1, c2, e } => {
                (c1 - s) * (3.0 * u * u) + (c2 - c1) * (6.0 * u * t) + (e - c2) * (3.0 * t * t)
            }
            EdgeShape::Arc { radius, a0, sweep, .. } => {
                let a = a0 + t * sweep;
                Vec2::new(-a.sin(), a.cos()) * (radius * sweep)
            }
        }
    }

    /// Cumulative arc length at t = k / ARC_TABLE (Beziers only).
    fn arc_table(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(ARC_TABLE + 1);
        out.push(0.0);
        let h = 1.0 / ARC_TABLE as f64;
        let mut acc = 0.0;
        for k in 0..ARC_TABLE {
            let mid = (k as f64 + 0.5) * h;
            acc += GAUSS3.iter().map(|&(x, w)| w * self.derivative(mid + x * h / 2.0).length()).sum::<f64>() * h / 2.0;
            out.push(acc);
        }
        out
    }

    /// Arc length (cm).
    pub fn length(&self) -> f64 {
        match *self {
            EdgeShape::Line { s, e } => (e - s).length(),
            EdgeShape::Arc { radius, sweep, .. } => radius * sweep.abs(),
            _ => self.arc_table()[ARC_TABLE],
        }
    }

    /// `segments + 1` points from start to end at equal arc length (end points exact).
    pub fn points_at_equal_length(&self, segments: usize) -> Vec<Vec2> {
        let segments = segments.max(1);
        let param: Box<dyn Fn(f64) -> f64> = match self {
            EdgeShape::Line { .. } | EdgeShape::Arc { .. } => Box::new(|f| f),
            _ => {
                let table = self.arc_table();
                let total = table[ARC_TABLE];
                Box::new(move |f| {
                    let target = total * f;
                    let i = table.partition_point(|&l| l < target).clamp(1, ARC_TABLE);
                    let (l0, l1) = (table[i - 1], table[i]);
                    let g = if l1 > l0 { (target - l0) / (l1 - l0) } else { 0.0 };
                    ((i - 1) as f64 + g) / ARC_TABLE as f64
                })
            }
        };
        (0..=segments)
            .map(|k| match k {
                0 => self.start(),
                k if k == segments => self.end(),
                k => self.point(param(k as f64 / segments as f64)),
            })
            .collect()
    }

    /// Points at equal parameter steps strictly inside the edge (`pieces - 1` of them), for outlines.
    pub fn interior_points(&self, pieces: usize, out: &mut Vec<Vec2>) {
        out.extend((1..pieces).map(|k| self.point(k as f64 / pieces as f64)));
    }

    /// The edge's term of a closed loop's signed area by Green's theorem, 1/2 of the integral of x dy - y dx
    /// (exact: Gauss-Legendre with 3 points integrates a cubic's degree-5 integrand exactly).
    pub fn area_term(&self) -> f64 {
        match *self {
            EdgeShape::Line { s, e } => cross2(s, e) / 2.0,
            EdgeShape::Quad { s, c, e } => (2.0 * cross2(s, c) + 2.0 * cross2(c, e) + cross2(s, e)) / 6.0,
            EdgeShape::Cubic { .. } => {
                GAUSS3
                    .iter()
                    .map(|&(x, w)| {
                        let t = 0.5 + x / 2.0;
                        w * cross2(self.point(t), self.derivative(t))
                    })
                    .sum::<f64>()
                    / 4.0
            }
            EdgeShape::Arc { centre, radius, a0, sweep, .. } => {
                let a1 = a0 + sweep;
                0.5 * (radius * radius * sweep + radius * centre.x * (a1.sin() - a0.sin())
                    - radius * centre.y * (a1.cos() - a0.cos()))
            }
        }
    }

    /// Pieces for drawing: quadratics and cubics as they are, arcs as cubics of at most 90 degrees each
    /// (radial error below 3e-4 of the radius).
    pub fn drawing_pieces(&self) -> Vec<DrawPiece> {
        match *self {
            EdgeShape::Line { e, .. } => vec![DrawPiece::Line(e)],
            EdgeShape::Quad { c, e, .. } => vec![DrawPiece::Quad(c, e)],
            EdgeShape::Cubic { c1, c2, e, .. } => vec![DrawPiece::Cubic(c1, c2, e)],
            EdgeShape::Arc { centre, radius, a0, sweep, .. } => {
                let n = ((sweep.abs() / FRAC_PI_2).ceil() as usize).max(1);
                let da = sweep / n as f64;
                let k = 4.0 / 3.0 * (da / 4.0).tan() * radius;
                (0..n)
                    .map(|i| {
                        let (b0, b1) = (a0 + da * i as f64, a0 + da * (i + 1) as f64);
                        let p0 = centre + Vec2::new(b0.cos(), b0.sin()) * radius;
                        let p1 = if i + 1 == n { self.end() } else { centre + Vec2::new(b1.cos(), b1.sin()) * radius };
                        let c1 = p0 + Vec2::new(-b0.sin(), b0.cos()) * k;
                        let c2 = p1 - Vec2::new(-b1.sin(), b1.cos()) * k;
                        DrawPiece::Cubic(c1, c2, p1)
                    })
                    .collect()
            }
        }
    }
}

/// One drawing command after the current point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DrawPiece {
    Line(Vec2),
    Quad(Vec2, Vec2),
    Cubic(Vec2, Vec2, Vec2),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shapes() -> Vec<EdgeShape> {
        let (s, e) = (Vec2::new(1.0, 2.0), Vec2::new(11.0, 4.0));
        vec![
            EdgeShape::new(s, e, None),
            EdgeShape::new(s, e, Some(&Curve::Quadratic(Vec2::new(0.3, 0.4)))),
            EdgeShape::new(s, e, Some(&Curve::Cubic([Vec2::new(0.5, -0.2), Vec2::new(0.8, -0.35)]))),
            EdgeShape::new(s, e, Some(&Curve::Circle { radius: 7.0, large_arc: false, right: true })),
            EdgeShape::new(s, e, Some(&Curve::Circle { radius: 7.0, large_arc: true, right: false })),
            EdgeShape::new(s, e, Some(&Curve::Circle { radius: 5.0, large_arc: false, right: false })),
        ]
    }

    fn polyline_length(sh: &EdgeShape, n: usize) -> f64 {
        (0..n).map(|k| (sh.point((k + 1) as f64 / n as f64) - sh.point(k as f64 / n as f64)).length()).sum()
    }

    #[test]
    fn lengths_match_fine_polylines() {
        for sh in shapes() {
            let fine = polyline_length(&sh, 200_000);
            assert!((sh.length() - fine).abs() < 1e-7 * fine, "{sh:?}: {} vs {fine}", sh.length());
        }
    }

    #[test]
    fn equal_length_points_are_equally_spaced_on_the_curve() {
        for sh in shapes() {
            let pts = sh.points_at_equal_length(10);
            assert_eq!(pts[0], sh.start());
            assert_eq!(pts[10], sh.end());
            let step = sh.length() / 10.0;
            // Chords of equal arcs are equal to first order; compare each chord with the mean chord.
            let chords: Vec<f64> = pts.windows(2).map(|w| (w[1] - w[0]).length()).collect();
            let mean = chords.iter().sum::<f64>() / 10.0;
            for c in &chords {
                assert!((c - mean).abs() < 0.02 * step, "{sh:?}: chords {chords:?}");
            }
        }
    }

    #[test]
    fn area_terms_match_fine_polygons() {
        for sh in shapes() {
            let n = 100_000;
            let poly: f64 =
                (0..n).map(|k| cross2(sh.point(k as f64 / n as f64), sh.point((k + 1) as f64 / n as f64))).sum::<f64>()
                    / 2.0;
            assert!((sh.area_term() - poly).abs() < 1e-6 * poly.abs().max(1.0), "{sh:?}: {} vs {poly}", sh.area_term());
        }
    }

    #[test]
    fn arcs_follow_the_garmentcode_convention() {
        let (s, e) = (Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0));
        // right = 1: bulges below the chord (to the right of +x, y up), travelling counter-clockwise.
        let right = EdgeShape::new(s, e, Some(&Curve::Circle { radius: 5.0, large_arc: false, right: true }));
        assert!((right.point(0.5) - Vec2::new(5.0, -5.0)).length() < 1e-12);
        let EdgeShape::Arc { sweep, .. } = right else { panic!() };
        assert!(sweep > 0.0);
        let left = EdgeShape::new(s, e, Some(&Curve::Circle { radius: 13.0, large_arc: false, right: false }));
        assert!((left.point(0.5) - Vec2::new(5.0, 1.0)).length() < 1e-12, "{:?}", left.point(0.5));
        let large = EdgeShape::new(s, e, Some(&Curve::Circle { radius: 13.0, large_arc: true, right: false }));
        assert!((large.point(0.5) - Vec2::new(5.0, 25.0)).length() < 1e-12, "{:?}", large.point(0.5));
        assert!((large.length() - 13.0 * (TAU - 2.0 * (5.0f64 / 13.0).asin())).abs() < 1e-12);
    }

    #[test]
    fn mirroring_a_curve_mirrors_its_points() {
        let (s, e) = (Vec2::new(1.0, 2.0), Vec2::new(11.0, 4.0));
        let m = |p: Vec2| Vec2::new(-p.x, p.y);
        for c in [
            Curve::Quadratic(Vec2::new(0.3, 0.4)),
            Curve::Cubic([Vec2::new(0.5, -0.2), Vec2::new(0.8, -0.35)]),
            Curve::Circle { radius: 7.0, large_arc: false, right: true },
            Curve::Circle { radius: 7.0, large_arc: true, right: false },
        ] {
            let a = EdgeShape::new(s, e, Some(&c));
            let b = EdgeShape::new(m(s), m(e), Some(&c.mirrored()));
            for k in 0..=8 {
                let t = k as f64 / 8.0;
                assert!((m(a.point(t)) - b.point(t)).length() < 1e-9, "{c:?} at {t}");
            }
        }
    }

    #[test]
    fn drawing_pieces_stay_on_the_arc() {
        let sh = EdgeShape::new(
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Some(&Curve::Circle { radius: 6.0, large_arc: true, right: true }),
        );
        let EdgeShape::Arc { centre, radius, .. } = sh else { panic!() };
        let mut p0 = sh.start();
        for piece in sh.drawing_pieces() {
            let DrawPiece::Cubic(c1, c2, p1) = piece else { panic!() };
            let cubic = EdgeShape::Cubic { s: p0, c1, c2, e: p1 };
            for k in 0..=16 {
                let d = (cubic.point(k as f64 / 16.0) - centre).length();
                assert!((d - radius).abs() < 3e-4 * radius, "{d} vs {radius}");
            }
            p0 = p1;
        }
        assert_eq!(p0, sh.end());
    }
}
