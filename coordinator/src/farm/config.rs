//! The dataset config (JSON): what a run makes. Deserialised by serde into the config as written
//! (`RawConfig`: unknown keys refused, through `serde_path_to_error` so that every error names the file and
//! the JSON path, `$.templates[1].count`), then checked and resolved (templates read and checked, the body read) before anything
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
        let Object::<RawConfig>(raw) = serde_path_to_error::deserialize(v).map_err(|e| {
            let at = json_path(e.path());
            bad(file, &at, e.into_inner())
        })?;
        if let Some(s) = &raw.name {
            check_component(s).map_err(|e| bad(file, "$.name", e))?;
        }
        let seed = raw.seed.unwrap_or(1);
        let templates = parse_templates(raw.templates.as_deref(), file, base)?;
        let body = parse_body(raw.body.as_ref(), file, base)?;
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
        let stages = parse_stages(raw.stages.as_deref(), file)?;
        let sample = raw.sample.map(|o| o.0).unwrap_or_default();
        let intersection_test = sample.intersection_test.unwrap_or(TestName::Curve).as_str().to_owned();
        let sample_max_attempts = match sample.max_attempts {
            None => gf_pattern::sample::DEFAULT_MAX_ATTEMPTS,
            Some(n) if (1..=100_000).contains(&n) => n as u32,
            Some(_) => return Err(bad(file, "$.sample.max_attempts", "expected 1 to 100000")),
        };
        let max_attempts = raw.max_attempts.unwrap_or(DEFAULT_MAX_ATTEMPTS as u64);
        if !(1..=1000).contains(&max_attempts) {
            return Err(bad(file, "$.max_attempts", "expected 1 to 1000"));
        }
        let lease = seconds(raw.lease_seconds, "$.lease_seconds", file)?.unwrap_or(DEFAULT_LEASE_SECONDS);
        if !(0.2..=86_400.0).contains(&lease) {
            return Err(bad(file, "$.lease_seconds", "expected 0.2 to 86400 seconds"));
        }
        let (mut base_ms, mut max_ms) = (1000u64, 300_000u64);
        if let Some(Object(b)) = raw.backoff_seconds {
            if let Some(x) = seconds(b.base, "$.backoff_seconds.base", file)? {
                base_ms = (x * 1000.0) as u64;
            }
            if let Some(x) = seconds(b.max, "$.backoff_seconds.max", file)? {
                max_ms = (x * 1000.0) as u64;
            }
            if max_ms < base_ms {
                return Err(bad(file, "$.backoff_seconds", "max is below base"));
            }
        }
        let section = |m: Option<Map<String, Value>>| Value::Object(m.unwrap_or_default());
        let (mut sim, scan, render) = (section(raw.sim), section(raw.scan), section(raw.render));
        // A GarmentCode body's attachment levels, from its measurement file beside the OBJ, go to the drape
        // stage as the sim config would give them (so every worker drapes alike, and the run records them).
        if let (BodySpec::Obj { path, .. }, Value::Object(m)) = (&body, &mut sim) {
            let levels = gf_body::garmentcode_levels(path).map_err(|e| bad(file, "$.body.obj", e.to_string()))?;
            if let Some(levels) = levels {
                m.entry("waist_level_cm").or_insert(json!(levels.waist_cm));
                m.entry("strapless_level_cm").or_insert(json!(levels.strapless_cm));
            }
        }
        // The stage settings are checked now, not as a dead letter per garment later.
        check_stage_settings(Stage::Drape, &sim, file, "$.sim")?;
        check_stage_settings(Stage::Scan, &scan, file, "$.scan")?;
        check_stage_settings(Stage::Render, &render, file, "$.render")?;
        Ok(Self {
            name: raw.name,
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

/// The config file as written: every key known (`deny_unknown_fields`), every value of its JSON type, and
/// a key given as `null` refused like any other wrong type ([`present`]). `RunConfig::from_value` then checks
/// ranges and combinations and resolves files.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    #[serde(default, deserialize_with = "present")]
    name: Option<String>,
    #[serde(default, deserialize_with = "present")]
    seed: Option<u64>,
    #[serde(default, deserialize_with = "present")]
    templates: Option<Vec<Object<RawTemplate>>>,
    #[serde(default, deserialize_with = "present")]
    body: Option<RawBody>,
    #[serde(default, deserialize_with = "present")]
    stages: Option<Vec<String>>,
    #[serde(default, deserialize_with = "present")]
    sample: Option<Object<RawSample>>,
    #[serde(default, deserialize_with = "present")]
    sim: Option<Map<String, Value>>,
    #[serde(default, deserialize_with = "present")]
    scan: Option<Map<String, Value>>,
    #[serde(default, deserialize_with = "present")]
    render: Option<Map<String, Value>>,
    #[serde(default, deserialize_with = "present")]
    max_attempts: Option<u64>,
    #[serde(default, deserialize_with = "present")]
    lease_seconds: Option<f64>,
    #[serde(default, deserialize_with = "present")]
    backoff_seconds: Option<Object<RawBackoff>>,
}

/// One `templates` entry: a template (`path` or `builtin`, with `count`) or finished designs (`spec` or
/// `specs`); which keys go together is checked in `parse_templates`, so the error names the key.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTemplate {
    #[serde(default, deserialize_with = "present")]
    path: Option<String>,
    #[serde(default, deserialize_with = "present")]
    builtin: Option<String>,
    #[serde(default, deserialize_with = "present")]
    count: Option<u64>,
    #[serde(default, deserialize_with = "present")]
    spec: Option<String>,
    #[serde(default, deserialize_with = "present")]
    specs: Option<String>,
}

