//! Closest points of two segments.
//!
//! Ericson, "Real-Time Collision Detection" (2005), section 5.1.9: minimise the squared distance over the
//! two segment parameters, clamping one and recomputing the other; degenerate (point-like) and parallel
//! segments take the nearest endpoint, so no division by zero is ever made.

use crate::math::Vec3;

/// The closest points of two segments: `s` along the first (0 at its start), `t` along the second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentPoints {
    pub s: f64,
    pub t: f64,
    pub on_first: Vec3,
    pub on_second: Vec3,
}

/// The closest points of segments `p0 p1` and `q0 q1`.
pub fn closest_points_on_segments(p0: Vec3, p1: Vec3, q0: Vec3, q1: Vec3) -> SegmentPoints {
    const EPS: f64 = 1e-18;
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            // Parallel segments: any s works; take the start of the first.
            let s = if denom > EPS * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    SegmentPoints { s, t, on_first: p0 + d1 * s, on_second: q0 + d2 * t }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance found is the least over a fine grid of both parameters (and never more than 1e-9 above).
    fn check(p0: Vec3, p1: Vec3, q0: Vec3, q1: Vec3) {
        let c = closest_points_on_segments(p0, p1, q0, q1);
        assert!((0.0..=1.0).contains(&c.s) && (0.0..=1.0).contains(&c.t), "{c:?}");
        assert!((c.on_first - (p0 + (p1 - p0) * c.s)).length() < 1e-12);
        assert!((c.on_second - (q0 + (q1 - q0) * c.t)).length() < 1e-12);
        let d = (c.on_first - c.on_second).length();
        let n = 200;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=n {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                best = best.min((p0 + (p1 - p0) * s - (q0 + (q1 - q0) * t)).length());
            }
        }
        assert!(d <= best + 1e-9, "found {d}, grid {best} for {p0:?} {p1:?} / {q0:?} {q1:?}");
    }

    #[test]
    fn crossing_skew_segments_meet_at_their_common_perpendicular() {
        let c = closest_points_on_segments(
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.5, -1.0, 0.3),
            Vec3::new(0.5, 1.0, 0.3),
        );
        assert!((c.s - 0.75).abs() < 1e-12 && (c.t - 0.5).abs() < 1e-12, "{c:?}");
        assert!(((c.on_first - c.on_second).length() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn clamped_parallel_and_degenerate_segments_match_a_brute_force_search() {
        let v = Vec3::new;
        let cases = [
            // Skew, with the perpendicular outside one or both segments.
            (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(2.0, -1.0, 0.5), v(2.0, 1.0, 0.5)),
            (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(-1.0, 2.0, 0.5), v(-2.0, 3.0, 0.1)),
            // Parallel, overlapping and not.
            (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.5, 0.2, 0.0), v(1.5, 0.2, 0.0)),
            (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(1.5, 0.2, 0.0), v(3.0, 0.2, 0.0)),
            (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(-2.0, 0.2, 0.0), v(-1.0, 0.2, 0.0)),
            // Collinear.
            (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(3.0, 0.0, 0.0)),
            // Degenerate: a point against a segment, a point against a point.
            (v(0.3, 0.3, 0.3), v(0.3, 0.3, 0.3), v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0)),
            (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.3, 0.3, 0.3), v(0.3, 0.3, 0.3)),
            (v(0.1, 0.2, 0.3), v(0.1, 0.2, 0.3), v(1.0, 1.0, 1.0), v(1.0, 1.0, 1.0)),
        ];
        for (p0, p1, q0, q1) in cases {
            check(p0, p1, q0, q1);
            check(q0, q1, p0, p1);
            check(p1, p0, q1, q0);
        }
    }
}
