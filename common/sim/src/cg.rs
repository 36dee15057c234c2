//! Modified preconditioned conjugate gradients with constraint filtering (Baraff & Witkin 1998, section 5.3):
//! constrained nodes have their constrained velocity directions fixed exactly inside the solve, and a
//! block-Jacobi preconditioner (inverse 3x3 diagonal blocks). Or, for stiff systems, CG on the filtered
//! matrix itself with a symmetric Gauss-Seidel (SSOR) preconditioner, applied by Eisenstat's trick.

use crate::math::{Mat3, Vec3};
use crate::multigrid::{safe_inverse, sort_sweep_row, Multigrid, SweepMatrix};
use crate::sparse::{dot, sum_by, BlockMatrix, BlockPattern, CHUNK};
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

/// CG's preconditioner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Preconditioner<'a> {
    /// The inverse 3x3 diagonal blocks.
    BlockJacobi,
    /// Symmetric successive over-relaxation with factor `omega` in (0, 2), sweeping in the layout's order
    /// ([`solve_ssor`], [`sweep_order`]).
    Ssor { omega: f64, layout: &'a SweepLayout },
    /// An aggregation multigrid K-cycle with Gauss-Seidel sweeps in the layout's order ([`solve_multigrid`]).
    Multigrid { layout: &'a SweepLayout },
}

#[derive(Debug, Clone, Copy)]
pub struct CgStats {
    pub iterations: usize,
    pub relative_residual: f64,
    pub converged: bool,
}

impl CgStats {
    /// After `iterations` with r^T M^-1 r = `delta`, against `delta0` for the right-hand side.
    fn after(iterations: usize, delta: f64, delta0: f64, tol: f64) -> Self {
        let rel = (delta.max(0.0) / delta0).sqrt();
        Self {
            iterations,
            relative_residual: rel,
            converged: (0.0..=tol * tol * delta0).contains(&delta) && rel.is_finite(),
        }
    }

    /// No iteration: the preconditioned right-hand side `delta0` is zero (solved) or not positive.
    fn unsolvable(delta0: f64) -> Self {
        Self { iterations: 0, relative_residual: 0.0, converged: delta0 == 0.0 }
    }
}

/// Solve A x = b for x, with `x` holding on entry the prescribed values in the constrained directions
/// (z of BW98) and an initial guess elsewhere. `tol` is relative to the filtered, preconditioned |b|.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    a: &BlockMatrix,
    p: &BlockPattern,
    b: &[Vec3],
    filter: &Filter,
    x: &mut [Vec3],
    tol: f64,
    max_iter: usize,
    preconditioner: Preconditioner,
) -> CgStats {
    match preconditioner {
        Preconditioner::Ssor { omega, layout } => {
            return solve_ssor(&FilteredSystem::new(a, p, layout, b, filter, x), x, tol, max_iter, omega)
        }
        Preconditioner::Multigrid { layout } => {
            return solve_multigrid(&FilteredSystem::new(a, p, layout, b, filter, x), x, tol, max_iter)
        }
        Preconditioner::BlockJacobi => {}
    }
    let n = b.len();
    let precond: Vec<Mat3> = a.diagonal(p).iter().map(|d| safe_inverse(*d)).collect();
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
        return CgStats::unsolvable(delta0);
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
        let old = delta;
        delta = step_and_precondition(x, &mut r, &mut s, &c, &q, &precond, alpha);
        let beta = delta / old;
        // c = S (s + beta c).
        c.par_chunks_mut(CHUNK).zip(s.par_chunks(CHUNK)).enumerate().for_each(|(ci, (cs, ss))| {
            for (k, (c, s)) in cs.iter_mut().zip(ss).enumerate() {
                *c = filtered(ci * CHUNK + k, *s + *c * beta);
            }
        });
        it += 1;
    }
    CgStats::after(it, delta, delta0, tol)
}

