//! Symmetric block-sparse matrix with 3x3 blocks (one block row per node), deterministic parallel products,
//! and fixed-order reductions (results independent of the thread count).

use crate::math::{Mat3, Vec3};
use rayon::prelude::*;

/// Rows per parallel work item; fixed so that reductions add partial sums in the same order on any pool.
pub const CHUNK: usize = 512;

/// Sparsity pattern: for each row, the sorted column indices (the diagonal always included).
#[derive(Debug, Clone)]
pub struct BlockPattern {
    pub row_start: Vec<usize>,
    pub cols: Vec<u32>,
}

impl BlockPattern {
    /// From the node pairs that interact (either order; duplicates allowed).
    pub fn new(n: usize, pairs: impl IntoIterator<Item = (u32, u32)>) -> Self {
        let mut rows: Vec<Vec<u32>> = (0..n as u32).map(|i| vec![i]).collect();
        for (a, b) in pairs {
            if a != b {
                rows[a as usize].push(b);
                rows[b as usize].push(a);
            }
        }
        let mut row_start = Vec::with_capacity(n + 1);
        let mut cols = Vec::new();
        row_start.push(0);
        for r in &mut rows {
            r.sort_unstable();
            r.dedup();
            cols.extend_from_slice(r);
            row_start.push(cols.len());
        }
        Self { row_start, cols }
    }

    pub fn rows(&self) -> usize {
        self.row_start.len() - 1
    }

    /// Index of block (r, c) in the block array; panics if the pattern lacks it (a programming error).
    pub fn index(&self, r: u32, c: u32) -> usize {
        let (s, e) = (self.row_start[r as usize], self.row_start[r as usize + 1]);
        s + self.cols[s..e].binary_search(&c).expect("block (r, c) is in the pattern")
    }
}

#[derive(Debug, Clone)]
pub struct BlockMatrix {
    pub blocks: Vec<Mat3>,
}

impl BlockMatrix {
    pub fn zeros(p: &BlockPattern) -> Self {
        Self { blocks: vec![Mat3::ZERO; p.cols.len()] }
    }

    /// y = A x.
    pub fn mul(&self, p: &BlockPattern, x: &[Vec3], y: &mut [Vec3]) {
        y.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, ys)| {
            for (k, yr) in ys.iter_mut().enumerate() {
                *yr = self.row_times(p, ci * CHUNK + k, x);
            }
        });
    }

    /// Row `r` of A x.
    #[inline]
    pub fn row_times(&self, p: &BlockPattern, r: usize, x: &[Vec3]) -> Vec3 {
        let row = p.row_start[r]..p.row_start[r + 1];
        let mut acc = Vec3::ZERO;
        for (b, &c) in self.blocks[row.clone()].iter().zip(&p.cols[row]) {
            acc += *b * x[c as usize];
        }
        acc
    }

    /// The diagonal blocks.
    pub fn diagonal(&self, p: &BlockPattern) -> Vec<Mat3> {
        (0..p.rows()).map(|r| self.blocks[p.index(r as u32, r as u32)]).collect()
    }
}

/// Sum of a per-node quantity, in a fixed order of fixed chunks.
pub fn sum_by<F: Fn(usize) -> f64 + Sync>(n: usize, f: F) -> f64 {
    let partials: Vec<f64> =
        (0..n.div_ceil(CHUNK)).into_par_iter().map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum()).collect();
    partials.iter().sum()
}

pub fn dot(a: &[Vec3], b: &[Vec3]) -> f64 {
    sum_by(a.len(), |i| a[i].dot(b[i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_is_independent_of_thread_count() {
        let a: Vec<Vec3> =
            (0..10_000).map(|i| Vec3::new((i as f64).sin(), (i as f64 * 0.3).cos(), 1e-3 * i as f64)).collect();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| dot(&a, &a));
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| dot(&a, &a));
        assert_eq!(one.to_bits(), two.to_bits());
    }
}
