//! Modified preconditioned conjugate gradients with constraint filtering (Baraff & Witkin 1998, section 5.3):
//! constrained nodes have their constrained velocity directions fixed exactly inside the solve, and a
//! block-Jacobi preconditioner (inverse 3x3 diagonal blocks).

use crate::math::{Mat3, Vec3};
use crate::sparse::{dot, BlockMatrix, BlockPattern, CHUNK};
use rayon::prelude::*;

/// Per-node filter S_i: the free directions of node i (I, or I - n n^T for a contact, or 0 when pinned).
/// Only the constrained nodes are stored: the others are free (S_i = I), and applying the filter skips them.
#[derive(Debug, Clone, Default)]
pub struct Filter {
    constrained: Vec<(u32, Mat3)>,
}

impl Filter {
    /// Every node free.
    pub fn free() -> Self {
        Self::default()
    }

    /// Restrict node `i` to the directions of `s` (once per node).
    pub fn constrain(&mut self, i: usize, s: Mat3) {
        self.constrained.push((i as u32, s));
    }

    /// For each of `n` nodes, its index in the constrained list (`u32::MAX` when free).
    fn slots(&self, n: usize) -> Vec<u32> {
        let mut slot = vec![u32::MAX; n];
        for (k, &(i, _)) in self.constrained.iter().enumerate() {
            slot[i as usize] = k as u32;
        }
        slot
    }

