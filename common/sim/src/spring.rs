//! Capped zero-length springs for sewing (as Blender's sewing springs): quadratic up to the cap distance,
//! then linear, so panels placed far apart are pulled in at a bounded force and do not tunnel.

use crate::math::{outer, Mat3, Vec3};

/// Energy, gradient on the first end (the second gets its negative) and PSD Hessian block (+H on the
/// diagonal, -H off it) of a spring between `a` and `b` with stiffness `k` and force cap `f_max`.
pub fn capped_spring(a: Vec3, b: Vec3, k: f64, f_max: f64) -> (f64, Vec3, Mat3) {
    let d = a - b;
    let len = d.length();
    let cap = f_max / k;
    if len <= cap {
        (0.5 * k * len * len, d * k, Mat3::IDENTITY * k)
    } else {
        let n = d / len;
        // E = f_max (len - cap / 2): continuous value and slope at len = cap.
        let h = (Mat3::IDENTITY - outer(n, n)) * (f_max / len);
        (f_max * (len - 0.5 * cap), n * f_max, h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fd_check::{check_element, random_positions};

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        for (seed, cap) in [(1, 100.0), (2, 0.3), (3, 1.0), (4, 0.05)] {
            check_element(random_positions::<2>(seed, 1.0), |x| {
                let (e, g, h) = capped_spring(x[0], x[1], 2.0, cap);
                (e, vec![g, -g], vec![h, -h, -h, h])
            });
        }
    }
}
