//! Membrane energy of one triangle: Baraff-Witkin stretch and shear on the flat 2D rest shape
//! (Baraff & Witkin 1998), softer in compression so buckling does not stiffen the solve, stiffer beyond a
//! lock-up strain (as fabrics are once their yarns are straight), with a
//! positive-semi-definite Hessian (exact eigen-clamping for stretch, Gauss-Newton for shear).

use crate::math::{outer, Mat2, Mat3, Vec2, Vec3};

/// Rest data of a triangle: area and the inverse of its 2D edge matrix.
#[derive(Debug, Clone, Copy)]
pub struct TriangleRest {
    pub area: f64,
    /// d w_u / d x_i and d w_v / d x_i for the three corners (w = deformation gradient columns).
    pub dwu: [f64; 3],
    pub dwv: [f64; 3],
}

impl TriangleRest {
    /// From the corners' 2D pattern coordinates (counter-clockwise, cm). `None` for a degenerate triangle.
    pub fn new(a: Vec2, b: Vec2, c: Vec2) -> Option<Self> {
        let dm = Mat2::from_cols(b - a, c - a);
        let det = dm.determinant();
        if det.is_nan() || det.abs() <= 1e-12 {
            return None;
        }
        let inv = dm.inverse();
        // w_u = (x_b - x_a) inv[0][0] + (x_c - x_a) inv[0][1] (glam: inv.col(c)[r]).
        let (i00, i10, i01, i11) = (inv.col(0).x, inv.col(0).y, inv.col(1).x, inv.col(1).y);
        Some(Self { area: det.abs() / 2.0, dwu: [-(i00 + i10), i00, i10], dwv: [-(i01 + i11), i01, i11] })
    }

    /// The larger stretch (3D length over pattern length) of the pattern's two directions, with the corners
    /// at `x`: what the membrane's stretch energy measures.
    pub fn stretch(&self, x: [Vec3; 3]) -> f64 {
        let (wu, wv) = self.deformation(x);
        wu.length().max(wv.length())
    }

    /// The deformation gradient's columns (w_u, w_v) with the corners at `x`.
    fn deformation(&self, x: [Vec3; 3]) -> (Vec3, Vec3) {
        let w = |d: [f64; 3]| x[0] * d[0] + x[1] * d[1] + x[2] * d[2];
        (w(self.dwu), w(self.dwv))
    }
}

/// Material of the membrane, per unit rest area (force per length; our units kg, cm, s).
#[derive(Debug, Clone, Copy)]
pub struct MembraneMaterial {
    pub stretch: f64,
    pub shear: f64,
    /// Factor on the stretch stiffness when a direction is compressed (< 1 lets cloth buckle).
    pub compression_ratio: f64,
    /// Strain beyond which the cloth stiffens (woven and knitted fabrics lock up once their yarns are
    /// straight), and the added stiffness there as a factor of `stretch` (0: linear).
    pub lockup_strain: f64,
    pub lockup_ratio: f64,
}

impl MembraneMaterial {
    /// The same material with stretch and shear stiffness scaled by `factor`.
    pub fn softened(self, factor: f64) -> Self {
        Self { stretch: self.stretch * factor, shear: self.shear * factor, ..self }
    }
}

/// phi(s) = (s - 1)^2 in tension, plus r (s - 1 - e)^2 beyond the lock-up strain e, and
/// compression_ratio * (s - 1)^2 in compression; returns (phi, phi', phi''). C1 at both joins, and convex.
#[inline]
fn phi(s: f64, m: &MembraneMaterial) -> (f64, f64, f64) {
    let k = if s >= 1.0 { 1.0 } else { m.compression_ratio };
    let (mut f, mut f1, mut f2) = (k * (s - 1.0) * (s - 1.0), 2.0 * k * (s - 1.0), 2.0 * k);
    let beyond = s - 1.0 - m.lockup_strain;
    if beyond > 0.0 && m.lockup_ratio > 0.0 {
        let r = m.lockup_ratio;
        f += r * beyond * beyond;
        f1 += 2.0 * r * beyond;
        f2 += 2.0 * r;
    }
    (f, f1, f2)
}

/// Energy, gradient (per corner) and 3x3 Hessian blocks (row-major corners) of one triangle.
#[derive(Debug, Clone, Copy)]
pub struct ElementEval<const N: usize, const NN: usize> {
    pub energy: f64,
    pub grad: [Vec3; N],
    pub hess: [Mat3; NN],
}

pub type TriangleEval = ElementEval<3, 9>;

