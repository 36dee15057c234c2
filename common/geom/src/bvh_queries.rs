//! Ray and segment queries on the BVH: closest hit, any hit, all hits, hit counts (SPEC B.7.6, B.10).
//!
//! Every query takes the ray's own `[t_min, t_max]` (closed) and, in the `_with` forms, a triangle filter
//! `accept(triangle_id) -> bool`: rejected triangles are not tested at all. Use it to ignore the face a ray
//! starts on, or faces sharing a vertex with the edge being cast. Triangle tests are watertight
//! (`ray_triangle.rs`) and box tests conservative (`aabb.rs`), so a query reports exactly what testing every
//! triangle would: an invalid ray ([`Ray::is_valid`], including any NaN) hits nothing.

use std::ops::ControlFlow;

use crate::aabb::SlabRay;
use crate::bvh::{Bvh, TraversalStack};
use crate::math::{pad_down, pad_up, Vec3};
use crate::ray::{Ray, RayHit};
use crate::ray_triangle::WatertightRay;

impl Bvh {
    /// The first hit along `ray`: smallest `t`, ties to the smaller triangle id.
    pub fn ray_closest(&self, ray: &Ray) -> Option<RayHit> {
        self.ray_closest_with(ray, |_| true)
    }

    /// [`Bvh::ray_closest`] among the triangles `accept` passes.
    pub fn ray_closest_with(&self, ray: &Ray, accept: impl Fn(u32) -> bool) -> Option<RayHit> {
        let mut sink = Closest { t_max: ray.t_max, best: None };
        self.walk_ray(ray, &accept, &mut sink);
        sink.best
    }

    /// Whether `ray` hits any triangle; stops at the first one found.
    pub fn ray_any(&self, ray: &Ray) -> bool {
        self.ray_any_with(ray, |_| true)
    }

    /// [`Bvh::ray_any`] among the triangles `accept` passes.
    pub fn ray_any_with(&self, ray: &Ray, accept: impl Fn(u32) -> bool) -> bool {
        let mut sink = Any { t_max: ray.t_max, hit: false };
        self.walk_ray(ray, &accept, &mut sink);
        sink.hit
    }

    /// Every accepted triangle `ray` hits, once each, sorted by `t` then triangle id; `out` is cleared first.
    pub fn ray_all_hits_with(&self, ray: &Ray, accept: impl Fn(u32) -> bool, out: &mut Vec<RayHit>) {
        out.clear();
        let mut sink = All { t_max: ray.t_max, hits: out };
        self.walk_ray(ray, &accept, &mut sink);
        out.sort_unstable_by(|a, b| a.t.total_cmp(&b.t).then(a.triangle.cmp(&b.triangle)));
    }

    /// How many accepted triangles `ray` hits (each triangle once, without allocating).
    pub fn ray_hits_count_with(&self, ray: &Ray, accept: impl Fn(u32) -> bool) -> usize {
        let mut sink = Count { t_max: ray.t_max, count: 0 };
        self.walk_ray(ray, &accept, &mut sink);
        sink.count
    }

    /// How many accepted triangles the segment from `a` to `b` touches, endpoints included: the per-face
    /// count of SPEC B.7.6 `intersect_self`. A segment exactly through a shared edge counts both faces.
    pub fn segment_hits_count(&self, a: Vec3, b: Vec3, accept: impl Fn(u32) -> bool) -> usize {
        self.ray_hits_count_with(&Ray::segment(a, b), accept)
    }

    /// Whether the segment from `a` to `b` touches any accepted triangle (SPEC B.7.6 `intersect_colliders`).
    pub fn segment_any_hit(&self, a: Vec3, b: Vec3, accept: impl Fn(u32) -> bool) -> bool {
        self.ray_any_with(&Ray::segment(a, b), accept)
    }

