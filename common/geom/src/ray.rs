//! Rays and segments as the queries take them, and the hit record they return.

use crate::math::Vec3;

/// The points `origin + t * dir` for `t` in the closed range `[t_min, t_max]`.
///
/// A segment from `a` to `b` is the ray with `dir = b - a` and `t` in `[0, 1]` ([`Ray::segment`]); this is how
/// Maya's `allIntersections` is called in SPEC B.7.6 and B.10 (parameter limited to 1, one direction only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    /// Need not be unit length; `t` is measured in multiples of it.
    pub dir: Vec3,
    pub t_min: f64,
    pub t_max: f64,
}

impl Ray {
    /// A half-line: `t` in `[0, inf)`.
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Self { origin, dir, t_min: 0.0, t_max: f64::INFINITY }
    }

    /// The segment from `a` to `b`: `dir = b - a`, `t` in `[0, 1]`. A zero-length segment hits nothing.
    pub fn segment(a: Vec3, b: Vec3) -> Self {
        Self { origin: a, dir: b - a, t_min: 0.0, t_max: 1.0 }
    }

    /// The same line with another parameter range, for example `(1e-5, 1.0)` to skip the face a scan ray
    /// starts on (SPEC B.10).
    pub fn with_t_range(self, t_min: f64, t_max: f64) -> Self {
        Self { t_min, t_max, ..self }
    }

    pub fn at(&self, t: f64) -> Vec3 {
        self.origin + self.dir * t
    }

    /// Queries answer "no hit" for rays that fail this: a non-finite origin or direction, a zero direction, a
    /// NaN bound or an empty range.
    pub fn is_valid(&self) -> bool {
        self.origin.is_finite()
            && self.dir.is_finite()
            && self.dir != Vec3::ZERO
            && !self.t_min.is_nan()
            && !self.t_max.is_nan()
            && self.t_min <= self.t_max
    }
}

/// Where a ray meets a triangle of a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Index into the mesh's triangle list (the original order, not the BVH's).
    pub triangle: u32,
    /// Ray parameter of the hit point.
    pub t: f64,
    /// Weights of the triangle's corners 0, 1, 2 at the hit point; they sum to 1.
    pub barycentric: [f64; 3],
}

impl RayHit {
    /// The hit point on `ray`.
    pub fn point(&self, ray: &Ray) -> Vec3 {
        ray.at(self.t)
    }

    /// Order of closest-hit queries: smaller `t` first, then smaller triangle id, so that a ray through a
    /// shared edge reports the same triangle whatever the tree looks like.
    pub(crate) fn precedes(&self, other: &RayHit) -> bool {
        self.t < other.t || (self.t == other.t && self.triangle < other.triangle)
    }
}
