//! Bodies drawn per garment, and the record that rebuilds one.
//!
//! A dataset config samples a body per garment either from ranges (`{"sex": ["female", "male"], "height":
//! [150, 195], "bust": [...], ...}`, uniform in each; the measurements not named follow from the named ones)
//! or from `"population"`: adult women and men between about the 5th and 95th percentile.
//!
//! The population is the US Army's 2012 anthropometric survey, ANSUR II (C. C. Gordon et al., *2012
//! Anthropometric Survey of U.S. Army Personnel: Methods and Summary Statistics*, NATICK/TR-15/007, 2014):
//! means and standard deviations of stature, chest, waist and buttock (hip) circumference, rounded to the
//! millimetre. The girths are drawn with a common size factor (correlation 0.8 between them, 0.3 with
//! stature, the order of the survey's correlations), each truncated at +-1.645 SD (5th-95th percentile).
//! The measurements our generator needs beyond those (shoulder breadth, arm length, inseam) follow the sex's
//! default proportions: inseam and arm length in proportion to stature, shoulder breadth to the geometric mean
//! of the stature and chest factors.

use crate::measurements::{BodyMeasurements, Sex};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The version of our body model: a record rebuilds the same body, bit for bit, with the same version.
pub const BODY_MODEL: &str = "garmentfarm-body-1";

/// Mean and standard deviation (cm) of stature, chest, waist and hip girth (ANSUR II, rounded).
const POPULATION: [(Sex, [(f64, f64); 4]); 2] = [
    (Sex::Female, [(162.9, 6.4), (94.9, 7.8), (79.0, 8.5), (102.2, 7.6)]),
    (Sex::Male, [(175.6, 6.9), (105.8, 7.8), (94.1, 10.8), (102.2, 6.5)]),
];

/// The measurements a range may name, with their field in [`BodyMeasurements`].
const NAMED: [&str; 4] = ["height", "bust", "waist", "hips"];

/// How a dataset samples its bodies.
#[derive(Debug, Clone, PartialEq)]
pub enum BodySampler {
    /// ANSUR II women and men, half and half.
    Population,
    /// One of `sexes` uniformly; each named measurement uniform in its range (cm).
    Ranges { sexes: Vec<Sex>, ranges: Vec<(&'static str, f64, f64)> },
}

/// What `<name>_body.json` holds: enough to rebuild the body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyRecord {
    pub sex: String,
    pub measurements: RecordMeasurements,
    pub model: String,
}

/// Measurements in cm, named as in the config.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordMeasurements {
    pub height: f64,
    pub bust: f64,
    pub waist: f64,
    pub hips: f64,
    pub shoulder_width: f64,
    pub arm_length: f64,
    pub inseam: f64,
}

impl BodyRecord {
    pub fn new(m: &BodyMeasurements) -> Self {
        Self {
            sex: m.sex.as_str().to_owned(),
            measurements: RecordMeasurements {
                height: m.height_cm,
                bust: m.bust_cm,
                waist: m.waist_cm,
                hips: m.hips_cm,
                shoulder_width: m.shoulder_width_cm,
                arm_length: m.arm_length_cm,
                inseam: m.inseam_cm,
            },
            model: BODY_MODEL.to_owned(),
        }
    }

    /// The measurements to build, checked (sex, model version, plausibility).
    pub fn measurements(&self) -> Result<BodyMeasurements, String> {
        let sex = Sex::parse(&self.sex).ok_or_else(|| format!("sex: `{}` is not female or male", self.sex))?;
        if self.model != BODY_MODEL {
            return Err(format!("model: `{}` is not this build's body model `{BODY_MODEL}`", self.model));
        }
        let r = &self.measurements;
        let m = BodyMeasurements {
            sex,
            height_cm: r.height,
            bust_cm: r.bust,
            waist_cm: r.waist,
            hips_cm: r.hips,
            shoulder_width_cm: r.shoulder_width,
            arm_length_cm: r.arm_length,
            inseam_cm: r.inseam,
        };
        m.validate().map_err(|e| format!("measurements: {e}"))?;
        Ok(m)
    }

    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("record serialises");
        s.push('\n');
        s
    }

    pub fn from_json(text: &str) -> Result<Self, String> {
        serde_json::from_str(text).map_err(|e| e.to_string())
    }
}

/// The measurements of a body of `sex` whose stature and girths are `named` (cm; `None` = not given), the
/// rest following the sex's default proportions.
pub fn complete(sex: Sex, height: f64, bust: f64, waist: f64, hips: f64) -> BodyMeasurements {
    let d = BodyMeasurements::defaults(sex);
    let (h, b) = (height / d.height_cm, bust / d.bust_cm);
    BodyMeasurements {
        sex,
        height_cm: height,
        bust_cm: bust,
        waist_cm: waist,
        hips_cm: hips,
        shoulder_width_cm: d.shoulder_width_cm * (h * b).sqrt(),
        arm_length_cm: d.arm_length_cm * h,
        inseam_cm: d.inseam_cm * h,
    }
}

