//! Fabrics: named presets with measured properties, and the per-garment choice a dataset config makes
//! (`"fabric": "denim"`, `{"choose": [...]}`, or log-uniform ranges per property on top of a preset).
//!
//! Units as in [`Material`]: area density kg/cm^2, stretch and shear N/m, bending kg cm^2/s^2 (1 = 1e-4 N m).
//!
//! Where the numbers come from. The Kawabata Evaluation System (KES-FB; S. Kawabata, *The Standardization and
//! Analysis of Hand Evaluation*, 2nd ed., Textile Machinery Society of Japan, 1980; typical values per fabric
//! class in J. Hu, *Fabric Testing*, Woodhead 2008, ch. 6, and in S. Kawabata & M. Niwa, "Fabric performance in
//! clothing and clothing manufacture", J. Textile Inst. 80(1), 1989) gives, per fabric:
//! - B, bending rigidity in gf cm^2/cm: 1 gf cm^2/cm = 9.81e-5 N m, i.e. 0.98 of our unit;
//! - G, shear rigidity in gf/(cm deg): 1 gf/(cm deg) = 56 N/m per radian;
//! - EMT, the strain at 500 gf/cm (490 N/m), and LT, the linearity of that curve (below 1: soft at first,
//!   stiffening: the J-shaped curve that our lock-up models). The secant stiffness is 490 N/m / EMT; the
//!   initial stiffness at the low loads of a hanging garment (1-20 N/m) is a fraction of it.
//! - W, the area density (g/m^2 = 1e-7 kg/cm^2).
//!
//! Wovens extend 2-8 % at 490 N/m (secant 6-25 kN/m) and knits 30-100 %; the data-driven cloth models
//! (H. Wang, J. O'Brien, R. Ramamoorthi, "Data-driven elastic models for cloth", SIGGRAPH 2011; E. Miguel et
//! al., "Data-driven estimation of cloth simulation models", Eurographics 2012) fit initial stretch moduli of
//! 10^3-10^4 N/m for woven cottons and wools and 10^2 N/m for knits, shear one to two orders lower. Friction:
//! fabric on skin 0.2 (silk) to 0.5 (knits, denim) (N. Gerhardt et al., "Skin-textile friction and skin
//! elasticity", Skin Research and Technology 14, 2008; S. Derler & L.-C. Gerhardt, Tribology Letters 45, 2012).

use crate::config::{ConfigError, Material};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The material values a fabric sets (damping and compression stay the config's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FabricValues {
    pub density: f64,
    pub stretch: f64,
    /// Factor on `stretch` in compression. Cloth buckles at tiny in-plane compressive loads (the yarns bend),
    /// so each preset keeps its compression stiffness at 5-15 N/m whatever its tensile stiffness: at the
    /// default factor (0.05, 100 N/m for a 2000 N/m shirting) a shirting tee crumpled at the scale of the
    /// mesh and failed `intersect_self` (334 self hits); at 5 N/m it is clean.
    pub compression_ratio: f64,
    pub shear: f64,
    pub bend: f64,
    pub lockup_strain: f64,
    pub lockup_ratio: f64,
    pub friction: f64,
    pub self_friction: f64,
}

impl FabricValues {
    /// The fabric values of a material.
    pub fn of(m: &Material) -> Self {
        Self {
            density: m.density,
            stretch: m.stretch,
            compression_ratio: m.compression_ratio,
            shear: m.shear,
            bend: m.bend,
            lockup_strain: m.lockup_strain,
            lockup_ratio: m.lockup_ratio,
            friction: m.friction,
            self_friction: m.self_friction,
        }
    }

    /// `base` with these values.
    pub fn apply(&self, base: &Material) -> Material {
        Material {
            density: self.density,
            stretch: self.stretch,
            compression_ratio: self.compression_ratio,
            shear: self.shear,
            bend: self.bend,
            lockup_strain: self.lockup_strain,
            lockup_ratio: self.lockup_ratio,
            friction: self.friction,
            self_friction: self.self_friction,
            ..base.clone()
        }
    }
}

/// A named fabric: its material values and where they come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    pub values: FabricValues,
}

