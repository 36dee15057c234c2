//! Quadratic bending for flat rest shapes (Bergou, Wardetzky, Harmon, Zorin & Grinspun 2006): per interior
//! edge a constant 4-vertex stencil K from the rest cotangents, E = k/2 * 3/(A0 + A1) * |sum_i K_i x_i|^2.
//! The Hessian is constant, so it is assembled once.

use crate::math::{Vec2, Vec3};

/// Stencil of one interior edge: nodes (x0, x1 the edge; x2, x3 the opposite corners) and weights.
#[derive(Debug, Clone, Copy)]
pub struct BendingStencil {
    pub nodes: [u32; 4],
    /// K_i * sqrt(3 / (A0 + A1)), so that E = k/2 |sum_i w_i x_i|^2.
    pub weights: [f64; 4],
}

fn cot(a: Vec2, b: Vec2) -> f64 {
    let cross = a.x * b.y - a.y * b.x;
    a.dot(b) / cross.abs().max(1e-12)
}

impl BendingStencil {
    /// From the rest (2D) corners of the two triangles: triangle A = (x0, x1, x2) as laid out in its panel,
    /// triangle B = (x0, x1, x3) in its own panel (the two may come from different panels across a seam).
    pub fn new(nodes: [u32; 4], a: [Vec2; 3], b: [Vec2; 3]) -> Self {
        // Angles at x0 and x1 in each triangle.
        let c01 = cot(a[1] - a[0], a[2] - a[0]);
        let c03 = cot(a[0] - a[1], a[2] - a[1]);
        let c02 = cot(b[1] - b[0], b[2] - b[0]);
        let c04 = cot(b[0] - b[1], b[2] - b[1]);
        let area = |t: [Vec2; 3]| ((t[1] - t[0]).perp_dot(t[2] - t[0])).abs() / 2.0;
        let s = (3.0 / (area(a) + area(b)).max(1e-12)).sqrt();
        let k = [c03 + c04, c01 + c02, -c01 - c03, -c02 - c04];
        Self { nodes, weights: k.map(|w| w * s) }
    }

    /// Energy and gradient at positions `x` (the four stencil nodes) for stiffness `k`.
    pub fn energy_grad(&self, k: f64, x: [Vec3; 4]) -> (f64, [Vec3; 4]) {
        let lap = x[0] * self.weights[0] + x[1] * self.weights[1] + x[2] * self.weights[2] + x[3] * self.weights[3];
        (0.5 * k * lap.length_squared(), self.weights.map(|w| lap * (k * w)))
    }

    /// Hessian block (i, j) is k w_i w_j I; this returns the scalar k w_i w_j.
    pub fn hessian_scalar(&self, k: f64, i: usize, j: usize) -> f64 {
        k * self.weights[i] * self.weights[j]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fd_check::{check_element, random_positions};
    use crate::math::Mat3;

    fn stencil() -> (BendingStencil, [Vec2; 4]) {
        let p = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.1), Vec2::new(0.4, 0.9), Vec2::new(0.6, -0.8)];
        (BendingStencil::new([0, 1, 2, 3], [p[0], p[1], p[2]], [p[0], p[1], p[3]]), p)
    }

    #[test]
    fn flat_and_rigidly_moved_rest_has_zero_energy() {
        let (s, p) = stencil();
        let q = glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.4, 1.0, -0.3);
        let x = p.map(|v| q * Vec3::new(v.x, v.y, 0.0) + Vec3::new(1.0, 2.0, 3.0));
        let (e, g) = s.energy_grad(2.0, x);
        assert!(e < 1e-20, "{e}");
        assert!(g.iter().all(|g| g.length() < 1e-9));
    }

    #[test]
    fn folding_costs_energy() {
        let (s, p) = stencil();
        let mut x = p.map(|v| Vec3::new(v.x, v.y, 0.0));
        x[3].z = 0.5;
        assert!(s.energy_grad(1.0, x).0 > 1e-3);
    }

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        let (s, _) = stencil();
        for seed in 0..10 {
            check_element(random_positions::<4>(seed, 1.0), |x| {
                let (e, g) = s.energy_grad(3.0, x);
                let h = (0..16).map(|ij| Mat3::IDENTITY * s.hessian_scalar(3.0, ij / 4, ij % 4)).collect();
                (e, g.to_vec(), h)
            });
        }
    }
}
