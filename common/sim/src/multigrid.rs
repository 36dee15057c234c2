//! An aggregation multigrid preconditioner for CG on the filtered system of a step (see
//! [`crate::cg::solve_multigrid`]).
//!
//! Stiff woven cloth makes the step's system badly conditioned: its stretch stiffness over a step is 10^5
//! times the nodes' mass, and CG preconditioned by Gauss-Seidel needs 500-1300 iterations. The slow parts
//! of the error are smooth over the cloth (a whole panel swinging, bending); Gauss-Seidel only damps the
//! rough ones. A hierarchy of coarse levels, each built from the one below by lumping neighbouring nodes
//! into aggregates (unsmoothed aggregation: the coarse unknowns move every node of their aggregate alike),
//! solves the smooth part there, where it is rough.
//!
//! One cycle: a forward Gauss-Seidel sweep, the residual restricted to the coarse level (summed per
//! aggregate), the coarse correction, prolonged back (the same value to every node of the aggregate), and
//! a backward sweep. The coarse correction is a K-cycle's (Notay & Vassilevski 2008): two steps of
//! Krylov acceleration on that level, each preconditioned by a cycle of it, recursively; a dense Cholesky
//! solve on the coarsest level. With plain V-cycles (one cycle of the level below as the correction), a
//! tee in shirting needed 123 CG iterations a draping step; with K-cycles 71, at about 1.3 times the
//! cost of each. With sweeps in the same fixed ranges as [`crate::cg::solve_ssor`]'s, the V-cycle is a
//! fixed symmetric positive definite operator (tested); the K-cycle's dot products make it nonlinear, so
//! CG is flexible around it. Either's result does not depend on the thread count.

use crate::cg::SWEEP_CHUNK;
use crate::math::{Mat3, Vec3};
use crate::sparse::{dot, CHUNK};
use rayon::prelude::*;

/// Nodes at or below which a level is solved directly.
const COARSEST: usize = 64;

/// Nodes above which a level where coarsening stalled is not factored (its dense factor would cost
/// (3n)^3 / 3 operations): it gets a symmetric Gauss-Seidel sweep instead.
const DENSE_MAX: usize = 256;

/// A block-sparse symmetric matrix in sweep order: per row its diagonal block, and its off-diagonal
/// blocks with their columns, first the lower ones inside its sweep range, then the upper ones inside it,
/// then those in other ranges.
#[derive(Debug, Clone)]
pub struct SweepMatrix {
    pub diag: Vec<Mat3>,
    pub diag_inv: Vec<Mat3>,
    pub start: Vec<usize>,
    /// Per row, where its upper blocks start and where the other ranges' start.
    pub split: Vec<[usize; 2]>,
    pub blocks: Vec<(Mat3, u32)>,
}

impl SweepMatrix {
    /// From rows already in sweep order: per row, its diagonal block and its off-diagonal (column, block)s.
    pub fn from_rows(diag: Vec<Mat3>, mut rows: Vec<Vec<(u32, Mat3)>>) -> Self {
        let n = diag.len();
        // Per row, sorted into lower / upper / other ranges; its number of lower and upper blocks.
        let counts: Vec<[usize; 2]> =
            rows.par_iter_mut().enumerate().map(|(k, row)| sort_sweep_row(k, row, |&(c, _)| c)).collect();
        let mut start = Vec::with_capacity(n + 1);
        let mut split = Vec::with_capacity(n);
        let mut blocks = Vec::with_capacity(rows.iter().map(Vec::len).sum());
        for (row, [lower, upper]) in rows.iter().zip(counts) {
            start.push(blocks.len());
            split.push([blocks.len() + lower, blocks.len() + lower + upper]);
            blocks.extend(row.iter().map(|&(c, b)| (b, c)));
        }
        start.push(blocks.len());
        let diag_inv = diag.par_iter().map(|d| safe_inverse(*d)).collect();
        Self { diag, diag_inv, start, split, blocks }
    }