/// The presets. Each comment gives the KES class values the numbers are taken from.
pub const PRESETS: [Preset; 6] = [
    // Single jersey, 100 % cotton, 160 g/m^2: EMT 30-50 % (secant ~1.2 kN/m, initial a few hundred N/m,
    // strongly J-shaped), G 0.3-0.5 gf/cm deg, B 0.02-0.05 gf cm^2/cm (Hu 2008, knit table).
    Preset {
        name: "cotton_jersey",
        description: "cotton single jersey (knit), 160 g/m^2",
        values: FabricValues {
            density: 1.6e-5,
            stretch: 300.0,
            compression_ratio: 0.05,
            shear: 25.0,
            bend: 0.05,
            lockup_strain: 0.1,
            lockup_ratio: 3.0,
            friction: 0.4,
            self_friction: 0.3,
        },
    },
    // Cotton poplin shirting, 120 g/m^2: EMT 3-5 % (secant ~12 kN/m), LT 0.6-0.7, G 0.8-1.5 gf/cm deg,
    // B 0.06-0.12 gf cm^2/cm (Kawabata & Niwa 1989, shirting class).
    Preset {
        name: "cotton_shirting",
        description: "woven cotton poplin shirting, 120 g/m^2",
        values: FabricValues {
            density: 1.2e-5,
            stretch: 2000.0,
            compression_ratio: 0.0025,
            shear: 60.0,
            bend: 0.08,
            lockup_strain: 0.03,
            lockup_ratio: 3.0,
            friction: 0.3,
            self_friction: 0.3,
        },
    },
    // 12 oz denim (3/1 twill), 400 g/m^2: EMT 4-8 %, G 2-4 gf/cm deg, B 0.6-1.5 gf cm^2/cm.
    Preset {
        name: "denim",
        description: "woven cotton denim, 12 oz (400 g/m^2)",
        values: FabricValues {
            density: 4.0e-5,
            stretch: 4000.0,
            compression_ratio: 0.00125,
            shear: 150.0,
            bend: 0.8,
            lockup_strain: 0.03,
            lockup_ratio: 3.0,
            friction: 0.45,
            self_friction: 0.4,
        },
    },
    // Silk chiffon / crepe de chine, 50 g/m^2: EMT 4-10 %, G 0.2-0.4 gf/cm deg, B 0.01-0.02 gf cm^2/cm.
    // Bending is kept at 0.02: below that, cloth meshed at 1.25-2 cm crumples at the scale of the mesh.
    Preset {
        name: "silk_chiffon",
        description: "woven silk chiffon, 50 g/m^2",
        values: FabricValues {
            density: 5.0e-6,
            stretch: 1000.0,
            compression_ratio: 0.005,
            shear: 15.0,
            bend: 0.02,
            lockup_strain: 0.05,
            lockup_ratio: 3.0,
            friction: 0.2,
            self_friction: 0.2,
        },
    },
    // Worsted wool suiting, 250 g/m^2: EMT 3-6 %, LT 0.6, G 0.5-1.0 gf/cm deg, B 0.08-0.15 gf cm^2/cm
    // (Kawabata's men's suiting standard).
    Preset {
        name: "wool_suiting",
        description: "woven worsted wool suiting, 250 g/m^2",
        values: FabricValues {
            density: 2.5e-5,
            stretch: 2500.0,
            compression_ratio: 0.002,
            shear: 45.0,
            bend: 0.12,
            lockup_strain: 0.03,
            lockup_ratio: 3.0,
            friction: 0.35,
            self_friction: 0.3,
        },
    },
    // Cotton-elastane stretch knit, 220 g/m^2: EMT 60-100 % with a soft start, G 0.2-0.4 gf/cm deg,
    // B 0.03-0.06 gf cm^2/cm.
    Preset {
        name: "stretch_knit",
        description: "cotton-elastane stretch knit, 220 g/m^2",
        values: FabricValues {
            density: 2.2e-5,
            stretch: 120.0,
            compression_ratio: 0.05,
            shear: 12.0,
            bend: 0.04,
            lockup_strain: 0.3,
            lockup_ratio: 3.0,
            friction: 0.5,
            self_friction: 0.4,
        },
    },
];

/// The preset called `name`.
pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

fn preset_names() -> String {
    PRESETS.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
}

impl Preset {
    /// The preset applied to `base` (damping and compression kept).
    pub fn apply(&self, base: &Material) -> Material {
        self.values.apply(base)
    }
}

/// The properties a config may sample.
pub const PROPERTIES: [&str; 9] = [
    "density",
    "stretch",
    "compression_ratio",
    "shear",
    "bend",
    "lockup_strain",
    "lockup_ratio",
    "friction",
    "self_friction",
];

