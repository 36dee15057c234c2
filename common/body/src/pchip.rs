//! Monotone piecewise-cubic interpolation (PCHIP) of the body's cross-section tables.
//!
//! A loft's rings give each shape parameter at a few stations along the loft's axis; between stations we
//! interpolate with a shape-preserving cubic (Fritsch & Carlson 1980, with the weighted-harmonic-mean slopes
//! of Fritsch & Butland 1984, as in SciPy's `PchipInterpolator`). It is C1, so the surface has no creases at
//! the stations, and it never overshoots, so a radius that is positive at every station stays positive.

/// One interpolated curve: knots `t` (strictly increasing), values and slopes at the knots.
#[derive(Debug, Clone)]
pub(crate) struct Pchip {
    t: Vec<f64>,
    v: Vec<f64>,
    d: Vec<f64>,
}

impl Pchip {
    /// Builds the curve; `t` must be strictly increasing and as long as `v` (checked by the caller's tables).
    pub(crate) fn new(t: &[f64], v: &[f64]) -> Pchip {
        debug_assert_eq!(t.len(), v.len());
        let n = t.len();
        let mut d = vec![0.0; n];
        if n >= 2 {
            let h: Vec<f64> = (0..n - 1).map(|i| t[i + 1] - t[i]).collect();
            let delta: Vec<f64> = (0..n - 1).map(|i| (v[i + 1] - v[i]) / h[i]).collect();
            for i in 1..n - 1 {
                let (a, b) = (delta[i - 1], delta[i]);
                if a * b > 0.0 {
                    let w1 = 2.0 * h[i] + h[i - 1];
                    let w2 = h[i] + 2.0 * h[i - 1];
                    d[i] = (w1 + w2) / (w1 / a + w2 / b);
                }
            }
            d[0] = end_slope(h[0], h.get(1).copied(), delta[0], delta.get(1).copied());
            d[n - 1] = end_slope(
                h[n - 2],
                if n >= 3 { Some(h[n - 3]) } else { None },
                delta[n - 2],
                if n >= 3 { Some(delta[n - 3]) } else { None },
            );
        }
        Pchip { t: t.to_vec(), v: v.to_vec(), d }
    }

    /// Value at `x`, held constant beyond the first and last knots.
    pub(crate) fn eval(&self, x: f64) -> f64 {
        match locate(&self.t, x) {
            Span::Before => self.v[0],
            Span::After => self.v[self.v.len() - 1],
            Span::Inside(i, [h00, h10, h01, h11]) => {
                h00 * self.v[i] + h10 * self.d[i] + h01 * self.v[i + 1] + h11 * self.d[i + 1]
            }
        }
    }
}

/// Where `x` falls on the knots `t`: before the first, after the last, or in interval `i` with the cubic
/// Hermite basis (h00, h10 * h, h01, h11 * h) at `x`.
enum Span {
    Before,
    After,
    Inside(usize, [f64; 4]),
}

fn locate(t: &[f64], x: f64) -> Span {
    let n = t.len();
    if n == 1 || x <= t[0] {
        return Span::Before;
    }
    if x >= t[n - 1] {
        return Span::After;
    }
    let i = t.partition_point(|&ti| ti <= x) - 1;
    let h = t[i + 1] - t[i];
    let s = (x - t[i]) / h;
    let (s2, s3) = (s * s, s * s * s);
    Span::Inside(i, [2.0 * s3 - 3.0 * s2 + 1.0, (s3 - 2.0 * s2 + s) * h, -2.0 * s3 + 3.0 * s2, (s3 - s2) * h])
}

/// One-sided three-point end slope, limited so the end interval stays monotone (SciPy's rule).
fn end_slope(h0: f64, h1: Option<f64>, d0: f64, d1: Option<f64>) -> f64 {
    let (Some(h1), Some(d1)) = (h1, d1) else {
        return d0;
    };
    let s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if s * d0 <= 0.0 {
        0.0
    } else if d0 * d1 <= 0.0 && s.abs() > 3.0 * d0.abs() {
        3.0 * d0
    } else {
        s
    }
}

/// `N` curves on the same knots, evaluated together: one interval search for all of them (a loft's ring
/// parameters are read at every field evaluation, so this is the hot path of body generation).
#[derive(Debug, Clone)]
pub(crate) struct PchipSet<const N: usize> {
    t: Vec<f64>,
    v: Vec<[f64; N]>,
    d: Vec<[f64; N]>,
}

impl<const N: usize> PchipSet<N> {
    /// Builds the set from per-knot value arrays; `t` strictly increasing, as long as `v`.
    pub(crate) fn new(t: &[f64], v: &[[f64; N]]) -> PchipSet<N> {
        let mut d = vec![[0.0; N]; t.len()];
        for c in 0..N {
            let col: Vec<f64> = v.iter().map(|x| x[c]).collect();
            let p = Pchip::new(t, &col);
            for (k, dk) in d.iter_mut().enumerate() {
                dk[c] = p.d[k];
            }
        }
        PchipSet { t: t.to_vec(), v: v.to_vec(), d }
    }

    /// All `N` values at `x`, held constant beyond the end knots.
    pub(crate) fn eval(&self, x: f64) -> [f64; N] {
        match locate(&self.t, x) {
            Span::Before => self.v[0],
            Span::After => self.v[self.v.len() - 1],
            Span::Inside(i, [h00, h10, h01, h11]) => {
                let (v0, v1, d0, d1) = (&self.v[i], &self.v[i + 1], &self.d[i], &self.d[i + 1]);
                std::array::from_fn(|c| h00 * v0[c] + h10 * d0[c] + h01 * v1[c] + h11 * d1[c])
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_knots_and_stays_monotone() {
        let t = [0.0, 1.0, 2.0, 4.0, 5.0];
        let v = [1.0, 3.0, 3.0, 0.5, 0.2];
        let p = Pchip::new(&t, &v);
        for (ti, vi) in t.iter().zip(v) {
            assert!((p.eval(*ti) - vi).abs() < 1e-12);
        }
        // between 1 and 2 the data is flat: no overshoot above 3
        for k in 0..=100 {
            let x = 1.0 + k as f64 / 100.0;
            assert!(p.eval(x) <= 3.0 + 1e-12);
        }
        // decreasing stretch stays between its end values
        for k in 0..=100 {
            let x = 2.0 + 3.0 * k as f64 / 100.0;
            let y = p.eval(x);
            assert!((0.2 - 1e-12..=3.0 + 1e-12).contains(&y));
        }
        assert_eq!(p.eval(-1.0), 1.0);
        assert_eq!(p.eval(9.0), 0.2);
    }

    #[test]
    fn a_set_evaluates_like_its_single_curves() {
        let t = [0.0, 1.0, 2.5, 4.0];
        let v = [[1.0, 0.0], [3.0, 1.0], [2.0, 4.0], [2.0, 5.0]];
        let set = PchipSet::new(&t, &v);
        let a = Pchip::new(&t, &[1.0, 3.0, 2.0, 2.0]);
        let b = Pchip::new(&t, &[0.0, 1.0, 4.0, 5.0]);
        for k in -5..=45 {
            let x = k as f64 / 10.0;
            let [sa, sb] = set.eval(x);
            assert!((sa - a.eval(x)).abs() < 1e-12 && (sb - b.eval(x)).abs() < 1e-12);
        }
    }
}