/// The CG update of one iteration: x += alpha c, r -= alpha q, s = P r for the block-diagonal P (one 3x3
/// block per node); returns r . s (partial sums added in chunk order).
fn step_and_precondition(
    x: &mut [Vec3],
    r: &mut [Vec3],
    s: &mut [Vec3],
    c: &[Vec3],
    q: &[Vec3],
    p: &[Mat3],
    alpha: f64,
) -> f64 {
    x.par_chunks_mut(CHUNK)
        .zip(r.par_chunks_mut(CHUNK))
        .zip(s.par_chunks_mut(CHUNK))
        .zip(c.par_chunks(CHUNK).zip(q.par_chunks(CHUNK)).zip(p.par_chunks(CHUNK)))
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
        .sum()
}

/// Nodes per independent sweep of [`solve_ssor`]: the Gauss-Seidel sweeps run inside fixed ranges of this
/// many nodes of the sweep order (couplings between ranges are left to CG), so that ranges sweep in
/// parallel and the result does not depend on the thread count.
pub const SWEEP_CHUNK: usize = 2048;

/// The order [`solve_ssor`] sweeps the nodes in: reverse Cuthill-McKee over the pattern (breadth first from
/// a node of least degree, neighbours by increasing degree, reversed), so that each sweep range is a
/// compact patch of cloth and few couplings cross between ranges. The mesh's own vertex order is not
/// spatially coherent: cut into ranges, it left so many couplings out that CG needed 1.7 times the
/// iterations.
pub fn sweep_order(p: &BlockPattern) -> Vec<u32> {
    let n = p.rows();
    let degree = |i: usize| p.row_start[i + 1] - p.row_start[i];
    let mut seen = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut by_degree: Vec<u32> = (0..n as u32).collect();
    by_degree.sort_by_key(|&i| (degree(i as usize), i));
    let mut next = Vec::new();
    for &start in &by_degree {
        if seen[start as usize] {
            continue;
        }
        seen[start as usize] = true;
        let mut head = order.len();
        order.push(start);
        while head < order.len() {
            let i = order[head] as usize;
            head += 1;
            next.clear();
            next.extend(p.cols[p.row_start[i]..p.row_start[i + 1]].iter().copied().filter(|&c| !seen[c as usize]));
            next.sort_by_key(|&c| (degree(c as usize), c));
            for &c in &next {
                seen[c as usize] = true;
                order.push(c);
            }
        }
    }
    order.reverse();
    order
}