    /// Front-to-back traversal shared by all ray queries; `sink` decides what a hit means and how far the
    /// search still has to look.
    fn walk_ray<S: HitSink>(&self, ray: &Ray, accept: &impl Fn(u32) -> bool, sink: &mut S) {
        if self.nodes.is_empty() || !ray.is_valid() {
            return;
        }
        let slab = SlabRay::new(ray);
        let tri_ray = WatertightRay::new(ray);
        let t_lo = pad_down(ray.t_min);
        let Some((root_t, _)) = self.nodes[0].aabb.slab_interval(&slab, t_lo, pad_up(sink.t_max())) else {
            return;
        };
        let mut stack = TraversalStack::new((0u32, 0.0f64));
        stack.push((0, root_t));
        while let Some((i, t_enter)) = stack.pop() {
            // The cut-off may have moved closer since this node was pushed.
            let cut = pad_up(sink.t_max());
            if t_enter > cut {
                continue;
            }
            let node = &self.nodes[i as usize];
            if let Some(slots) = node.primitive_range() {
                for &t in &self.primitives[slots] {
                    if !accept(t) {
                        continue;
                    }
                    let [a, b, c] = self.mesh.corners(t);
                    if let Some(h) = tri_ray.intersect(a, b, c, ray.t_min, sink.t_max()) {
                        let hit = RayHit { triangle: t, t: h.t, barycentric: h.barycentric };
                        if sink.add(hit).is_break() {
                            return;
                        }
                    }
                }
                continue;
            }
            let [l, r] = [node.first, node.first + 1];
            let hl = self.nodes[l as usize].aabb.slab_interval(&slab, t_lo, cut);
            let hr = self.nodes[r as usize].aabb.slab_interval(&slab, t_lo, cut);
            // Push the farther child first so the nearer one is visited first and shrinks the cut-off.
            match (hl, hr) {
                (Some((tl, _)), Some((tr, _))) if tl <= tr => {
                    stack.push((r, tr));
                    stack.push((l, tl));
                }
                (Some((tl, _)), Some((tr, _))) => {
                    stack.push((l, tl));
                    stack.push((r, tr));
                }
                (Some((tl, _)), None) => stack.push((l, tl)),
                (None, Some((tr, _))) => stack.push((r, tr)),
                (None, None) => {}
            }
        }
    }
}

/// What a traversal does with hits.
trait HitSink {
    /// Largest `t` still of interest (inclusive).
    fn t_max(&self) -> f64;
    /// Records a hit; `Break` ends the traversal.
    fn add(&mut self, hit: RayHit) -> ControlFlow<()>;
}

struct Closest {
    t_max: f64,
    best: Option<RayHit>,
}

impl HitSink for Closest {
    fn t_max(&self) -> f64 {
        // Inclusive, so a hit at the same t with a smaller triangle id still gets tested.
        self.best.map_or(self.t_max, |b| b.t)
    }
    fn add(&mut self, hit: RayHit) -> ControlFlow<()> {
        match self.best {
            Some(b) if !hit.precedes(&b) => {}
            _ => self.best = Some(hit),
        }
        ControlFlow::Continue(())
    }
}

struct Any {
    t_max: f64,
    hit: bool,
}

impl HitSink for Any {
    fn t_max(&self) -> f64 {
        self.t_max
    }
    fn add(&mut self, _: RayHit) -> ControlFlow<()> {
        self.hit = true;
        ControlFlow::Break(())
    }
}

struct All<'a> {
    t_max: f64,
    hits: &'a mut Vec<RayHit>,
}

impl HitSink for All<'_> {
    fn t_max(&self) -> f64 {
        self.t_max
    }
    fn add(&mut self, hit: RayHit) -> ControlFlow<()> {
        self.hits.push(hit);
        ControlFlow::Continue(())
    }
}

struct Count {
    t_max: f64,
    count: usize,
}

impl HitSink for Count {
    fn t_max(&self) -> f64 {
        self.t_max
    }
    fn add(&mut self, _: RayHit) -> ControlFlow<()> {
        self.count += 1;
        ControlFlow::Continue(())
    }
}