/// A population body from stature and girths, its waist kept below 94 % of chest and hips: our body's waist
/// is its narrowest girth (the tape finds it that way), so a heavy man whose waist reaches his hips (about
/// the top 10 % of ANSUR II men) is built with a waist 6 % under them.
fn population_body(sex: Sex, v: [f64; 4]) -> BodyMeasurements {
    complete(sex, v[0], v[1], v[2].min(0.94 * v[1].min(v[3])), v[3])
}

fn population(sex: Sex) -> [(f64, f64); 4] {
    POPULATION.iter().find(|(s, _)| *s == sex).map(|(_, p)| *p).expect("both sexes listed")
}

/// A standard normal draw truncated to +-1.645 (the 5th-95th percentile), by rejection.
fn truncated_normal(rng: &mut ChaCha8Rng) -> f64 {
    loop {
        // Box-Muller; one of the pair is enough.
        let (u1, u2): (f64, f64) = (rng.gen::<f64>().max(f64::MIN_POSITIVE), rng.gen());
        let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        if z.abs() <= 1.645 {
            return z;
        }
    }
}

impl BodySampler {
    /// Parse the `sample` value of a config's `body`; errors are `(JSON path below it, message)`.
    pub fn from_json(v: &Value) -> Result<Self, (String, String)> {
        match v {
            Value::String(s) if s == "population" => Ok(BodySampler::Population),
            Value::Object(o) => Self::ranges(o),
            _ => {
                Err((String::new(), "expected \"population\" or {\"sex\": [...], \"height\": [min, max], ...}".into()))
            }
        }
    }

    fn ranges(o: &Map<String, Value>) -> Result<Self, (String, String)> {
        let mut sexes = vec![Sex::Female, Sex::Male];
        let mut ranges = Vec::new();
        for (k, v) in o {
            if k == "sex" {
                let list = match v {
                    Value::String(_) => vec![v.clone()],
                    Value::Array(a) if !a.is_empty() => a.clone(),
                    _ => return Err((".sex".into(), "expected \"female\", \"male\" or a list of them".into())),
                };
                sexes = list
                    .iter()
                    .enumerate()
                    .map(|(i, s)| {
                        s.as_str()
                            .and_then(Sex::parse)
                            .ok_or_else(|| (format!(".sex[{i}]"), format!("{s} is not \"female\" or \"male\"")))
                    })
                    .collect::<Result<_, _>>()?;
                continue;
            }
            let name = *NAMED
                .iter()
                .find(|n| **n == k)
                .ok_or_else(|| (format!(".{k}"), format!("unknown measurement (known: sex, {})", NAMED.join(", "))))?;
            let r = v
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or_else(|| (format!(".{k}"), "expected [min, max] in cm".into()))?;
            let num = |i: usize| match r[i].as_f64() {
                Some(x) if x.is_finite() && x > 0.0 => Ok(x),
                _ => Err((format!(".{k}[{i}]"), format!("must be a positive number of cm, found {}", r[i]))),
            };
            let (lo, hi) = (num(0)?, num(1)?);
            if lo > hi {
                return Err((format!(".{k}"), format!("min {lo} is above max {hi}")));
            }
            ranges.push((name, lo, hi));
        }
        let s = BodySampler::Ranges { sexes, ranges };
        // Every corner of the ranges must be a body the generator builds, for each sex.
        for corner in s.corners() {
            corner.validate().map_err(|e| (String::new(), format!("the ranges allow an implausible body: {e}")))?;
        }
        Ok(s)
    }

    /// The bodies at the corners of the ranges (both ends of each named measurement) for each sex; for the
    /// population, its 5th and 95th percentile bodies.
    pub fn corners(&self) -> Vec<BodyMeasurements> {
        let mut out = Vec::new();
        match self {
            BodySampler::Population => {
                for (sex, p) in POPULATION {
                    for z in [-1.645, 1.645] {
                        out.push(population_body(sex, p.map(|(m, s)| m + z * s)));
                    }
                }
            }
            BodySampler::Ranges { sexes, ranges } => {
                for &sex in sexes {
                    for bits in 0..(1u32 << ranges.len()) {
                        let pick: Vec<f64> = ranges
                            .iter()
                            .enumerate()
                            .map(|(i, (_, lo, hi))| if bits >> i & 1 == 1 { *hi } else { *lo })
                            .collect();
                        out.push(self.body_with(sex, &pick));
                    }
                }
            }
        }
        out
    }

