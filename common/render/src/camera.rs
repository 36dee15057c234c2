//! The orthographic front and back cameras, framed on a box.
//!
//! Camera space: x to the right of the picture, y up, z towards the viewer. The body faces +Z (SPEC B.1.5),
//! so the front camera looks along -Z with world x to the right, and the back camera looks along +Z with
//! world -x to the right. Image coordinates: x right, y down, in pixels (or samples) from the top-left
//! corner; depth grows away from the camera.

use gf_geom::math::Vec3;
use gf_geom::Aabb;

/// Which side the camera looks at the body from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum View {
    /// From +Z, facing the body.
    Front,
    /// From -Z, behind the body.
    Back,
}

impl View {
    /// Both views, in file order.
    pub const ALL: [View; 2] = [View::Front, View::Back];

    /// The camera's short name, as in the published dataset's file names (SPEC B.7.8):
    /// `<name>_camera_front.png`, `<name>_camera_back.png`.
    pub fn camera_name(self) -> &'static str {
        match self {
            View::Front => "camera_front",
            View::Back => "camera_back",
        }
    }
}

/// An orthographic camera: a view direction and a square window in the picture plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    view: View,
    /// World point at the centre of the picture.
    centre: Vec3,
    /// Half the side of the square window, in cm.
    half_side_cm: f64,
}

impl Camera {
    /// Margin around the framed box on each side, as a fraction of its larger picture-plane extent.
    pub const DEFAULT_MARGIN: f64 = 0.05;

    /// A camera whose square picture holds `frame` seen from `view`, centred on it, with `margin` (a fraction
    /// of the larger of its x and y extents) on each side. `None` for an empty or non-finite box.
    pub fn framing(view: View, frame: &Aabb, margin: f64) -> Option<Camera> {
        if frame.is_empty() || !frame.min.is_finite() || !frame.max.is_finite() || !margin.is_finite() || margin < 0.0 {
            return None;
        }
        let e = frame.extent();
        // Both views see the x and y extents; a box of no extent gets a 1 cm window.
        let side = e.x.max(e.y);
        let half_side_cm = if side > 0.0 { 0.5 * side * (1.0 + 2.0 * margin) } else { 1.0 };
        Some(Camera { view, centre: frame.center(), half_side_cm })
    }

    pub fn view(&self) -> View {
        self.view
    }

    /// Half the side of the window in cm (the picture shows `2 * half_side_cm` cm across).
    pub fn half_side_cm(&self) -> f64 {
        self.half_side_cm
    }

    /// A world direction in camera space.
    pub fn direction(&self, d: Vec3) -> Vec3 {
        match self.view {
            View::Front => d,
            View::Back => Vec3::new(-d.x, d.y, -d.z),
        }
    }

    /// Image coordinates of world point `p` for a picture `size` pixels (or samples) across: `[x, y, depth]`
    /// with depth in cm, growing away from the camera.
    #[inline]
    pub fn project(&self, p: Vec3, size: f64) -> [f64; 3] {
        let c = self.direction(p - self.centre);
        let scale = size / (2.0 * self.half_side_cm);
        [0.5 * size + c.x * scale, 0.5 * size - c.y * scale, -c.z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_and_back_mirror_each_other() {
        let frame = Aabb::new(Vec3::new(-10.0, 0.0, -5.0), Vec3::new(10.0, 100.0, 5.0));
        let front = Camera::framing(View::Front, &frame, 0.0).unwrap();
        let back = Camera::framing(View::Back, &frame, 0.0).unwrap();
        assert_eq!(front.half_side_cm(), 50.0);
        // The top-centre of the box is at the top-centre of the picture, its right side at x = 60 of 100.
        assert_eq!(front.project(Vec3::new(0.0, 100.0, 0.0), 100.0), [50.0, 0.0, -0.0]);
        assert_eq!(front.project(Vec3::new(10.0, 50.0, 5.0), 100.0), [60.0, 50.0, -5.0]);
        assert_eq!(back.project(Vec3::new(10.0, 50.0, 5.0), 100.0), [40.0, 50.0, 5.0]);
        assert!(Camera::framing(View::Front, &Aabb::EMPTY, 0.0).is_none());
        assert_eq!(View::Back.camera_name(), "camera_back");
    }
}
