//! A uniform spatial hash grid for proximity queries between many small moving boxes: cloth self-collision,
//! rebuilt every step (Teschner et al. 2003, "Optimized Spatial Hashing for Collision Detection of Deformable
//! Objects").
//!
//! Items are boxes (inflate triangle or edge boxes by the contact thickness; points are zero-size boxes). Each
//! item is entered in every cell of side `cell_size` its box touches; a query box gathers the items of its
//! cells and keeps those whose box really overlaps. The table is a sorted array, not a `HashMap`, so there is
//! no iteration-order randomness: results come back sorted by id, the same on every run and thread count.
//! Choose `cell_size` about the size of a typical item (the cloth edge length): much smaller multiplies the
//! cells per item, much larger the candidates per cell.

use crate::aabb::Aabb;
use crate::error::GeomError;
use crate::math::Vec3;
use crate::tri_mesh::check_count;
use rayon::prelude::*;

/// Cells one item may cover before the build refuses; beyond it the cell size is surely wrong for the data.
pub const MAX_CELLS_PER_ITEM: u128 = 1 << 15;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Entry {
    cell: [i64; 3],
    id: u32,
}

/// Items binned by grid cell; see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialHash {
    cell_size: f64,
    inv_cell_size: f64,
    boxes: Vec<Aabb>,
    /// Per item, the lowest cell its box touches.
    first_cells: Vec<[i64; 3]>,
    /// `entries[bucket_starts[b]..bucket_starts[b + 1]]` are the entries of hash bucket `b`, in id order.
    bucket_starts: Vec<usize>,
    entries: Vec<Entry>,
    bucket_bits: u32,
    /// Smallest and largest occupied cell per axis; queries are clipped to it.
    cell_min: [i64; 3],
    cell_max: [i64; 3],
}

