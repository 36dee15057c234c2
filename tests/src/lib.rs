//! Shared helpers of the integration tests: paths to the reference data and a tolerant JSON comparison.

pub mod cdp;
pub mod farm_support;
pub mod netlab;
pub mod studio_support;

use serde_json::Value;
use std::path::PathBuf;

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `../shared/reference` beside the project (third-party data, read in place, never copied).
pub fn reference() -> PathBuf {
    root().join("../shared/reference")
}

/// Template stems of the reference set, sorted.
pub fn reference_templates() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(reference().join("templates"))
        .expect("../shared/reference/templates must exist")
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "json").then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    v.sort();
    v
}

/// Our own templates in `templates/`, sorted.
pub fn own_templates() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("templates"))
        .expect("templates/ must exist")
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "json").then_some(p)
        })
        .collect();
    v.sort();
    v
}

pub fn read_json(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Compare two JSON values: same structure and key sets, numbers within `tol` (absolute), and a negative
/// zero where the expected value has one. Returns the first difference as a JSON path.
pub fn json_diff(got: &Value, want: &Value, tol: f64, path: &str) -> Option<String> {
    match (got, want) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            if (a - b).abs() > tol || (b == 0.0 && b.is_sign_negative() && !a.is_sign_negative()) {
                return Some(format!("{path}: got {a:?}, want {b:?}"));
            }
            None
        }
        (Value::Array(a), Value::Array(b)) => {
            if a.len() != b.len() {
                return Some(format!("{path}: length {} vs {}", a.len(), b.len()));
            }
            a.iter().zip(b).enumerate().find_map(|(i, (x, y))| json_diff(x, y, tol, &format!("{path}[{i}]")))
        }
        (Value::Object(a), Value::Object(b)) => {
            let ka: Vec<_> = a.keys().collect();
            let kb: Vec<_> = b.keys().collect();
            let (mut sa, mut sb) = (ka.clone(), kb.clone());
            sa.sort();
            sb.sort();
            if sa != sb {
                return Some(format!("{path}: keys {ka:?} vs {kb:?}"));
            }
            b.iter().find_map(|(k, y)| json_diff(&a[k], y, tol, &format!("{path}.{k}")))
        }
        _ if got == want => None,
        _ => Some(format!("{path}: got {got}, want {want}")),
    }
}

/// Run the `garmentfarm` command line in-process; returns the exit code.
pub fn garmentfarm(args: &[&str]) -> i32 {
    let mut all = vec!["garmentfarm"];
    all.extend_from_slice(args);
    garmentfarm::main_from(all)
}

/// Every file below `dir` as (relative path, bytes), sorted by path.
pub fn tree(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    fn walk(base: &std::path::Path, dir: &std::path::Path, out: &mut Vec<(String, Vec<u8>)>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push((p.strip_prefix(base).unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// The GarmentCode reference designs (`../shared/reference/garmentcode/specs/gc_NNN/`), sorted.
pub fn garmentcode_designs() -> Vec<PathBuf> {
    let dir = reference().join("garmentcode/specs");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| Some(e.ok()?.path()))
        .filter(|p| p.is_dir())
        .collect();
    v.sort();
    v
}

/// The spec file of a GarmentCode reference design folder.
pub fn garmentcode_spec(design: &std::path::Path) -> PathBuf {
    let name = design.file_name().unwrap().to_string_lossy();
    design.join(format!("{name}_specification.json"))
}