fn property_mut<'a>(m: &'a mut Material, name: &str) -> &'a mut f64 {
    match name {
        "density" => &mut m.density,
        "stretch" => &mut m.stretch,
        "compression_ratio" => &mut m.compression_ratio,
        "shear" => &mut m.shear,
        "bend" => &mut m.bend,
        "lockup_strain" => &mut m.lockup_strain,
        "lockup_ratio" => &mut m.lockup_ratio,
        "friction" => &mut m.friction,
        "self_friction" => &mut m.self_friction,
        _ => unreachable!("checked against PROPERTIES"),
    }
}

/// A property's value or log-uniform range.
#[derive(Debug, Clone, PartialEq)]
pub enum Amount {
    Fixed(f64),
    LogUniform(f64, f64),
}

/// What a sim config says about the fabric of each garment.
#[derive(Debug, Clone, PartialEq)]
pub enum FabricSpec {
    /// One preset for every garment.
    Preset(&'static Preset),
    /// One of these presets per garment, uniformly.
    Choose(Vec<&'static Preset>),
    /// A base (a preset, or the config's own `material`) with some properties set or drawn per garment.
    Ranges { base: Option<&'static Preset>, amounts: Vec<(&'static str, Amount)> },
}

/// The fabric a garment was draped in, as recorded in its stats.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FabricRecord {
    /// The preset the values came from (or were drawn around), if any.
    pub preset: Option<String>,
    #[serde(flatten)]
    pub values: FabricValues,
}

impl FabricRecord {
    pub fn new(preset: Option<&str>, m: &Material) -> Self {
        Self { preset: preset.map(str::to_owned), values: FabricValues::of(m) }
    }
}

fn invalid(field: String, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid { field, message: message.into() }
}

fn lookup(v: &Value, field: &str) -> Result<&'static Preset, ConfigError> {
    let name = v.as_str().ok_or_else(|| invalid(field.into(), "expected a preset name (a string)"))?;
    preset(name).ok_or_else(|| invalid(field.into(), format!("unknown fabric `{name}` (known: {})", preset_names())))
}

