//! Building the BVH: top-down binned SAH (Wald 2007, "On fast Construction of SAH-based Bounding Volume
//! Hierarchies") into a flat node array.
//!
//! The build is serial and uses no hashing or floating-point reductions whose order could vary, so the
//! same mesh always gives the same tree, whatever the thread count. Splits are chosen on single-precision
//! copies of the triangle boxes, which halves the memory every level streams through (and lets unions use
//! four-lane SIMD); the node boxes are then computed exactly in double precision by the refit sweep, so the
//! f32 rounding can only make a split slightly less good, never a box wrong. See `examples/bvh_bench.rs`.

use crate::aabb::Aabb;
use crate::bvh::{Bvh, BvhNode, MAX_LEAF_SIZE};
use crate::error::GeomError;
use crate::math::Vec3;
use crate::tri_mesh::TriMesh;

/// Most bins per split. Wald reports 8-16 bins reach nearly the quality of a full sweep at a fraction of its
/// cost.
const BIN_COUNT: usize = 16;

/// Cost of visiting a node relative to testing one triangle, in the SAH: a split must save at least one
/// expected triangle test to beat a leaf. Our box test costs about half a watertight triangle test, so 1.0
/// errs towards leaves; leaves average about two triangles on cloth-like meshes.
const TRAVERSAL_COST: f32 = 1.0;

impl Bvh {
    /// Builds the tree over `mesh`, which must pass [`TriMesh::validate`].
    pub fn build(mesh: TriMesh) -> Result<Bvh, GeomError> {
        mesh.validate()?;
        let (nodes, primitives) = build_nodes(&mesh);
        let mut bvh = Bvh { mesh, nodes, primitives };
        bvh.refit_boxes();
        Ok(bvh)
    }

    /// Builds the tree over copies of `positions` and `triangles`.
    pub fn from_slices(positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<Bvh, GeomError> {
        Bvh::build(TriMesh { positions: positions.to_vec(), triangles: triangles.to_vec() })
    }
}

/// A single-precision box, for split decisions only. Four lanes (the last unused) let the compiler do each
/// union in two SIMD instructions.
#[derive(Clone, Copy)]
struct Box32 {
    min: [f32; 4],
    max: [f32; 4],
}

impl Box32 {
    const EMPTY: Box32 = Box32 { min: [f32::INFINITY; 4], max: [f32::NEG_INFINITY; 4] };

    fn from_aabb(b: &Aabb) -> Self {
        // Rounding either way is harmless: these boxes only steer the split choice.
        let (lo, hi) = (b.min.as_vec3(), b.max.as_vec3());
        Box32 { min: [lo.x, lo.y, lo.z, 0.0], max: [hi.x, hi.y, hi.z, 0.0] }
    }

    fn point(p: [f32; 4]) -> Self {
        Box32 { min: p, max: p }
    }

    /// A NaN here (only from overflow) just yields a poor split.
    #[inline(always)]
    fn merge(&mut self, o: &Box32) {
        for a in 0..4 {
            self.min[a] = self.min[a].min(o.min[a]);
            self.max[a] = self.max[a].max(o.max[a]);
        }
    }

    fn extent(&self, axis: usize) -> f32 {
        self.max[axis] - self.min[axis]
    }

    /// Zero for an empty box.
    fn surface_area(&self) -> f32 {
        let [x, y, z] = [0, 1, 2].map(|a| self.extent(a).max(0.0));
        2.0 * (x * y + y * z + z * x)
    }
}

/// What the build knows of one triangle. The records themselves are permuted (not an index array into
/// them), so every pass reads memory in order; at 40 bytes a level streams 4 MB per 100k triangles.
#[derive(Clone, Copy)]
struct PrimRef {
    bounds: Box32,
    triangle: u32,
    /// Bin of the current node's split axis, written by binning and read by the partition that follows.
    bin: u32,
}

impl PrimRef {
    /// Box centre rather than triangle centroid: it bins long thin triangles by the space they occupy.
    #[inline(always)]
    fn centroid(&self) -> [f32; 4] {
        let (lo, hi) = (&self.bounds.min, &self.bounds.max);
        [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]), 0.0]
    }
}

