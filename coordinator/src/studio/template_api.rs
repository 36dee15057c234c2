//! The template page's endpoints: the catalog (built-ins, files under `--templates`, uploads kept in
//! memory), a template's parameters, and the pattern for given values (`commands::apply` + `gf_pattern::draw`).

use super::{resolve_inside, ApiError, ApiResult, Studio};
use crate::commands::apply;
use crate::templates::{self, Template};
use crate::CommandError;
use axum::extract::{Query, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use gf_pattern::sample::{sample_design, sample_seed, DEFAULT_MAX_ATTEMPTS};
use gf_pattern::spec::{InfluenceEdges, ParamValue};
use gf_pattern::{IntersectionTest, Spec};
use serde::Deserialize;
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

/// Uploaded templates kept (the oldest goes first).
const MAX_UPLOADS: usize = 32;
/// How deep `--templates` is searched for JSON files and body OBJs.
const MAX_DEPTH: usize = 4;

/// Where the page's templates come from.
#[derive(Debug)]
pub struct Catalog {
    builtin: Vec<Arc<Template>>,
    dir: Option<PathBuf>,
    /// Files under `dir` as loaded, keyed by path and invalidated by modification time.
    files: Mutex<HashMap<PathBuf, (SystemTime, Arc<Template>)>>,
    uploads: Mutex<Vec<(u64, Arc<Template>)>>,
    next_upload: Mutex<u64>,
}

/// Files under `dir` (relative, `/`-separated, sorted) whose name ends with `ext`; symlinks are not followed.
pub fn files_under(dir: &Path, ext: &str) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, depth: usize, ext: &str, out: &mut Vec<String>) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            let Ok(ft) = e.file_type() else { continue };
            let path = e.path();
            if ft.is_dir() && depth < MAX_DEPTH {
                walk(root, &path, depth + 1, ext, out);
            } else if ft.is_file() && path.extension().is_some_and(|x| x.eq_ignore_ascii_case(ext)) {
                if let Ok(rel) = path.strip_prefix(root) {
                    let parts: Vec<String> =
                        rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
                    out.push(parts.join("/"));
                }
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, 0, ext, &mut out);
    out.sort();
    out
}

impl Catalog {
    pub fn new(dir: Option<&Path>) -> Result<Self, CommandError> {
        if let Some(d) = dir {
            if !d.is_dir() {
                return Err(CommandError::input(format!("--templates {}: not a folder", d.display())));
            }
        }
        Ok(Self {
            builtin: templates::builtin()?.into_iter().map(Arc::new).collect(),
            dir: dir.map(Path::to_owned),
            files: Mutex::default(),
            uploads: Mutex::default(),
            next_upload: Mutex::new(1),
        })
    }

    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }

    /// `builtin:<file>`, `file:<relative path>` or `upload:<n>`.
    pub fn get(&self, id: &str) -> ApiResult<Arc<Template>> {
        let unknown = || ApiError::not_found(format!("unknown template `{id}`"));
        if let Some(f) = id.strip_prefix("builtin:") {
            return self.builtin.iter().find(|t| t.file_name == f).cloned().ok_or_else(unknown);
        }
        if let Some(n) = id.strip_prefix("upload:") {
            let n: u64 = n.parse().map_err(|_| unknown())?;
            let ups = self.uploads.lock().expect("uploads lock");
            return ups.iter().find(|(k, _)| *k == n).map(|(_, t)| t.clone()).ok_or_else(unknown);
        }
        if let Some(rel) = id.strip_prefix("file:") {
            let dir = self.dir.as_deref().ok_or_else(unknown)?;
            if !rel.to_ascii_lowercase().ends_with(".json") {
                return Err(unknown());
            }
            let path = resolve_inside(dir, rel)?;
            let mtime = std::fs::metadata(&path).and_then(|m| m.modified()).unwrap_or(SystemTime::UNIX_EPOCH);
            if let Some((t, tpl)) = self.files.lock().expect("files lock").get(&path) {
                if *t == mtime {
                    return Ok(tpl.clone());
                }
            }
            let tpl = Arc::new(templates::load_file(&path)?);
            self.files.lock().expect("files lock").insert(path, (mtime, tpl.clone()));
            return Ok(tpl);
        }
        Err(unknown())
    }

    fn list(&self) -> Vec<Value> {
        let mut out: Vec<Value> = self
            .builtin
            .iter()
            .map(|t| json!({"id": format!("builtin:{}", t.file_name), "name": t.name, "source": "built-in"}))
            .collect();
        if let Some(d) = &self.dir {
            for rel in files_under(d, "json") {
                let name = gf_pattern::spec_name_from_path(Path::new(&rel));
                out.push(json!({"id": format!("file:{rel}"), "name": name, "source": rel}));
            }
        }
        for (n, t) in self.uploads.lock().expect("uploads lock").iter() {
            out.push(json!({"id": format!("upload:{n}"), "name": t.name, "source": "upload"}));
        }
        out
    }

    fn add_upload(&self, t: Template) -> u64 {
        let mut next = self.next_upload.lock().expect("upload counter lock");
        let n = *next;
        *next += 1;
        let mut ups = self.uploads.lock().expect("uploads lock");
        if ups.len() >= MAX_UPLOADS {
            ups.remove(0);
        }
        ups.push((n, Arc::new(t)));
        n
    }
}