impl RawTemplate {
    /// The keys given, in the order of the struct (for messages).
    fn keys(&self) -> Vec<&'static str> {
        let given = [
            ("path", self.path.is_some()),
            ("builtin", self.builtin.is_some()),
            ("count", self.count.is_some()),
            ("spec", self.spec.is_some()),
            ("specs", self.specs.is_some()),
        ];
        given.into_iter().filter(|(_, g)| *g).map(|(k, _)| k).collect()
    }
}

/// `"default"` or an object (`{"obj": FILE}` or `{"sample": ..., "write_mesh", "grade"}`).
#[derive(Debug)]
enum RawBody {
    Default,
    Object(RawBodyObject),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBodyObject {
    #[serde(default, deserialize_with = "present")]
    obj: Option<String>,
    /// Checked by `gf_body::BodySampler::from_json`, which names its own paths.
    #[serde(default, deserialize_with = "present")]
    sample: Option<Value>,
    #[serde(default, deserialize_with = "present")]
    write_mesh: Option<bool>,
    #[serde(default, deserialize_with = "present")]
    grade: Option<bool>,
}

const BODY_EXPECTED: &str = "\"default\", {\"obj\": \"body.obj\"} or {\"sample\": \"population\" | {ranges}}";

impl<'de> Deserialize<'de> for RawBody {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = RawBody;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(BODY_EXPECTED)
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<RawBody, E> {
                match s {
                    "default" => Ok(RawBody::Default),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(s), &self)),
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<RawBody, A::Error> {
                // Through the same map access, so the paths of errors inside go on (`$.body.grade`).
                RawBodyObject::deserialize(serde::de::value::MapAccessDeserializer::new(map)).map(RawBody::Object)
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSample {
    #[serde(default, deserialize_with = "present")]
    intersection_test: Option<TestName>,
    #[serde(default, deserialize_with = "present")]
    max_attempts: Option<u64>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
enum TestName {
    #[serde(rename = "curve")]
    Curve,
    #[serde(rename = "control-polygon")]
    ControlPolygon,
}

impl TestName {
    fn as_str(self) -> &'static str {
        match self {
            TestName::Curve => "curve",
            TestName::ControlPolygon => "control-polygon",
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBackoff {
    #[serde(default, deserialize_with = "present")]
    base: Option<f64>,
    #[serde(default, deserialize_with = "present")]
    max: Option<f64>,
}

/// A struct of the config that must be written as a JSON object: serde would also take a list of its fields
/// in order (`"sample": []`, `"backoff_seconds": [1, 2]`), which the config never allowed.
#[derive(Debug)]
struct Object<T>(T);

/// What a config object is, for "expected ..." in messages.
trait Expecting {
    const WHAT: &'static str;
}

impl<'de, T: Deserialize<'de> + Expecting> Deserialize<'de> for Object<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de> + Expecting> serde::de::Visitor<'de> for V<T> {
            type Value = Object<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(T::WHAT)
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Object<T>, A::Error> {
                // Through the same map access, so the paths of errors inside go on (`$.sample.max_attempts`).
                T::deserialize(serde::de::value::MapAccessDeserializer::new(map)).map(Object)
            }
        }
        d.deserialize_map(V(std::marker::PhantomData))
    }
}

impl Expecting for RawConfig {
    const WHAT: &'static str = "a dataset config object";
}

impl Expecting for RawTemplate {
    const WHAT: &'static str = "{\"path\" or \"builtin\", \"count\"}, {\"spec\": FILE} or {\"specs\": DIR}";
}

impl Expecting for RawSample {
    const WHAT: &'static str = "{\"intersection_test\", \"max_attempts\"}";
}

impl Expecting for RawBackoff {
    const WHAT: &'static str = "{\"base\": s, \"max\": s}";
}

/// A key that is there must hold a value of its type: `null` is refused as it always was (serde would take
/// it for a missing key). Missing keys are `None` through `#[serde(default)]`.
fn present<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    T::deserialize(d).map(Some)
}

/// `$`, `$.templates[1].count`: the JSON path of a deserialisation error, as every message of ours spells it.
fn json_path(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::from("$");
    for s in path.iter() {
        match s {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } => {
                out.push('.');
                out.push_str(key);
            }
            Segment::Enum { variant } => {
                out.push('.');
                out.push_str(variant);
            }
            Segment::Unknown => out.push_str(".?"),
        }
    }
    out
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

/// Seconds: a finite, non-negative number.
fn seconds(v: Option<f64>, path: &str, file: &str) -> Result<Option<f64>, FarmError> {
    match v {
        Some(x) if !(x.is_finite() && x >= 0.0) => Err(bad(file, path, "expected a non-negative number")),
        v => Ok(v),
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

fn parse_templates(
    list: Option<&[Object<RawTemplate>]>,
    file: &str,
    base: &Path,
) -> Result<Vec<TemplateEntry>, FarmError> {
    let list = match list {
        Some([]) => return Err(bad(file, "$.templates", "empty list")),
        Some(a) => a,
        None => return Err(bad(file, "$.templates", "missing (a list of {\"path\" or \"builtin\", \"count\"})")),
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
    for (i, Object(t)) in list.iter().enumerate() {
        let at = format!("$.templates[{i}]");
        if t.spec.is_some() || t.specs.is_some() {
            for (k, path) in fixed_specs(t, &at, file, base)?.into_iter().enumerate() {
                let text =
                    std::fs::read_to_string(&path).map_err(|e| bad(file, &at, format!("{}: {e}", path.display())))?;
                let origin = path.display().to_string();
                let (spec, _) =
                    gf_pattern::load_spec_str(&text).map_err(|e| bad(file, &at, format!("{origin}: {e}")))?;
                let name = gf_pattern::spec_name(&path, &spec);
                let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let at = if t.specs.is_some() { format!("{at}.specs ({k}: {origin})") } else { at.clone() };
                push(TemplateEntry { name, file_name, text, count: 1, origin, fixed: true, garmentcode: false }, &at)?;
            }
            continue;
        }
        let count = match t.count {
            None => DEFAULT_COUNT,
            Some(c) if c >= 1 => c,
            Some(_) => return Err(bad(file, &format!("{at}.count"), "expected a positive integer")),
        };
        let (name, file_name, origin, text) = match (&t.path, &t.builtin) {
            (Some(p), None) => {
                let path = base.join(p);
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| bad(file, &format!("{at}.path"), format!("{}: {e}", path.display())))?;
                let name = gf_pattern::spec_name_from_path(&path);
                let fname = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| name.clone());
                (name, fname, path.display().to_string(), text)
            }
            (None, Some(b)) => {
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
fn fixed_specs(t: &RawTemplate, at: &str, file: &str, base: &Path) -> Result<Vec<PathBuf>, FarmError> {
    if let Some(k) = t.keys().into_iter().find(|k| !["spec", "specs"].contains(k)) {
        return Err(bad(file, &format!("{at}.{k}"), "unknown key beside spec/specs (a spec is one garment: no count)"));
    }
    match (&t.spec, &t.specs) {
        (Some(p), None) => Ok(vec![base.join(p)]),
        (None, Some(d)) => {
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

fn parse_body(v: Option<&RawBody>, file: &str, base: &Path) -> Result<BodySpec, FarmError> {
    let o = match v {
        None | Some(RawBody::Default) => return Ok(BodySpec::Default),
        Some(RawBody::Object(o)) => o,
    };
    match o {
        RawBodyObject { obj: Some(obj), sample: None, write_mesh: None, grade: None } => {
            let p = base.join(obj);
            let bytes = std::fs::read(&p).map_err(|e| bad(file, "$.body.obj", format!("{}: {e}", p.display())))?;
            gf_body::load_obj(&p).map_err(|e| bad(file, "$.body.obj", format!("{}: {e}", p.display())))?;
            let file_name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let sha256 = hex(&Sha256::digest(&bytes));
            let path = std::fs::canonicalize(&p).unwrap_or(p);
            Ok(BodySpec::Obj { file_name, path, sha256 })
        }
        RawBodyObject { obj: None, sample: Some(sample), write_mesh, grade } => {
            gf_body::BodySampler::from_json(sample)
                .map_err(|(path, msg)| bad(file, &format!("$.body.sample{path}"), msg))?;
            Ok(BodySpec::Sample {
                sample: sample.clone(),
                write_mesh: write_mesh.unwrap_or(false),
                grade: grade.unwrap_or(false),
            })
        }
        _ => Err(bad(file, "$.body", format!("expected {BODY_EXPECTED}"))),
    }
}

fn parse_stages(list: Option<&[String]>, file: &str) -> Result<Vec<Stage>, FarmError> {
    let Some(list) = list else {
        return Ok(vec![Stage::Sample]);
    };
    let mut stages = Vec::new();
    for (i, s) in list.iter().enumerate() {
        let st: Stage = s.parse().map_err(|e| bad(file, &format!("$.stages[{i}]"), e))?;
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

    /// The message of refusing `v` as `c.json`.
    fn refusal(v: Value) -> String {
        match RunConfig::from_value(&v, "c.json", Path::new(".")) {
            Ok(_) => panic!("accepted {v}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn bad_values_are_refused_with_the_file_and_their_json_path() {
        let tee = || json!({"builtin": "tee_basic", "count": 1});
        let with = |key: &str, value: Value| {
            let mut c = json!({"templates": [tee()]});
            c[key] = value;
            c
        };
        let cases: Vec<(Value, &str)> = vec![
            (
                json!({"templates": [tee(), {"builtin": "tee_basic", "count": 0}]}),
                "$.templates[1].count: expected a positive",
            ),
            (
                json!({"templates": [tee(), {"builtin": "tee_basic", "count": "2"}]}),
                "$.templates[1].count: invalid type: string",
            ),
            (
                json!({"templates": [tee(), {"builtin": "tee_basic", "count": null}]}),
                "$.templates[1].count: invalid type: null",
            ),
            (json!({"templates": [{"path": 5}]}), "$.templates[0].path: invalid type: integer `5`, expected a string"),
            (
                json!({"templates": [{"builtin": "tee_basic", "colour": 1}]}),
                "$.templates[0].colour: unknown field `colour`",
            ),
            (
                json!({"templates": ["tee_basic"]}),
                "$.templates[0]: invalid type: string \"tee_basic\", expected {\"path\"",
            ),
            (
                json!({"templates": [{"builtin": "tee_basic", "path": "t.json"}]}),
                "$.templates[0]: expected exactly one of",
            ),
            (
                json!({"templates": [{"spec": "a.json", "count": 2}]}),
                "$.templates[0].count: unknown key beside spec/specs",
            ),
            (json!({"templates": {"builtin": "tee_basic"}}), "$.templates: invalid type: map, expected a sequence"),
            (json!({"templates": []}), "$.templates: empty list"),
            (json!({"seed": 1}), "$.templates: missing"),
            (with("seed", json!(-1)), "$.seed: invalid value: integer `-1`, expected u64"),
            (with("seed", json!(1.5)), "$.seed: invalid type: floating point `1.5`, expected u64"),
            (with("name", json!(7)), "$.name: invalid type: integer `7`, expected a string"),
            (with("name", json!("a/b")), "$.name:"),
            (with("body", json!("ours")), "$.body: invalid value: string \"ours\", expected \"default\""),
            (with("body", json!(3)), "$.body: invalid type: integer `3`, expected \"default\""),
            (with("body", json!({"obj": "b.obj", "grade": true})), "$.body: expected \"default\""),
            (
                with("body", json!({"sample": "population", "grade": "yes"})),
                "$.body.grade: invalid type: string \"yes\", expected a boolean",
            ),
            (with("body", json!({"sample": "population", "height": 1})), "$.body.height: unknown field `height`"),
            (with("stages", json!(["drape", "paint"])), "$.stages[1]:"),
            (with("stages", json!(["drape", 2])), "$.stages[1]: invalid type: integer `2`, expected a string"),
            (with("stages", json!(["drape", "drape"])), "$.stages[1]: `drape` listed twice"),
            (with("stages", json!("drape")), "$.stages: invalid type: string \"drape\", expected a sequence"),
            (
                with("sample", json!({"intersection_test": "edges"})),
                "$.sample.intersection_test: unknown variant `edges`",
            ),
            (with("sample", json!({"max_attempts": 0})), "$.sample.max_attempts: expected 1 to 100000"),
            (with("sample", json!({"retries": 3})), "$.sample.retries: unknown field `retries`"),
            (with("sample", json!([])), "$.sample: invalid type: sequence"),
            (with("sim", json!(null)), "$.sim: invalid type: null, expected a map"),
            (with("scan", json!([1])), "$.scan: invalid type: sequence, expected a map"),
            (with("max_attempts", json!(0)), "$.max_attempts: expected 1 to 1000"),
            (with("lease_seconds", json!(0.1)), "$.lease_seconds: expected 0.2 to 86400 seconds"),
            (with("lease_seconds", json!("60")), "$.lease_seconds: invalid type: string \"60\", expected f64"),
            (with("backoff_seconds", json!({"base": -1})), "$.backoff_seconds.base: expected a non-negative number"),
            (with("backoff_seconds", json!({"base": 5, "max": 1})), "$.backoff_seconds: max is below base"),
            (with("backoff_seconds", json!({"base": 1, "cap": 3})), "$.backoff_seconds.cap: unknown field `cap`"),
            (
                with("backoff_seconds", json!(3)),
                "$.backoff_seconds: invalid type: integer `3`, expected {\"base\": s, \"max\": s}",
            ),
            (with("colour", json!("red")), "$.colour: unknown field `colour`"),
            (json!([1]), "$: invalid type: sequence, expected a dataset config object"),
        ];
        for (v, want) in cases {
            let e = refusal(v.clone());
            assert!(e.starts_with("c.json: ") && e.contains(want), "{v}: got `{e}`, want `{want}`");
        }
    }

    #[test]
    fn every_key_at_its_kind_of_value_is_accepted() {
        let v = json!({
            "name": "ds", "seed": 7,
            "templates": [{"builtin": "tee_basic", "count": 2}, {"builtin": "skirt_flared"}],
            "body": {"sample": "population", "write_mesh": true, "grade": false},
            "stages": ["render", "drape", "sample"],
            "sample": {"intersection_test": "control-polygon", "max_attempts": 9},
            "sim": {"resolution_cm": 3.0}, "scan": {"rays": 12}, "render": {"size": 64},
            "max_attempts": 3, "lease_seconds": 2, "backoff_seconds": {"base": 0.5, "max": 4}
        });
        let c = RunConfig::from_value(&v, "c.json", Path::new(".")).unwrap();
        assert_eq!((c.name.as_deref(), c.seed, c.templates.len()), (Some("ds"), 7, 2));
        assert_eq!((c.templates[0].count, c.templates[1].count), (2, DEFAULT_COUNT));
        assert_eq!(c.stages, vec![Stage::Sample, Stage::Drape, Stage::Render]);
        assert!(matches!(c.body, BodySpec::Sample { write_mesh: true, grade: false, .. }));
        assert_eq!((c.test(), c.sample_max_attempts), (IntersectionTest::ControlPolygon, 9));
        assert_eq!((c.max_attempts, c.lease_ms, c.backoff_base_ms, c.backoff_max_ms), (3, 2000, 500, 4000));
        assert_eq!((c.sim["resolution_cm"].as_f64(), c.render["size"].as_u64()), (Some(3.0), Some(64)));
        // The shortest config, and the default body by name.
        let c = RunConfig::from_value(
            &json!({"templates": [{"builtin": "tee_basic"}], "body": "default"}),
            "c",
            Path::new("."),
        )
        .unwrap();
        assert_eq!((c.seed, &c.body, c.test()), (1, &BodySpec::Default, IntersectionTest::Curve));
        assert_eq!((c.max_attempts, c.lease_ms, c.backoff_base_ms, c.backoff_max_ms), (5, 60_000, 1000, 300_000));
        assert_eq!((&c.sim, &c.scan), (&json!({}), &json!({})));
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
