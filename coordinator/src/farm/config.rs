//! The dataset config (JSON): what a run makes. Parsed by hand from `serde_json::Value` so that every error
//! names the file and the JSON path; resolved (templates read and checked, the body read) before anything
//! starts, and stored in the run's database so that a resume makes exactly the same dataset.
//!
//! ```json
//! {
//!   "name": "my_dataset",                       // default: the output folder's name
//!   "seed": 1,                                  // dataset seed
//!   "templates": [{"path": "tee.json", "count": 100}, {"builtin": "skirt_flared", "count": 50}],
//!   "body": "default",                          // or {"obj": "body.obj"}
//!   "stages": ["sample", "drape", "scan", "render"],
//!   "sample": {"intersection_test": "curve", "max_attempts": 100},
//!   "sim": {}, "scan": {}, "render": {},        // stage settings, handed to the stage code as they are
//!   "max_attempts": 5,                          // leases of a task before it goes to the dead letters
//!   "lease_seconds": 60,                        // a lease lapses after this long without a heartbeat
//!   "backoff_seconds": {"base": 1, "max": 300}  // retry delay: base * 2^(n-1), capped, with jitter
//! }
//! ```
//! Paths are relative to the config file's folder.

use super::FarmError;
use crate::templates::{self, Template};
use gf_pattern::IntersectionTest;
use gf_task::{check_component, Stage};
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Designs per built-in template in the default (demo) dataset.
pub const DEFAULT_COUNT: u64 = 4;
pub const DEFAULT_MAX_ATTEMPTS: u32 = 5;
pub const DEFAULT_LEASE_SECONDS: f64 = 60.0;

/// A template of the run, with its JSON text (stored, so a resume never re-reads a changed file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TemplateEntry {
    pub name: String,
    pub file_name: String,
    pub text: String,
    pub count: u64,
    /// `builtin` or the path given.
    pub origin: String,
    /// A finished design (`{"spec": FILE}` or one file of `{"specs": DIR}`): one garment named after the
    /// spec, draped as written, with no sampling and no template copy.
    #[serde(default)]
    pub fixed: bool,
    /// The spec is in GarmentCode's format (placed for GarmentCode's bodies).
    #[serde(default)]
    pub garmentcode: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodySpec {
    /// Our own default body, built into the stage code.
    Default,
    /// An OBJ file, copied into the run's database and handed to the workers as the input `body.obj`.
    Obj { file_name: String, path: PathBuf, sha256: String },
    /// Our body, one per garment drawn by the sampler (`sample`, as in the config), written by the sample
    /// stage as `<name>_body.json` (and `<name>_body.obj` with `write_mesh`) and rebuilt by every stage.
    /// With `grade`, each design is graded to its body (`grade`) before it is written and draped.
    Sample { sample: Value, write_mesh: bool, grade: bool },
}

impl BodySpec {
    /// The sampler of a sampled body (checked when the config was read).
    pub fn sampler(&self) -> Option<gf_body::BodySampler> {
        match self {
            BodySpec::Sample { sample, .. } => gf_body::BodySampler::from_json(sample).ok(),
            _ => None,
        }
    }
}

/// A resolved dataset config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    pub name: Option<String>,
    pub seed: u64,
    pub templates: Vec<TemplateEntry>,
    pub body: BodySpec,
    /// Enabled stages, in pipeline order; always starts with `sample`.
    pub stages: Vec<Stage>,
    pub intersection_test: String,
    pub sample_max_attempts: u32,
    pub sim: Value,
    pub scan: Value,
    pub render: Value,
    pub max_attempts: u32,
    pub lease_ms: u32,
    pub backoff_base_ms: u64,
    pub backoff_max_ms: u64,
}

fn bad(file: &str, path: &str, msg: impl std::fmt::Display) -> FarmError {
    FarmError::input(format!("{file}: {path}: {msg}"))
}

impl RunConfig {
    /// The config's stage settings for `stage` (`{}` when absent).
    pub fn stage_config(&self, stage: Stage) -> &Value {
        match stage {
            Stage::Drape => &self.sim,
            Stage::Scan => &self.scan,
            Stage::Render => &self.render,
            Stage::Sample => &Value::Null,
        }
    }

    pub fn has(&self, stage: Stage) -> bool {
        self.stages.contains(&stage)
    }