impl SpatialHash {
    /// Bins boxes; item ids are their indices. Empty boxes are stored but occupy no cell.
    pub fn from_aabbs(cell_size: f64, aabbs: &[Aabb]) -> Result<Self, GeomError> {
        let inv_cell_size = 1.0 / cell_size;
        if !(cell_size > 0.0 && cell_size.is_finite() && inv_cell_size.is_finite()) {
            return Err(GeomError::InvalidCellSize(cell_size));
        }
        check_count("spatial hash item", aabbs.len())?;
        let mut entries = Vec::with_capacity(aabbs.len());
        let mut first_cells = vec![[0; 3]; aabbs.len()];
        let (mut cell_min, mut cell_max) = ([i64::MAX; 3], [i64::MIN; 3]);
        for (index, b) in aabbs.iter().enumerate() {
            let finite = b.min.is_finite() && b.max.is_finite();
            if b.min.is_nan() || b.max.is_nan() || !(b.is_empty() || finite) {
                return Err(GeomError::NonFiniteAabb { index, min: b.min.to_array(), max: b.max.to_array() });
            }
            if b.is_empty() {
                continue;
            }
            let (lo, hi) = (cell_of(b.min, inv_cell_size), cell_of(b.max, inv_cell_size));
            first_cells[index] = lo;
            let cells = cell_count(lo, hi);
            if cells > MAX_CELLS_PER_ITEM {
                return Err(GeomError::TooManyCells { index, cells, limit: MAX_CELLS_PER_ITEM });
            }
            for axis in 0..3 {
                cell_min[axis] = cell_min[axis].min(lo[axis]);
                cell_max[axis] = cell_max[axis].max(hi[axis]);
            }
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        entries.push(Entry { cell: [x, y, z], id: index as u32 });
                    }
                }
            }
        }
        // Counting sort by bucket: stable, so each bucket keeps entries in id order.
        let bucket_bits = entries.len().max(1).next_power_of_two().trailing_zeros();
        let mut bucket_starts = vec![0usize; (1usize << bucket_bits) + 1];
        for e in &entries {
            bucket_starts[bucket_of(e.cell, bucket_bits) + 1] += 1;
        }
        for b in 1..bucket_starts.len() {
            bucket_starts[b] += bucket_starts[b - 1];
        }
        let mut fill = bucket_starts.clone();
        let mut sorted = vec![Entry { cell: [0; 3], id: 0 }; entries.len()];
        for e in entries {
            let b = bucket_of(e.cell, bucket_bits);
            sorted[fill[b]] = e;
            fill[b] += 1;
        }
        Ok(Self {
            cell_size,
            inv_cell_size,
            boxes: aabbs.to_vec(),
            first_cells,
            bucket_starts,
            entries: sorted,
            bucket_bits,
            cell_min,
            cell_max,
        })
    }

    /// Bins points (zero-size boxes).
    pub fn from_points(cell_size: f64, points: &[Vec3]) -> Result<Self, GeomError> {
        let boxes: Vec<Aabb> = points.iter().map(|&p| Aabb::from_point(p)).collect();
        Self::from_aabbs(cell_size, &boxes)
    }

    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// Number of items (including empty boxes).
    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    /// Ids of the items whose (closed) box overlaps `aabb`, increasing; `out` is cleared first. A box with a
    /// NaN bound finds nothing; infinite bounds are fine (they are clipped to the occupied cells).
    pub fn query(&self, aabb: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        if self.entries.is_empty() || aabb.is_empty() {
            return;
        }
        let (mut lo, mut hi) = (cell_of(aabb.min, self.inv_cell_size), cell_of(aabb.max, self.inv_cell_size));
        for axis in 0..3 {
            lo[axis] = lo[axis].max(self.cell_min[axis]);
            hi[axis] = hi[axis].min(self.cell_max[axis]);
            if lo[axis] > hi[axis] {
                return;
            }
        }
        let in_range = |c: [i64; 3]| (0..3).all(|a| c[a] >= lo[a] && c[a] <= hi[a]);
        if cell_count(lo, hi) > self.entries.len() as u128 {
            // A query box spanning more cells than there are entries: scanning the entries is cheaper.
            out.extend(self.entries.iter().filter(|e| in_range(e.cell)).map(|e| e.id));
        } else {
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        let cell = [x, y, z];
                        let b = bucket_of(cell, self.bucket_bits);
                        let bucket = &self.entries[self.bucket_starts[b]..self.bucket_starts[b + 1]];
                        out.extend(bucket.iter().filter(|e| e.cell == cell).map(|e| e.id));
                    }
                }
            }
        }
        if lo != hi {
            // Several cells: an item may be in more than one. (One cell's bucket holds its items in id order.)
            out.sort_unstable();
            out.dedup();
        }
        out.retain(|&id| self.boxes[id as usize].intersects(aabb));
    }

    /// Items within `radius` of `p` in the box sense (their box overlaps the cube of half-side `radius`).
    pub fn query_point(&self, p: Vec3, radius: f64, out: &mut Vec<u32>) {
        self.query(&Aabb::from_point(p).inflated(radius), out);
    }

    /// All pairs `[i, j]`, `i < j`, of items whose boxes overlap, each once: the broad phase among one set
    /// (for example cloth edges against cloth edges). Two items meet in every cell both boxes touch; the pair
    /// is taken in the first of them only (the lowest on every axis), so the buckets are scanned in parallel
    /// and nothing needs deduplicating. The order is by bucket, then by id: fixed by the boxes and the cell
    /// size, whatever the thread count, but not sorted.
    pub fn overlapping_pairs(&self) -> Vec<[u32; 2]> {
        let pairs: Vec<[u32; 2]> = (0..self.bucket_starts.len() - 1)
            .into_par_iter()
            .with_min_len(256)
            .flat_map_iter(|b| {
                let bucket = &self.entries[self.bucket_starts[b]..self.bucket_starts[b + 1]];
                bucket.iter().enumerate().flat_map(move |(k, e)| {
                    bucket[k + 1..].iter().filter(move |f| f.cell == e.cell && f.id != e.id).filter_map(move |f| {
                        let (i, j) = (e.id.min(f.id), e.id.max(f.id));
                        let (fi, fj) = (self.first_cells[i as usize], self.first_cells[j as usize]);
                        let first = (0..3).all(|a| e.cell[a] == fi[a].max(fj[a]));
                        (first && self.boxes[i as usize].intersects(&self.boxes[j as usize])).then_some([i, j])
                    })
                })
            })
            .collect();
        pairs
    }
}

/// The cell holding `p`. `as` saturates, so huge coordinates land in the extreme cells instead of wrapping.
fn cell_of(p: Vec3, inv_cell_size: f64) -> [i64; 3] {
    [(p.x * inv_cell_size).floor() as i64, (p.y * inv_cell_size).floor() as i64, (p.z * inv_cell_size).floor() as i64]
}

