//! The implicit body: lofted cross-sections and ellipsoids, smoothly unioned, evaluated as a signed field.
//!
//! Every primitive returns an approximate signed distance in centimetres (negative inside): a first-order
//! estimate `(rho - 1) / |grad rho|` of its normalised radius `rho`, which is exact on the surface and close to
//! the Euclidean distance within a few centimetres of it. That is all the blends need: the polynomial smooth
//! minimum with radius `k` only looks at values below `k`. Each primitive is also clamped from below by the
//! signed distance to its bounding box, so a whole subtree can be skipped, exactly, whenever its box is farther
//! than the blend radius from the current value (see [`Node::eval`]).

use crate::pchip::PchipSet;

/// A point or vector in centimetres, in double precision while the body is built.
pub(crate) type P3 = [f64; 3];

/// Which world coordinates a loft's local (t, u, v) are, each with a sign (-1 mirrors a left limb).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub t: (usize, f64),
    pub u: (usize, f64),
    pub v: (usize, f64),
}

impl Frame {
    /// Vertical loft (torso, legs, neck): t = y, u = sign * x, v = z.
    pub(crate) const fn vertical(x_sign: f64) -> Frame {
        Frame { t: (1, 1.0), u: (0, x_sign), v: (2, 1.0) }
    }
    /// Horizontal loft along sign * x (an arm in T-pose): t = sign * x, u = y, v = z.
    pub(crate) const fn along_x(x_sign: f64) -> Frame {
        Frame { t: (0, x_sign), u: (1, 1.0), v: (2, 1.0) }
    }
    /// Loft along z (a foot, heel to toe): t = z, u = sign * x, v = y.
    pub(crate) const fn along_z(x_sign: f64) -> Frame {
        Frame { t: (2, 1.0), u: (0, x_sign), v: (1, 1.0) }
    }
    fn local(&self, p: &P3) -> (f64, f64, f64) {
        (p[self.t.0] * self.t.1, p[self.u.0] * self.u.1, p[self.v.0] * self.v.1)
    }
    fn world(&self, t: f64, u: f64, v: f64) -> P3 {
        let mut p = [0.0; 3];
        p[self.t.0] = t * self.t.1;
        p[self.u.0] = u * self.u.1;
        p[self.v.0] = v * self.v.1;
        p
    }
}

/// One cross-section of a loft at station `t`: a superellipse centred at (u0, v0) with its own half-extent on
/// each side (so a torso can be deeper in front than behind) and exponent `n` (2 = ellipse, larger = boxier).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ring {
    pub t: f64,
    pub u0: f64,
    pub v0: f64,
    pub u_neg: f64,
    pub u_pos: f64,
    pub v_neg: f64,
    pub v_pos: f64,
    pub n: f64,
}

impl Ring {
    /// A ring from its extents: u in [u_lo, u_hi] (centred), v in [v_lo, v_hi] with its widest point at `v_mid`.
    pub(crate) fn span(t: f64, u: [f64; 2], v: [f64; 2], v_mid: f64, n: f64) -> Ring {
        Ring {
            t,
            u0: 0.5 * (u[0] + u[1]),
            v0: v_mid,
            u_neg: 0.5 * (u[1] - u[0]),
            u_pos: 0.5 * (u[1] - u[0]),
            v_neg: v_mid - v[0],
            v_pos: v[1] - v_mid,
            n,
        }
    }
}

/// Smallest half-extent a ring may have after interpolation and scaling (cm); keeps the field finite.
const MIN_HALF_EXTENT: f64 = 0.05;

/// A generalised cylinder through a sequence of rings, capped flat at the first and last station.
#[derive(Debug, Clone)]
pub(crate) struct Loft {
    frame: Frame,
    t_lo: f64,
    t_hi: f64,
    curves: PchipSet<7>,
    bbox: Aabb,
}