    /// A body of `sex` with the named measurements at `values` (in the order of `ranges`) and the others
    /// following them: unnamed girths scaled with the named ones (their mean ratio to the population mean),
    /// an unnamed stature at the population mean.
    fn body_with(&self, sex: Sex, values: &[f64]) -> BodyMeasurements {
        let p = population(sex);
        let BodySampler::Ranges { ranges, .. } = self else { unreachable!("named values come from ranges") };
        let mut got: [Option<f64>; 4] = [None; 4];
        for ((name, _, _), v) in ranges.iter().zip(values) {
            got[NAMED.iter().position(|n| n == name).expect("named")] = Some(*v);
        }
        let girth_ratios: Vec<f64> = (1..4).filter_map(|i| got[i].map(|v| v / p[i].0)).collect();
        let size =
            if girth_ratios.is_empty() { 1.0 } else { girth_ratios.iter().sum::<f64>() / girth_ratios.len() as f64 };
        let v: Vec<f64> = (0..4).map(|i| got[i].unwrap_or(if i == 0 { p[0].0 } else { p[i].0 * size })).collect();
        complete(sex, v[0], v[1], v[2], v[3])
    }

    /// The body of one garment: a pure function of the sampler and `seed`. A draw the generator cannot build
    /// (the proportions of the parts do not fit together) is drawn again from the same stream.
    pub fn sample(&self, seed: u64) -> BodyMeasurements {
        self.sample_of(seed, None)
    }

    /// [`BodySampler::sample`] of a given sex (`None`: drawn too).
    pub fn sample_of(&self, seed: u64, sex: Option<Sex>) -> BodyMeasurements {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x626f_6479_0000_0001);
        // The sex is drawn once: redrawing it with the measurements would bias the mix toward the sex whose
        // draws are built more often.
        let drawn = match self {
            BodySampler::Population => [Sex::Female, Sex::Male][rng.gen_range(0..2)],
            BodySampler::Ranges { sexes, .. } => sexes[rng.gen_range(0..sexes.len())],
        };
        let sex = sex.unwrap_or(drawn);
        for _ in 0..64 {
            let m = match self {
                BodySampler::Population => {
                    let p = population(sex);
                    let g = truncated_normal(&mut rng);
                    let own = |rng: &mut ChaCha8Rng, load: f64| {
                        let z = load * g + (1.0 - load * load).sqrt() * truncated_normal(rng);
                        z.clamp(-1.645, 1.645)
                    };
                    let zh = own(&mut rng, 0.3);
                    let zs: Vec<f64> = (0..3).map(|_| own(&mut rng, 0.8f64.sqrt())).collect();
                    population_body(
                        sex,
                        [
                            p[0].0 + zh * p[0].1,
                            p[1].0 + zs[0] * p[1].1,
                            p[2].0 + zs[1] * p[2].1,
                            p[3].0 + zs[2] * p[3].1,
                        ],
                    )
                }
                BodySampler::Ranges { ranges, .. } => {
                    let values: Vec<f64> = ranges.iter().map(|(_, lo, hi)| lo + rng.gen::<f64>() * (hi - lo)).collect();
                    self.body_with(sex, &values)
                }
            };
            if m.validate().is_ok() {
                return m;
            }
        }
        // The corners were checked when the sampler was made, so a valid body is always near; this is the
        // sex's default, which is valid.
        BodyMeasurements::defaults(sex)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn bad_samplers_name_the_path() {
        let err = |v: Value| BodySampler::from_json(&v).unwrap_err();
        assert_eq!(err(json!({"height": [190, 150]})).0, ".height");
        assert_eq!(err(json!({"height": [-1, 150]})).0, ".height[0]");
        assert_eq!(err(json!({"neck": [30, 40]})).0, ".neck");
        assert_eq!(err(json!({"sex": ["female", "other"]})).0, ".sex[1]");
        assert!(err(json!({"height": [100, 250]})).1.contains("implausible"));
        assert_eq!(err(json!("everyone")).0, "");
    }

    #[test]
    fn draws_are_pure_functions_of_the_seed_and_stay_in_range() {
        let s = BodySampler::from_json(&json!({"sex": ["male"], "height": [170, 190], "hips": [95, 105]})).unwrap();
        for seed in 0..100 {
            let m = s.sample(seed);
            assert_eq!(m, s.sample(seed));
            assert_eq!(m.sex, Sex::Male);
            assert!((170.0..=190.0).contains(&m.height_cm) && (95.0..=105.0).contains(&m.hips_cm), "{m:?}");
        }
        let p = BodySampler::Population;
        let men = (0..400).filter(|s| p.sample(*s).sex == Sex::Male).count();
        assert!((160..=240).contains(&men), "{men} men of 400");
        for seed in 0..400 {
            let m = p.sample(seed);
            m.validate().unwrap();
            let (mean, sd) = population(m.sex)[0];
            assert!((m.height_cm - mean).abs() <= 1.645 * sd + 1e-9);
        }
    }

    #[test]
    fn a_record_round_trips_and_refuses_another_model() {
        let m = BodySampler::Population.sample(3);
        let r = BodyRecord::new(&m);
        let back = BodyRecord::from_json(&r.to_json()).unwrap();
        assert_eq!(back.measurements().unwrap(), m);
        let other = BodyRecord { model: "garmentfarm-body-0".into(), ..r };
        assert!(other.measurements().unwrap_err().starts_with("model:"));
    }
}