    pub fn test(&self) -> IntersectionTest {
        if self.intersection_test == "control-polygon" {
            IntersectionTest::ControlPolygon
        } else {
            IntersectionTest::Curve
        }
    }

    /// The templates, loaded and normalised.
    pub fn load_templates(&self) -> Result<Vec<Template>, FarmError> {
        self.templates.iter().map(|t| template_from_text(&t.name, &t.file_name, &t.origin, &t.text, t.fixed)).collect()
    }

    /// What must be equal for a resume: everything but where files were read from (a resume may run from
    /// another folder); template texts and the body's hash are compared instead.
    pub fn fingerprint(&self) -> String {
        let mut c = self.clone();
        for t in &mut c.templates {
            t.origin.clear();
        }
        if let BodySpec::Obj { path, .. } = &mut c.body {
            *path = PathBuf::new();
        }
        serde_json::to_string(&c).expect("config serialises")
    }

    /// The default (demo) dataset: every built-in template, `DEFAULT_COUNT` designs each, our default
    /// body, and the stages this build can run (`leased` = stages with an executor here).
    pub fn demo(leased: &[Stage]) -> Result<Self, FarmError> {
        Self::from_value(&Self::demo_json(leased), "default config", Path::new("."))
    }

    /// The default (demo) dataset's config as JSON (the tests run it at other settings).
    pub fn demo_json(leased: &[Stage]) -> Value {
        let stages: Vec<&str> =
            std::iter::once("sample").chain(valid_chain(leased).iter().map(|s| s.as_str())).collect();
        json!({
            "seed": 1,
            "templates": templates::BUILTIN_TEMPLATES.iter()
                .map(|(f, _)| json!({"builtin": f.trim_end_matches(".json"), "count": DEFAULT_COUNT}))
                .collect::<Vec<_>>(),
            "stages": stages,
            // A coarser cloth mesh keeps the demo to a few minutes on a laptop; a knit, the fabric of most
            // of the built-in garments.
            "sim": {"resolution_cm": 2.0, "fabric": "cotton_jersey"},
        })
    }

