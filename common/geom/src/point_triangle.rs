//! Exact closest point on a triangle and the feature (vertex, edge or face) it lies on.
//!
//! Ericson, "Real-Time Collision Detection" (2005), section 5.1.5: the point is classified into one of the
//! seven Voronoi regions of the triangle by signs of dot products, and only the region's own feature is
//! projected on. The feature is what signed distance needs: the angle-weighted pseudonormal of that feature
//! gives the sign (Baerentzen & Aanaes 2005). Degenerate triangles (zero area, repeated corners) fall back to
//! the closest of their three edges, so no division by zero is ever made.

use crate::math::Vec3;

/// The feature of a triangle a closest point lies on, by local index.
///
/// Edge `k` joins corners `k` and `(k + 1) % 3`; [`crate::MeshEdges::triangle_edges`] numbers them the same way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TriangleFeature {
    Vertex(u8),
    Edge(u8),
    Face,
}

/// The closest point of one triangle to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrianglePoint {
    pub point: Vec3,
    /// Weights of corners 0, 1, 2; they sum to 1.
    pub barycentric: [f64; 3],
    pub feature: TriangleFeature,
}

/// The point of triangle `abc` closest to `p`.
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> TrianglePoint {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return vertex(a, 0);
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return vertex(b, 1);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let den = d1 - d3;
        if den > 0.0 {
            let v = d1 / den;
            return TrianglePoint {
                point: a + ab * v,
                barycentric: [1.0 - v, v, 0.0],
                feature: TriangleFeature::Edge(0),
            };
        }
        return degenerate(p, a, b, c);
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return vertex(c, 2);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let den = d2 - d6;
        if den > 0.0 {
            let w = d2 / den;
            return TrianglePoint {
                point: a + ac * w,
                barycentric: [1.0 - w, 0.0, w],
                feature: TriangleFeature::Edge(2),
            };
        }
        return degenerate(p, a, b, c);
    }
    let va = d3 * d6 - d5 * d4;
    let d43 = d4 - d3;
    let d56 = d5 - d6;
    if va <= 0.0 && d43 >= 0.0 && d56 >= 0.0 {
        let den = d43 + d56;
        if den > 0.0 {
            let w = d43 / den;
            return TrianglePoint {
                point: b + (c - b) * w,
                barycentric: [0.0, 1.0 - w, w],
                feature: TriangleFeature::Edge(1),
            };
        }
        return degenerate(p, a, b, c);
    }
    let den = va + vb + vc;
    // In the face region all three are positive for a proper triangle; anything else (zero, NaN from
    // overflow) is a triangle too thin to have a face region.
    if !(den > 0.0 && den.is_finite()) {
        return degenerate(p, a, b, c);
    }
    let v = vb / den;
    let w = vc / den;
    TrianglePoint { point: a + ab * v + ac * w, barycentric: [1.0 - v - w, v, w], feature: TriangleFeature::Face }
}

fn vertex(p: Vec3, k: u8) -> TrianglePoint {
    let mut barycentric = [0.0; 3];
    barycentric[k as usize] = 1.0;
    TrianglePoint { point: p, barycentric, feature: TriangleFeature::Vertex(k) }
}

/// Closest point over the three edges, for triangles without a usable face region.
fn degenerate(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> TrianglePoint {
    let corners = [a, b, c];
    let mut best: Option<(f64, TrianglePoint)> = None;
    for k in 0..3u8 {
        let (i, j) = (k as usize, (k as usize + 1) % 3);
        let (s, q) = closest_on_segment(p, corners[i], corners[j]);
        let mut barycentric = [0.0; 3];
        barycentric[i] = 1.0 - s;
        barycentric[j] += s;
        let feature = if s <= 0.0 {
            TriangleFeature::Vertex(i as u8)
        } else if s >= 1.0 {
            TriangleFeature::Vertex(j as u8)
        } else {
            TriangleFeature::Edge(k)
        };
        let d2 = (p - q).length_squared();
        let better = match &best {
            None => true,
            Some((bd, _)) => d2 < *bd,
        };
        if better {
            best = Some((d2, TrianglePoint { point: q, barycentric, feature }));
        }
    }
    // Three candidates always exist; a NaN distance (overflow) keeps the first one.
    best.map_or_else(|| vertex(a, 0), |(_, tp)| tp)
}

/// Parameter `s` in `[0, 1]` and point of segment `ab` closest to `p`; a zero-length segment gives `a`.
fn closest_on_segment(p: Vec3, a: Vec3, b: Vec3) -> (f64, Vec3) {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2.is_nan() || len2 <= 0.0 {
        return (0.0, a);
    }
    let s = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    if s.is_nan() {
        return (0.0, a);
    }
    (s, a + ab * s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Dense sampling of the triangle: no sample may be closer than the reported point.
    fn brute_distance(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f64 {
        let n = 120;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let q = a + (b - a) * u + (c - a) * v;
                best = best.min((p - q).length());
            }
        }
        best
    }

    #[test]
    fn matches_dense_sampling_and_barycentrics_reproduce_the_point() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let mut r = || Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            let (a, b, c, p) = (r(), r(), r(), r() * 2.0);
            let tp = closest_point_on_triangle(p, a, b, c);
            let d = (p - tp.point).length();
            assert!(d <= brute_distance(p, a, b, c) + 1e-12);
            // Sampling is at most one grid step from the true closest point.
            assert!(d >= brute_distance(p, a, b, c) - 0.05);
            let [wa, wb, wc] = tp.barycentric;
            assert!((wa + wb + wc - 1.0).abs() < 1e-12);
            assert!((a * wa + b * wb + c * wc - tp.point).length() < 1e-12);
        }
    }

    #[test]
    fn classifies_the_seven_regions() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let f = |p: Vec3| closest_point_on_triangle(p, a, b, c).feature;
        assert_eq!(f(Vec3::new(-1.0, -1.0, 0.3)), TriangleFeature::Vertex(0));
        assert_eq!(f(Vec3::new(2.0, -0.5, 0.0)), TriangleFeature::Vertex(1));
        assert_eq!(f(Vec3::new(-0.5, 2.0, 0.0)), TriangleFeature::Vertex(2));
        assert_eq!(f(Vec3::new(0.5, -1.0, 1.0)), TriangleFeature::Edge(0));
        assert_eq!(f(Vec3::new(1.0, 1.0, -1.0)), TriangleFeature::Edge(1));
        assert_eq!(f(Vec3::new(-1.0, 0.5, 0.0)), TriangleFeature::Edge(2));
        assert_eq!(f(Vec3::new(0.2, 0.2, 5.0)), TriangleFeature::Face);
    }

    #[test]
    fn degenerate_triangles_give_finite_points() {
        let p = Vec3::new(0.3, 1.0, 0.0);
        let tp = closest_point_on_triangle(p, Vec3::ZERO, Vec3::X, Vec3::X * 0.5);
        assert!((tp.point - Vec3::new(0.3, 0.0, 0.0)).length() < 1e-12);
        let tp = closest_point_on_triangle(p, Vec3::ONE, Vec3::ONE, Vec3::ONE);
        assert_eq!(tp.point, Vec3::ONE);
        assert!(matches!(tp.feature, TriangleFeature::Vertex(_)));
    }
}
