//! How requested measurements move the default body's cross-section tables.
//!
//! Every factor is a ratio to the default measurements, so the default measurements leave the tables exactly
//! as they are. Heights: the body above the crotch scales about y = 0 (near the waist, where the 2021 garment
//! templates hang), the legs below it scale to the inseam. Girths: the torso rings at the hip, waist and bust
//! stations are scaled about their centres to the requested girths (scaling a ring scales its tape girth by
//! the same factor), and the rings between two of them get the girth at the same fraction of the way from
//! one landmark girth to the other as in the default body, so the profile keeps its shape and the waist stays
//! the narrowest and the hips the widest (the tape measure looks for them that way). Above the bust the
//! shoulder width takes over the breadth. Arms are stretched beyond the armpit points to the arm length and
//! moved out with the shoulder width.

use crate::measurements::BodyMeasurements;
use crate::pchip::Pchip;

/// Soles of the default body (cm), the reference body's floor.
pub const FLOOR_Y: f64 = -112.07;
/// Top of the default head (cm).
pub(crate) const HEAD_TOP_Y: f64 = 53.77;
/// Torso stations (default heights, cm) whose rings carry the hip, waist and bust girths; between the bust
/// and the chest top the breadth turns from the bust's factor to the shoulder width's.
pub const HIP_Y: f64 = -31.0;
pub const WAIST_Y: f64 = -4.0;
pub const BUST_Y: f64 = 7.0;
const CHEST_TOP_Y: f64 = 13.0;
/// Default knee and upper-thigh heights (cm): the lower leg takes half the hip factor.
const KNEE_Y: f64 = -70.0;
const THIGH_Y: f64 = -45.0;
/// The inner edge of the thighs (cm from the midline) stays put, so the gap between them keeps its width.
pub(crate) const INNER_THIGH_X: f64 = 1.0;
/// Hand thickness never drops below this half-extent (cm): thinner would fall between grid points.
pub(crate) const MIN_HAND_HALF_CM: f64 = 1.1;

/// The factor at default height `y` (cm) of factors `f` given at the hip, waist and bust stations: linear
/// between them by height, constant below the hips and above the bust. Garments are placed (above the bust,
/// the shoulder width takes over) and graded by it.
pub fn station_factor(f: [f64; 3], y: f64) -> f64 {
    let lerp = |a: f64, b: f64, u: f64| a + (b - a) * u.clamp(0.0, 1.0);
    if y <= HIP_Y {
        f[0]
    } else if y <= WAIST_Y {
        lerp(f[0], f[1], (y - HIP_Y) / (WAIST_Y - HIP_Y))
    } else if y <= BUST_Y {
        lerp(f[1], f[2], (y - WAIST_Y) / (BUST_Y - WAIST_Y))
    } else {
        f[2]
    }
}

/// The deformation for one set of measurements.
#[derive(Debug)]
pub(crate) struct Deform {
    /// Vertical scale above the crotch (about y = 0) and below it.
    upper: f64,
    lower: f64,
    /// Default crotch height (y) where the two vertical scales meet.
    crotch_y: f64,
    hips: f64,
    waist: f64,
    pub bust: f64,
    /// Breadth factor from the bust up to the shoulders.
    chest_x: Pchip,
    leg: Pchip,
    /// Half shoulder width of the default body, and the factors of shoulder width and arm length.
    half_shoulder: f64,
    shoulder: f64,
    arm_length: f64,
    pub arm: f64,
    pub neck: f64,
    pub head: f64,
    pub foot: f64,
}

impl Deform {
    pub(crate) fn new(m: &BodyMeasurements) -> Deform {
        let d = BodyMeasurements::default();
        let (bust, waist, hips) = (m.bust_cm / d.bust_cm, m.waist_cm / d.waist_cm, m.hips_cm / d.hips_cm);
        let shoulder = m.shoulder_width_cm / d.shoulder_width_cm;
        let upper = (m.height_cm - m.inseam_cm) / (d.height_cm - d.inseam_cm);
        let lower = m.inseam_cm / d.inseam_cm;
        let limb = 0.5 * (bust + hips);
        Deform {
            upper,
            lower,
            crotch_y: FLOOR_Y + d.inseam_cm,
            hips,
            waist,
            bust,
            chest_x: Pchip::new(&[BUST_Y, CHEST_TOP_Y], &[bust, shoulder]),
            leg: Pchip::new(&[KNEE_Y, THIGH_Y], &[1.0 + 0.5 * (hips - 1.0), hips]),
            half_shoulder: 0.5 * d.shoulder_width_cm,
            shoulder,
            arm_length: m.arm_length_cm / d.arm_length_cm,
            // Limbs and neck thicken with the body, but less than the torso does.
            arm: 1.0 + 0.6 * (limb - 1.0),
            neck: 1.0 + 0.4 * (limb - 1.0),
            // Heads and feet vary less than stature between adults.
            head: 1.0 + 0.3 * (upper - 1.0),
            foot: 1.0 + 0.5 * (m.height_cm / d.height_cm - 1.0),
        }
    }

