//! Random designs from a template (SPEC B.4, with our reproducibility rule of Part A): sample i of a dataset
//! is a pure function of (dataset seed, template name, i); its name comes from the same seed.

use crate::error::SpecError;
use crate::intersect::{first_self_intersecting_panel, IntersectionTest};
use crate::spec::{ParamValue, Spec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Attempts before a sample is recorded as a sampling failure (never emitted).
pub const DEFAULT_MAX_ATTEMPTS: u32 = 100;

const NAME_ALPHABET: &[u8; 36] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";

/// SplitMix64 finaliser: a bijective 64-bit mixer (Steele et al. 2014).
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a of the template name, so that two templates in one dataset get unrelated streams.
fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// The seed of sample `index` of template `template` in a dataset with seed `dataset_seed`. Stable forever:
/// changing it changes every dataset.
pub fn sample_seed(dataset_seed: u64, template: &str, index: u64) -> u64 {
    mix64(
        mix64(dataset_seed) ^ mix64(fnv1a(template)).rotate_left(17) ^ mix64(index.wrapping_add(0x5851_F42D_4C95_7F2D)),
    )
}

/// `<template>_<10 chars of [A-Z0-9]>`, from the sample seed (stream 0 of its ChaCha8 generator).
pub fn sample_name(template: &str, seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(0);
    let suffix: String = (0..10).map(|_| NAME_ALPHABET[rng.gen_range(0..36)] as char).collect();
    format!("{template}_{suffix}")
}

/// A sampled design, or the record of a failure to find one.
#[derive(Debug, Clone)]
pub struct Sample {
    pub name: String,
    pub seed: u64,
    /// How many value draws were tested (1 = the first draw passed).
    pub attempts: u32,
    /// `None` when every attempt self-intersected (a sampling failure).
    pub spec: Option<Spec>,
}

/// Draw values uniformly in each range; |v| < 0.01 becomes +-0.01 (0 -> +0.01) so a value can be inverted.
fn draw_values(template: &Spec, rng: &mut ChaCha8Rng) -> Vec<ParamValue> {
    let mut draw = |[lo, hi]: [f64; 2]| {
        let u: f64 = rng.gen();
        let v = lo + (hi - lo) * u;
        if v.abs() < 0.01 {
            if v < 0.0 {
                -0.01
            } else {
                0.01
            }
        } else {
            v
        }
    };
    template
        .parameters
        .iter()
        .map(|p| match &p.value {
            ParamValue::Scalar(_) => ParamValue::Scalar(draw(p.range[0])),
            ParamValue::List(_) => ParamValue::List(p.range.iter().map(|&r| draw(r)).collect()),
        })
        .collect()
}

/// Sample one design from a template that is at its default values.
pub fn sample_design(
    template: &Spec,
    template_name: &str,
    seed: u64,
    test: IntersectionTest,
    max_attempts: u32,
) -> Result<Sample, SpecError> {
    let name = sample_name(template_name, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    for attempt in 1..=max_attempts.max(1) {
        let mut spec = template.clone();
        spec.set_values_and_apply(draw_values(template, &mut rng))?;
        if first_self_intersecting_panel(&spec, test).is_none() {
            return Ok(Sample { name, seed, attempts: attempt, spec: Some(spec) });
        }
    }
    Ok(Sample { name, seed, attempts: max_attempts.max(1), spec: None })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_stable_and_well_formed() {
        let s = sample_seed(1, "tee", 0);
        assert_eq!(s, sample_seed(1, "tee", 0));
        assert_ne!(s, sample_seed(1, "tee", 1));
        assert_ne!(s, sample_seed(1, "skirt", 0));
        assert_ne!(s, sample_seed(2, "tee", 0));
        let n = sample_name("tee", s);
        assert_eq!(n.len(), 14);
        assert!(n[4..].bytes().all(|b| NAME_ALPHABET.contains(&b)));
    }
}