    pub fn n(&self) -> usize {
        self.diag.len()
    }

    /// y = A x.
    pub fn mul(&self, x: &[Vec3], y: &mut [Vec3]) {
        y.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, ys)| {
            for (kk, y) in ys.iter_mut().enumerate() {
                let k = ci * CHUNK + kk;
                let mut acc = self.diag[k] * x[k];
                for &(b, c) in &self.blocks[self.start[k]..self.start[k + 1]] {
                    acc += b * x[c as usize];
                }
                *y = acc;
            }
        });
    }

    /// One Gauss-Seidel sweep on A z = r, forward or backward, updating `z` in place (`from_zero`: z is 0 on
    /// entry, and the blocks it would multiply are skipped). The sweep ranges ([`SWEEP_CHUNK`] rows) are
    /// coloured so that no two coupled ranges share a colour ([`Self::range_colours`]); the colours sweep one
    /// after the other and the ranges of a colour in parallel, so that every row sees its neighbours' latest
    /// values, as one sequential sweep in that order would. (Ranges swept at once with each other's old
    /// values, as SSOR's are, made the cycle indefinite.)
    pub fn sweep(&self, r: &[Vec3], z: &mut [Vec3], forward: bool, from_zero: bool, colours: &[u8]) {
        let n_colours = colours.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
        let mut z_in = Vec::new();
        for step in 0..n_colours {
            let colour = if forward { step } else { n_colours - 1 - step } as u8;
            if n_colours > 1 {
                z_in.clear();
                z_in.extend_from_slice(z);
            }
            z.par_chunks_mut(SWEEP_CHUNK).enumerate().filter(|(ci, _)| colours[*ci] == colour).for_each(|(ci, zs)| {
                let base = ci * SWEEP_CHUNK;
                let len = zs.len();
                let one = |zs: &mut [Vec3], li: usize| {
                    let k = base + li;
                    let mut t = r[k];
                    let in_range = self.start[k]..if from_zero { self.split[k][0] } else { self.split[k][1] };
                    for &(b, c) in &self.blocks[in_range] {
                        t -= b * zs[c as usize - base];
                    }
                    for &(b, c) in &self.blocks[self.split[k][1]..self.start[k + 1]] {
                        t -= b * z_in[c as usize];
                    }
                    zs[li] = self.diag_inv[k] * t;
                };
                if forward {
                    (0..len).for_each(|li| one(zs, li));
                } else {
                    (0..len).rev().for_each(|li| one(zs, li));
                }
            });
        }
    }

    /// r - A z right after a forward [`Self::sweep`] from zero: each row's equation then holds with the
    /// values swept before it, so what is left is the couplings to the rows swept after it (upper in its
    /// range, or in a range of a later colour), at half the cost of a product with A.
    pub fn residual_after_forward(&self, z: &[Vec3], colours: &[u8], out: &mut [Vec3]) {
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, os)| {
            for (kk, o) in os.iter_mut().enumerate() {
                let k = ci * CHUNK + kk;
                let colour = colours[k / SWEEP_CHUNK];
                let mut acc = Vec3::ZERO;
                for &(b, c) in &self.blocks[self.split[k][0]..self.split[k][1]] {
                    acc -= b * z[c as usize];
                }
                for &(b, c) in &self.blocks[self.split[k][1]..self.start[k + 1]] {
                    if colours[c as usize / SWEEP_CHUNK] > colour {
                        acc -= b * z[c as usize];
                    }
                }
                *o = acc;
            }
        });
    }

    /// A colour per sweep range, greedily in range order: the least colour none of its coupled ranges has.
    pub fn range_colours(&self) -> Vec<u8> {
        let ranges = self.n().div_ceil(SWEEP_CHUNK);
        let mut colours: Vec<u8> = Vec::with_capacity(ranges);
        for ri in 0..ranges {
            let mut taken = 0u64;
            for k in ri * SWEEP_CHUNK..((ri + 1) * SWEEP_CHUNK).min(self.n()) {
                for &(_, c) in &self.blocks[self.split[k][1]..self.start[k + 1]] {
                    let rc = c as usize / SWEEP_CHUNK;
                    if rc < ri {
                        taken |= 1 << colours[rc].min(63);
                    }
                }
            }
            colours.push(taken.trailing_ones().min(63) as u8);
        }
        colours
    }
}