impl Loft {
    /// Builds the loft; rings must have strictly increasing `t` (the shape tables guarantee it).
    pub(crate) fn new(frame: Frame, rings: &[Ring]) -> Loft {
        let t: Vec<f64> = rings.iter().map(|r| r.t).collect();
        let values: Vec<[f64; 7]> =
            rings.iter().map(|r| [r.u0, r.v0, r.u_neg, r.u_pos, r.v_neg, r.v_pos, r.n]).collect();
        let curves = PchipSet::new(&t, &values);
        // The interpolants never overshoot the ring values, so the rings' extents bound the loft.
        let mut bbox = Aabb::empty();
        for r in rings {
            for (u, v) in [
                (r.u0 - r.u_neg, r.v0 - r.v_neg),
                (r.u0 + r.u_pos, r.v0 + r.v_pos),
                (r.u0 - r.u_neg, r.v0 + r.v_pos),
                (r.u0 + r.u_pos, r.v0 - r.v_neg),
            ] {
                bbox.grow(&frame.world(r.t, u, v));
            }
        }
        Loft { frame, t_lo: t[0], t_hi: t[t.len() - 1], curves, bbox: bbox.inflated(0.5) }
    }

    fn eval(&self, p: &P3) -> f64 {
        let (t, u, v) = self.frame.local(p);
        let [u0, v0, u_neg, u_pos, v_neg, v_pos, n] = self.curves.eval(t.clamp(self.t_lo, self.t_hi));
        let du = u - u0;
        let dv = v - v0;
        let au = if du > 0.0 { u_pos } else { u_neg }.max(MIN_HALF_EXTENT);
        let av = if dv > 0.0 { v_pos } else { v_neg }.max(MIN_HALF_EXTENT);
        let radial = superellipse_distance(du / au, dv / av, au, av, n);
        radial.max(self.t_lo - t).max(t - self.t_hi)
    }
}

/// First-order signed distance of the point (x * au, y * av) to the superellipse |x|^n + |y|^n = 1.
fn superellipse_distance(x: f64, y: f64, au: f64, av: f64, n: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    // Limbs and neck are plain ellipses: skip the powers there (most field evaluations).
    let elliptic = (n - 2.0).abs() < 1e-12;
    let rho = if elliptic { (ax * ax + ay * ay).sqrt() } else { (ax.powf(n) + ay.powf(n)).powf(1.0 / n) };
    if rho < 1e-9 {
        return -au.min(av);
    }
    // grad rho = rho^(1-n) * (|x|^(n-1) / au, |y|^(n-1) / av); evaluate on the unit direction to stay scale free.
    let (xs, ys) = (ax / rho, ay / rho);
    let (gx, gy) = if elliptic { (xs / au, ys / av) } else { (xs.powf(n - 1.0) / au, ys.powf(n - 1.0) / av) };
    (rho - 1.0) / (gx * gx + gy * gy).sqrt()
}

/// An axis-aligned ellipsoid (head, jaw, breasts).
#[derive(Debug, Clone)]
pub(crate) struct Ellipsoid {
    centre: P3,
    radii: P3,
    bbox: Aabb,
}

impl Ellipsoid {
    pub(crate) fn new(centre: P3, radii: P3) -> Ellipsoid {
        let lo = [centre[0] - radii[0], centre[1] - radii[1], centre[2] - radii[2]];
        let hi = [centre[0] + radii[0], centre[1] + radii[1], centre[2] + radii[2]];
        Ellipsoid { centre, radii, bbox: Aabb { lo, hi }.inflated(0.5) }
    }

    fn eval(&self, p: &P3) -> f64 {
        let q: [f64; 3] = std::array::from_fn(|i| (p[i] - self.centre[i]) / self.radii[i]);
        let rho = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
        if rho < 1e-9 {
            return -self.radii.iter().cloned().fold(f64::INFINITY, f64::min);
        }
        // grad rho = (q / r) / rho
        let g: f64 = (0..3).map(|i| (q[i] / (self.radii[i] * rho)).powi(2)).sum::<f64>().sqrt();
        (rho - 1.0) / g
    }
}