fn values_json(spec: &Spec) -> Map<String, Value> {
    spec.parameters
        .iter()
        .map(|p| {
            let v = match &p.value {
                ParamValue::Scalar(x) => json!(x),
                ParamValue::List(v) => json!(v),
            };
            (p.name.clone(), v)
        })
        .collect()
}

/// The parameters of a template as the page builds its sliders.
fn parameters_json(spec: &Spec) -> Vec<Value> {
    spec.parameters
        .iter()
        .map(|p| {
            json!({
                "name": p.name,
                "kind": p.kind.as_str(),
                "list": matches!(p.value, ParamValue::List(_)),
                "range": p.range,
                "default": p.default_value().as_slice(),
            })
        })
        .collect()
}

/// What the constraints did: per constraint, the lengths measured before scaling and the scale applied.
fn constraints_json(spec: &Spec) -> Vec<Value> {
    spec.constraints
        .iter()
        .map(|c| {
            let mut items = Vec::new();
            for inf in &c.influence {
                if let InfluenceEdges::Length(edges) = &inf.edges {
                    for e in edges {
                        items.push(json!({
                            "panel": spec.panel(inf.panel).name,
                            "edges": e.ids,
                            "length_cm": e.length,
                            "scale": e.value,
                        }));
                    }
                }
            }
            let lengths: Vec<f64> = items.iter().filter_map(|i| i["length_cm"].as_f64()).collect();
            let target = (!lengths.is_empty()).then(|| lengths.iter().sum::<f64>() / lengths.len() as f64);
            json!({"name": c.name, "target_cm": target, "items": items})
        })
        .collect()
}

/// The template with `values` applied, as `apply` does it (same messages).
pub fn applied(t: &Template, values: &Map<String, Value>) -> Result<(Spec, apply::ApplyReport), CommandError> {
    let mut spec = t.spec.clone();
    let report = apply::apply_values(&mut spec, values, &t.origin, IntersectionTest::Curve)?;
    Ok((spec, report))
}

/// The page's drawing of a design: the SVG exactly as `sample` writes it, with what the checks found.
pub fn draw_json(t: &Template, values: &Map<String, Value>) -> Result<Value, CommandError> {
    let (spec, report) = applied(t, values)?;
    let svg = gf_pattern::draw::Drawing::new(&spec, t.svg_scale, false).to_svg();
    Ok(json!({
        "svg": svg,
        "self_intersecting": report.self_intersecting_panel,
        "constraints": constraints_json(&spec),
        "values": values_json(&spec),
    }))
}

#[derive(Debug, Deserialize)]
pub struct IdQuery {
    id: String,
}

pub async fn list(State(st): State<Arc<Studio>>) -> Json<Value> {
    Json(
        json!({"templates": st.templates.list(), "bodies": st.templates.dir().map(|d| files_under(d, "obj")).unwrap_or_default()}),
    )
}

pub async fn describe(State(st): State<Arc<Studio>>, Query(q): Query<IdQuery>) -> ApiResult<Json<Value>> {
    let t = st.templates.get(&q.id)?;
    let draw = draw_json(&t, &Map::new())?;
    Ok(Json(json!({
        "id": q.id,
        "name": t.name,
        "origin": t.origin,
        "format": format!("{:?}", t.spec.format),
        "parameters": parameters_json(&t.spec),
        "draw": draw,
    })))
}