/// Where column `c` of row `k` goes in a [`SweepMatrix`] row: 0 lower in the row's sweep range, 1 upper in
/// it, 2 in another range.
pub fn sweep_kind(k: usize, c: u32) -> u8 {
    if c as usize / SWEEP_CHUNK != k / SWEEP_CHUNK {
        2
    } else {
        u8::from(c as usize > k)
    }
}

/// Sorts the off-diagonal entries of row `k` (column `col` of each) as a [`SweepMatrix`] keeps them: by
/// [`sweep_kind`], then column; returns how many are lower and how many upper in the row's range.
pub fn sort_sweep_row<T>(k: usize, row: &mut [T], col: impl Fn(&T) -> u32) -> [usize; 2] {
    row.sort_by_key(|e| (sweep_kind(k, col(e)), col(e)));
    let count = |kind: u8| row.iter().filter(|e| sweep_kind(k, col(e)) == kind).count();
    [count(0), count(1)]
}

/// The inverse of a diagonal block (the identity for a singular one, which SPD systems do not have).
pub fn safe_inverse(d: Mat3) -> Mat3 {
    if d.determinant().abs() > 1e-300 {
        d.inverse()
    } else {
        Mat3::IDENTITY
    }
}

/// A level of the hierarchy below the finest: the aggregate of each node of the level above, and this
/// level's matrix (the Galerkin product P^T A P).
#[derive(Debug)]
struct Coarse {
    aggregate: Vec<u32>,
    a: SweepMatrix,
    colours: Vec<u8>,
}

/// The hierarchy over a fine matrix, down to a level of at most [`COARSEST`] nodes (or where coarsening
/// stalls), solved there by a dense Cholesky factor, or swept if it is larger than [`DENSE_MAX`].
#[derive(Debug)]
pub struct Multigrid {
    fine_colours: Vec<u8>,
    levels: Vec<Coarse>,
    /// The coarsest level's dense Cholesky factor (row-major lower triangle, 3n x 3n), if factored.
    chol: Option<(Vec<f64>, usize)>,
}

impl Multigrid {
    pub fn new(fine: &SweepMatrix) -> Self {
        Self::build(fine, COARSEST, DENSE_MAX)
    }

    /// [`Self::new`] with the limits as arguments.
    fn build(fine: &SweepMatrix, coarsest: usize, dense_max: usize) -> Self {
        let mut levels: Vec<Coarse> = Vec::new();
        loop {
            let a = levels.last().map_or(fine, |l| &l.a);
            if a.n() <= coarsest {
                break;
            }
            let aggregate = aggregate(a, 0.08 * 0.5f64.powi(levels.len() as i32));
            let nc = aggregate.iter().filter(|&&g| g != u32::MAX).map(|&g| g as usize + 1).max().unwrap_or(0);
            if nc * 10 > a.n() * 9 {
                break; // no longer coarsening: solve this level directly
            }
            let coarse = galerkin(a, &aggregate, nc);
            let colours = coarse.range_colours();
            levels.push(Coarse { aggregate, a: coarse, colours });
        }
        let last = levels.last().map_or(fine, |l| &l.a);
        let chol = (last.n() <= dense_max).then(|| dense_cholesky(last));
        Self { fine_colours: fine.range_colours(), levels, chol }
    }