/// [`solve`] with an SSOR preconditioner, for stiff systems where block Jacobi needs hundreds of
/// iterations. The filter is folded into the matrix: Â = S A S + (I - S) d (d the node's diagonal scale)
/// is solved for y in the free directions, Â y = S (b - A z) with z = (I - S) x the prescribed part, and
/// x = z + S y. In the sweep order `order` ([`sweep_order`]), write Â = L + D + L^T + C, with C the
/// couplings between sweep ranges ([`SWEEP_CHUNK`]) and L the strictly lower part inside them; with
/// D~ = D / omega and E = D~ + L, the preconditioner is E D~^-1 E^T, and CG runs on the split system
/// B = E^-1 Â E^-T (preconditioned by D~), whose product with a vector v is, by Eisenstat's trick
/// (Â = E + E^T - (2 D~ - D) + C), t + E^-1 (v + (C - 2 D~ + D) t) with t = E^-T v: one backward and one
/// forward sweep, about the cost of one product with Â. The stopping rule is [`solve`]'s: r^T M^-1 r
/// relative to b^T M^-1 b, M the preconditioner.
fn solve_ssor(sys: &FilteredSystem, x: &mut [Vec3], tol: f64, max_iter: usize, omega: f64) -> CgStats {
    let n = x.len();
    let (rhs, y0) = (&sys.rhs, &sys.y0);
    let (diag, start, split, blocks) = (&sys.a.diag, &sys.a.start, &sys.a.split, &sys.a.blocks);
    // D~, its inverse and K = 2 D~ - D.
    let dt: Vec<Mat3> = diag.iter().map(|d| *d * (1.0 / omega)).collect();
    let dt_inv: Vec<Mat3> = dt.iter().map(|d| safe_inverse(*d)).collect();
    let k_diag: Vec<Mat3> = dt.iter().zip(diag).map(|(t, d)| *t * 2.0 - *d).collect();
    // E^-1 v (forward) and E^-T v (backward) into `out`, each sweep range on its own.
    let forward = |v: &[Vec3], out: &mut [Vec3]| {
        out.par_chunks_mut(SWEEP_CHUNK).enumerate().for_each(|(ci, out)| {
            let base = ci * SWEEP_CHUNK;
            for li in 0..out.len() {
                let k = base + li;
                let mut t = v[k];
                for &(blk, c) in &blocks[start[k]..split[k][0]] {
                    t -= blk * out[c as usize - base];
                }
                out[li] = dt_inv[k] * t;
            }
        })
    };
    let backward = |v: &[Vec3], out: &mut [Vec3]| {
        out.par_chunks_mut(SWEEP_CHUNK).enumerate().for_each(|(ci, out)| {
            let base = ci * SWEEP_CHUNK;
            for li in (0..out.len()).rev() {
                let k = base + li;
                let mut t = v[k];
                for &(blk, c) in &blocks[split[k][0]..split[k][1]] {
                    t -= blk * out[c as usize - base];
                }
                out[li] = dt_inv[k] * t;
            }
        })
    };
    let mut t = vec![Vec3::ZERO; n];
    let mut u = vec![Vec3::ZERO; n];
    // B v = t + E^-1 (v + (C - K) t), t = E^-T v.
    let mut split_product = |v: &[Vec3], out: &mut [Vec3]| {
        backward(v, &mut t);
        u.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, us)| {
            for (kk, u) in us.iter_mut().enumerate() {
                let k = ci * CHUNK + kk;
                let mut acc = v[k] - k_diag[k] * t[k];
                for &(blk, c) in &blocks[split[k][1]..start[k + 1]] {
                    acc += blk * t[c as usize];
                }
                *u = acc;
            }
        });
        forward(&u, out);
        out.par_iter_mut().zip(t.par_iter()).for_each(|(o, t)| *o += *t);
    };
    let mut bh = vec![Vec3::ZERO; n];
    forward(rhs, &mut bh);
    let delta0 = sum_by(n, |k| bh[k].dot(dt[k] * bh[k]));
    if delta0 <= 0.0 || !delta0.is_finite() {
        return CgStats::unsolvable(delta0);
    }
    // ŷ = E^T y0, r = b̂ - B ŷ.
    let mut yh: Vec<Vec3> = (0..n)
        .map(|k| {
            let mut acc = dt[k] * y0[k];
            for &(blk, c) in &blocks[split[k][0]..split[k][1]] {
                acc += blk * y0[c as usize];
            }
            acc
        })
        .collect();
    let mut q = vec![Vec3::ZERO; n];
    split_product(&yh, &mut q);
    let mut r: Vec<Vec3> = (0..n).map(|k| bh[k] - q[k]).collect();
    let mut sr: Vec<Vec3> = (0..n).map(|k| dt[k] * r[k]).collect();
    let mut c = sr.clone();
    let mut delta = dot(&r, &sr);
    let eps2 = tol * tol;
    let mut it = 0;
    while it < max_iter && delta > eps2 * delta0 {
        split_product(&c, &mut q);
        let cq = dot(&c, &q);
        if cq.is_nan() || cq <= 0.0 {
            break;
        }
        let alpha = delta / cq;
        let old = delta;
        delta = step_and_precondition(&mut yh, &mut r, &mut sr, &c, &q, &dt, alpha);
        let beta = delta / old;
        c.par_iter_mut().zip(sr.par_iter()).for_each(|(c, s)| *c = *s + *c * beta);
        it += 1;
    }
    let mut y = vec![Vec3::ZERO; n];
    backward(&yh, &mut y);
    sys.solution(&y, x);
    CgStats::after(it, delta, delta0, tol)
}

