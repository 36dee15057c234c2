//! The one place that names the scalar and vector types: `f64` everywhere (centimetres in the domain crates).
//!
//! Cloth positions differ by fractions of a millimetre across a body 170 cm tall, and the quality checks of
//! SPEC B.7.6 compare against 1e-6 tolerances, so single precision is not enough anywhere in the pipeline.

/// The scalar type.
pub type Real = f64;

pub use glam::DMat3 as Mat3;
pub use glam::DVec2 as Vec2;
pub use glam::DVec3 as Vec3;

/// `2 * gamma(3)` of Ize 2013 ("Robust BVH Ray Traversal"), with `gamma(n) = n u / (1 - n u)` and `u` half the
/// machine epsilon: padding a slab exit distance by this factor makes the ray-box test conservative, so a box is
/// never culled because of rounding when the exact ray touches it.
pub(crate) const SLAB_PADDING: f64 = 2.0 * (3.0 * (f64::EPSILON * 0.5)) / (1.0 - 3.0 * (f64::EPSILON * 0.5));

/// Moves a finite `x` up by the relative slab padding; infinities pass through unchanged.
pub(crate) fn pad_up(x: f64) -> f64 {
    if x.is_finite() {
        x + x.abs() * SLAB_PADDING
    } else {
        x
    }
}

/// Moves a finite `x` down by the relative slab padding; infinities pass through unchanged.
pub(crate) fn pad_down(x: f64) -> f64 {
    if x.is_finite() {
        x - x.abs() * SLAB_PADDING
    } else {
        x
    }
}
