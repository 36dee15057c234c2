//! Tape measurements of a T-pose body mesh (Y up, facing +Z, arms along X), the same way for any body.
//!
//! Everything is read off plane sections, so the vertex density of a mesh does not matter. Landmarks, in the
//! order they are found (all heights are above the floor, the lowest point of the mesh):
//! - **arm level**: the centre height of the arm's section by the planes x = centre +- 35 % of the arm span.
//! - **crotch**: the lowest horizontal section, above a quarter of the height, that is one loop around the
//!   body's centre line instead of two legs.
//! - **armpit**: the lowest section, 10 cm or more above the crotch, whose central loop is wider than 45 % of
//!   the arm span, i.e. has joined both arms (the underside of the upper arms).
//! - **waist**: the smallest torso girth between 25 % and 80 % of the way from crotch to armpit.
//! - **hips**: the largest torso girth between the crotch and the waist.
//! - **bust**: the torso girth at the height of the most forward point of the chest (within 10 % of the span
//!   of the centre line), searched from 40 % of the way from waist to armpit up to 1 cm below the armpit; the
//!   height is the top of a parabola fitted to the front profile within 2 cm of its highest sample.
//! - **armpit points**: walking outwards along x, where the underside of the arm's column (the vertical
//!   section's interval that holds the arm level) first rises to 2.5 cm below the armpit height: the fold
//!   between chest and arm. Their distance is the shoulder width; the top of that column above them is the
//!   shoulder height (the top of the shoulder at the arm junction).
//!
//! Girths are convex-hull perimeters of the torso's loop, so arms (separate loops below the armpit) are left
//! out and a tape bridges the hollows between the breasts or buttocks, as a tailor's tape would.
//! The same rules as the independent Python check in `shared/tools/body_measure.py`, refined by bisection.

use crate::error::BodyError;
use crate::measurements::BodyMeasurements;
use crate::mesh::BodyMesh;
use crate::section::{SectionLoop, Sectioner};

/// What a tape measure reads on a T-pose body, in centimetres; heights are above the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapeMeasurements {
    /// y of the lowest point of the mesh (the soles).
    pub floor_y_cm: f64,
    /// Y extent.
    pub height_cm: f64,
    /// X extent, fingertip to fingertip.
    pub arm_span_cm: f64,
    /// Top of the shoulder above the armpit points.
    pub shoulder_height_cm: f64,
    /// Distance between the armpit points.
    pub shoulder_width_cm: f64,
    /// (arm span - shoulder width) / 2: armpit point to fingertip.
    pub arm_length_cm: f64,
    /// Floor to crotch (the inseam).
    pub crotch_height_cm: f64,
    /// Floor to the lowest section that joins both arms.
    pub armpit_height_cm: f64,
    /// Centre height of the arms.
    pub arm_height_cm: f64,
    /// Torso girth at the most forward point of the chest, and that point's height.
    pub bust_cm: f64,
    pub bust_height_cm: f64,
    /// Smallest torso girth between 25 % and 80 % of the way from crotch to armpit, and its height.
    pub waist_cm: f64,
    pub waist_height_cm: f64,
    /// Largest torso girth between crotch and waist, and its height.
    pub hips_cm: f64,
    pub hip_height_cm: f64,
}

impl TapeMeasurements {
    /// The generator's inputs that would ask for a body of `sex` measuring like this one.
    pub fn body_measurements(&self, sex: crate::Sex) -> BodyMeasurements {
        BodyMeasurements {
            sex,
            height_cm: self.height_cm,
            bust_cm: self.bust_cm,
            waist_cm: self.waist_cm,
            hips_cm: self.hips_cm,
            shoulder_width_cm: self.shoulder_width_cm,
            arm_length_cm: self.arm_length_cm,
            inseam_cm: self.crotch_height_cm,
        }
    }
}

/// Sections with a hull perimeter below this (cm) are fingers or mesh noise, not a torso or a leg.
const MIN_LOOP_GIRTH: f64 = 20.0;
/// Sampling step of the height profiles (cm); landmarks found on it are then refined by bisection.
const STEP: f64 = 0.25;
/// Bisection rounds: 0.25 cm / 2^12, far below a mesh's own accuracy.
const REFINE: usize = 12;

/// A horizontal section summarised: number of loops of torso or leg size and the loop around the centre line.
struct Level {
    big: usize,
    central: Option<SectionLoop>,
}

fn level(sy: &Sectioner<'_>, y: f64, xc: f64) -> Level {
    let loops: Vec<SectionLoop> = sy.loops(y).into_iter().filter(|l| l.hull_perimeter() > MIN_LOOP_GIRTH).collect();
    let big = loops.len();
    let central = loops
        .into_iter()
        .filter(|l| l.min(0) < xc && xc < l.max(0))
        .max_by(|a, b| (a.max(0) - a.min(0)).total_cmp(&(b.max(0) - b.min(0))));
    Level { big, central }
}

/// Half-width (cm) of the window of the front profile fitted around its highest sample.
const APEX_WINDOW: f64 = 2.0;