/// Axis-aligned box in centimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Aabb {
    pub lo: P3,
    pub hi: P3,
}

impl Aabb {
    pub(crate) fn empty() -> Aabb {
        Aabb { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3] }
    }
    pub(crate) fn grow(&mut self, p: &P3) {
        for (i, &c) in p.iter().enumerate() {
            self.lo[i] = self.lo[i].min(c);
            self.hi[i] = self.hi[i].max(c);
        }
    }
    pub(crate) fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            lo: std::array::from_fn(|i| self.lo[i].min(o.lo[i])),
            hi: std::array::from_fn(|i| self.hi[i].max(o.hi[i])),
        }
    }
    pub(crate) fn inflated(&self, d: f64) -> Aabb {
        Aabb { lo: self.lo.map(|x| x - d), hi: self.hi.map(|x| x + d) }
    }
    /// Signed Euclidean distance to the box (negative inside).
    fn signed_distance(&self, p: &P3) -> f64 {
        let mut outside = 0.0;
        let mut inside = f64::NEG_INFINITY;
        for (i, &c) in p.iter().enumerate() {
            let d = (self.lo[i] - c).max(c - self.hi[i]);
            if d > 0.0 {
                outside += d * d;
            }
            inside = inside.max(d);
        }
        if outside > 0.0 {
            outside.sqrt()
        } else {
            inside
        }
    }
}

/// A leaf shape.
#[derive(Debug, Clone)]
pub(crate) enum Primitive {
    Loft(Loft),
    Ellipsoid(Ellipsoid),
}

impl Primitive {
    fn bbox(&self) -> Aabb {
        match self {
            Primitive::Loft(l) => l.bbox,
            Primitive::Ellipsoid(e) => e.bbox,
        }
    }
}

/// A node of the body's blend tree.
#[derive(Debug, Clone)]
pub(crate) enum Node {
    Leaf(Primitive, Aabb),
    /// Children folded left to right: `f = smin(f, child, k)` (k = 0 is the plain minimum).
    Blend {
        children: Vec<(Node, f64)>,
        bbox: Aabb,
    },
    /// A morph along y from `upper` (at y >= y_hi) to `lower` (at y <= y_lo): the fields, each clamped from
    /// below at `-depth`, mixed with a smoothstep weight. Where both describe nearly the same surface (the hips
    /// of torso and thighs) the mix stays on it, where a smooth union would bulge; where only `lower` has a gap
    /// (between the thighs) the gap opens gradually. The clamp keeps the torso's deep interior from delaying
    /// that opening: the crotch is where the weight of `lower` reaches depth / (depth + half the gap).
    Morph {
        upper: Box<Node>,
        lower: Box<Node>,
        y_hi: f64,
        y_lo: f64,
        depth: f64,
        bbox: Aabb,
    },
}

impl Node {
    pub(crate) fn leaf(p: Primitive) -> Node {
        let b = p.bbox();
        Node::Leaf(p, b)
    }

    /// Blends children in order; the first child's blend radius is ignored.
    pub(crate) fn blend(children: Vec<(Node, f64)>) -> Node {
        let bbox = children.iter().fold(Aabb::empty(), |b, (c, _)| b.union(c.bbox()));
        Node::Blend { children, bbox }
    }

    pub(crate) fn morph(upper: Node, lower: Node, y_hi: f64, y_lo: f64, depth: f64) -> Node {
        let bbox = upper.bbox().union(lower.bbox());
        Node::Morph { upper: Box::new(upper), lower: Box::new(lower), y_hi, y_lo, depth, bbox }
    }

    pub(crate) fn bbox(&self) -> &Aabb {
        match self {
            Node::Leaf(_, b) => b,
            Node::Blend { bbox, .. } | Node::Morph { bbox, .. } => bbox,
        }
    }

