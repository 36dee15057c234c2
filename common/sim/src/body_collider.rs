//! The body as a collider: signed distance from a BVH with angle-weighted pseudonormals (gf-geom), valid
//! for a watertight, outward-oriented mesh such as our default body or SMPL.

use crate::collider::{Collider, Proximity};
use crate::math::Vec3;
use gf_geom::{Bvh, MeshSdf, Ray};

/// Depth (cm) to which penetrating nodes are searched: deeper than any sewing or drape push-through.
const DEEP_SEARCH_CM: f64 = 8.0;

/// A body vertex whose outward normal meets the body again within this distance (cm) leaves no room for
/// two cloth layers: SMPL's inner thighs touch and overlap. Cloth cannot be kept out there.
pub const NO_ROOM_CM: f64 = 1.2;

#[derive(Debug)]
pub struct MeshCollider {
    sdf: MeshSdf,
    /// Body vertices with room for cloth, with their angle-weighted normals.
    corners: Vec<(Vec3, Vec3)>,
    /// Body edges between corners (indices into `corners`).
    corner_edges: Vec<[u32; 2]>,
    /// Per body vertex: is there room for cloth over it (see [`NO_ROOM_CM`])?
    room: Vec<bool>,
    /// The floor the body stands on (the plane y = height), if any.
    floor: Option<f64>,
}

impl MeshCollider {
    /// From body positions (cm) and outward-oriented triangles.
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<Self, gf_geom::GeomError> {
        let bvh = Bvh::from_slices(positions, triangles)?;
        let sdf = MeshSdf::new_lenient(bvh);
        let normals = &sdf.pseudonormals().vertex;
        let room: Vec<bool> = positions
            .iter()
            .zip(normals)
            .map(|(p, n)| {
                n.length_squared() > 0.5 && {
                    let ray = Ray { origin: *p + *n * 1e-3, dir: *n, t_min: 0.0, t_max: NO_ROOM_CM };
                    sdf.bvh().ray_closest(&ray).is_none()
                }
            })
            .collect();
        let corners =
            positions.iter().zip(normals).zip(&room).filter(|(_, r)| **r).map(|((p, n), _)| (*p, *n)).collect();
        let mut corner_of = vec![u32::MAX; positions.len()];
        let mut next = 0;
        for (v, r) in room.iter().enumerate() {
            if *r {
                corner_of[v] = next;
                next += 1;
            }
        }
        let corner_edges = sdf
            .edges()
            .edges
            .iter()
            .map(|e| e.map(|v| corner_of[v as usize]))
            .filter(|e| e[0] != u32::MAX && e[1] != u32::MAX && e[0] != e[1])
            .collect();
        Ok(Self { sdf, corners, corner_edges, room, floor: None })
    }

    /// The body standing on a floor: the plane through its lowest point (long hems and trouser legs rest
    /// on it instead of hanging through it). The solid is the union of body and the half-space below.
    pub fn with_floor(mut self) -> Self {
        self.floor = self.bvh().mesh().positions.iter().map(|p| p.y).reduce(f64::min);
        self
    }

    /// The floor's height, if the body stands on one.
    pub fn floor(&self) -> Option<f64> {
        self.floor
    }

    pub fn sdf(&self) -> &MeshSdf {
        &self.sdf
    }

    pub fn bvh(&self) -> &Bvh {
        self.sdf.bvh()
    }

    /// Whether `p` lies where the body leaves no room for cloth: its closest body point, within
    /// [`NO_ROOM_CM`], is on a triangle with a corner without room.
    pub fn in_no_room_zone(&self, p: Vec3) -> bool {
        self.bvh()
            .closest_point(p, NO_ROOM_CM)
            .is_some_and(|c| !self.bvh().mesh().triangles[c.triangle as usize].iter().all(|&v| self.has_room(v)))
    }

    /// Whether body vertex `v` has room for cloth over it (see [`NO_ROOM_CM`]).
    pub fn has_room(&self, v: u32) -> bool {
        self.room.get(v as usize).copied().unwrap_or(true)
    }
}

impl Collider for MeshCollider {
    fn proximity(&self, p: Vec3, max_distance: f64) -> Option<Proximity> {
        // Search deeper than asked so that nodes far inside the body are always found (and pushed out).
        let body = self.sdf.signed_distance(p, max_distance.max(DEEP_SEARCH_CM)).and_then(|s| {
            let normal =
                if s.gradient.is_finite() && s.gradient.length_squared() > 0.5 { s.gradient } else { s.pseudonormal };
            (s.distance < max_distance).then_some(Proximity { distance: s.distance, normal })
        });
        // The union of two solids: the nearer surface (the smaller signed distance) constrains.
        let floor =
            self.floor.map(|h| Proximity { distance: p.y - h, normal: Vec3::Y }).filter(|f| f.distance < max_distance);
        match (body, floor) {
            (Some(b), Some(f)) => Some(if f.distance < b.distance { f } else { b }),
            (b, f) => b.or(f),
        }
    }

    fn corners(&self) -> &[(Vec3, Vec3)] {
        &self.corners
    }

    fn corner_edges(&self) -> &[[u32; 2]] {
        &self.corner_edges
    }
}
