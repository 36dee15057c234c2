//! The measurements our default body is generated from, with their plausibility checks.
//!
//! Each field is defined the way [`crate::measure()`] measures it on a T-pose mesh, so a generated body measures
//! as asked. The defaults are those of the reference body (the SMPL average female of the 2021 dataset), so the
//! default body fits the 2021 garment templates placed around that body.

use crate::error::BodyError;

/// The body's sex: the shape its proportions are built on. A male body has no bust shaping (the chest is one
/// torso ring), and his default measurements (broader shoulders and chest, narrower hips) are those of
/// GarmentCode's `mean_male` body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Sex {
    #[default]
    Female,
    Male,
}

impl Sex {
    pub fn as_str(self) -> &'static str {
        match self {
            Sex::Female => "female",
            Sex::Male => "male",
        }
    }

    /// `female` or `male`.
    pub fn parse(s: &str) -> Option<Sex> {
        match s {
            "female" => Some(Sex::Female),
            "male" => Some(Sex::Male),
            _ => None,
        }
    }
}

/// Tape measurements of a T-pose body, in centimetres, and the sex whose shape they are built on. See
/// [`crate::measure::TapeMeasurements`] for how each is taken on a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMeasurements {
    pub sex: Sex,
    /// Floor to top of the head.
    pub height_cm: f64,
    /// Girth of the torso at the height of the most forward point of the chest (convex hull, i.e. a tape).
    pub bust_cm: f64,
    /// Smallest torso girth between the crotch and the armpits.
    pub waist_cm: f64,
    /// Largest torso girth between the crotch and the waist.
    pub hips_cm: f64,
    /// Breadth between the two armpit points (where the arm's underside meets the torso's side), a T-pose
    /// stand-in for shoulder breadth.
    pub shoulder_width_cm: f64,
    /// From an armpit point to the fingertip along the arm: arm span = shoulder width + 2 arm lengths.
    pub arm_length_cm: f64,
    /// Floor to crotch.
    pub inseam_cm: f64,
}

impl Default for BodyMeasurements {
    /// The reference body as measured by [`crate::measure::measure`] (rounded to 0.1 cm).
    fn default() -> Self {
        BodyMeasurements {
            sex: Sex::Female,
            height_cm: 165.8,
            bust_cm: 96.9,
            waist_cm: 81.2,
            hips_cm: 104.6,
            shoulder_width_cm: 40.0,
            arm_length_cm: 63.5,
            inseam_cm: 77.7,
        }
    }
}

/// Plausible ranges (cm) for an adult body the generator can build without its parts colliding. They are wide
/// on purpose: a dataset wants variety. Ratios between measurements are checked separately.
const RANGES: [(&str, f64, f64); 7] = [
    ("height_cm", 130.0, 210.0),
    ("bust_cm", 70.0, 150.0),
    ("waist_cm", 50.0, 140.0),
    ("hips_cm", 75.0, 160.0),
    ("shoulder_width_cm", 30.0, 55.0),
    ("arm_length_cm", 45.0, 85.0),
    ("inseam_cm", 55.0, 100.0),
];

// Indices of the fields in `RANGES` and `fields()`.
const HEIGHT: usize = 0;
const BUST: usize = 1;
const WAIST: usize = 2;
const HIPS: usize = 3;
const SHOULDER: usize = 4;
const ARM: usize = 5;
const INSEAM: usize = 6;

/// Ratios a / b that must hold, with their bounds (the reference body's ratio in the comment).
const RATIOS: &[(usize, usize, f64, f64)] = &[
    (INSEAM, HEIGHT, 0.42, 0.52),   // 0.469
    (BUST, HEIGHT, 0.42, 0.80),     // 0.581
    (HIPS, HEIGHT, 0.45, 0.85),     // 0.631
    (HIPS, BUST, 0.85, 1.40),       // 1.085
    (WAIST, BUST, 0.55, 1.0),       // 0.842
    (SHOULDER, HEIGHT, 0.20, 0.29), // 0.241
    (BUST, SHOULDER, 1.8, 3.0),     // 2.41
    (ARM, HEIGHT, 0.34, 0.43),      // 0.383
];