/// A request body as JSON (errors in `apply`'s words, naming the request).
pub fn parse_body(what: &str, body: &str) -> ApiResult<Map<String, Value>> {
    apply::parse_values(what, body).map_err(|e| ApiError::bad(e.to_string()))
}

fn field<'a>(m: &'a Map<String, Value>, what: &str, key: &str) -> ApiResult<&'a Value> {
    m.get(key).ok_or_else(|| ApiError::bad(format!("{what}: `{key}` is missing")))
}

fn str_field<'a>(m: &'a Map<String, Value>, what: &str, key: &str) -> ApiResult<&'a str> {
    field(m, what, key)?.as_str().ok_or_else(|| ApiError::bad(format!("{what}: `{key}`: expected a string")))
}

/// `id` and `values` of a request body.
pub fn id_and_values(
    st: &Studio,
    what: &str,
    m: &Map<String, Value>,
) -> ApiResult<(Arc<Template>, Map<String, Value>)> {
    let t = st.templates.get(str_field(m, what, "id")?)?;
    let values = match m.get("values") {
        None | Some(Value::Null) => Map::new(),
        Some(v) => apply::values_object(what, v.clone()).map_err(|e| ApiError::bad(e.to_string()))?,
    };
    Ok((t, values))
}

pub async fn draw(State(st): State<Arc<Studio>>, body: String) -> ApiResult<Json<Value>> {
    let m = parse_body("draw request", &body)?;
    let (t, values) = id_and_values(&st, "draw request", &m)?;
    Ok(Json(
        tokio::task::spawn_blocking(move || draw_json(&t, &values))
            .await
            .map_err(|e| ApiError::bad(e.to_string()))??,
    ))
}

/// The next design of a seed: `index` counts the designs drawn so far (the page adds one per click).
pub async fn random(State(st): State<Arc<Studio>>, body: String) -> ApiResult<Json<Value>> {
    let what = "random request";
    let m = parse_body(what, &body)?;
    let t = st.templates.get(str_field(&m, what, "id")?)?;
    let num = |k: &str| -> ApiResult<u64> {
        field(&m, what, k)?.as_u64().ok_or_else(|| ApiError::bad(format!("{what}: `{k}`: expected a whole number")))
    };
    let (seed, index) = (num("seed")?, num("index")?);
    let s = sample_design(
        &t.spec,
        &t.name,
        sample_seed(seed, &t.name, index),
        IntersectionTest::Curve,
        DEFAULT_MAX_ATTEMPTS,
    )
    .map_err(|e| ApiError::from(CommandError::input(format!("{}: {e}", t.origin))))?;
    let Some(spec) = s.spec else {
        return Err(ApiError::from(CommandError::input(format!(
            "{}: no design without a self-intersecting panel in {} draws",
            s.name, s.attempts
        ))));
    };
    Ok(Json(json!({"name": s.name, "attempts": s.attempts, "values": values_json(&spec)})))
}

/// The design as a spec file (what `apply` writes), as a download.
pub async fn spec(State(st): State<Arc<Studio>>, body: String) -> ApiResult<Response> {
    let m = parse_body("spec request", &body)?;
    let (t, values) = id_and_values(&st, "spec request", &m)?;
    let (spec, _) = applied(&t, &values)?;
    let file = format!("attachment; filename=\"{}_specification.json\"", t.name.replace(['"', '\\'], "_"));
    Ok((
        [(header::CONTENT_TYPE, "application/json".to_owned()), (header::CONTENT_DISPOSITION, file)],
        spec.to_json_string(),
    )
        .into_response())
}

#[derive(Debug, Deserialize)]
pub struct UploadQuery {
    name: Option<String>,
}

/// A template file sent by the page (kept in memory only; nothing is written).
pub async fn upload(
    State(st): State<Arc<Studio>>,
    Query(q): Query<UploadQuery>,
    body: String,
) -> ApiResult<Json<Value>> {
    let file = q.name.unwrap_or_else(|| "upload.json".into());
    let file =
        Path::new(&file).file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "upload.json".into());
    let origin = format!("upload {file}");
    let spec = templates::parse(&origin, &body)?;
    let name = gf_pattern::spec_name(Path::new(&file), &spec);
    let t = templates::from_spec(name.clone(), file, origin, spec, true)?;
    let n = st.templates.add_upload(t);
    Ok(Json(json!({"id": format!("upload:{n}"), "name": name})))
}