    fn apply(&self, v: &mut [Vec3]) {
        for &(i, s) in &self.constrained {
            v[i as usize] = s * v[i as usize];
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub struct CgStats {
    pub iterations: usize,
    pub relative_residual: f64,
    pub converged: bool,
}

/// Solve A x = b for x, with `x` holding on entry the prescribed values in the constrained directions
/// (z of BW98) and an initial guess elsewhere. `tol` is relative to the filtered, preconditioned |b|.
pub fn solve(
    a: &BlockMatrix,
    p: &BlockPattern,
    b: &[Vec3],
    filter: &Filter,
    x: &mut [Vec3],
    tol: f64,
    max_iter: usize,
) -> CgStats {
    let n = b.len();
    let precond: Vec<Mat3> = a
        .diagonal(p)
        .iter()
        .map(|d| {
            let det = d.determinant();
            if det.abs() > 1e-300 {
                d.inverse()
            } else {
                Mat3::IDENTITY
            }
        })
        .collect();
    let pre = |r: &[Vec3], out: &mut [Vec3]| {
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, os)| {
            for (k, o) in os.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                *o = precond[i] * r[i];
            }
        })
    };
    let mut fb = b.to_vec();
    filter.apply(&mut fb);
    let mut tmp = vec![Vec3::ZERO; n];
    pre(&fb, &mut tmp);
    let delta0 = dot(&fb, &tmp);
    // r = S (b - A x)
    let mut ax = vec![Vec3::ZERO; n];
    a.mul(p, x, &mut ax);
    let mut r: Vec<Vec3> = b.iter().zip(&ax).map(|(b, ax)| *b - *ax).collect();
    filter.apply(&mut r);
    let mut c = vec![Vec3::ZERO; n];
    pre(&r, &mut c);
    filter.apply(&mut c);
    let mut delta = dot(&r, &c);
    let mut q = vec![Vec3::ZERO; n];
    let mut s = vec![Vec3::ZERO; n];
    let eps2 = tol * tol;
    let mut it = 0;
    if delta0 <= 0.0 || !delta0.is_finite() {
        return CgStats { iterations: 0, relative_residual: 0.0, converged: delta0 == 0.0 };
    }
    // Each iteration is three parallel passes over fixed chunks (partial sums added in chunk order, so the
    // result does not depend on the thread count); on small systems the cost of a pass is mostly its start.
    let slot = filter.slots(n);
    let filtered = |i: usize, v: Vec3| match slot[i] {
        u32::MAX => v,
        k => filter.constrained[k as usize].1 * v,
    };
    while it < max_iter && delta > eps2 * delta0 {
        // q = S A c and c . q.
        let cq: f64 = q
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(ci, qs)| {
                let base = ci * CHUNK;
                for (k, q) in qs.iter_mut().enumerate() {
                    *q = a.row_times(p, base + k, &c);
                }
                let mut sum = 0.0;
                for (k, (q, c)) in qs.iter_mut().zip(&c[base..]).enumerate() {
                    *q = filtered(base + k, *q);
                    sum += c.dot(*q);
                }
                sum
            })
            .collect::<Vec<f64>>()
            .iter()
            .sum();
        if cq.is_nan() || cq <= 0.0 {
            break; // not positive definite along c (should not happen with PSD energies + mass)
        }
        let alpha = delta / cq;
        // x += alpha c, r -= alpha q, s = P r and r . s.
        let old = delta;
        delta = x
            .par_chunks_mut(CHUNK)
            .zip(r.par_chunks_mut(CHUNK))
            .zip(s.par_chunks_mut(CHUNK))
            .zip(c.par_chunks(CHUNK).zip(q.par_chunks(CHUNK)).zip(precond.par_chunks(CHUNK)))
            .map(|(((xs, rs), ss), ((cs, qs), ps))| {
                let mut sum = 0.0;
                for (((x, r), s), ((c, q), pc)) in
                    xs.iter_mut().zip(rs.iter_mut()).zip(ss.iter_mut()).zip(cs.iter().zip(qs).zip(ps))
                {
                    *x += *c * alpha;
                    *r -= *q * alpha;
                    *s = *pc * *r;
                    sum += r.dot(*s);
                }
                sum
            })
            .collect::<Vec<f64>>()
            .iter()
            .sum();
        let beta = delta / old;
        // c = S (s + beta c).
        c.par_chunks_mut(CHUNK).zip(s.par_chunks(CHUNK)).enumerate().for_each(|(ci, (cs, ss))| {
            for (k, (c, s)) in cs.iter_mut().zip(ss).enumerate() {
                *c = filtered(ci * CHUNK + k, *s + *c * beta);
            }
        });
        it += 1;
    }
    let rel = (delta.max(0.0) / delta0).sqrt();
    CgStats { iterations: it, relative_residual: rel, converged: delta <= eps2 * delta0 && rel.is_finite() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_spd_chain_with_a_constraint() {
        // A 1D chain Laplacian + mass, node 0 constrained along x.
        let n = 50;
        let p = BlockPattern::new(n, (0..n as u32 - 1).map(|i| (i, i + 1)));
        let mut a = BlockMatrix::zeros(&p);
        for i in 0..n as u32 {
            a.blocks[p.index(i, i)] += Mat3::IDENTITY * 3.0;
            if i + 1 < n as u32 {
                a.blocks[p.index(i, i + 1)] -= Mat3::IDENTITY;
                a.blocks[p.index(i + 1, i)] -= Mat3::IDENTITY;
            }
        }
        let b: Vec<Vec3> = (0..n).map(|i| Vec3::new(1.0, (i as f64).sin(), 0.5)).collect();
        let mut f = Filter::free();
        f.constrain(0, Mat3::from_diagonal(Vec3::new(0.0, 1.0, 1.0)));
        let mut x = vec![Vec3::ZERO; n];
        x[0].x = 0.25; // prescribed
        let st = solve(&a, &p, &b, &f, &mut x, 1e-10, 500);
        assert!(st.converged, "{st:?}");
        assert_eq!(x[0].x, 0.25, "constrained direction untouched");
        let mut ax = vec![Vec3::ZERO; n];
        a.mul(&p, &x, &mut ax);
        for i in 0..n {
            let mut r = b[i] - ax[i];
            if i == 0 {
                r.x = 0.0;
            }
            assert!(r.length() < 1e-8, "residual at {i}: {r}");
        }
    }
}