impl BodyMeasurements {
    /// The default measurements of a body of `sex`: the reference body's for a woman; for a man those of
    /// GarmentCode's `mean_male` (height 178.9, chest 102.8, waist 89.0, hips 102.9 cm, crotch at 80.2 cm),
    /// with shoulder breadth and arm length scaled from ours by its ratios to `mean_female` (our armpit
    /// breadth and armpit-to-fingertip length are not GarmentCode's measures).
    pub fn defaults(sex: Sex) -> BodyMeasurements {
        match sex {
            Sex::Female => BodyMeasurements::default(),
            Sex::Male => BodyMeasurements {
                sex: Sex::Male,
                height_cm: 178.9,
                bust_cm: 102.8,
                waist_cm: 89.0,
                hips_cm: 102.9,
                shoulder_width_cm: 44.4,
                arm_length_cm: 69.9,
                inseam_cm: 80.2,
            },
        }
    }

    /// The measurements to ask the shape for so that the body measures `self`, given that asking for `self`
    /// gave a body measuring `got`: each one scaled by how far it fell short (one fixed-point step).
    pub(crate) fn corrected(&self, got: &BodyMeasurements) -> BodyMeasurements {
        let (want, have) = (self.fields(), got.fields());
        let v: [f64; 7] = std::array::from_fn(|i| want[i] * want[i] / have[i]);
        BodyMeasurements {
            sex: self.sex,
            height_cm: v[HEIGHT],
            bust_cm: v[BUST],
            waist_cm: v[WAIST],
            hips_cm: v[HIPS],
            shoulder_width_cm: v[SHOULDER],
            arm_length_cm: v[ARM],
            inseam_cm: v[INSEAM],
        }
    }

    /// Largest difference between two sets of measurements (cm).
    pub fn max_difference(&self, other: &BodyMeasurements) -> f64 {
        self.fields().iter().zip(other.fields()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    }

    fn fields(&self) -> [f64; 7] {
        [
            self.height_cm,
            self.bust_cm,
            self.waist_cm,
            self.hips_cm,
            self.shoulder_width_cm,
            self.arm_length_cm,
            self.inseam_cm,
        ]
    }

    /// Checks that every measurement is finite and plausible, and that they fit together.
    pub fn validate(&self) -> Result<(), BodyError> {
        for ((name, min, max), value) in RANGES.iter().zip(self.fields()) {
            if !value.is_finite() {
                return Err(BodyError::NonFiniteMeasurement { name, value });
            }
            if !(*min..=*max).contains(&value) {
                return Err(BodyError::ImplausibleMeasurement { name, value, min: *min, max: *max });
            }
        }
        // Proportions: each ratio within what adults show (about +-30 % around the reference body, whose
        // ratio is given), so that the parts do not collide (e.g. a chest wider than the arm roots allow).
        let v = self.fields();
        for &(a, b, min, max) in RATIOS {
            if !(min..=max).contains(&(v[a] / v[b])) {
                return Err(BodyError::InconsistentMeasurements {
                    a: RANGES[a].0,
                    a_value: v[a],
                    b: RANGES[b].0,
                    b_value: v[b],
                    min_ratio: min,
                    max_ratio: max,
                });
            }
        }
        // The waist is measured as the smallest girth between crotch and armpits, so it must stay below both
        // bust and hips (5 % keeps the narrowest place well defined).
        let (narrow, name) =
            if self.bust_cm <= self.hips_cm { (self.bust_cm, "bust_cm") } else { (self.hips_cm, "hips_cm") };
        if self.waist_cm > 0.95 * narrow {
            return Err(BodyError::InconsistentMeasurements {
                a: "waist_cm",
                a_value: self.waist_cm,
                b: name,
                b_value: narrow,
                min_ratio: 0.0,
                max_ratio: 0.95,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid() {
        BodyMeasurements::default().validate().unwrap();
    }

    #[test]
    fn bad_values_are_named() {
        let m = BodyMeasurements { waist_cm: f64::NAN, ..Default::default() };
        assert_eq!(
            m.validate().unwrap_err().to_string(),
            "measurement `waist_cm` is NaN, not a finite number of centimetres"
        );
        let m = BodyMeasurements { height_cm: 20.0, ..Default::default() };
        assert_eq!(
            m.validate().unwrap_err().to_string(),
            "measurement `height_cm` is 20 cm, outside the plausible range 130..=210 cm"
        );
        let m = BodyMeasurements { inseam_cm: 95.0, height_cm: 150.0, ..Default::default() };
        assert_eq!(
            m.validate().unwrap_err().to_string(),
            "measurements `inseam_cm` = 95 cm and `height_cm` = 150 cm do not fit together: \
             their ratio 0.6333 is outside 0.42..=0.52"
        );
    }
}