    /// Read and resolve a config file.
    pub fn from_file(path: &Path) -> Result<Self, FarmError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| FarmError::input(format!("{file}: {e}")))?;
        let v: Value = serde_json::from_str(&text).map_err(|e| FarmError::input(format!("{file}: {e}")))?;
        let base = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        Self::from_value(&v, &file, base)
    }

    /// Resolve a parsed config; `file` names it in messages, `base` anchors relative paths.
    pub fn from_value(v: &Value, file: &str, base: &Path) -> Result<Self, FarmError> {
        let obj = v.as_object().ok_or_else(|| bad(file, "$", "expected a JSON object"))?;
        const KEYS: &[&str] = &[
            "name",
            "seed",
            "templates",
            "body",
            "stages",
            "sample",
            "sim",
            "scan",
            "render",
            "max_attempts",
            "lease_seconds",
            "backoff_seconds",
        ];
        if let Some(k) = obj.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(bad(file, &format!("$.{k}"), format!("unknown key (known: {})", KEYS.join(", "))));
        }
        let name = match obj.get("name") {
            None => None,
            Some(Value::String(s)) => {
                check_component(s).map_err(|e| bad(file, "$.name", e))?;
                Some(s.clone())
            }
            Some(_) => return Err(bad(file, "$.name", "expected a string")),
        };
        let seed = uint(obj, "seed", file)?.unwrap_or(1);
        let templates = parse_templates(obj.get("templates"), file, base)?;
        let body = parse_body(obj.get("body"), file, base)?;
        if let Some(t) = templates.iter().find(|t| t.garmentcode) {
            if !matches!(body, BodySpec::Obj { .. }) {
                return Err(bad(
                    file,
                    "$.body",
                    format!(
                        "{} is a GarmentCode spec, placed for GarmentCode's A-pose bodies (feet at y = 0), not for \
                         ours: give {{\"obj\": \"mean_all.obj\"}} (the body it was made for)",
                        t.origin
                    ),
                ));
            }
        }
        let stages = parse_stages(obj.get("stages"), file)?;
        let (intersection_test, sample_max_attempts) = parse_sample(obj.get("sample"), file)?;
        let section = |k: &str| -> Result<Value, FarmError> {
            match obj.get(k) {
                None => Ok(json!({})),
                Some(v @ Value::Object(_)) => Ok(v.clone()),
                Some(_) => Err(bad(file, &format!("$.{k}"), "expected a JSON object")),
            }
        };
        let max_attempts = uint(obj, "max_attempts", file)?.unwrap_or(DEFAULT_MAX_ATTEMPTS as u64);
        if !(1..=1000).contains(&max_attempts) {
            return Err(bad(file, "$.max_attempts", "expected 1 to 1000"));
        }
        let lease = number(obj.get("lease_seconds"), "$.lease_seconds", file)?.unwrap_or(DEFAULT_LEASE_SECONDS);
        if !(0.2..=86_400.0).contains(&lease) {
            return Err(bad(file, "$.lease_seconds", "expected 0.2 to 86400 seconds"));
        }
        let (mut base_ms, mut max_ms) = (1000u64, 300_000u64);
        match obj.get("backoff_seconds") {
            None => {}
            Some(Value::Object(b)) => {
                if let Some(k) = b.keys().find(|k| *k != "base" && *k != "max") {
                    return Err(bad(file, &format!("$.backoff_seconds.{k}"), "unknown key (known: base, max)"));
                }
                if let Some(x) = number(b.get("base"), "$.backoff_seconds.base", file)? {
                    base_ms = (x * 1000.0) as u64;
                }
                if let Some(x) = number(b.get("max"), "$.backoff_seconds.max", file)? {
                    max_ms = (x * 1000.0) as u64;
                }
                if max_ms < base_ms {
                    return Err(bad(file, "$.backoff_seconds", "max is below base"));
                }
            }
            Some(_) => return Err(bad(file, "$.backoff_seconds", "expected {\"base\": s, \"max\": s}")),
        }
        let (sim, scan, render) = (section("sim")?, section("scan")?, section("render")?);
        // The stage settings are checked now, not as a dead letter per garment later.
        check_stage_settings(Stage::Drape, &sim, file, "$.sim")?;
        check_stage_settings(Stage::Scan, &scan, file, "$.scan")?;
        check_stage_settings(Stage::Render, &render, file, "$.render")?;
        Ok(Self {
            name,
            seed,
            templates,
            body,
            stages,
            intersection_test,
            sample_max_attempts,
            sim,
            scan,
            render,
            max_attempts: max_attempts as u32,
            lease_ms: (lease * 1000.0) as u32,
            backoff_base_ms: base_ms,
            backoff_max_ms: max_ms,
        })
    }
}

/// Check the settings section of a leased stage (`sim`, `scan` or `render`) as the stage code reads it; an
/// error names `file` and the JSON path under `at` (`$.sim` in a run config, `$` for a file that is the
/// section itself).
pub fn check_stage_settings(stage: Stage, v: &Value, file: &str, at: &str) -> Result<(), FarmError> {
    if !v.is_object() {
        return Err(bad(file, at, "expected a JSON object"));
    }
    match stage {
        Stage::Drape => gf_sim::config::SimConfig::from_json(v.clone()).map(drop).map_err(|e| match e {
            gf_sim::config::ConfigError::Invalid { field, message } => bad(file, &format!("{at}.{field}"), message),
            gf_sim::config::ConfigError::Json(m) => bad(file, at, m),
        }),
        Stage::Scan => gf_scan::ScanSettings::from_json(v, None).map(drop).map_err(|e| bad(file, at, e)),
        Stage::Render => gf_render::RenderSettings::from_json(v).map(drop).map_err(|e| bad(file, at, e)),
        Stage::Sample => Err(bad(file, at, "sampling has no stage settings to change")),
    }
}

/// The longest valid pipeline made of the given leased stages (scan and render need drape).
fn valid_chain(leased: &[Stage]) -> Vec<Stage> {
    if !leased.contains(&Stage::Drape) {
        return Vec::new();
    }
    [Stage::Drape, Stage::Scan, Stage::Render].into_iter().filter(|s| leased.contains(s)).collect()
}

fn uint(obj: &Map<String, Value>, key: &str, file: &str) -> Result<Option<u64>, FarmError> {
    match obj.get(key) {
        None => Ok(None),
        Some(v) => {
            v.as_u64().map(Some).ok_or_else(|| bad(file, &format!("$.{key}"), "expected a non-negative integer"))
        }
    }
}