/// The filtered system of [`solve_ssor`] and [`solve_multigrid`] in the sweep order `order`: Â y = S (b - A z),
/// with z = (I - S) x the prescribed part of the guess `x` and y0 = S x the rest.
struct FilteredSystem<'a> {
    order: &'a [u32],
    a: SweepMatrix,
    s: Vec<Option<Mat3>>,
    z: Vec<Vec3>,
    rhs: Vec<Vec3>,
    y0: Vec<Vec3>,
}

impl<'a> FilteredSystem<'a> {
    fn new(
        a: &BlockMatrix,
        p: &BlockPattern,
        layout: &'a SweepLayout,
        b: &[Vec3],
        filter: &Filter,
        x: &[Vec3],
    ) -> Self {
        let order = &layout.order[..];
        let (am, s) = filtered_sweep_matrix(a, layout, filter);
        let filtered = |i: usize, v: Vec3| s[i].map_or(v, |si| si * v);
        let z: Vec<Vec3> = (0..x.len()).into_par_iter().map(|i| x[i] - filtered(i, x[i])).collect();
        let mut az = vec![Vec3::ZERO; x.len()];
        a.mul(p, &z, &mut az);
        let rhs = order.par_iter().map(|&i| filtered(i as usize, b[i as usize] - az[i as usize])).collect();
        let y0 = order.par_iter().map(|&i| filtered(i as usize, x[i as usize])).collect();
        Self { order, a: am, s, z, rhs, y0 }
    }

    /// x = z + S y, for y in the sweep order.
    fn solution(&self, y: &[Vec3], x: &mut [Vec3]) {
        for (k, &i) in self.order.iter().enumerate() {
            let i = i as usize;
            x[i] = self.z[i] + self.s[i].map_or(y[k], |si| si * y[k]);
        }
    }
}

/// Where the blocks of a model's filtered matrix go in the sweep order (fixed for a pattern and an order,
/// so built once per model): row k is node `order[k]`; per row its diagonal block's index in the pattern,
/// then its off-diagonal blocks as [`SweepMatrix`] keeps them (lower in its sweep range, upper in it, other
/// ranges), each with the pattern index it comes from, its column (a sweep position) and its row's node.
/// Filling a step's matrix is then a parallel copy, with no sorting.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepLayout {
    pub order: Vec<u32>,
    diag: Vec<u32>,
    start: Vec<usize>,
    split: Vec<[usize; 2]>,
    /// Per off-diagonal block: [pattern index, column, row's node].
    src: Vec<[u32; 3]>,
}

impl SweepLayout {
    /// The layout in [`sweep_order`].
    pub fn new(p: &BlockPattern) -> Self {
        let order = sweep_order(p);
        let n = order.len();
        let mut pos = vec![0u32; n];
        for (k, &i) in order.iter().enumerate() {
            pos[i as usize] = k as u32;
        }
        let (mut diag, mut start, mut split) =
            (Vec::with_capacity(n), Vec::with_capacity(n + 1), Vec::with_capacity(n));
        let mut src = Vec::with_capacity(p.cols.len().saturating_sub(n));
        let mut row: Vec<[u32; 3]> = Vec::new();
        for (k, &i) in order.iter().enumerate() {
            let iu = i as usize;
            row.clear();
            for kk in p.row_start[iu]..p.row_start[iu + 1] {
                let c = p.cols[kk];
                if c == i {
                    diag.push(kk as u32);
                } else {
                    row.push([kk as u32, pos[c as usize], i]);
                }
            }
            let [lower, upper] = sort_sweep_row(k, &mut row, |b| b[1]);
            start.push(src.len());
            split.push([src.len() + lower, src.len() + lower + upper]);
            src.extend_from_slice(&row);
        }
        start.push(src.len());
        Self { order, diag, start, split, src }
    }

    pub fn n(&self) -> usize {
        self.order.len()
    }
}

