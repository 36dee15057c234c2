//! The camera surface of SPEC B.10: an axis-aligned box around garment and body with an open floor.

use gf_geom::math::Vec3;
#[cfg(test)]
use gf_geom::{ray_triangle, Ray};
use gf_geom::{Aabb, TriMesh};

/// Width and depth of the box over the larger horizontal extent of the scene (SPEC B.10).
const WIDTH_FACTOR: f64 = 1.2;
/// Height of the box over the vertical extent of the scene (SPEC B.10).
const HEIGHT_FACTOR: f64 = 1.5;
/// Smallest half extent of the box on any axis, as a fraction of the largest scene extent. The original has
/// none, so a flat horizontal garment without a body gets a box of zero height there; this keeps the box a
/// box without changing it for any real garment on a body (whose height dwarfs 5 % of its width).
const MIN_HALF_EXTENT: f64 = 0.05;

/// The box every scan ray must reach: walls (+-x, +-z) and ceiling (+y), no floor (-y), so cloth seen only
/// from below (by a camera lying on the floor) counts as hidden, as in the original.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraBox {
    aabb: Aabb,
    /// The 10 triangles of the open box, in the face order of [`TriMesh::cuboid`] with the floor removed.
    mesh: TriMesh,
}

impl CameraBox {
    /// The box around `scene` (the joint bounding box of garment and body): centred on it, width = depth =
    /// 1.2 x the larger of its x and z extents, height = 1.5 x its y extent. `None` for an empty box or one of
    /// zero size on every axis.
    pub fn around(scene: &Aabb) -> Option<CameraBox> {
        if scene.is_empty() {
            return None;
        }
        let e = scene.extent();
        let largest = e.max_element();
        if !largest.is_finite() || largest <= 0.0 {
            return None;
        }
        let floor = MIN_HALF_EXTENT * largest;
        let half_w = (0.5 * WIDTH_FACTOR * e.x.max(e.z)).max(floor);
        let half_h = (0.5 * HEIGHT_FACTOR * e.y).max(floor);
        let c = scene.center();
        let half = Vec3::new(half_w, half_h, half_w);
        let aabb = Aabb::new(c - half, c + half);
        let mut mesh = TriMesh::cuboid(aabb.min, aabb.max);
        // Triangles 4 and 5 of the cuboid are its -y face (asserted in gf-geom's tests).
        mesh.triangles.drain(4..6);
        Some(CameraBox { aabb, mesh })
    }

    /// The closed box the camera surface spans.
    pub fn aabb(&self) -> &Aabb {
        &self.aabb
    }

    /// Walls and ceiling as triangles, for inspection and tests.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Whether the half-line from `origin` (inside the box, as every face centre is) along `dir` meets a
    /// wall or the ceiling, rather than leaving through the open floor.
    ///
    /// Analytic: the ray leaves the box through the face whose slab it exits first, so it is lost exactly
    /// when it moves down and reaches the floor plane before any wall plane. A ray exactly through a
    /// floor edge counts as reaching the wall. The same answer as testing the ten triangles of
    /// [`CameraBox::mesh`] (a test checks it), at a tenth of the cost.
    #[inline]
    pub fn is_reached_by(&self, origin: Vec3, dir: Vec3) -> bool {
        if dir.y >= 0.0 {
            return dir != Vec3::ZERO && dir.is_finite();
        }
        let exit = |o: f64, d: f64, lo: f64, hi: f64| {
            if d > 0.0 {
                (hi - o) / d
            } else if d < 0.0 {
                (lo - o) / d
            } else {
                f64::INFINITY
            }
        };
        let (lo, hi) = (self.aabb.min, self.aabb.max);
        let floor = (lo.y - origin.y) / dir.y;
        exit(origin.x, dir.x, lo.x, hi.x).min(exit(origin.z, dir.z, lo.z, hi.z)) <= floor
    }

    /// [`CameraBox::is_reached_by`] by testing the triangles of the open box: the reference for the tests.
    #[cfg(test)]
    pub(crate) fn is_reached_by_mesh(&self, origin: Vec3, dir: Vec3) -> bool {
        let ray = Ray::new(origin, dir);
        (0..self.mesh.triangles.len() as u32).any(|t| {
            let [a, b, c] = self.mesh.corners(t);
            ray_triangle(&ray, a, b, c).is_some()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_is_scaled_centred_and_open_at_the_floor() {
        let scene = Aabb::new(Vec3::new(-10.0, 0.0, -5.0), Vec3::new(10.0, 100.0, 5.0));
        let cam = CameraBox::around(&scene).unwrap();
        assert_eq!(cam.aabb().min, Vec3::new(-12.0, -25.0, -12.0));
        assert_eq!(cam.aabb().max, Vec3::new(12.0, 125.0, 12.0));
        assert_eq!(cam.mesh().triangle_count(), 10);
        cam.mesh().validate().unwrap();
        assert!((0..10).all(|t| cam.mesh().face_normal(t).y > -0.5), "no triangle faces the floor");
        let o = Vec3::new(0.0, 50.0, 0.0);
        assert!(cam.is_reached_by(o, Vec3::Y), "ceiling");
        assert!(cam.is_reached_by(o, Vec3::new(1.0, -0.1, 0.3)), "wall");
        assert!(!cam.is_reached_by(o, -Vec3::Y), "the floor is open");
        assert!(!cam.is_reached_by(o, Vec3::new(0.01, -1.0, 0.02)), "steeply down leaves through the floor");
    }

    #[test]
    fn analytic_test_agrees_with_the_triangles() {
        use rand::{Rng, SeedableRng};
        let scene = Aabb::new(Vec3::new(-30.0, -110.0, -15.0), Vec3::new(40.0, 55.0, 20.0));
        let cam = CameraBox::around(&scene).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let dirs = crate::face_directions(1, 0, 20_000);
        let (mut lost, mut disagree) = (0, 0);
        for d in dirs {
            let o = scene.min + (scene.max - scene.min) * Vec3::new(rng.gen(), rng.gen(), rng.gen());
            let analytic = cam.is_reached_by(o, d);
            lost += usize::from(!analytic);
            disagree += usize::from(analytic != cam.is_reached_by_mesh(o, d));
        }
        assert_eq!(disagree, 0);
        assert!(lost > 500, "{lost} rays through the floor");
        // Axis-aligned rays, and one exactly through the floor's edge (counted as reaching the wall).
        let o = scene.center();
        for d in [Vec3::X, -Vec3::X, Vec3::Z, -Vec3::Z, Vec3::Y] {
            assert!(cam.is_reached_by(o, d) && cam.is_reached_by_mesh(o, d), "{d}");
        }
        assert!(!cam.is_reached_by(o, -Vec3::Y) && !cam.is_reached_by_mesh(o, -Vec3::Y));
        let corner = Vec3::new(cam.aabb().max.x, cam.aabb().min.y, o.z);
        assert!(cam.is_reached_by(o, corner - o));
    }

    #[test]
    fn flat_or_empty_scenes() {
        let flat = Aabb::new(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 1.0));
        let cam = CameraBox::around(&flat).unwrap();
        assert!(cam.aabb().extent().y > 0.0 && cam.aabb().contains_aabb(&flat));
        assert!(CameraBox::around(&Aabb::EMPTY).is_none());
        assert!(CameraBox::around(&Aabb::from_point(Vec3::ONE)).is_none());
    }
}