fn number(v: Option<&Value>, path: &str, file: &str) -> Result<Option<f64>, FarmError> {
    match v {
        None => Ok(None),
        Some(v) => match v.as_f64() {
            Some(x) if x.is_finite() && x >= 0.0 => Ok(Some(x)),
            _ => Err(bad(file, path, "expected a non-negative number")),
        },
    }
}

/// A template from its JSON text: loaded, normalised, restored to its defaults (as `templates`);
/// a finished design (`fixed`) keeps its values.
pub fn template_from_text(
    name: &str,
    file_name: &str,
    origin: &str,
    text: &str,
    fixed: bool,
) -> Result<Template, FarmError> {
    let spec = templates::parse(origin, text)?;
    Ok(templates::from_spec(name.to_owned(), file_name.to_owned(), origin.to_owned(), spec, !fixed)?)
}

fn parse_templates(v: Option<&Value>, file: &str, base: &Path) -> Result<Vec<TemplateEntry>, FarmError> {
    let list = match v {
        Some(Value::Array(a)) if !a.is_empty() => a,
        Some(Value::Array(_)) => return Err(bad(file, "$.templates", "empty list")),
        None => return Err(bad(file, "$.templates", "missing (a list of {\"path\" or \"builtin\", \"count\"})")),
        Some(_) => return Err(bad(file, "$.templates", "expected a list")),
    };
    let mut out: Vec<TemplateEntry> = Vec::new();
    let mut push = |entry: TemplateEntry, at: &str| -> Result<(), FarmError> {
        check_component(&entry.name).map_err(|e| bad(file, at, format!("template name: {e}")))?;
        // A garbage template is refused here, before anything starts.
        let t = template_from_text(&entry.name, &entry.file_name, &entry.origin, &entry.text, entry.fixed)
            .map_err(|e| bad(file, at, e))?;
        if out.iter().any(|o| o.name == entry.name) {
            let what = if entry.fixed { "spec" } else { "template" };
            return Err(bad(file, at, format!("a second {what} named `{}`", entry.name)));
        }
        let garmentcode = t.spec.format == gf_pattern::Format::GarmentCode;
        out.push(TemplateEntry { garmentcode, ..entry });
        Ok(())
    };
    for (i, t) in list.iter().enumerate() {
        let at = format!("$.templates[{i}]");
        let o = t.as_object().ok_or_else(|| {
            bad(file, &at, "expected {\"path\" or \"builtin\", \"count\"}, {\"spec\": FILE} or {\"specs\": DIR}")
        })?;
        if o.contains_key("spec") || o.contains_key("specs") {
            for (k, path) in fixed_specs(o, &at, file, base)?.into_iter().enumerate() {
                let text =
                    std::fs::read_to_string(&path).map_err(|e| bad(file, &at, format!("{}: {e}", path.display())))?;
                let origin = path.display().to_string();
                let (spec, _) =
                    gf_pattern::load_spec_str(&text).map_err(|e| bad(file, &at, format!("{origin}: {e}")))?;
                let name = gf_pattern::spec_name(&path, &spec);
                let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let at = if o.contains_key("specs") { format!("{at}.specs ({k}: {origin})") } else { at.clone() };
                push(TemplateEntry { name, file_name, text, count: 1, origin, fixed: true, garmentcode: false }, &at)?;
            }
            continue;
        }
        if let Some(k) = o.keys().find(|k| !["path", "builtin", "count"].contains(&k.as_str())) {
            return Err(bad(file, &format!("{at}.{k}"), "unknown key (known: path, builtin, count; or spec, specs)"));
        }
        let count = match o.get("count") {
            None => DEFAULT_COUNT,
            Some(c) => c
                .as_u64()
                .filter(|c| *c >= 1)
                .ok_or_else(|| bad(file, &format!("{at}.count"), "expected a positive integer"))?,
        };
        let (name, file_name, origin, text) = match (o.get("path"), o.get("builtin")) {
            (Some(Value::String(p)), None) => {
                let path = base.join(p);
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| bad(file, &format!("{at}.path"), format!("{}: {e}", path.display())))?;
                let name = gf_pattern::spec_name_from_path(&path);
                let fname = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| name.clone());
                (name, fname, path.display().to_string(), text)
            }
            (None, Some(Value::String(b))) => {
                let (f, text) = templates::BUILTIN_TEMPLATES
                    .iter()
                    .find(|(f, _)| f.trim_end_matches(".json") == b)
                    .ok_or_else(|| {
                        let known: Vec<&str> =
                            templates::BUILTIN_TEMPLATES.iter().map(|(f, _)| f.trim_end_matches(".json")).collect();
                        bad(
                            file,
                            &format!("{at}.builtin"),
                            format!("no built-in template `{b}` (known: {})", known.join(", ")),
                        )
                    })?;
                (b.clone(), (*f).to_owned(), "builtin".to_owned(), (*text).to_owned())
            }
            _ => return Err(bad(file, &at, "expected exactly one of \"path\" (a string) or \"builtin\" (a string)")),
        };
        push(TemplateEntry { name, file_name, text, count, origin, fixed: false, garmentcode: false }, &at)?;
    }
    Ok(out)
}