/// Evaluate at corner positions `x`. With `project`, the Hessian is made positive semi-definite; without, it
/// is the exact Hessian (used by the finite-difference tests).
pub fn evaluate(rest: &TriangleRest, m: &MembraneMaterial, x: [Vec3; 3], project: bool) -> TriangleEval {
    let (wu, wv) = rest.deformation(x);
    let a = rest.area;
    // Energy E = a [ k/2 phi(|wu|) + k/2 phi(|wv|) + ks/2 (wu . wv)^2 ].
    let mut energy = 0.0;
    // Gradient and Hessian with respect to (wu, wv): gw[0], gw[1]; hw[0][0], hw[0][1], hw[1][0], hw[1][1].
    let mut gw = [Vec3::ZERO; 2];
    let mut hw = [[Mat3::ZERO; 2]; 2];
    for (d, w) in [wu, wv].into_iter().enumerate() {
        let s = w.length();
        if s < 1e-12 {
            continue;
        }
        let n = w / s;
        let (f, f1, f2) = phi(s, m);
        let k = 0.5 * m.stretch * a;
        energy += k * f;
        gw[d] += n * (k * f1);
        let nn = outer(n, n);
        let tangential = k * f1 / s;
        let tangential = if project { tangential.max(0.0) } else { tangential };
        hw[d][d] += nn * (k * f2) + (Mat3::IDENTITY - nn) * tangential;
    }
    let c = wu.dot(wv);
    let ks = m.shear * a;
    energy += 0.5 * ks * c * c;
    gw[0] += wv * (ks * c);
    gw[1] += wu * (ks * c);
    hw[0][0] += outer(wv, wv) * ks;
    hw[1][1] += outer(wu, wu) * ks;
    hw[0][1] += outer(wv, wu) * ks;
    hw[1][0] += outer(wu, wv) * ks;
    if !project {
        // The indefinite part c * [[0, I], [I, 0]], dropped by the Gauss-Newton projection.
        hw[0][1] += Mat3::IDENTITY * (ks * c);
        hw[1][0] += Mat3::IDENTITY * (ks * c);
    }
    let dw = [rest.dwu, rest.dwv];
    let mut grad = [Vec3::ZERO; 3];
    let mut hess = [Mat3::ZERO; 9];
    for i in 0..3 {
        grad[i] = gw[0] * dw[0][i] + gw[1] * dw[1][i];
        for j in 0..3 {
            let mut h = Mat3::ZERO;
            for (p, dp) in dw.iter().enumerate() {
                for (q, dq) in dw.iter().enumerate() {
                    h += hw[p][q] * (dp[i] * dq[j]);
                }
            }
            hess[i * 3 + j] = h;
        }
    }
    TriangleEval { energy, grad, hess }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fd_check::{check_element, random_positions};

    const MAT: MembraneMaterial =
        MembraneMaterial { stretch: 300.0, shear: 40.0, compression_ratio: 0.1, lockup_strain: 0.1, lockup_ratio: 5.0 };

    /// The test triangle's pattern corners.
    const CORNERS: [[f64; 2]; 3] = [[0.0, 0.0], [1.3, 0.1], [0.4, 1.1]];

    fn rest() -> TriangleRest {
        let [a, b, c] = CORNERS.map(Vec2::from);
        TriangleRest::new(a, b, c).unwrap()
    }

    /// The rest shape laid flat in 3D, scaled by `stretch`.
    fn flat(stretch: f64) -> [Vec3; 3] {
        CORNERS.map(|[u, v]| Vec3::new(u, v, 0.0) * stretch)
    }

    #[test]
    fn rest_shape_has_zero_energy_and_force() {
        let r = rest();
        let x = flat(1.0);
        // Rotate and translate rigidly: still at rest.
        let q = glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1);
        let x = x.map(|p| q * p + Vec3::new(3.0, -2.0, 5.0));
        let e = evaluate(&r, &MAT, x, true);
        assert!(e.energy.abs() < 1e-18);
        assert!(e.grad.iter().all(|g| g.length() < 1e-9));
    }

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        // Random shapes, and shapes near the rest shape stretched 25 % (beyond the lock-up strain).
        for seed in 0..40 {
            let x = if seed < 20 {
                random_positions::<3>(seed, 1.0)
            } else {
                // random_positions' noise alone: the same call without noise gives its base shape.
                let (noisy, base) = (random_positions::<3>(seed, 0.05), random_positions::<3>(seed, 0.0));
                let stretched = flat(1.25);
                std::array::from_fn(|i| stretched[i] + noisy[i] - base[i])
            };
            check_element(x, |x| {
                let e = evaluate(&rest(), &MAT, x, false);
                (e.energy, e.grad.to_vec(), e.hess.to_vec())
            });
        }
    }

    #[test]
    fn stretch_stiffens_beyond_the_lockup_strain() {
        // A right triangle stretched along u only: the force grows as k e below the lock-up strain and as
        // k (e + r (e - e0)) beyond it; nothing changes in compression.
        let r = TriangleRest::new(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)).unwrap();
        let linear = MembraneMaterial { lockup_ratio: 0.0, ..MAT };
        let force = |m: &MembraneMaterial, strain: f64| {
            let x = [Vec3::ZERO, Vec3::new(1.0 + strain, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
            evaluate(&r, m, x, true).grad[1].x
        };
        for strain in [-0.2, 0.05, 0.1] {
            assert!((force(&MAT, strain) - force(&linear, strain)).abs() < 1e-9, "strain {strain}");
        }
        for strain in [0.15, 0.3] {
            let want = (strain + MAT.lockup_ratio * (strain - MAT.lockup_strain)) / strain;
            assert!((force(&MAT, strain) / force(&linear, strain) - want).abs() < 1e-9, "strain {strain}");
        }
    }

    #[test]
    fn projected_hessian_is_psd() {
        for seed in 0..50 {
            let x = random_positions::<3>(seed, 1.5);
            let e = evaluate(&rest(), &MAT, x, true);
            crate::fd_check::assert_psd(&e.hess, 3);
        }
    }
}