/// The filtered matrix Â = S A S + (I - S) d of [`solve_ssor`] in the sweep order of `layout` (columns are
/// sweep positions), and each node's filter S_i (`None` when free).
pub(crate) fn filtered_sweep_matrix(
    a: &BlockMatrix,
    layout: &SweepLayout,
    filter: &Filter,
) -> (SweepMatrix, Vec<Option<Mat3>>) {
    let n = layout.n();
    let mut s: Vec<Option<Mat3>> = vec![None; n];
    for &(i, m) in &filter.constrained {
        s[i as usize] = Some(m);
    }
    let diag: Vec<Mat3> = layout
        .order
        .par_iter()
        .zip(&layout.diag)
        .map(|(&i, &kk)| {
            let blk = a.blocks[kk as usize];
            match s[i as usize] {
                Some(si) => {
                    let scale = (blk.x_axis.x + blk.y_axis.y + blk.z_axis.z) / 3.0;
                    si * blk * si + (Mat3::IDENTITY - si) * scale
                }
                None => blk,
            }
        })
        .collect();
    let blocks: Vec<(Mat3, u32)> = layout
        .src
        .par_iter()
        .map(|&[kk, col, i]| {
            let mut blk = a.blocks[kk as usize];
            if let Some(si) = s[i as usize] {
                blk = si * blk;
            }
            if let Some(sc) = s[layout.order[col as usize] as usize] {
                blk *= sc;
            }
            (blk, col)
        })
        .collect();
    let diag_inv = diag.par_iter().map(|d| safe_inverse(*d)).collect();
    let m = SweepMatrix { diag, diag_inv, start: layout.start.clone(), split: layout.split.clone(), blocks };
    (m, s)
}

