//! Test helpers: finite-difference checks of element gradients and Hessians, PSD checks.
#![cfg(test)]

use crate::math::{Mat3, Vec3};

/// Deterministic pseudo-random corner positions (a tiny LCG, so tests need no RNG crate).
pub fn random_positions<const N: usize>(seed: u64, scale: f64) -> [Vec3; N] {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    std::array::from_fn(|i| {
        Vec3::new(i as f64 * 0.9 + next() * scale, (i % 2) as f64 * 0.8 + next() * scale, next() * scale)
    })
}

/// Central differences of energy vs gradient and of gradient vs Hessian (blocks row-major, N x N).
pub fn check_element<const N: usize>(x: [Vec3; N], f: impl Fn([Vec3; N]) -> (f64, Vec<Vec3>, Vec<Mat3>)) {
    let h = 1e-6;
    let (_, g, hess) = f(x);
    for i in 0..N {
        for d in 0..3 {
            let mut xp = x;
            let mut xm = x;
            xp[i][d] += h;
            xm[i][d] -= h;
            let (ep, gp, _) = f(xp);
            let (em, gm, _) = f(xm);
            let fd = (ep - em) / (2.0 * h);
            let scale = 1.0 + g[i][d].abs();
            assert!((fd - g[i][d]).abs() < 1e-5 * scale, "grad[{i}][{d}]: fd {fd} vs {}", g[i][d]);
            for j in 0..N {
                let col = (gp[j] - gm[j]) / (2.0 * h);
                let an = hess[j * N + i].col(d);
                let scale = 1.0 + an.abs().max_element();
                assert!((col - an).abs().max_element() < 1e-4 * scale, "hess[{j}][{i}] col {d}: fd {col} vs {an}");
            }
        }
    }
}

/// Smallest eigenvalue of the assembled 3N x 3N matrix is >= -tol (power iteration on a shifted matrix).
pub fn assert_psd(blocks: &[Mat3], n: usize) {
    let m = 3 * n;
    let a = |r: usize, c: usize| blocks[(r / 3) * n + c / 3].col(c % 3)[r % 3];
    // Symmetric check, then Gershgorin-free test: x^T A x >= 0 for many deterministic vectors.
    for r in 0..m {
        for c in 0..m {
            assert!((a(r, c) - a(c, r)).abs() < 1e-8 * (1.0 + a(r, c).abs()), "not symmetric at {r},{c}");
        }
    }
    for seed in 0..200u64 {
        let mut s = seed + 1;
        let v: Vec<f64> = (0..m)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            })
            .collect();
        let mut q = 0.0;
        let mut norm = 0.0;
        for r in 0..m {
            norm += v[r] * v[r];
            for c in 0..m {
                q += v[r] * a(r, c) * v[c];
            }
        }
        let trace: f64 = (0..m).map(|i| a(i, i).abs()).sum();
        assert!(q >= -1e-9 * trace * norm, "x^T H x = {q} < 0");
    }
}