/// Height of the top of a profile of (y, value) samples: the vertex of a least-squares parabola through the
/// samples within `APEX_WINDOW` of the highest one. A faceted mesh flattens the top of a breast into a short
/// plateau of equal samples, and the girth climbs a few centimetres per centimetre there: the highest sample
/// alone would jump along the plateau, the parabola takes its middle.
fn apex(profile: &[(f64, f64)]) -> Option<f64> {
    let &(y0, _) = profile.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    let near: Vec<(f64, f64)> = profile.iter().copied().filter(|p| (p.0 - y0).abs() <= APEX_WINDOW).collect();
    // Normal equations of v = a + b t + c t^2 in t = y - y0.
    let mut m = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for &(y, v) in &near {
        let t = y - y0;
        let pw = [1.0, t, t * t];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += pw[i] * pw[j];
            }
            r[i] += pw[i] * v;
        }
    }
    let det3 = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(&m);
    if near.len() < 3 || d.abs() < 1e-12 {
        return Some(y0);
    }
    // Cramer's rule for b and c.
    let with = |col: usize| {
        let mut a = m;
        for i in 0..3 {
            a[i][col] = r[i];
        }
        det3(&a) / d
    };
    let (b, c) = (with(1), with(2));
    if c >= 0.0 {
        return Some(y0);
    }
    Some(y0 + (-b / (2.0 * c)).clamp(-APEX_WINDOW, APEX_WINDOW))
}