/// [`solve`] on the filtered system of [`solve_ssor`], preconditioned by an aggregation multigrid K-cycle
/// ([`Multigrid`]) instead of SSOR: for stiff cloth, a fraction of SSOR's iterations at a few times the
/// cost of each. Flexible CG (Notay 2000): the K-cycle is not a fixed linear operator, so beta is
/// Polak-Ribiere's, r.(z - z_old) / r_old.z_old, which for a fixed preconditioner is the usual one.
fn solve_multigrid(sys: &FilteredSystem, x: &mut [Vec3], tol: f64, max_iter: usize) -> CgStats {
    let n = x.len();
    let (am, rhs) = (&sys.a, &sys.rhs);
    let mut y = sys.y0.clone();
    let mg = Multigrid::new(am);
    let mut mr = vec![Vec3::ZERO; n];
    mg.apply(am, rhs, &mut mr);
    let delta0 = dot(rhs, &mr);
    if delta0 <= 0.0 || !delta0.is_finite() {
        return CgStats::unsolvable(delta0);
    }
    let mut q = vec![Vec3::ZERO; n];
    am.mul(&y, &mut q);
    let mut r: Vec<Vec3> = (0..n).map(|k| rhs[k] - q[k]).collect();
    mg.apply(am, &r, &mut mr);
    let mut c = mr.clone();
    let mut mr_old = vec![Vec3::ZERO; n];
    let mut delta = dot(&r, &mr);
    let eps2 = tol * tol;
    let mut it = 0;
    while it < max_iter && delta > eps2 * delta0 {
        am.mul(&c, &mut q);
        let cq = dot(&c, &q);
        if cq.is_nan() || cq <= 0.0 {
            break;
        }
        let alpha = delta / cq;
        y.par_iter_mut().zip(c.par_iter()).for_each(|(y, c)| *y += *c * alpha);
        r.par_iter_mut().zip(q.par_iter()).for_each(|(r, q)| *r -= *q * alpha);
        std::mem::swap(&mut mr, &mut mr_old);
        mg.apply(am, &r, &mut mr);
        let old = delta;
        delta = dot(&r, &mr);
        // Flexible (Polak-Ribiere) beta: the K-cycle is not a fixed linear operator.
        let beta = (delta - dot(&r, &mr_old)) / old;
        c.par_iter_mut().zip(mr.par_iter()).for_each(|(c, m)| *c = *m + *c * beta);
        it += 1;
    }
    sys.solution(&y, x);
    CgStats::after(it, delta, delta0, tol)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::math::outer;
    use crate::multigrid::sweep_kind;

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
        let layout = SweepLayout::new(&p);
        for pre in [
            Preconditioner::BlockJacobi,
            Preconditioner::Ssor { omega: 1.0, layout: &layout },
            Preconditioner::Ssor { omega: 1.5, layout: &layout },
            Preconditioner::Multigrid { layout: &layout },
        ] {
            let mut x = x.clone();
            let st = solve(&a, &p, &b, &f, &mut x, 1e-10, 500, pre);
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

    /// A stiff square sheet (a grid of springs much stiffer than its masses, as cloth at a step's time
    /// scale), larger than a sweep range, with contacts (one direction fixed) and pinned nodes.
    #[test]
    fn the_sweep_layout_puts_each_filtered_block_in_its_row_and_kind() {
        // 3600 nodes: two sweep ranges, with nodes constrained along a normal and held.
        let (p, a, _, f, _) = stiff_sheet(60);
        let layout = SweepLayout::new(&p);
        let (m, s) = filtered_sweep_matrix(&a, &layout, &f);
        let filtered = |i: usize, blk: Mat3| match s[i] {
            Some(si) => si * blk,
            None => blk,
        };
        for (k, &i) in layout.order.iter().enumerate() {
            let i = i as usize;
            let d = a.blocks[p.index(i as u32, i as u32)];
            let want = match s[i] {
                Some(si) => si * d * si + (Mat3::IDENTITY - si) * ((d.x_axis.x + d.y_axis.y + d.z_axis.z) / 3.0),
                None => d,
            };
            assert_eq!(m.diag[k], want, "row {k}");
            // The row's blocks: every off-diagonal block of the pattern's row once, filtered on both sides,
            // sorted by kind (lower, upper, other ranges), then column.
            let row = &m.blocks[m.start[k]..m.start[k + 1]];
            assert_eq!(row.len(), p.row_start[i + 1] - p.row_start[i] - 1, "row {k}");
            let keys: Vec<(u8, u32)> = row.iter().map(|&(_, c)| (sweep_kind(k, c), c)).collect();
            assert!(keys.windows(2).all(|w| w[0] < w[1]), "row {k}: {keys:?}");
            let count = |kind: u8| keys.iter().filter(|key| key.0 == kind).count();
            assert_eq!(m.split[k], [m.start[k] + count(0), m.start[k] + count(0) + count(1)], "row {k}");
            for &(blk, c) in row {
                let j = layout.order[c as usize] as usize;
                let want = filtered(i, a.blocks[p.index(i as u32, j as u32)]);
                let want = match s[j] {
                    Some(sj) => want * sj,
                    None => want,
                };
                assert_eq!(blk, want, "row {k}, column {c}");
            }
        }
    }

    pub(crate) fn stiff_sheet(side: usize) -> (BlockPattern, BlockMatrix, Vec<Vec3>, Filter, Vec<Vec3>) {
        let n = side * side;
        let id = |r: usize, c: usize| (r * side + c) as u32;
        let mut pairs = Vec::new();
        for r in 0..side {
            for c in 0..side {
                if c + 1 < side {
                    pairs.push((id(r, c), id(r, c + 1)));
                }
                if r + 1 < side {
                    pairs.push((id(r, c), id(r + 1, c)));
                }
                if r + 1 < side && c + 1 < side {
                    pairs.push((id(r, c), id(r + 1, c + 1)));
                }
            }
        }
        let p = BlockPattern::new(n, pairs.iter().copied());
        let mut a = BlockMatrix::zeros(&p);
        for i in 0..n as u32 {
            a.blocks[p.index(i, i)] += Mat3::IDENTITY * 1.0;
        }
        for (k, &(i, j)) in pairs.iter().enumerate() {
            // Anisotropic couplings, so that the 3x3 blocks are not multiples of the identity.
            let d = Vec3::new(1.0, 0.3 + 0.1 * (k % 3) as f64, 0.2).normalize();
            let kij = Mat3::IDENTITY * 300.0 + outer(d, d) * 700.0;
            a.blocks[p.index(i, i)] += kij;
            a.blocks[p.index(j, j)] += kij;
            a.blocks[p.index(i, j)] -= kij;
            a.blocks[p.index(j, i)] -= kij;
        }
        let b: Vec<Vec3> = (0..n).map(|i| Vec3::new((i as f64 * 0.1).sin(), -1.0, (i as f64 * 0.37).cos())).collect();
        let mut f = Filter::free();
        let mut x = vec![Vec3::ZERO; n];
        for i in (0..n).step_by(97) {
            let nrm = Vec3::new(0.2, 1.0, 0.1).normalize();
            f.constrain(i, Mat3::IDENTITY - outer(nrm, nrm));
            x[i] = nrm * 0.05; // prescribed normal velocity change
        }
        for i in (5..n).step_by(401) {
            f.constrain(i, Mat3::ZERO);
            x[i] = Vec3::new(0.01, 0.0, -0.02);
        }
        (p, a, b, f, x)
    }

    /// On the stiff sheet of `side` x `side` nodes, `better` needs fewer than 1/`factor` of `worse`'s
    /// iterations for the same solution, keeps the prescribed directions exactly, and gives the same bits on
    /// two threads as on one.
    fn assert_better(
        side: usize,
        better: impl Fn(&SweepLayout) -> Preconditioner,
        worse: impl Fn(&SweepLayout) -> Preconditioner,
        factor: usize,
    ) {
        let (p, a, b, f, x0) = stiff_sheet(side);
        let layout = SweepLayout::new(&p);
        let mut seen = layout.order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..p.rows() as u32).collect::<Vec<_>>(), "the sweep order is a permutation");
        let run = |threads: usize, pre: Preconditioner| {
            let mut x = x0.clone();
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let st = pool.install(|| solve(&a, &p, &b, &f, &mut x, 1e-10, 5000, pre));
            (x, st)
        };
        let (xw, w) = run(1, worse(&layout));
        let (xb, bs) = run(1, better(&layout));
        assert!(w.converged && bs.converged, "{bs:?} {w:?}");
        assert!(factor * bs.iterations < w.iterations, "{} iterations against {}", bs.iterations, w.iterations);
        let scale = xw.iter().map(|v| v.length()).fold(0.0, f64::max);
        for (i, (x, y)) in xb.iter().zip(&xw).enumerate() {
            assert!((*x - *y).length() < 1e-6 * scale, "node {i}: {x} against {y}");
        }
        for &(i, si) in &f.constrained {
            let i = i as usize;
            let fixed = |v: Vec3| v - si * v;
            assert!((fixed(xb[i]) - fixed(x0[i])).length() < 1e-12, "node {i}");
        }
        let (x2, st2) = run(2, better(&layout));
        assert_eq!(st2.iterations, bs.iterations);
        assert!(xb.iter().zip(&x2).all(|(a, b)| a.to_array().map(f64::to_bits) == b.to_array().map(f64::to_bits)));
    }

    #[test]
    fn ssor_solves_what_block_jacobi_solves_in_fewer_iterations_on_any_thread_count() {
        // 3600 nodes: two sweep ranges.
        assert_better(60, |layout| Preconditioner::Ssor { omega: 1.0, layout }, |_| Preconditioner::BlockJacobi, 2);
    }

    #[test]
    fn multigrid_solves_what_ssor_solves_in_fewer_iterations_on_any_thread_count() {
        // 6400 nodes: four sweep ranges, three levels. 24 iterations against SSOR's 207 (45 with V-cycles).
        assert_better(
            80,
            |layout| Preconditioner::Multigrid { layout },
            |layout| Preconditioner::Ssor { omega: 1.0, layout },
            6,
        );
    }
}
