//! Axis-aligned bounding boxes: the bounding volume of the BVH and the source of spatial hash cells.

use crate::math::{pad_down, pad_up, Vec3};
use crate::ray::Ray;

/// A closed axis-aligned box `[min, max]`; the box with `min > max` on any axis is empty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The empty box: `min = +inf`, `max = -inf`, so growing it by a point gives exactly that point.
    pub const EMPTY: Aabb = Aabb { min: Vec3::INFINITY, max: Vec3::NEG_INFINITY };

    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    pub fn from_point(p: Vec3) -> Self {
        Self { min: p, max: p }
    }

    /// The smallest box holding all `points` (empty for no points).
    pub fn from_points(points: &[Vec3]) -> Self {
        let mut b = Self::EMPTY;
        for &p in points {
            b.grow(p);
        }
        b
    }

    /// The box of a triangle; exact, because min and max round nothing.
    pub fn from_triangle(a: Vec3, b: Vec3, c: Vec3) -> Self {
        Self { min: a.min(b).min(c), max: a.max(b).max(c) }
    }

    /// True when the box holds no point; a NaN bound also makes it empty.
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    /// Enlarges the box to hold `p`.
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// Enlarges the box to hold `other`.
    pub fn merge(&mut self, other: &Aabb) {
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
    }

    /// The smallest box holding both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    /// The box grown by `margin` on every side (a contact thickness, for example).
    pub fn inflated(&self, margin: f64) -> Aabb {
        Aabb { min: self.min - Vec3::splat(margin), max: self.max + Vec3::splat(margin) }
    }

    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Side lengths; zero for an empty box.
    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// Surface area, the quantity the SAH weighs children by; zero for an empty box.
    pub fn surface_area(&self) -> f64 {
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Whether `p` lies in the closed box.
    pub fn contains_point(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Whether `other` lies in the closed box; the empty box lies in every box.
    pub fn contains_aabb(&self, other: &Aabb) -> bool {
        other.is_empty() || (other.min.cmpge(self.min).all() && other.max.cmple(self.max).all())
    }

    /// Whether the two closed boxes share a point.
    pub fn intersects(&self, other: &Aabb) -> bool {
        self.min.cmple(other.max).all() && other.min.cmple(self.max).all()
    }

    /// Squared distance from `p` to the closest point of the box; zero inside.
    pub fn distance_squared(&self, p: Vec3) -> f64 {
        let d = (self.min - p).max(p - self.max).max(Vec3::ZERO);
        d.length_squared()
    }

    /// The parameter interval `[t_enter, t_exit]` of `ray` inside the box, clipped to the ray's `[t_min, t_max]`,
    /// or `None` when they do not meet. Conservative: rounding may report a touch that is not there, never the
    /// reverse (the exit distance is padded as in Ize 2013, "Robust BVH Ray Traversal").
    pub fn ray_interval(&self, ray: &Ray) -> Option<(f64, f64)> {
        if self.is_empty() || !ray.is_valid() {
            return None;
        }
        self.slab_interval(&SlabRay::new(ray), pad_down(ray.t_min), pad_up(ray.t_max))
    }

    /// Slab test against a prepared ray; `t_lo..t_hi` must already be padded by the caller.
    ///
    /// No branch for axis-parallel rays: a zero direction component has `inv_dir = +inf`, so the slab
    /// distances are `-inf`/`+inf` when the origin is inside the slab (no constraint) and both `+inf` or both
    /// `-inf` when outside (a miss). On the slab's boundary one distance is `0 * inf = NaN`; the comparisons
    /// below are ordered so that a NaN never wins a min or a max, i.e. it leaves that side unconstrained.
    #[inline(always)]
    pub(crate) fn slab_interval(&self, ray: &SlabRay, t_lo: f64, t_hi: f64) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (t_lo, t_hi);
        let mut axis = |lo: f64, hi: f64, o: f64, inv: f64| {
            let a = (lo - o) * inv;
            let b = (hi - o) * inv;
            let near = if b < a { b } else { a };
            let far = if a > b { a } else { b };
            if near > t0 {
                t0 = near;
            }
            if far < t1 {
                t1 = far;
            }
        };
        axis(self.min.x, self.max.x, ray.origin.x, ray.inv_dir.x);
        axis(self.min.y, self.max.y, ray.origin.y, ray.inv_dir.y);
        axis(self.min.z, self.max.z, ray.origin.z, ray.inv_dir.z);
        // Ize 2013: padding the exit distance covers the rounding of both. Padding the minimum over the
        // axes equals taking the minimum of padded exits, as the padding is monotonic.
        let t1 = pad_up(t1);
        // `!(t0 <= t1)` would also reject a NaN from overflow; `t0 > t1` keeps it, erring on the side of a visit.
        if t0 > t1 {
            return None;
        }
        Some((t0, t1))
    }
}

