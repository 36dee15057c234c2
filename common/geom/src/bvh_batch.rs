//! Batch queries, parallel over queries with rayon.
//!
//! Each query runs serially and alone, and results are collected in query order, so the output is the same
//! bytes for any thread count: the determinism the dataset needs (same seed, same files) costs nothing here.
//! Filters receive `(query_index, triangle_id)` so one closure can skip, say, each scan ray's own start face.

use rayon::prelude::*;

use crate::bvh::Bvh;
use crate::bvh_closest_point::ClosestPoint;
use crate::math::Vec3;
use crate::ray::{Ray, RayHit};
use crate::signed_distance::{MeshSdf, SdfSample};

/// Queries per rayon task: each is a few microseconds, so smaller tasks would spend more on scheduling.
const MIN_QUERIES_PER_TASK: usize = 64;

impl Bvh {
    /// [`Bvh::ray_closest_with`] for every ray, in order.
    pub fn ray_closest_batch<F>(&self, rays: &[Ray], accept: F) -> Vec<Option<RayHit>>
    where
        F: Fn(usize, u32) -> bool + Sync,
    {
        rays.par_iter()
            .with_min_len(MIN_QUERIES_PER_TASK)
            .enumerate()
            .map(|(i, r)| self.ray_closest_with(r, |t| accept(i, t)))
            .collect()
    }

    /// [`Bvh::ray_any_with`] for every ray, in order.
    pub fn ray_any_batch<F>(&self, rays: &[Ray], accept: F) -> Vec<bool>
    where
        F: Fn(usize, u32) -> bool + Sync,
    {
        rays.par_iter()
            .with_min_len(MIN_QUERIES_PER_TASK)
            .enumerate()
            .map(|(i, r)| self.ray_any_with(r, |t| accept(i, t)))
            .collect()
    }

    /// [`Bvh::ray_hits_count_with`] for every ray, in order.
    pub fn ray_hits_count_batch<F>(&self, rays: &[Ray], accept: F) -> Vec<usize>
    where
        F: Fn(usize, u32) -> bool + Sync,
    {
        rays.par_iter()
            .with_min_len(MIN_QUERIES_PER_TASK)
            .enumerate()
            .map(|(i, r)| self.ray_hits_count_with(r, |t| accept(i, t)))
            .collect()
    }

    /// [`Bvh::closest_point`] for every point, in order.
    pub fn closest_point_batch(&self, points: &[Vec3], max_distance: f64) -> Vec<Option<ClosestPoint>> {
        points.par_iter().with_min_len(MIN_QUERIES_PER_TASK).map(|&p| self.closest_point(p, max_distance)).collect()
    }
}

impl MeshSdf {
    /// [`MeshSdf::signed_distance`] for every point, in order.
    pub fn signed_distance_batch(&self, points: &[Vec3], max_distance: f64) -> Vec<Option<SdfSample>> {
        points.par_iter().with_min_len(MIN_QUERIES_PER_TASK).map(|&p| self.signed_distance(p, max_distance)).collect()
    }
}