    /// The field at `p`: approximately the signed distance to the surface, negative inside.
    pub(crate) fn eval(&self, p: &P3) -> f64 {
        match self {
            Node::Leaf(prim, bbox) => {
                let f = match prim {
                    Primitive::Loft(l) => l.eval(p),
                    Primitive::Ellipsoid(e) => e.eval(p),
                };
                f.max(bbox.signed_distance(p))
            }
            Node::Blend { children, .. } => {
                let mut acc = f64::INFINITY;
                for (child, k) in children {
                    // Every leaf value is at least the distance to its box, hence so is a subtree's; a subtree
                    // whose box is farther than acc + k cannot change the smooth minimum (its support is k).
                    if child.bbox().signed_distance(p) >= acc + k {
                        continue;
                    }
                    acc = smooth_min(acc, child.eval(p), *k);
                }
                acc
            }
            // A convex mix of values that are each at least their own box's distance is at least the distance
            // to the union of the boxes, so the culling above stays exact.
            Node::Morph { upper, lower, y_hi, y_lo, depth, .. } => {
                let s = ((y_hi - p[1]) / (y_hi - y_lo)).clamp(0.0, 1.0);
                let w = s * s * (3.0 - 2.0 * s);
                let a = if w < 1.0 { upper.eval(p).max(-depth) } else { 0.0 };
                let b = if w > 0.0 { lower.eval(p).max(-depth) } else { 0.0 };
                (1.0 - w) * a + w * b
            }
        }
    }
}

/// Polynomial smooth minimum (Quilez): equals min(a, b) when |a - b| >= k, and at most k / 4 below it.
pub(crate) fn smooth_min(a: f64, b: f64, k: f64) -> f64 {
    if k <= 0.0 {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipsoid_field_is_distance_like() {
        let e = Node::leaf(Primitive::Ellipsoid(Ellipsoid::new([0.0, 0.0, 0.0], [2.0, 3.0, 4.0])));
        assert!(e.eval(&[2.0, 0.0, 0.0]).abs() < 1e-12);
        assert!((e.eval(&[3.0, 0.0, 0.0]) - 1.0).abs() < 1e-9);
        assert!((e.eval(&[0.0, 0.0, 5.0]) - 1.0).abs() < 1e-9);
        assert!(e.eval(&[0.0, 0.0, 0.0]) < 0.0);
    }

    #[test]
    fn loft_of_equal_circles_is_a_cylinder() {
        let rings: Vec<Ring> = (0..3).map(|i| Ring::span(i as f64 * 5.0, [-2.0, 2.0], [-2.0, 2.0], 0.0, 2.0)).collect();
        let l = Node::leaf(Primitive::Loft(Loft::new(Frame::vertical(1.0), &rings)));
        assert!(l.eval(&[2.0, 4.0, 0.0]).abs() < 1e-9);
        assert!((l.eval(&[0.0, 4.0, 3.0]) - 1.0).abs() < 1e-9);
        assert!((l.eval(&[0.0, 11.0, 0.0]) - 1.0).abs() < 1e-9);
        assert!(l.eval(&[0.0, 5.0, 0.0]) < 0.0);
    }

    #[test]
    fn skipping_far_subtrees_changes_nothing() {
        let a = Node::leaf(Primitive::Ellipsoid(Ellipsoid::new([0.0, 0.0, 0.0], [2.0, 2.0, 2.0])));
        let b = Node::leaf(Primitive::Ellipsoid(Ellipsoid::new([30.0, 0.0, 0.0], [2.0, 2.0, 2.0])));
        let tree = Node::blend(vec![(a.clone(), 0.0), (b.clone(), 3.0)]);
        for x in [-5.0, 0.0, 2.5, 10.0, 15.0, 26.0, 29.0] {
            let p = [x, 0.3, 0.0];
            let direct = smooth_min(a.eval(&p), b.eval(&p), 3.0);
            assert_eq!(tree.eval(&p), direct, "x = {x}");
        }
    }
}