/// A range of `refs` still to be turned into the subtree rooted at `node`, with its bounds.
struct Task {
    node: usize,
    start: usize,
    end: usize,
    bounds: Box32,
    centroid_bounds: Box32,
}

/// Triangles whose centroid falls in one bin: their count, box and centroid box.
#[derive(Clone, Copy)]
struct Bin {
    bounds: Box32,
    centroid_bounds: Box32,
    count: usize,
}

const EMPTY_BIN: Bin = Bin { bounds: Box32::EMPTY, centroid_bounds: Box32::EMPTY, count: 0 };

impl Bin {
    fn add(&mut self, other: &Bin) {
        self.bounds.merge(&other.bounds);
        self.centroid_bounds.merge(&other.centroid_bounds);
        self.count += other.count;
    }
}

/// The chosen split: records in bins `< bin` go left; the sides' bounds come straight from the bins.
struct Split {
    bin: usize,
    cost: f32,
    left: Bin,
    right: Bin,
}

/// The tree topology and leaf order; node boxes are left for [`Bvh::refit_boxes`] to compute exactly.
fn build_nodes(mesh: &TriMesh) -> (Vec<BvhNode>, Vec<u32>) {
    let n = mesh.triangles.len();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let mut refs: Vec<PrimRef> = (0..n as u32)
        .map(|t| PrimRef { bounds: Box32::from_aabb(&mesh.triangle_aabb(t)), triangle: t, bin: 0 })
        .collect();
    let (bounds, centroid_bounds) = range_bounds(&refs);

    let mut nodes = Vec::with_capacity(n);
    nodes.push(BvhNode::PLACEHOLDER);
    let mut tasks = vec![Task { node: 0, start: 0, end: n, bounds, centroid_bounds }];
    while let Some(task) = tasks.pop() {
        let count = task.end - task.start;
        let range = &mut refs[task.start..task.end];
        let split = if count > 1 { best_split(range, &task) } else { None };
        let must_split = count > MAX_LEAF_SIZE;
        let (mid, left, right) = match split {
            Some(s) if must_split || s.cost < count as f32 => {
                let mid = task.start + partition(range, s.bin);
                (mid, (s.left.bounds, s.left.centroid_bounds), (s.right.bounds, s.right.centroid_bounds))
            }
            // Centroids all equal (or the SAH costs overflowed): any division is as good, halve the run.
            _ if must_split => {
                let mid = task.start + count / 2;
                (mid, range_bounds(&refs[task.start..mid]), range_bounds(&refs[mid..task.end]))
            }
            _ => {
                nodes[task.node] = BvhNode { aabb: Aabb::EMPTY, first: task.start as u32, count: count as u32 };
                continue;
            }
        };
        let first = nodes.len();
        nodes.push(BvhNode::PLACEHOLDER);
        nodes.push(BvhNode::PLACEHOLDER);
        nodes[task.node] = BvhNode { aabb: Aabb::EMPTY, first: first as u32, count: 0 };
        // The left subtree is popped first; the order changes node numbering only, not the tree.
        tasks.push(Task { node: first + 1, start: mid, end: task.end, bounds: right.0, centroid_bounds: right.1 });
        tasks.push(Task { node: first, start: task.start, end: mid, bounds: left.0, centroid_bounds: left.1 });
    }
    (nodes, refs.into_iter().map(|r| r.triangle).collect())
}

fn range_bounds(range: &[PrimRef]) -> (Box32, Box32) {
    let mut bounds = Box32::EMPTY;
    let mut centroid_bounds = Box32::EMPTY;
    for r in range {
        bounds.merge(&r.bounds);
        centroid_bounds.merge(&Box32::point(r.centroid()));
    }
    (bounds, centroid_bounds)
}

