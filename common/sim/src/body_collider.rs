//! The body as a collider: signed distance from a BVH with angle-weighted pseudonormals (gf-geom), valid
//! for a watertight, outward-oriented mesh such as our default body or SMPL.

use crate::collider::{Collider, Proximity};
use crate::math::Vec3;
use gf_geom::{Bvh, MeshSdf, Ray};
use std::sync::OnceLock;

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
    /// The arms, found on first use (only GarmentCode's lower-body cloth asks).
    arms: OnceLock<Arms>,
}

/// A body's arms (see [`arm_vertices`]).
#[derive(Debug)]
struct Arms {
    /// The body without its arms, when it has arms apart from the torso.
    without: Option<MeshSdf>,
    /// Per corner: on an arm.
    corner: Vec<bool>,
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
        Ok(Self { sdf, corners, corner_edges, room, floor: None, arms: OnceLock::new() })
    }

    fn arms(&self) -> &Arms {
        self.arms.get_or_init(|| {
            let mesh = self.bvh().mesh();
            let arm = arm_vertices(&mesh.positions, &mesh.triangles);
            let corner = arm.iter().zip(&self.room).filter(|(_, r)| **r).map(|(a, _)| *a).collect();
            // A triangle with a corner off the arm stays: the hole is cut inside the arm, clear of the torso.
            let armless: Vec<[u32; 3]> =
                mesh.triangles.iter().filter(|t| !t.iter().all(|&v| arm[v as usize])).copied().collect();
            // The positions built a BVH already, so this one builds too.
            let without = (armless.len() < mesh.triangles.len())
                .then(|| Bvh::from_slices(&mesh.positions, &armless).ok().map(MeshSdf::new_lenient))
                .flatten();
            Arms { without, corner }
        })
    }

    /// Whether the body has arms apart from its torso, which cloth may be let through.
    pub fn has_separate_arms(&self) -> bool {
        self.arms().without.is_some()
    }

    /// Nearest surface of `sdf` (or the floor) within `max_distance`.
    fn proximity_in(&self, sdf: &MeshSdf, p: Vec3, max_distance: f64) -> Option<Proximity> {
        // Search deeper than asked so that nodes far inside the body are always found (and pushed out).
        let body = sdf.signed_distance(p, max_distance.max(DEEP_SEARCH_CM)).and_then(|s| {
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

    /// The body standing on a floor: the plane through its lowest point (long hems and trouser legs rest
    /// on it instead of hanging through it). The solid is the union of body and the half-space below.
    pub fn with_floor(mut self) -> Self {
        self.floor = self.bvh().mesh().positions.iter().map(|p| p.y).reduce(f64::min);
        self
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
    /// The floor's height, if the body stands on one.
    fn floor(&self) -> Option<f64> {
        self.floor
    }

    fn proximity(&self, p: Vec3, max_distance: f64) -> Option<Proximity> {
        self.proximity_in(&self.sdf, p, max_distance)
    }

    fn proximity_without_arms(&self, p: Vec3, max_distance: f64) -> Option<Proximity> {
        self.proximity_in(self.arms().without.as_ref().unwrap_or(&self.sdf), p, max_distance)
    }

    fn corner_on_arm(&self, c: usize) -> bool {
        self.arms().corner.get(c).copied().unwrap_or(false)
    }

    fn corners(&self) -> &[(Vec3, Vec3)] {
        &self.corners
    }

    fn corner_edges(&self) -> &[[u32; 2]] {
        &self.corner_edges
    }
}

/// Height (cm) of the horizontal sections [`arm_vertices`] cuts the body into.
const SECTION_CM: f64 = 0.5;

/// The vertices of a body's arms where they hang apart from the torso, as in an A-pose: below the armpits
/// (and on the hands) a horizontal section of the body falls into separate loops, the torso's around the
/// body's middle line and one per arm beside it; below the crotch, a leg's loop is the innermost one on its
/// side and the arm's lies outside it. Above the armpits (the shoulders) nothing is an arm. Of these loops
/// only the ones connected to the hands (the outermost points) count: an ear also makes a loop of its own.
/// A T-pose body's arms are level with the shoulders, so it has (almost) no arm vertices.
pub fn arm_vertices(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<bool> {
    let candidate = apart_from_the_middle(positions, triangles);
    let mut neighbours = vec![Vec::new(); positions.len()];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            if candidate[a] && candidate[b] {
                neighbours[a].push(b);
                neighbours[b].push(a);
            }
        }
    }
    let by_x = |a: &usize, b: &usize| positions[*a].x.total_cmp(&positions[*b].x);
    let hands = [(0..positions.len()).min_by(by_x), (0..positions.len()).max_by(by_x)];
    let mut arm = vec![false; positions.len()];
    let mut stack: Vec<usize> = hands.into_iter().flatten().filter(|&v| candidate[v]).collect();
    while let Some(v) = stack.pop() {
        if !std::mem::replace(&mut arm[v], true) {
            stack.extend(neighbours[v].iter().copied().filter(|&u| !arm[u]));
        }
    }
    arm
}

/// Vertices that may be on an arm (see [`arm_vertices`]): every triangle cut by a section is on its loop's
/// side; a vertex is a candidate unless a triangle of it was cut on the torso's or a leg's loop (vertices of
/// small triangles between two sections, as on the fingertips, are candidates: the flood from the hands
/// decides).
fn apart_from_the_middle(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<bool> {
    let mut candidate = vec![true; positions.len()];
    let (lo, hi) = positions.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    let (xl, xh) = positions.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p.x), h.max(p.x)));
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return vec![false; positions.len()];
    }
    let middle = 0.5 * (xl + xh);
    let sections = ((hi - lo) / SECTION_CM).ceil() as usize + 1;
    // The triangles spanning each section's height.
    let mut spanning: Vec<Vec<usize>> = vec![Vec::new(); sections];
    for (t, tri) in triangles.iter().enumerate() {
        let ys = tri.map(|v| (positions[v as usize].y - lo) / SECTION_CM);
        let (a, b) =
            (ys.iter().copied().fold(f64::INFINITY, f64::min), ys.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        for list in &mut spanning[(a.ceil() as usize).min(sections)..(b.floor() as usize + 1).min(sections)] {
            list.push(t);
        }
    }
    for (k, tris) in spanning.iter().enumerate() {
        let (cuts, loops) = section(positions, triangles, tris, lo + k as f64 * SECTION_CM);
        let on_arm = arm_intervals(&loops, middle);
        for (t, l) in cuts {
            if !on_arm[l] {
                triangles[t].iter().for_each(|&v| candidate[v as usize] = false);
            }
        }
    }
    candidate
}

