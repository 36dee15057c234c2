//! What the solver needs from a collider (the body): the closest surface point within a distance, signed
//! (positive outside), with the outward normal there. Implemented over the BVH by the caller; simple
//! analytic colliders serve the tests.

use crate::math::Vec3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proximity {
    /// Signed distance (cm): positive outside the body, negative inside.
    pub distance: f64,
    /// Outward unit normal of the surface at the closest point.
    pub normal: Vec3,
}

pub trait Collider: Sync {
    /// The surface near `p`, if it is closer than `max_distance` (or `p` is inside).
    fn proximity(&self, p: Vec3, max_distance: f64) -> Option<Proximity>;

    /// [`Collider::proximity`] as if the body had no arms (for cloth that passes through them, see
    /// [`crate::model::Model::ignores_arms`]). Colliders without arms answer as `proximity`.
    fn proximity_without_arms(&self, p: Vec3, max_distance: f64) -> Option<Proximity> {
        self.proximity(p, max_distance)
    }

    /// [`Collider::proximity_without_arms`] or [`Collider::proximity`].
    fn proximity_where(&self, without_arms: bool, p: Vec3, max_distance: f64) -> Option<Proximity> {
        if without_arms {
            self.proximity_without_arms(p, max_distance)
        } else {
            self.proximity(p, max_distance)
        }
    }

    /// The proximity that node `i` of `m` sees: with or without the arms.
    fn proximity_of(&self, m: &crate::model::Model, i: usize, p: Vec3, max_distance: f64) -> Option<Proximity> {
        self.proximity_where(m.ignores_arms[i], p, max_distance)
    }

    /// Whether corner `c` (an index into [`Collider::corners`]) lies on an arm.
    fn corner_on_arm(&self, _c: usize) -> bool {
        false
    }

    /// Corners of a faceted surface with their outward normals: points that can poke through the cloth
    /// between its nodes. Smooth analytic colliders have none.
    fn corners(&self) -> &[(Vec3, Vec3)] {
        &[]
    }

    /// Edges of the faceted surface between corners (indices into [`Collider::corners`]).
    fn corner_edges(&self) -> &[[u32; 2]] {
        &[]
    }

    /// The height of a floor (the half-space below it solid), if the collider has one.
    fn floor(&self) -> Option<f64> {
        None
    }
}

/// No collider at all.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoCollider;

impl Collider for NoCollider {
    fn proximity(&self, _: Vec3, _: f64) -> Option<Proximity> {
        None
    }
}

/// The half-space y >= height (a floor), for tests.
#[derive(Debug, Clone, Copy)]
pub struct Floor {
    pub height: f64,
}

impl Collider for Floor {
    fn proximity(&self, p: Vec3, max_distance: f64) -> Option<Proximity> {
        let d = p.y - self.height;
        (d < max_distance).then_some(Proximity { distance: d, normal: Vec3::Y })
    }

    fn floor(&self) -> Option<f64> {
        Some(self.height)
    }
}

/// A solid sphere, for tests.
#[derive(Debug, Clone, Copy)]
pub struct Sphere {
    pub centre: Vec3,
    pub radius: f64,
}

impl Collider for Sphere {
    fn proximity(&self, p: Vec3, max_distance: f64) -> Option<Proximity> {
        let r = p - self.centre;
        let len = r.length();
        let d = len - self.radius;
        (d < max_distance).then(|| Proximity { distance: d, normal: if len > 0.0 { r / len } else { Vec3::Y } })
    }
}
