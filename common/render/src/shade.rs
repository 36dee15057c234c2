//! Lambert shading with lights fixed to the camera, so the front and back pictures are lit alike.
//!
//! A soft studio setup: a key light from the upper left, a weaker fill from the right, a little light from
//! above-behind to separate the top of the shoulders from the background, and ambient so no side is black.
//! The weights sum to 1.15 at most for a normal facing the key light, so a white surface just saturates.

use gf_geom::math::Vec3;

use crate::colour::Rgb;

/// Unit direction towards each light, in camera space (x right, y up, z towards the viewer), and its weight.
const LIGHTS: [([f64; 3], f64); 3] =
    [([-0.45, 0.55, 0.70], 0.80), ([0.70, 0.05, 0.71], 0.25), ([0.0, 0.90, -0.44], 0.15)];

/// Light reaching every surface regardless of its orientation.
const AMBIENT: f64 = 0.12;

/// The lights, normalised once per render.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lighting {
    lights: [(Vec3, f64); 3],
}

impl Lighting {
    pub(crate) fn studio() -> Self {
        Self { lights: LIGHTS.map(|(d, w)| (Vec3::from_array(d).normalize(), w)) }
    }

    /// The shaded linear colour of a surface point with unit normal `n` (camera space, already turned
    /// towards the viewer) and albedo `albedo`.
    #[inline]
    pub(crate) fn lambert(&self, n: Vec3, albedo: Rgb) -> [f64; 3] {
        let mut light = AMBIENT;
        for (l, weight) in self.lights {
            light += weight * n.dot(l).max(0.0);
        }
        albedo.0.map(|c| c * light)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn facing_surfaces_are_brighter_than_grazing_ones() {
        let (l, white) = (Lighting::studio(), Rgb::WHITE);
        let facing = l.lambert(Vec3::Z, white)[0];
        let grazing = l.lambert(Vec3::X, white)[0];
        let away = l.lambert(-Vec3::Z, white)[0];
        assert!(facing > grazing && grazing > away && away >= AMBIENT);
        assert!(facing <= 1.2);
    }
}