    /// The sweep-range colours of level `level` (0: the fine matrix).
    fn colours(&self, level: usize) -> &[u8] {
        if level == 0 {
            &self.fine_colours
        } else {
            &self.levels[level - 1].colours
        }
    }

    /// z = M^-1 r for the fine matrix `fine` this hierarchy was built on: the K-cycle (each coarse
    /// level's correction two steps of Krylov acceleration, [`Self::krylov`]). Nonlinear in r: CG must be
    /// flexible around it.
    pub fn apply(&self, fine: &SweepMatrix, r: &[Vec3], z: &mut [Vec3]) {
        self.cycle(0, fine, r, z, true);
    }

    /// One cycle on level `level` (matrix `a`): a forward sweep, the coarse correction of the residual
    /// (`krylov`: accelerated, else one cycle of the level below), a backward sweep.
    fn cycle(&self, level: usize, a: &SweepMatrix, r: &[Vec3], z: &mut [Vec3], krylov: bool) {
        let colours = self.colours(level);
        if level == self.levels.len() {
            match &self.chol {
                Some((l, n)) => solve_dense(l, *n, r, z),
                None => {
                    z.iter_mut().for_each(|v| *v = Vec3::ZERO);
                    a.sweep(r, z, true, true, colours);
                    a.sweep(r, z, false, false, colours);
                }
            }
            return;
        }
        let below = &self.levels[level];
        z.iter_mut().for_each(|v| *v = Vec3::ZERO);
        a.sweep(r, z, true, true, colours);
        let mut rest = vec![Vec3::ZERO; a.n()];
        a.residual_after_forward(z, colours, &mut rest);
        let nc = below.a.n();
        let mut rc = vec![Vec3::ZERO; nc];
        for (k, &g) in below.aggregate.iter().enumerate() {
            if g != u32::MAX {
                rc[g as usize] += rest[k];
            }
        }
        let mut zc = vec![Vec3::ZERO; nc];
        if krylov && level + 1 < self.levels.len() {
            self.krylov(level + 1, &below.a, &rc, &mut zc);
        } else {
            self.cycle(level + 1, &below.a, &rc, &mut zc, krylov);
        }
        for (k, &g) in below.aggregate.iter().enumerate() {
            if g != u32::MAX {
                z[k] += zc[g as usize];
            }
        }
        a.sweep(r, z, false, false, colours);
    }

    /// The K-cycle's coarse correction (Notay & Vassilevski 2008): z minimising the energy of the error
    /// of a z = r over the span of c1 = B r and c2 = B (r - t c1), B one cycle of this level and t the
    /// best step along c1. Two steps of flexible CG, in closed form. Unsmoothed aggregation's coarse
    /// corrections are too small (a constant per aggregate has more energy than the smooth error it
    /// stands for) and the error of an inexact coarse solve compounds from level to level; the two steps
    /// scale the correction and correct it again. While draping shirting, CG needed 40-48 % fewer
    /// iterations than with V-cycles (a flared skirt 148 -> 85 a step).
    fn krylov(&self, level: usize, a: &SweepMatrix, r: &[Vec3], z: &mut [Vec3]) {
        let n = a.n();
        let mut c1 = vec![Vec3::ZERO; n];
        self.cycle(level, a, r, &mut c1, true);
        let mut v1 = vec![Vec3::ZERO; n];
        a.mul(&c1, &mut v1);
        let (rho1, alpha1) = (dot(&c1, &v1), dot(&c1, r));
        if rho1 <= 0.0 || !rho1.is_finite() {
            z.copy_from_slice(&c1);
            return;
        }
        let t = alpha1 / rho1;
        let r2: Vec<Vec3> = r.iter().zip(&v1).map(|(r, v)| *r - *v * t).collect();
        let mut c2 = vec![Vec3::ZERO; n];
        self.cycle(level, a, &r2, &mut c2, true);
        let mut v2 = vec![Vec3::ZERO; n];
        a.mul(&c2, &mut v2);
        let (gamma, beta, alpha2) = (dot(&c2, &v1), dot(&c2, &v2), dot(&c2, &r2));
        let rho2 = beta - gamma * gamma / rho1;
        if rho2 <= 1e-12 * beta.abs() || !rho2.is_finite() {
            z.iter_mut().zip(&c1).for_each(|(z, c)| *z = *c * t);
            return;
        }
        let (s1, s2) = (t - gamma * alpha2 / (rho1 * rho2), alpha2 / rho2);
        z.iter_mut().zip(c1.iter().zip(&c2)).for_each(|(z, (c1, c2))| *z = *c1 * s1 + *c2 * s2);
    }
}