/// The spec files of a `{"spec": FILE}` entry, or of `{"specs": DIR}`: every `*specification.json` in DIR
/// and in its sub-folders one level down (GarmentCode's and the 2021 layout), sorted by path.
fn fixed_specs(o: &Map<String, Value>, at: &str, file: &str, base: &Path) -> Result<Vec<PathBuf>, FarmError> {
    if let Some(k) = o.keys().find(|k| !["spec", "specs"].contains(&k.as_str())) {
        return Err(bad(file, &format!("{at}.{k}"), "unknown key beside spec/specs (a spec is one garment: no count)"));
    }
    match (o.get("spec"), o.get("specs")) {
        (Some(Value::String(p)), None) => Ok(vec![base.join(p)]),
        (None, Some(Value::String(d))) => {
            let dir = base.join(d);
            let list = |d: &Path| -> Result<Vec<PathBuf>, FarmError> {
                let rd = std::fs::read_dir(d)
                    .map_err(|e| bad(file, &format!("{at}.specs"), format!("{}: {e}", d.display())))?;
                Ok(rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
            };
            let is_spec = |p: &Path| p.is_file() && p.to_string_lossy().ends_with("specification.json");
            let mut found = Vec::new();
            for p in list(&dir)? {
                if p.is_dir() {
                    found.extend(list(&p)?.into_iter().filter(|q| is_spec(q)));
                } else if is_spec(&p) {
                    found.push(p);
                }
            }
            found.sort();
            if found.is_empty() {
                return Err(bad(
                    file,
                    &format!("{at}.specs"),
                    format!("{}: no *specification.json in it", dir.display()),
                ));
            }
            Ok(found)
        }
        _ => Err(bad(file, at, "expected exactly one of \"spec\" (a file) or \"specs\" (a folder), a string")),
    }
}

fn parse_body(v: Option<&Value>, file: &str, base: &Path) -> Result<BodySpec, FarmError> {
    match v {
        None => Ok(BodySpec::Default),
        Some(Value::String(s)) if s == "default" => Ok(BodySpec::Default),
        Some(Value::Object(o)) if o.len() == 1 && o.get("obj").is_some_and(Value::is_string) => {
            let p = base.join(o["obj"].as_str().unwrap_or_default());
            let bytes = std::fs::read(&p).map_err(|e| bad(file, "$.body.obj", format!("{}: {e}", p.display())))?;
            gf_body::load_obj(&p).map_err(|e| bad(file, "$.body.obj", format!("{}: {e}", p.display())))?;
            let file_name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let sha256 = hex(&Sha256::digest(&bytes));
            let path = std::fs::canonicalize(&p).unwrap_or(p);
            Ok(BodySpec::Obj { file_name, path, sha256 })
        }
        Some(Value::Object(o)) if o.contains_key("sample") => {
            if let Some(k) = o.keys().find(|k| !["sample", "write_mesh", "grade"].contains(&k.as_str())) {
                return Err(bad(file, &format!("$.body.{k}"), "unknown key (known: sample, write_mesh, grade)"));
            }
            gf_body::BodySampler::from_json(&o["sample"])
                .map_err(|(path, msg)| bad(file, &format!("$.body.sample{path}"), msg))?;
            let flag = |k: &str| match o.get(k) {
                None => Ok(false),
                Some(Value::Bool(b)) => Ok(*b),
                Some(_) => Err(bad(file, &format!("$.body.{k}"), "expected true or false")),
            };
            Ok(BodySpec::Sample { sample: o["sample"].clone(), write_mesh: flag("write_mesh")?, grade: flag("grade")? })
        }
        Some(_) => Err(bad(
            file,
            "$.body",
            "expected \"default\", {\"obj\": \"body.obj\"} or {\"sample\": \"population\" | {ranges}}",
        )),
    }
}

fn parse_stages(v: Option<&Value>, file: &str) -> Result<Vec<Stage>, FarmError> {
    let list = match v {
        None => return Ok(vec![Stage::Sample]),
        Some(Value::Array(a)) => a,
        Some(_) => return Err(bad(file, "$.stages", "expected a list of stage names")),
    };
    let mut stages = Vec::new();
    for (i, s) in list.iter().enumerate() {
        let st: Stage = s
            .as_str()
            .ok_or_else(|| bad(file, &format!("$.stages[{i}]"), "expected a stage name"))?
            .parse()
            .map_err(|e| bad(file, &format!("$.stages[{i}]"), e))?;
        if stages.contains(&st) {
            return Err(bad(file, &format!("$.stages[{i}]"), format!("`{st}` listed twice")));
        }
        stages.push(st);
    }
    if !stages.contains(&Stage::Sample) {
        stages.push(Stage::Sample);
    }
    stages.sort();
    for s in [Stage::Scan, Stage::Render] {
        if stages.contains(&s) && !stages.contains(&Stage::Drape) {
            return Err(bad(file, "$.stages", format!("`{s}` needs `drape` (it reads the draped mesh)")));
        }
    }
    Ok(stages)
}

fn parse_sample(v: Option<&Value>, file: &str) -> Result<(String, u32), FarmError> {
    let mut test = "curve".to_owned();
    let mut max = gf_pattern::sample::DEFAULT_MAX_ATTEMPTS;
    match v {
        None => {}
        Some(Value::Object(o)) => {
            for (k, x) in o {
                match k.as_str() {
                    "intersection_test" => match x.as_str() {
                        Some(t @ ("curve" | "control-polygon")) => test = t.to_owned(),
                        _ => {
                            return Err(bad(
                                file,
                                "$.sample.intersection_test",
                                "expected \"curve\" or \"control-polygon\"",
                            ))
                        }
                    },
                    "max_attempts" => {
                        max = x
                            .as_u64()
                            .filter(|n| (1..=100_000).contains(n))
                            .ok_or_else(|| bad(file, "$.sample.max_attempts", "expected 1 to 100000"))?
                            as u32
                    }
                    _ => {
                        return Err(bad(
                            file,
                            &format!("$.sample.{k}"),
                            "unknown key (known: intersection_test, max_attempts)",
                        ))
                    }
                }
            }
        }
        Some(_) => return Err(bad(file, "$.sample", "expected a JSON object")),
    }
    Ok((test, max))
}

pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_json_path() {
        let e = RunConfig::from_value(&json!({"templates": [{"builtin": "nope"}]}), "c.json", Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(e.contains("c.json: $.templates[0].builtin"), "{e}");
        let e =
            RunConfig::from_value(&json!({"templates": [], "x": 1}), "c.json", Path::new(".")).unwrap_err().to_string();
        assert!(e.contains("$.x"), "{e}");
        let e = RunConfig::from_value(
            &json!({"templates": [{"builtin": "tee_basic"}], "stages": ["scan"]}),
            "c.json",
            Path::new("."),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("needs `drape`"), "{e}");
    }

    #[test]
    fn demo_config_resolves() {
        let c = RunConfig::demo(&[]).unwrap();
        assert_eq!(c.stages, vec![Stage::Sample]);
        assert_eq!(c.templates.len(), templates::BUILTIN_TEMPLATES.len());
        let c = RunConfig::demo(&[Stage::Drape, Stage::Render]).unwrap();
        assert_eq!(c.stages, vec![Stage::Sample, Stage::Drape, Stage::Render]);
        let c2 = RunConfig::demo(&[Stage::Scan]).unwrap();
        assert_eq!(c2.stages, vec![Stage::Sample]);
    }
}
