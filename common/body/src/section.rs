//! Plane sections of a triangle mesh: the closed curves where a plane x, y or z = const cuts the body, and
//! the tape (convex hull) perimeter of a curve.

use crate::mesh::BodyMesh;

/// One connected curve of a plane section, as its crossing points in the plane's two other coordinates
/// (for a y-section: (x, z); x-section: (y, z); z-section: (x, y)). Points are unordered.
#[derive(Debug, Clone)]
pub(crate) struct SectionLoop {
    pub points: Vec<[f64; 2]>,
}

impl SectionLoop {
    pub(crate) fn min(&self, i: usize) -> f64 {
        self.points.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min)
    }
    pub(crate) fn max(&self, i: usize) -> f64 {
        self.points.iter().map(|p| p[i]).fold(f64::NEG_INFINITY, f64::max)
    }
    /// Perimeter of the convex hull: what a tape measure laid around the section reads.
    pub(crate) fn hull_perimeter(&self) -> f64 {
        hull_perimeter(&self.points)
    }
}

/// A mesh prepared for many parallel sections along one axis.
#[derive(Debug)]
pub(crate) struct Sectioner<'a> {
    mesh: &'a BodyMesh,
    axis: usize,
    /// Triangles sorted by their lowest coordinate along the axis, with (lowest, highest).
    order: Vec<(f64, f64, u32)>,
    /// Largest extent of a triangle along the axis, to bound the scan.
    max_extent: f64,
}

impl<'a> Sectioner<'a> {
    pub(crate) fn new(mesh: &'a BodyMesh, axis: usize) -> Sectioner<'a> {
        let mut order: Vec<(f64, f64, u32)> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                let c = tri.map(|i| mesh.positions[i as usize][axis] as f64);
                (c[0].min(c[1]).min(c[2]), c[0].max(c[1]).max(c[2]), t as u32)
            })
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
        let max_extent = order.iter().map(|o| o.1 - o.0).fold(0.0, f64::max);
        Sectioner { mesh, axis, order, max_extent }
    }

    /// The connected curves of the section `coordinate[axis] = value`. Two crossing points belong to the same
    /// curve when a triangle joins them; vertices exactly on the plane count as just above it.
    pub(crate) fn loops(&self, value: f64) -> Vec<SectionLoop> {
        let (a1, a2) = match self.axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let lo = self.order.partition_point(|o| o.0 < value - self.max_extent - 1e-9);
        let hi = self.order.partition_point(|o| o.0 <= value);
        let p = |i: u32| self.mesh.positions[i as usize].as_dvec3().to_array();
        let d = |i: u32| {
            let v = p(i)[self.axis] - value;
            if v.abs() < 1e-9 {
                1e-9
            } else {
                v
            }
        };
        let mut keys: Vec<(u32, u32)> = Vec::new();
        let mut links: Vec<(usize, usize)> = Vec::new();
        let mut index = std::collections::HashMap::new();
        for &(_, top, t) in &self.order[lo..hi] {
            if top < value {
                continue;
            }
            let tri = self.mesh.triangles[t as usize];
            let mut ends = [usize::MAX; 2];
            let mut n = 0;
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if (d(a) > 0.0) != (d(b) > 0.0) && n < 2 {
                    let key = (a.min(b), a.max(b));
                    let id = *index.entry(key).or_insert_with(|| {
                        keys.push(key);
                        keys.len() - 1
                    });
                    ends[n] = id;
                    n += 1;
                }
            }
            if n == 2 {
                links.push((ends[0], ends[1]));
            }
        }
        let mut parent: Vec<usize> = (0..keys.len()).collect();
        fn find(parent: &mut [usize], mut a: usize) -> usize {
            while parent[a] != a {
                parent[a] = parent[parent[a]];
                a = parent[a];
            }
            a
        }
        for (a, b) in links {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
        let mut groups: std::collections::BTreeMap<usize, Vec<[f64; 2]>> = Default::default();
        for (id, &(a, b)) in keys.iter().enumerate() {
            let (pa, pb) = (p(a), p(b));
            let (da, db) = (d(a), d(b));
            let w = da / (da - db);
            let q = [pa[a1] + w * (pb[a1] - pa[a1]), pa[a2] + w * (pb[a2] - pa[a2])];
            groups.entry(find(&mut parent, id)).or_default().push(q);
        }
        groups.into_values().filter(|g| g.len() >= 3).map(|points| SectionLoop { points }).collect()
    }
}

/// Perimeter of the convex hull of points (Andrew's monotone chain); 0 for fewer than two distinct points.
pub(crate) fn hull_perimeter(points: &[[f64; 2]]) -> f64 {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 2 {
        return 0.0;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let n = hull.len();
    (0..n)
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % n]);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_perimeter_of_a_square_with_inner_points() {
        let pts = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [1.0, 1.0], [1.0, 0.0]];
        assert!((hull_perimeter(&pts) - 8.0).abs() < 1e-12);
    }
}