/// A ray prepared for many slab tests: the reciprocal direction is computed once per query. Zero components
/// (either sign) become `+inf`, which `Aabb::slab_interval` relies on; a subnormal component also overflows to
/// infinity and is treated as zero, which can only matter for hits at parameters beyond about 1e300.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SlabRay {
    origin: Vec3,
    inv_dir: Vec3,
}

impl SlabRay {
    pub(crate) fn new(ray: &Ray) -> Self {
        let inv = |d: f64| {
            let inv = 1.0 / d;
            if inv.is_finite() {
                inv
            } else {
                f64::INFINITY
            }
        };
        Self { origin: ray.origin, inv_dir: Vec3::new(inv(ray.dir.x), inv(ray.dir.y), inv(ray.dir.z)) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Aabb {
        Aabb::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn empty_box_grows_to_the_point_and_has_no_area() {
        let mut b = Aabb::EMPTY;
        assert!(b.is_empty());
        assert_eq!(b.surface_area(), 0.0);
        b.grow(Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(b, Aabb::from_point(Vec3::new(1.0, 2.0, 3.0)));
        assert!(!b.is_empty());
        assert!(unit().contains_aabb(&Aabb::EMPTY));
    }

    #[test]
    fn union_area_and_containment() {
        let a = unit();
        let b = Aabb::new(Vec3::splat(2.0), Vec3::splat(3.0));
        let u = a.union(&b);
        assert_eq!(u, Aabb::new(Vec3::ZERO, Vec3::splat(3.0)));
        assert_eq!(a.surface_area(), 6.0);
        assert!(u.contains_aabb(&a) && u.contains_aabb(&b));
        assert!(!a.intersects(&b));
        assert!(a.intersects(&Aabb::new(Vec3::ONE, Vec3::splat(2.0))), "touching closed boxes intersect");
        assert_eq!(a.inflated(1.0), Aabb::new(Vec3::splat(-1.0), Vec3::splat(2.0)));
    }

    #[test]
    fn distance_squared_is_zero_inside_and_euclidean_outside() {
        let b = unit();
        assert_eq!(b.distance_squared(Vec3::splat(0.5)), 0.0);
        assert_eq!(b.distance_squared(Vec3::new(2.0, 0.5, 0.5)), 1.0);
        assert_eq!(b.distance_squared(Vec3::new(2.0, 2.0, -1.0)), 3.0);
    }

    #[test]
    fn ray_interval_respects_t_range_and_parallel_rays() {
        let b = unit();
        let r = Ray::new(Vec3::new(-1.0, 0.5, 0.5), Vec3::X);
        let (t0, t1) = b.ray_interval(&r).unwrap();
        assert!((t0 - 1.0).abs() < 1e-12 && (t1 - 2.0).abs() < 1e-12);
        assert!(b.ray_interval(&r.with_t_range(0.0, 0.5)).is_none());
        // Parallel to the x slabs, origin on the face plane y = 1: inside the closed box.
        let on_face = Ray::new(Vec3::new(-1.0, 1.0, 0.5), Vec3::X);
        assert!(b.ray_interval(&on_face).is_some());
        let outside = Ray::new(Vec3::new(-1.0, 1.5, 0.5), Vec3::X);
        assert!(b.ray_interval(&outside).is_none());
        // Pointing away.
        assert!(b.ray_interval(&Ray::new(Vec3::new(-1.0, 0.5, 0.5), -Vec3::X)).is_none());
        assert!(Aabb::EMPTY.ray_interval(&r).is_none());
        assert!(b.ray_interval(&Ray::new(Vec3::NAN, Vec3::X)).is_none());
    }
}
