//! Scalar and vector aliases used by all pattern code (f64: golden data is compared at 1e-6 cm).

pub use glam::{DMat3 as Mat3, DVec2 as Vec2, DVec3 as Vec3};

/// 2D cross product (z of the 3D cross product), positive when `b` is counter-clockwise of `a`.
#[inline]
pub fn cross2(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// `v` turned +90 degrees (counter-clockwise), same length.
#[inline]
pub fn perp(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

/// Rotation matrix R = Rz * Ry * Rx for Euler angles in degrees (Maya rotate order "xyz", SPEC B.1.5).
pub fn euler_xyz_deg_to_mat(rot_deg: Vec3) -> Mat3 {
    let r = rot_deg * (std::f64::consts::PI / 180.0);
    Mat3::from_rotation_z(r.z) * Mat3::from_rotation_y(r.y) * Mat3::from_rotation_x(r.x)
}

/// Inverse of [`euler_xyz_deg_to_mat`], exactly the original's decomposition (SPEC B.1.5), degrees.
pub fn mat_to_euler_xyz_deg(m: &Mat3) -> Vec3 {
    // glam is column-major: m.col(c)[r] is R[r][c].
    let r = |row: usize, col: usize| m.col(col)[row];
    let tol = 10.0 * f64::EPSILON;
    let (x, y, z);
    if r(0, 0).abs() < tol && r(1, 0).abs() < tol {
        z = 0.0;
        y = (-r(2, 0)).atan2(r(0, 0));
        x = (-r(1, 2)).atan2(r(1, 1));
    } else {
        z = r(1, 0).atan2(r(0, 0));
        let (s, c) = z.sin_cos();
        y = (-r(2, 0)).atan2(c * r(0, 0) + s * r(1, 0));
        x = (s * r(0, 2) - c * r(1, 2)).atan2(c * r(1, 1) - s * r(0, 1));
    }
    Vec3::new(x, y, z) * (180.0 / std::f64::consts::PI)
}

/// Point of a quadratic Bezier with control point `c` at parameter `t`; exact at t = 0 and t = 1.
#[inline]
pub fn quad_bezier(s: Vec2, c: Vec2, e: Vec2, t: f64) -> Vec2 {
    if t <= 0.0 {
        return s;
    }
    if t >= 1.0 {
        return e;
    }
    let u = 1.0 - t;
    s * (u * u) + c * (2.0 * u * t) + e * (t * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip() {
        for rot in [Vec3::new(10.0, -20.0, 30.0), Vec3::new(-36.3, -80.0, 5.0), Vec3::ZERO] {
            let m = euler_xyz_deg_to_mat(rot);
            let back = mat_to_euler_xyz_deg(&m);
            assert!((back - rot).length() < 1e-9, "{rot} -> {back}");
        }
    }

    #[test]
    fn ry_matches_spec_rows() {
        // SPEC B.1.5: Ry(t) rows (cos, 0, sin), (0, 1, 0), (-sin, 0, cos).
        let m = euler_xyz_deg_to_mat(Vec3::new(0.0, 30.0, 0.0));
        let t = 30f64.to_radians();
        assert!((m.col(2)[0] - t.sin()).abs() < 1e-15);
        assert!((m.col(0)[2] + t.sin()).abs() < 1e-15);
    }
}