/// Bin of a centroid coordinate.
#[inline(always)]
fn bin_of(c: f32, lo: f32, scale: f32, bins: usize) -> usize {
    // `as` saturates (NaN to 0), so odd inputs land in an end bin instead of panicking.
    (((c - lo) * scale) as usize).min(bins - 1)
}

fn bin_scale(extent: f32, bins: usize) -> Option<f32> {
    let scale = bins as f32 / extent;
    (extent > 0.0 && scale.is_finite()).then_some(scale)
}

/// Bins for a run of `count` records: at most one per record, since most nodes are small and the sweep
/// over bins would otherwise cost more than the binning itself.
fn bin_count(count: usize) -> usize {
    count.clamp(2, BIN_COUNT)
}

/// The cheapest SAH split along the axis where the centroids spread most (Wald 2007 bins that axis only: the
/// other two rarely win and would triple the cost of the build), or `None` when all centroids coincide.
fn best_split(range: &mut [PrimRef], task: &Task) -> Option<Split> {
    let parent_area = task.bounds.surface_area();
    if !(parent_area > 0.0 && parent_area.is_finite()) {
        return None;
    }
    let cb = &task.centroid_bounds;
    let (ex, ey, ez) = (cb.extent(0), cb.extent(1), cb.extent(2));
    // Ties take the lower axis, a deterministic choice.
    let axis = if ex >= ey && ex >= ez {
        0
    } else if ey >= ez {
        1
    } else {
        2
    };
    let nb = bin_count(range.len());
    let scale = bin_scale(cb.extent(axis), nb)?;
    let lo = cb.min[axis];
    let mut bins = [EMPTY_BIN; BIN_COUNT];
    for r in range.iter_mut() {
        let c = r.centroid();
        let b = bin_of(c[axis], lo, scale, nb);
        r.bin = b as u32;
        let bin = &mut bins[b];
        bin.bounds.merge(&r.bounds);
        bin.centroid_bounds.merge(&Box32::point(c));
        bin.count += 1;
    }
    // Suffix area*count right to left, then prefix unions left to right complete each plane's cost.
    let mut suffix_cost = [0.0f32; BIN_COUNT];
    let mut suffix_count = [0usize; BIN_COUNT];
    let (mut acc, mut acc_count) = (Box32::EMPTY, 0);
    for i in (1..nb).rev() {
        acc.merge(&bins[i].bounds);
        acc_count += bins[i].count;
        suffix_cost[i] = acc.surface_area() * acc_count as f32;
        suffix_count[i] = acc_count;
    }
    let mut best: Option<(usize, f32)> = None;
    let (mut prefix, mut prefix_count) = (Box32::EMPTY, 0);
    for i in 1..nb {
        prefix.merge(&bins[i - 1].bounds);
        prefix_count += bins[i - 1].count;
        if prefix_count == 0 || suffix_count[i] == 0 {
            continue;
        }
        let cost = TRAVERSAL_COST + (prefix.surface_area() * prefix_count as f32 + suffix_cost[i]) / parent_area;
        // Strict comparison: ties keep the lower plane.
        let better = match best {
            None => true,
            Some((_, c)) => cost < c,
        };
        if cost.is_finite() && better {
            best = Some((i, cost));
        }
    }
    let (bin, cost) = best?;
    let (mut left, mut right) = (EMPTY_BIN, EMPTY_BIN);
    bins[..bin].iter().for_each(|b| left.add(b));
    bins[bin..nb].iter().for_each(|b| right.add(b));
    Some(Split { bin, cost, left, right })
}

/// Moves the records binned below `bin` (by the `best_split` call just made) to the front; returns how many.
fn partition(range: &mut [PrimRef], bin: usize) -> usize {
    let (mut i, mut j) = (0, range.len());
    while i < j {
        if (range[i].bin as usize) < bin {
            i += 1;
        } else {
            j -= 1;
            range.swap(i, j);
        }
    }
    i
}
