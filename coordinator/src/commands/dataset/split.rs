//! `garmentfarm dataset split`: training / validation / test lists in the form NeuralTailor's loader reads
//! (`data_split_on_full_dataset.json`: `{"test": [...], "training": [...], "validation": [...]}`, each entry
//! `<dataset folder>/<datapoint>`, the folder as named on disk). Stratified by template: each template's
//! garments are split by the same fractions. A garment's place in its template's order is the SHA-256 of the
//! seed and its name, so the split is the same for the same seed on any machine and a garment's side does not
//! depend on the other garments' names. Failed garments are left out unless asked for.

use crate::dataset::atomic::write_atomic;
use crate::dataset::index::DatasetIndex;
use crate::CommandError;
use serde_json::json;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone)]
pub struct SplitOptions {
    pub valid: f64,
    pub test: f64,
    pub seed: u64,
    pub include_failed: bool,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Split {
    pub training: Vec<String>,
    pub validation: Vec<String>,
    pub test: Vec<String>,
    /// Garments left out because they failed.
    pub left_out: usize,
}

impl Split {
    /// The split file's text: sorted keys, entries sorted, indent 2.
    pub fn to_text(&self) -> String {
        let v = json!({"test": self.test, "training": self.training, "validation": self.validation});
        crate::dataset::properties::to_text(&v)
    }
}

fn rank(seed: u64, name: &str) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(seed.to_le_bytes());
    h.update(name.as_bytes());
    h.finalize().into()
}

/// Split the datapoints of `dir`.
pub fn split(dir: &Path, opts: &SplitOptions) -> Result<Split, CommandError> {
    for (flag, x) in [("--valid", opts.valid), ("--test", opts.test)] {
        if !(0.0..=1.0).contains(&x) {
            return Err(CommandError::input(format!("{flag} {x}: expected a fraction from 0 to 1")));
        }
    }
    if opts.valid + opts.test > 1.0 {
        return Err(CommandError::input(format!(
            "--valid {} plus --test {} is more than the whole dataset",
            opts.valid, opts.test
        )));
    }
    let ix = DatasetIndex::open(dir)?;
    // The folder's name on disk, which the loaders join to their datasets path (`data_folder` in the
    // properties goes stale when a folder is renamed).
    let folder = std::fs::canonicalize(dir)
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| ix.folder_name());
    let failures = ix.failures();
    let mut by_template: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    let mut out = Split::default();
    for name in ix.datapoints() {
        if !opts.include_failed && failures.contains_key(name) {
            out.left_out += 1;
            continue;
        }
        by_template.entry(ix.template_of(name).expect("datapoints have a template")).or_default().push(name);
    }
    for names in by_template.values_mut() {
        names.sort_by_cached_key(|n| rank(opts.seed, n));
        let n = names.len() as f64;
        let n_valid = (n * opts.valid).round() as usize;
        let n_test = ((n * opts.test).round() as usize).min(names.len() - n_valid);
        let entry = |n: &&str| format!("{folder}/{n}");
        out.validation.extend(names[..n_valid].iter().map(entry));
        out.test.extend(names[n_valid..n_valid + n_test].iter().map(entry));
        out.training.extend(names[n_valid + n_test..].iter().map(entry));
    }
    for l in [&mut out.training, &mut out.validation, &mut out.test] {
        l.sort();
    }
    Ok(out)
}

/// Split `dir` and write the split file to `output`.
pub fn run(dir: &Path, opts: &SplitOptions, output: &Path) -> Result<Split, CommandError> {
    let s = split(dir, opts)?;
    write_atomic(output, s.to_text().as_bytes(), true)?;
    Ok(s)
}