/// Smallest y in (lo, hi] where `pred` holds, given it fails at `lo` and holds at `hi`.
fn bisect(mut lo: f64, mut hi: f64, pred: impl Fn(f64) -> bool) -> f64 {
    for _ in 0..REFINE {
        let mid = 0.5 * (lo + hi);
        if pred(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// Measures a T-pose body; fails with [`BodyError::Landmark`] when a landmark is missing (not a T-pose body,
/// not Y up, or not in centimetres), and with [`BodyError::Mesh`] for indices out of range.
pub fn measure(mesh: &BodyMesh) -> Result<TapeMeasurements, BodyError> {
    mesh.check_indices()?;
    let (lo, hi) = mesh.bounds().ok_or(BodyError::Landmark { landmark: "body (the mesh has no vertices)" })?;
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    let height = hi.y - lo.y;
    let span = hi.x - lo.x;
    let xc = 0.5 * (hi.x + lo.x);
    let sx = Sectioner::new(mesh, 0);
    let sy = Sectioner::new(mesh, 1);

    // Arm level: centre of the arm's vertical section a third of the way out along each arm.
    let arm_centre = |x: f64| {
        sx.loops(x).into_iter().max_by(|a, b| a.points.len().cmp(&b.points.len())).map(|l| 0.5 * (l.min(0) + l.max(0)))
    };
    let arm_y = match (arm_centre(xc - 0.35 * span), arm_centre(xc + 0.35 * span)) {
        (Some(a), Some(b)) => 0.5 * (a + b),
        _ => return Err(BodyError::Landmark { landmark: "arms at 35 % of the span" }),
    };

    // Crotch: first single loop around the centre line going up from a quarter of the height.
    let is_joined = |y: f64| {
        let l = level(&sy, y, xc);
        l.big == 1 && l.central.is_some()
    };
    let start = lo.y + 0.25 * height;
    let mut y = start;
    let crotch = loop {
        if y >= arm_y {
            return Err(BodyError::Landmark { landmark: "crotch (legs joining below the arms)" });
        }
        if is_joined(y) {
            break if y > start { bisect(y - STEP, y, is_joined) } else { y };
        }
        y += STEP;
    };

    // Armpit: first central loop that reaches into both arms.
    let reaches_arms = |y: f64| level(&sy, y, xc).central.is_some_and(|c| c.max(0) - c.min(0) > 0.45 * span);
    let mut y = crotch + 10.0;
    let armpit = loop {
        if y >= hi.y {
            return Err(BodyError::Landmark { landmark: "armpits (torso section joining the arms)" });
        }
        if reaches_arms(y) {
            break bisect(y - STEP, y, reaches_arms);
        }
        y += STEP;
    };

    // Torso girth profile between crotch and armpit.
    let girth = |y: f64| level(&sy, y, xc).central.map(|c| c.hull_perimeter());
    let mut profile: Vec<(f64, f64)> = Vec::new();
    let mut y = crotch + 1.0;
    while y < armpit - 1.0 {
        if let Some(g) = girth(y) {
            profile.push((y, g));
        }
        y += STEP;
    }
    let (w_lo, w_hi) = (crotch + 0.25 * (armpit - crotch), crotch + 0.8 * (armpit - crotch));
    let &(waist_y, waist) = profile
        .iter()
        .filter(|(y, _)| (w_lo..=w_hi).contains(y))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or(BodyError::Landmark { landmark: "waist" })?;
    let &(hip_y, hips) = profile
        .iter()
        .filter(|(y, _)| *y < waist_y)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or(BodyError::Landmark { landmark: "hips" })?;

    // Bust: height of the most forward chest point near the centre line.
    let mut front: Vec<(f64, f64)> = Vec::new();
    let mut y = waist_y + 0.4 * (armpit - waist_y);
    while y < armpit - 1.0 {
        if let Some(c) = level(&sy, y, xc).central {
            let z = c
                .points
                .iter()
                .filter(|p| (p[0] - xc).abs() < 0.1 * span)
                .map(|p| p[1])
                .fold(f64::NEG_INFINITY, f64::max);
            if z.is_finite() {
                front.push((y, z));
            }
        }
        y += STEP;
    }
    let bust_y = apex(&front).ok_or(BodyError::Landmark { landmark: "bust (chest front)" })?;
    let bust = girth(bust_y).ok_or(BodyError::Landmark { landmark: "bust girth" })?;

    // Armpit points and shoulder height, on each side.
    let target = armpit - 2.5;
    let column = |x: f64| -> Option<(f64, f64)> {
        // Merge the vertical section's y-intervals; keep the one that holds the arm level.
        let mut iv: Vec<(f64, f64)> = sx.loops(x).iter().map(|l| (l.min(0), l.max(0))).collect();
        iv.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut merged: Vec<(f64, f64)> = Vec::new();
        for (a, b) in iv {
            match merged.last_mut() {
                Some(last) if a <= last.1 => last.1 = last.1.max(b),
                _ => merged.push((a, b)),
            }
        }
        merged.into_iter().find(|&(a, b)| a <= arm_y && arm_y <= b)
    };
    let under_arm = |x: f64| column(x).is_some_and(|(bottom, _)| bottom >= target);
    let mut sides = [0.0; 2];
    let mut tops = [0.0; 2];
    for (k, dir) in [-1.0, 1.0].into_iter().enumerate() {
        let mut off = 0.05 * span;
        let found = loop {
            if off > 0.3 * span {
                return Err(BodyError::Landmark { landmark: "armpit points (fold between chest and arm)" });
            }
            if under_arm(xc + dir * off) {
                break bisect(off - STEP, off, |o| under_arm(xc + dir * o));
            }
            off += STEP;
        };
        sides[k] = found;
        tops[k] = column(xc + dir * found).map(|c| c.1).unwrap_or(f64::NAN);
    }
    let shoulder_width = sides[0] + sides[1];
    let shoulder_top = 0.5 * (tops[0] + tops[1]);
    if !shoulder_top.is_finite() {
        return Err(BodyError::Landmark { landmark: "shoulder top" });
    }

    Ok(TapeMeasurements {
        floor_y_cm: lo.y,
        height_cm: height,
        arm_span_cm: span,
        shoulder_height_cm: shoulder_top - lo.y,
        shoulder_width_cm: shoulder_width,
        arm_length_cm: 0.5 * (span - shoulder_width),
        crotch_height_cm: crotch - lo.y,
        armpit_height_cm: armpit - lo.y,
        arm_height_cm: arm_y - lo.y,
        bust_cm: bust,
        bust_height_cm: bust_y - lo.y,
        waist_cm: waist,
        waist_height_cm: waist_y - lo.y,
        hips_cm: hips,
        hip_height_cm: hip_y - lo.y,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_that_are_not_bodies_are_errors_not_panics() {
        use glam::Vec3;
        let tetra = BodyMesh {
            positions: vec![Vec3::ZERO, Vec3::X * 50.0, Vec3::Y * 170.0, Vec3::Z * 30.0],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        };
        assert!(matches!(measure(&tetra), Err(BodyError::Landmark { .. })));
        assert!(matches!(measure(&BodyMesh::default()), Err(BodyError::Landmark { .. })));
        let broken = BodyMesh { triangles: vec![[0, 1, 7]], ..tetra };
        assert!(matches!(measure(&broken), Err(BodyError::Mesh(_))));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, ..Default::default() })]
        #[test]
        fn any_triangle_soup_measures_or_fails(
            pts in proptest::collection::vec((-90.0..90.0f32, -120.0..60.0f32, -20.0..20.0f32), 3..40),
            tris in proptest::collection::vec((0u32..40, 0u32..40, 0u32..40), 1..60),
        ) {
            let positions: Vec<glam::Vec3> = pts.iter().map(|&(x, y, z)| glam::Vec3::new(x, y, z)).collect();
            let n = positions.len() as u32;
            let triangles = tris.iter().map(|&(a, b, c)| [a % n, b % n, c % n]).collect();
            let _ = measure(&BodyMesh { positions, triangles });
        }
    }

    #[test]
    fn apex_of_a_plateau_is_its_middle() {
        let profile: Vec<(f64, f64)> =
            (0..40).map(|k| k as f64 * 0.25).map(|y| (y, -(y - 5.0).abs().max(0.6).powi(2))).collect();
        let y = apex(&profile).unwrap();
        assert!((y - 5.0).abs() < 0.05, "{y}");
    }
}