fn positive(v: &Value, field: &str) -> Result<f64, ConfigError> {
    match v.as_f64() {
        Some(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(invalid(field.into(), format!("must be a positive number, found {v}"))),
    }
}

impl FabricSpec {
    /// Parse the `fabric` value of a sim config; errors name the field (`fabric.choose[1]`, ...).
    pub fn from_json(v: &Value) -> Result<Self, ConfigError> {
        match v {
            Value::String(_) => Ok(FabricSpec::Preset(lookup(v, "fabric")?)),
            Value::Object(o) if o.contains_key("choose") => {
                if let Some(k) = o.keys().find(|k| *k != "choose") {
                    return Err(invalid(format!("fabric.{k}"), "unknown key beside `choose`"));
                }
                let list = o["choose"]
                    .as_array()
                    .filter(|a| !a.is_empty())
                    .ok_or_else(|| invalid("fabric.choose".into(), "expected a non-empty list of preset names"))?;
                let presets = list
                    .iter()
                    .enumerate()
                    .map(|(i, n)| lookup(n, &format!("fabric.choose[{i}]")))
                    .collect::<Result<Vec<_>, _>>()?;
                Ok(FabricSpec::Choose(presets))
            }
            Value::Object(o) => Self::ranges(o),
            _ => Err(invalid("fabric".into(), "expected a preset name, {\"choose\": [...]} or {property: [min, max]}")),
        }
    }

    fn ranges(o: &Map<String, Value>) -> Result<Self, ConfigError> {
        let base = o.get("preset").map(|p| lookup(p, "fabric.preset")).transpose()?;
        let mut amounts = Vec::new();
        for (k, v) in o {
            if k == "preset" {
                continue;
            }
            let field = format!("fabric.{k}");
            let name = *PROPERTIES.iter().find(|p| **p == k).ok_or_else(|| {
                invalid(field.clone(), format!("unknown fabric property (known: preset, {})", PROPERTIES.join(", ")))
            })?;
            let amount = match v {
                Value::Array(r) if r.len() == 2 => {
                    let lo = positive(&r[0], &format!("{field}[0]"))?;
                    let hi = positive(&r[1], &format!("{field}[1]"))?;
                    if lo > hi {
                        return Err(invalid(field, format!("min {lo} is above max {hi}")));
                    }
                    Amount::LogUniform(lo, hi)
                }
                Value::Number(_) => match v.as_f64() {
                    Some(x) if x.is_finite() && x >= 0.0 => Amount::Fixed(x),
                    _ => return Err(invalid(field, format!("must be a number >= 0, found {v}"))),
                },
                _ => return Err(invalid(field, "expected a number or a range [min, max] (sampled log-uniform)")),
            };
            amounts.push((name, amount));
        }
        Ok(FabricSpec::Ranges { base, amounts })
    }

    /// The material of one garment: a pure function of the spec, the config's own `material` and `seed`.
    pub fn material(&self, material: &Material, seed: u64) -> (Material, FabricRecord) {
        // A stream of its own, so that adding a property to the config does not change the preset drawn.
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6661_6272_6963_0001);
        let (m, name) = match self {
            FabricSpec::Preset(p) => (p.apply(material), Some(p.name)),
            FabricSpec::Choose(list) => {
                let p = list[rng.gen_range(0..list.len())];
                (p.apply(material), Some(p.name))
            }
            FabricSpec::Ranges { base, amounts } => {
                let mut m = base.map_or_else(|| material.clone(), |p| p.apply(material));
                for (name, a) in amounts {
                    *property_mut(&mut m, name) = match *a {
                        Amount::Fixed(x) => x,
                        Amount::LogUniform(lo, hi) => {
                            let u: f64 = rng.gen();
                            (lo.ln() + u * (hi.ln() - lo.ln())).exp()
                        }
                    };
                }
                (m, base.map(|p| p.name))
            }
        };
        let record = FabricRecord::new(name, &m);
        (m, record)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn err(v: Value) -> String {
        FabricSpec::from_json(&v).unwrap_err().to_string()
    }

    #[test]
    fn presets_are_plausible_and_valid() {
        for p in &PRESETS {
            let m = p.apply(&Material::default());
            assert!((3e-6..=6e-5).contains(&m.density), "{}", p.name);
            assert!((50.0..=2e4).contains(&m.stretch), "{}", p.name);
            assert!(m.shear < m.stretch && m.bend > 0.0 && (0.1..=0.6).contains(&m.friction), "{}", p.name);
        }
        for woven in ["cotton_shirting", "denim", "wool_suiting", "silk_chiffon"] {
            assert!(preset(woven).unwrap().values.stretch >= 1000.0, "{woven}");
        }
    }

    #[test]
    fn bad_fabrics_name_the_field() {
        assert!(err(json!("tweed")).starts_with("fabric: unknown fabric `tweed`"));
        assert!(err(json!({"choose": ["denim", "felt"]})).starts_with("fabric.choose[1]: unknown fabric"));
        assert!(err(json!({"choose": []})).starts_with("fabric.choose:"));
        assert!(err(json!({"stretch": [500, 100]})).starts_with("fabric.stretch: min 500 is above max 100"));
        assert!(err(json!({"stretch": [-1, 100]})).starts_with("fabric.stretch[0]: must be a positive"));
        assert!(err(json!({"density": -2})).starts_with("fabric.density: must be a number >= 0"));
        assert!(err(json!({"stiffness": [1, 2]})).starts_with("fabric.stiffness: unknown fabric property"));
        assert!(err(json!({"preset": "felt"})).starts_with("fabric.preset: unknown fabric"));
        assert!(err(json!(3)).starts_with("fabric: expected"));
    }

    #[test]
    fn sampling_is_a_function_of_the_seed_and_stays_in_range() {
        let s = FabricSpec::from_json(&json!({"preset": "denim", "stretch": [1000, 8000], "friction": 0.2})).unwrap();
        let base = Material::default();
        let mut seen = Vec::new();
        for seed in 0..200 {
            let (m, r) = s.material(&base, seed);
            assert_eq!(s.material(&base, seed).0, m);
            assert!((1000.0..=8000.0).contains(&m.stretch));
            assert_eq!((m.friction, m.density, r.preset.as_deref()), (0.2, 4.0e-5, Some("denim")));
            seen.push(m.stretch);
        }
        // Log-uniform: about half of the draws below the geometric mean (2828).
        let below = seen.iter().filter(|x| **x < (1000.0f64 * 8000.0).sqrt()).count();
        assert!((70..=130).contains(&below), "{below}");
        let c = FabricSpec::from_json(&json!({"choose": ["denim", "cotton_jersey"]})).unwrap();
        let names: std::collections::BTreeSet<_> = (0..50).map(|s| c.material(&base, s).1.preset.unwrap()).collect();
        assert_eq!(names.len(), 2);
    }
}