/// Cells of the block `lo..=hi`, saturating: two axes of 2^64 cells each would wrap a plain product to 0.
fn cell_count(lo: [i64; 3], hi: [i64; 3]) -> u128 {
    (0..3).map(|a| (hi[a] as i128 - lo[a] as i128 + 1).max(0) as u128).fold(1, u128::saturating_mul)
}

/// Teschner's prime hash, then a Fibonacci multiply so the top bits (the bucket) mix all three coordinates.
fn bucket_of(cell: [i64; 3], bits: u32) -> usize {
    let h = (cell[0] as u64).wrapping_mul(73_856_093)
        ^ (cell[1] as u64).wrapping_mul(19_349_663)
        ^ (cell[2] as u64).wrapping_mul(83_492_791);
    if bits == 0 {
        return 0;
    }
    (h.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - bits)) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_boxes(rng: &mut ChaCha8Rng, n: usize, world: f64, size: f64) -> Vec<Aabb> {
        (0..n)
            .map(|_| {
                let c =
                    Vec3::new(rng.gen_range(-world..world), rng.gen_range(-world..world), rng.gen_range(-world..world));
                let e = Vec3::new(rng.gen_range(0.0..size), rng.gen_range(0.0..size), rng.gen_range(0.0..size));
                Aabb::new(c - e, c + e)
            })
            .collect()
    }

    #[test]
    fn queries_and_pairs_match_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let boxes = random_boxes(&mut rng, 600, 10.0, 0.8);
        let hash = SpatialHash::from_aabbs(1.0, &boxes).unwrap();
        let mut out = Vec::new();
        for q in random_boxes(&mut rng, 300, 12.0, 2.0)
            .iter()
            .chain([Aabb::new(Vec3::splat(-1e300), Vec3::splat(1e300))].iter())
        {
            hash.query(q, &mut out);
            let brute: Vec<u32> = (0..boxes.len() as u32).filter(|&i| boxes[i as usize].intersects(q)).collect();
            assert_eq!(out, brute);
        }
        let mut brute_pairs = Vec::new();
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                if boxes[i].intersects(&boxes[j]) {
                    brute_pairs.push([i as u32, j as u32]);
                }
            }
        }
        let mut pairs = hash.overlapping_pairs();
        pairs.sort_unstable();
        assert_eq!(pairs, brute_pairs);
    }

    #[test]
    fn points_negative_cells_and_odd_inputs() {
        let pts = [Vec3::new(-0.5, -0.5, -0.5), Vec3::new(0.5, 0.5, 0.5), Vec3::new(-3.0, 0.0, 0.0)];
        let hash = SpatialHash::from_points(1.0, &pts).unwrap();
        let mut out = Vec::new();
        hash.query_point(Vec3::ZERO, 0.6, &mut out);
        assert_eq!(out, vec![0, 1]);
        hash.query(&Aabb::new(Vec3::NAN, Vec3::ONE), &mut out);
        assert!(out.is_empty());
        assert_eq!(SpatialHash::from_points(0.0, &pts), Err(GeomError::InvalidCellSize(0.0)));
        assert!(SpatialHash::from_points(f64::NAN, &pts).is_err());
        assert!(matches!(
            SpatialHash::from_points(1.0, &[Vec3::new(f64::NAN, 0.0, 0.0)]),
            Err(GeomError::NonFiniteAabb { index: 0, .. })
        ));
        assert!(matches!(
            SpatialHash::from_aabbs(1e-3, &[Aabb::new(Vec3::ZERO, Vec3::ONE)]),
            Err(GeomError::TooManyCells { index: 0, .. })
        ));
        // 2^64 cells on two axes (coordinates saturate): the count must not wrap to 0 and let the build try.
        let huge = Aabb::new(Vec3::new(-1e300, -1e300, 0.0), Vec3::new(1e300, 1e300, 0.0));
        assert!(matches!(SpatialHash::from_aabbs(1.0, &[huge]), Err(GeomError::TooManyCells { index: 0, .. })));
        let with_empty = SpatialHash::from_aabbs(1.0, &[Aabb::EMPTY, Aabb::from_point(Vec3::ONE)]).unwrap();
        with_empty.query(&Aabb::new(Vec3::splat(-10.0), Vec3::splat(10.0)), &mut out);
        assert_eq!(out, vec![1]);
        assert!(SpatialHash::from_aabbs(1.0, &[]).unwrap().overlapping_pairs().is_empty());
    }
}