/// z = A^-1 r by the dense Cholesky factor `l` (3n x 3n, [`dense_cholesky`]).
fn solve_dense(l: &[f64], n: usize, r: &[Vec3], z: &mut [Vec3]) {
    let mut y: Vec<f64> = r.iter().flat_map(|v| v.to_array()).collect();
    for i in 0..n {
        let mut s = y[i];
        for j in 0..i {
            s -= l[i * n + j] * y[j];
        }
        y[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = y[i];
        for j in i + 1..n {
            s -= l[j * n + i] * y[j];
        }
        y[i] = s / l[i * n + i];
    }
    for (k, v) in z.iter_mut().enumerate() {
        *v = Vec3::new(y[3 * k], y[3 * k + 1], y[3 * k + 2]);
    }
}

/// Frobenius norm of a block.
fn norm(m: &Mat3) -> f64 {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

/// Greedy aggregation over the strong couplings (|A_ij| >= theta sqrt(|A_ii| |A_jj|); 0.08 on the finest
/// level, halved on each coarser one, as usual in smoothed aggregation):
/// in sweep order, a node with no aggregated strong neighbour starts an aggregate with its free strong
/// neighbours; then every node left joins the aggregate of its strongest aggregated neighbour, or starts
/// its own. A node with no strong coupling belongs to no aggregate (`u32::MAX`): a node held in place by
/// static friction is coupled to nothing, and Gauss-Seidel solves it exactly. Returns the aggregate of each
/// node, numbered in the order they were started.
fn aggregate(a: &SweepMatrix, theta: f64) -> Vec<u32> {
    let n = a.n();
    let dn: Vec<f64> = a.diag.par_iter().map(norm).collect();
    // Per node, its strong neighbours and their coupling strength, in row order.
    let strong: Vec<Vec<(usize, f64)>> = (0..n)
        .into_par_iter()
        .map(|k| {
            a.blocks[a.start[k]..a.start[k + 1]]
                .iter()
                .filter_map(|&(b, c)| {
                    let s = norm(&b);
                    (s >= theta * (dn[k] * dn[c as usize]).sqrt()).then_some((c as usize, s))
                })
                .collect()
        })
        .collect();
    let mut agg = vec![u32::MAX; n];
    let mut count = 0u32;
    for k in 0..n {
        if agg[k] != u32::MAX || strong[k].is_empty() || strong[k].iter().any(|&(c, _)| agg[c] != u32::MAX) {
            continue;
        }
        agg[k] = count;
        for &(c, _) in &strong[k] {
            agg[c] = count;
        }
        count += 1;
    }
    let first = agg.clone();
    for (k, g) in agg.iter_mut().enumerate() {
        if *g != u32::MAX {
            continue;
        }
        let best = strong[k].iter().filter(|&&(c, _)| first[c] != u32::MAX).fold(
            None,
            |best: Option<(usize, f64)>, &(c, s)| match best {
                Some((_, bs)) if bs >= s => best,
                _ => Some((c, s)),
            },
        );
        *g = match best {
            Some((c, _)) => first[c],
            None if strong[k].is_empty() => u32::MAX, // coupled to nothing: the sweeps solve it exactly
            None => {
                count += 1;
                count - 1
            }
        };
    }
    agg
}

/// P^T A P for the piecewise-constant prolongation P of `aggregate`: block (I, J) is the sum of the blocks
/// (i, j) with i in I and j in J, added in the fine matrix's row order.
fn galerkin(a: &SweepMatrix, aggregate: &[u32], nc: usize) -> SweepMatrix {
    // The fine rows of each aggregate, in row order (a counting sort).
    let mut members_start = vec![0usize; nc + 1];
    for &g in aggregate.iter().filter(|&&g| g != u32::MAX) {
        members_start[g as usize + 1] += 1;
    }
    for g in 0..nc {
        members_start[g + 1] += members_start[g];
    }
    let mut fill = members_start.clone();
    let mut members = vec![0u32; members_start[nc]];
    for (k, &g) in aggregate.iter().enumerate().filter(|(_, &g)| g != u32::MAX) {
        members[fill[g as usize]] = k as u32;
        fill[g as usize] += 1;
    }
    let (diag, rows): (Vec<Mat3>, Vec<Vec<(u32, Mat3)>>) = (0..nc)
        .into_par_iter()
        .map(|g| {
            let mut diag = Mat3::ZERO;
            let mut row: Vec<(u32, Mat3)> = Vec::new();
            for &k in &members[members_start[g]..members_start[g + 1]] {
                let k = k as usize;
                diag += a.diag[k];
                for &(b, c) in &a.blocks[a.start[k]..a.start[k + 1]] {
                    let gc = aggregate[c as usize];
                    if gc == u32::MAX {
                        continue;
                    }
                    if gc as usize == g {
                        diag += b;
                    } else {
                        row.push((gc, b));
                    }
                }
            }
            row.sort_by_key(|&(c, _)| c); // stable: equal columns keep their order
            let mut out: Vec<(u32, Mat3)> = Vec::with_capacity(row.len());
            for (c, b) in row {
                match out.last_mut() {
                    Some(last) if last.0 == c => last.1 += b,
                    _ => out.push((c, b)),
                }
            }
            (diag, out)
        })
        .unzip();
    SweepMatrix::from_rows(diag, rows)
}

/// The dense lower Cholesky factor of a small level (3n x 3n, row-major); a pivot that is not positive
/// (round-off on a near-singular level) is replaced by a small positive one, which only weakens the
/// preconditioner.
fn dense_cholesky(a: &SweepMatrix) -> (Vec<f64>, usize) {
    let n = 3 * a.n();
    let mut m = vec![0.0; n * n];
    let mut put = |r: usize, c: usize, b: &Mat3| {
        for i in 0..3 {
            for j in 0..3 {
                m[(3 * r + i) * n + 3 * c + j] = b.col(j)[i];
            }
        }
    };
    for k in 0..a.n() {
        put(k, k, &a.diag[k]);
        for &(b, c) in &a.blocks[a.start[k]..a.start[k + 1]] {
            put(k, c as usize, &b);
        }
    }
    let scale = (0..n).map(|i| m[i * n + i].abs()).fold(0.0, f64::max).max(1e-300);
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        let d = if d > 1e-12 * scale { d.sqrt() } else { (1e-12 * scale).sqrt() };
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = s / d;
        }
    }
    (m, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cg::{filtered_sweep_matrix, tests::stiff_sheet, SweepLayout};

    fn sheet_matrix(side: usize) -> SweepMatrix {
        let (p, a, _, f, _) = stiff_sheet(side);
        filtered_sweep_matrix(&a, &SweepLayout::new(&p), &f).0
    }

    fn wave(n: usize, phase: f64) -> Vec<Vec3> {
        (0..n).map(|i| Vec3::new((i as f64 * 0.13 + phase).sin(), (i as f64 * 0.071).cos(), phase)).collect()
    }

    #[test]
    fn the_residual_after_a_forward_sweep_is_r_minus_a_z() {
        let a = sheet_matrix(80);
        let colours = a.range_colours();
        assert!(colours.iter().any(|&c| c > 0), "several colours: {colours:?}");
        let r = wave(a.n(), 0.3);
        let mut z = vec![Vec3::ZERO; a.n()];
        a.sweep(&r, &mut z, true, true, &colours);
        let mut full = vec![Vec3::ZERO; a.n()];
        a.mul(&z, &mut full);
        let mut rest = vec![Vec3::ZERO; a.n()];
        a.residual_after_forward(&z, &colours, &mut rest);
        let scale = r.iter().map(|v| v.length()).fold(0.0, f64::max);
        for k in 0..a.n() {
            assert!((r[k] - full[k] - rest[k]).length() < 1e-9 * scale, "row {k}");
        }
    }

    #[test]
    fn the_v_cycle_is_symmetric_positive_definite() {
        let a = sheet_matrix(80);
        let mg = Multigrid::new(&a);
        assert!(mg.levels.len() >= 2 && mg.chol.is_some(), "{} levels", mg.levels.len());
        assert_symmetric_positive(&a, &mg);
        // A coarsest level too large to factor is swept instead.
        let swept = Multigrid::build(&a, 2000, 0);
        assert!(!swept.levels.is_empty() && swept.chol.is_none());
        assert_symmetric_positive(&a, &swept);
    }

    #[test]
    fn the_k_cycle_corrects_more_than_the_v_cycle() {
        // r = A x for a known x: the error of one application is x - M r, measured in the energy norm.
        let side = 80;
        let (p, full, _, f, _) = stiff_sheet(side);
        let layout = SweepLayout::new(&p);
        let a = filtered_sweep_matrix(&full, &layout, &f).0;
        let order = &layout.order;
        let mg = Multigrid::new(&a);
        assert!(mg.levels.len() >= 3, "{} levels: the K-cycle needs two coarse levels", mg.levels.len());
        // A smooth displacement of the sheet (row k of the matrix is node order[k]).
        let x: Vec<Vec3> = order
            .iter()
            .map(|&i| {
                let i = i as usize;
                let (u, v) = ((i / side) as f64 / side as f64, (i % side) as f64 / side as f64);
                Vec3::new(0.3 * (2.0 * u).sin(), (3.0 * u).sin() * (2.0 * v).cos(), u * v)
            })
            .collect();
        let mut r = vec![Vec3::ZERO; a.n()];
        a.mul(&x, &mut r);
        let energy_error = |krylov: bool| {
            let mut z = vec![Vec3::ZERO; a.n()];
            mg.cycle(0, &a, &r, &mut z, krylov);
            let e: Vec<Vec3> = x.iter().zip(&z).map(|(x, z)| *x - *z).collect();
            let mut ae = vec![Vec3::ZERO; a.n()];
            a.mul(&e, &mut ae);
            dot(&e, &ae).sqrt()
        };
        let (k, v) = (energy_error(true), energy_error(false));
        assert!(k < 0.9 * v, "K-cycle error {k}, V-cycle error {v}");
    }

    fn assert_symmetric_positive(a: &SweepMatrix, mg: &Multigrid) {
        let (u, v) = (wave(a.n(), 0.1), wave(a.n(), 1.7));
        let (mut mu, mut mv) = (vec![Vec3::ZERO; a.n()], vec![Vec3::ZERO; a.n()]);
        mg.cycle(0, a, &u, &mut mu, false);
        mg.cycle(0, a, &v, &mut mv, false);
        let (uv, vu) = (dot(&u, &mv), dot(&v, &mu));
        assert!((uv - vu).abs() < 1e-9 * uv.abs().max(vu.abs()), "u.Mv {uv}, v.Mu {vu}");
        assert!(dot(&u, &mu) > 0.0 && dot(&v, &mv) > 0.0);
    }
}