    /// Default-frame height -> height of the deformed body.
    pub(crate) fn y(&self, y: f64) -> f64 {
        if y >= self.crotch_y {
            y * self.upper
        } else {
            self.crotch_y * self.upper + (y - self.crotch_y) * self.lower
        }
    }

    /// Breadth and depth factors of each torso ring, given every ring's default (height, girth) in order of
    /// height. The hip, waist and bust stations must be among them.
    pub(crate) fn torso(&self, rings: &[(f64, f64)]) -> Vec<(f64, f64)> {
        let at = |y: f64| {
            let k = rings.iter().position(|r| r.0 == y).expect("the torso table has the landmark stations");
            rings[k].1
        };
        let landmarks =
            [(HIP_Y, at(HIP_Y), self.hips), (WAIST_Y, at(WAIST_Y), self.waist), (BUST_Y, at(BUST_Y), self.bust)];
        rings
            .iter()
            .map(|&(y, g)| {
                if y <= HIP_Y {
                    return (self.hips, self.hips);
                }
                if y >= BUST_Y {
                    return (self.chest_x.eval(y), self.bust);
                }
                let k = if y <= WAIST_Y { 0 } else { 1 };
                let ((ya, ga, sa), (yb, gb, sb)) = (landmarks[k], landmarks[k + 1]);
                // Fraction of the way between the landmark girths; by height where the two are nearly equal.
                let u = if (gb - ga).abs() > 1.0 { (g - ga) / (gb - ga) } else { (y - ya) / (yb - ya) };
                let f = (ga * sa + u * (gb * sb - ga * sa)) / g;
                (f, f)
            })
            .collect()
    }

    /// Thickness factor of a leg at default height `y`.
    pub(crate) fn leg(&self, y: f64) -> f64 {
        self.leg.eval(y)
    }

    /// A leg's x in the default frame -> x of the deformed body (thighs widen outwards from their inner edge).
    pub(crate) fn leg_x(&self, x: f64, y: f64) -> f64 {
        INNER_THIGH_X + (x - INNER_THIGH_X) * self.leg(y)
    }

    /// Distance of an arm station from the midline: inside the armpit point it follows the shoulder width,
    /// beyond it the arm length.
    pub(crate) fn arm_t(&self, t: f64) -> f64 {
        if t <= self.half_shoulder {
            t * self.shoulder
        } else {
            self.half_shoulder * self.shoulder + (t - self.half_shoulder) * self.arm_length
        }
    }

    /// Where a point near the default body goes on this one (the frame garments are placed in): heights as
    /// the body's, and outward as its parts widen: the torso by its ring factors about the body's axis
    /// (z = 2.5 cm), the legs from their inner edge, the arms along their length beyond the armpits.
    pub(crate) fn place(&self, p: [f64; 3]) -> [f64; 3] {
        const AXIS_Z: f64 = 2.5;
        let [x, y, z] = p;
        let (sx, ax) = (x.signum(), x.abs());
        if ax > self.half_shoulder && y > BUST_Y {
            return [sx * self.arm_t(ax), self.y(y), z];
        }
        if y < self.crotch_y {
            let f = self.leg(y);
            return [sx * self.leg_x(ax, y), self.y(y), AXIS_Z + (z - AXIS_Z) * f];
        }
        // Torso factors between the landmark stations by height (the ring tables interpolate by girth; by
        // height is close enough for a panel placed a few centimetres off the body).
        let (fx, fz) = if y <= BUST_Y {
            let f = station_factor([self.hips, self.waist, self.bust], y);
            (f, f)
        } else {
            (self.chest_x.eval(y.min(CHEST_TOP_Y)), self.bust)
        };
        [x * fx, self.y(y), AXIS_Z + (z - AXIS_Z) * fz]
    }

    /// A head point: scaled about the top of the head, which goes where the height puts it.
    pub(crate) fn head_point(&self, p: [f64; 3], z_axis: f64) -> [f64; 3] {
        [p[0] * self.head, self.y(HEAD_TOP_Y) + (p[1] - HEAD_TOP_Y) * self.head, z_axis + (p[2] - z_axis) * self.head]
    }
}
