//! Watertight ray-triangle intersection (Woop, Benthin & Wald 2013, "Watertight Ray/Triangle Intersection").
//!
//! # Epsilon policy
//! There is none, on purpose. Moller-Trumbore computes the barycentrics of two triangles that share an edge
//! from different products, so a ray through the edge can miss both; padding it with an epsilon instead makes
//! the test neither watertight nor exact. Woop et al. move the ray to the origin and shear it onto +z, then
//! decide inclusion from three 2D edge functions. The edge function of a shared edge is computed from the same
//! two transformed vertices in both triangles, `fl(a*b - c*d)` and `fl(c*d - a*b)`, which are exact negatives,
//! so a ray crossing the surface at a shared edge or vertex hits at least one triangle around it: a ray from
//! inside a closed mesh always hits it (tests aim rays exactly at vertices and edges to check this). A ray
//! exactly on an edge hits *both* triangles (the edge function is zero in each), so the per-face B.7.6 counts
//! count both faces of an exactly-hit edge. The test is two-sided. Hits are accepted for `t` in the closed
//! range `[t_min, t_max]` with no tolerance; callers that must ignore a start face use a triangle filter or a
//! positive `t_min` (SPEC B.10 uses 1e-5).
//!
//! The paper falls back to double precision when an edge function is exactly zero in single precision; we
//! already compute in double, so the zero case is accepted as a touch.

use crate::math::Vec3;
use crate::ray::Ray;

/// A ray-triangle intersection without a triangle id.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleHit {
    pub t: f64,
    /// Weights of corners 0, 1, 2.
    pub barycentric: [f64; 3],
}

/// Intersects one triangle; `None` for an invalid ray ([`Ray::is_valid`]), a miss, a degenerate triangle
/// seen edge-on, or a hit outside `[t_min, t_max]`.
pub fn ray_triangle(ray: &Ray, a: Vec3, b: Vec3, c: Vec3) -> Option<TriangleHit> {
    if !ray.is_valid() {
        return None;
    }
    WatertightRay::new(ray).intersect(a, b, c, ray.t_min, ray.t_max)
}

/// The per-ray part of the test: the axis permutation and shear, computed once per query.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WatertightRay {
    origin: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f64,
    sy: f64,
    sz: f64,
}

impl WatertightRay {
    /// `ray` must be valid (finite, non-zero direction).
    pub(crate) fn new(ray: &Ray) -> Self {
        let d = ray.dir;
        let ad = d.abs();
        // The dominant axis becomes z; ties take the lower axis so the choice is deterministic.
        let kz = if ad.x >= ad.y && ad.x >= ad.z {
            0
        } else if ad.y >= ad.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        // Keeps the winding of the triangle after the permutation, so the sign of det means the same side.
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Self { origin: ray.origin, kx, ky, kz, sx: d[kx] / d[kz], sy: d[ky] / d[kz], sz: 1.0 / d[kz] }
    }

    /// The hit with `t` in the closed range `[t_min, t_max]`, if any.
    #[inline]
    pub(crate) fn intersect(&self, a: Vec3, b: Vec3, c: Vec3, t_min: f64, t_max: f64) -> Option<TriangleHit> {
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let a = a - self.origin;
        let b = b - self.origin;
        let c = c - self.origin;
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        // Scaled barycentric weights of a, b, c: twice the signed areas of the sub-triangles at the ray.
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        // Zero: the triangle is degenerate or seen exactly edge-on. NaN fails the range test below.
        if det == 0.0 {
            return None;
        }
        let az = self.sz * a[kz];
        let bz = self.sz * b[kz];
        let cz = self.sz * c[kz];
        let t = (u * az + v * bz + w * cz) / det;
        if !(t >= t_min && t <= t_max) {
            return None;
        }
        let inv = 1.0 / det;
        Some(TriangleHit { t, barycentric: [u * inv, v * inv, w * inv] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: Vec3 = Vec3::new(0.0, 0.0, 0.0);
    const B: Vec3 = Vec3::new(1.0, 0.0, 0.0);
    const C: Vec3 = Vec3::new(0.0, 1.0, 0.0);

    #[test]
    fn hits_inside_with_barycentrics_and_both_sides() {
        let up = Ray::new(Vec3::new(0.25, 0.25, -1.0), Vec3::Z);
        let h = ray_triangle(&up, A, B, C).unwrap();
        assert!((h.t - 1.0).abs() < 1e-15);
        let [wa, wb, wc] = h.barycentric;
        assert!((wa - 0.5).abs() < 1e-15 && (wb - 0.25).abs() < 1e-15 && (wc - 0.25).abs() < 1e-15);
        let down = Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z);
        assert!(ray_triangle(&down, A, B, C).is_some(), "the test is two-sided");
    }

    #[test]
    fn misses_outside_behind_and_beyond_t_max() {
        assert!(ray_triangle(&Ray::new(Vec3::new(0.75, 0.75, -1.0), Vec3::Z), A, B, C).is_none());
        assert!(ray_triangle(&Ray::new(Vec3::new(0.25, 0.25, 1.0), Vec3::Z), A, B, C).is_none());
        let seg = Ray::segment(Vec3::new(0.25, 0.25, -1.0), Vec3::new(0.25, 0.25, -0.5));
        assert!(ray_triangle(&seg, A, B, C).is_none());
        // The segment ending exactly on the plane touches it (closed range).
        let touching = Ray::segment(Vec3::new(0.25, 0.25, -1.0), Vec3::new(0.25, 0.25, 0.0));
        assert_eq!(ray_triangle(&touching, A, B, C).unwrap().t, 1.0);
    }

    #[test]
    fn a_ray_through_a_shared_edge_hits_both_triangles() {
        // Quad split along the diagonal B-C; the ray passes exactly through the diagonal's midpoint.
        let d = Vec3::new(1.0, 1.0, 0.0);
        let r = Ray::new(Vec3::new(0.5, 0.5, -3.0), Vec3::new(0.0, 0.0, 1.0));
        assert!(ray_triangle(&r, A, B, C).is_some());
        assert!(ray_triangle(&r, B, d, C).is_some());
    }

    #[test]
    fn degenerate_triangles_and_invalid_rays_do_not_hit() {
        let r = Ray::new(Vec3::new(0.25, 0.0, -1.0), Vec3::Z);
        assert!(ray_triangle(&r, A, B, B).is_none());
        assert!(ray_triangle(&Ray::new(Vec3::ZERO, Vec3::ZERO), A, B, C).is_none());
        assert!(ray_triangle(&Ray::new(Vec3::NAN, Vec3::Z), A, B, C).is_none());
    }
}