/// The body's section by the plane at height `y` (`near`: the triangles spanning it): the triangles it cuts, each with the index of its loop's
/// interval, and those intervals (the merged x ranges of the cuts, sorted: one per loop of the section,
/// unless loops overlap in x).
fn section(positions: &[Vec3], triangles: &[[u32; 3]], near: &[usize], y: f64) -> (Vec<(usize, usize)>, Vec<[f64; 2]>) {
    let mut cuts: Vec<(usize, [f64; 2])> = near
        .iter()
        .filter_map(|&t| {
            let p = triangles[t].map(|v| positions[v as usize]);
            let mut xs = (0..3).filter_map(|i| {
                let (a, b) = (p[i], p[(i + 1) % 3]);
                ((a.y - y) * (b.y - y) <= 0.0 && a.y != b.y).then(|| a.x + (b.x - a.x) * (y - a.y) / (b.y - a.y))
            });
            let first = xs.next()?;
            let (l, h) = xs.fold((first, first), |(l, h), x| (l.min(x), h.max(x)));
            Some((t, [l, h]))
        })
        .collect();
    cuts.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]));
    let mut loops: Vec<[f64; 2]> = Vec::new();
    let mut of_cut = Vec::with_capacity(cuts.len());
    for &(t, c) in &cuts {
        match loops.last_mut() {
            Some(last) if c[0] <= last[1] => last[1] = last[1].max(c[1]),
            _ => loops.push(c),
        }
        of_cut.push((t, loops.len() - 1));
    }
    (of_cut, loops)
}

/// Which of a section's sorted intervals are arms: with a loop across the middle line (the torso, the neck,
/// the head) every other loop is; without one (the legs) all but the innermost on each side are.
fn arm_intervals(loops: &[[f64; 2]], middle: f64) -> Vec<bool> {
    let across = loops.iter().any(|&[a, b]| a <= middle && middle <= b);
    let innermost_left = loops.iter().rposition(|&[_, b]| b < middle);
    let innermost_right = loops.iter().position(|&[a, _]| a > middle);
    (0..loops.len())
        .map(|i| {
            let [a, b] = loops[i];
            let crosses = a <= middle && middle <= b;
            !crosses && (across || (Some(i) != innermost_left && Some(i) != innermost_right))
        })
        .collect()
}
