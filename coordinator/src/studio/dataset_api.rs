//! The dataset pages: an in-memory index per dataset (built once from `dataset::index`, rebuilt when the
//! dataset folder or its properties change), the filtered, paged grid over it, a garment's page, its files
//! and meshes, and the farm's live progress from the status file its coordinator keeps.

use super::{mesh, resolve_inside, ApiError, ApiResult, Studio};
use crate::dataset::index::DatasetIndex;
use crate::dataset::layout::{self, PROPERTIES_FILE};
use crate::farm::FarmPaths;
use crate::CommandError;
use axum::extract::{Path as UrlPath, Query, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};
use std::time::{Duration, Instant, SystemTime};

/// How often a dataset is checked for changes (a running farm adds folders and rewrites its properties).
const REFRESH_EVERY: Duration = Duration::from_secs(5);
/// Largest page of the grid.
const MAX_PER_PAGE: usize = 500;

/// One garment of the grid.
#[derive(Debug, Clone)]
struct Row {
    name: String,
    /// `name` in lower case, for the search.
    lower: String,
    /// Index into `GarmentIndex::templates`.
    template: u16,
    /// Indices into `GarmentIndex::flags`, sorted.
    flags: Vec<u16>,
}

/// What the grid filters: built from the properties and one listing of the dataset folder.
#[derive(Debug, Default)]
pub struct GarmentIndex {
    templates: Vec<String>,
    flags: Vec<String>,
    rows: Vec<Row>,
    by_name: HashMap<String, usize>,
    /// Why the dataset could not be read (the page shows it), if it could not.
    error: Option<String>,
    build_ms: f64,
    stamp: Option<(SystemTime, SystemTime)>,
}

fn stamp(root: &Path) -> Option<(SystemTime, SystemTime)> {
    let m = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    Some((m(root)?, m(&root.join(PROPERTIES_FILE)).unwrap_or(SystemTime::UNIX_EPOCH)))
}

impl GarmentIndex {
    pub fn build(root: &Path) -> Self {
        let start = Instant::now();
        let st = stamp(root);
        let idx = match DatasetIndex::open(root) {
            Ok(i) => i,
            Err(e) => return Self { error: Some(e.to_string()), stamp: st, ..Self::default() },
        };
        let mut templates: Vec<String> = idx.templates.clone();
        templates.sort();
        let failures = idx.failures();
        let mut flags: Vec<String> = failures.values().flatten().map(|f| f.to_string()).collect();
        flags.sort();
        flags.dedup();
        let rows: Vec<Row> = idx
            .datapoints()
            .map(|name| {
                let t = idx.template_of(name).expect("datapoints have a template");
                let template = templates.iter().position(|x| x == t).expect("listed") as u16;
                let flags = failures
                    .get(name)
                    .map(|fs| fs.iter().filter_map(|f| flags.iter().position(|x| x == f)).map(|i| i as u16).collect())
                    .unwrap_or_default();
                Row { name: name.to_owned(), lower: name.to_ascii_lowercase(), template, flags }
            })
            .collect();
        let by_name = rows.iter().enumerate().map(|(i, r)| (r.name.clone(), i)).collect();
        Self { templates, flags, rows, by_name, error: None, build_ms: start.elapsed().as_secs_f64() * 1e3, stamp: st }
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }
}

/// A dataset served by the studio.
#[derive(Debug)]
pub struct DatasetView {
    pub id: usize,
    pub root: PathBuf,
    index: RwLock<Arc<GarmentIndex>>,
}

impl DatasetView {
    pub fn open(id: usize, root: &Path) -> Result<Self, CommandError> {
        if !root.is_dir() {
            return Err(CommandError::input(format!("--dataset {}: not a folder", root.display())));
        }
        let index = GarmentIndex::build(root);
        tracing::info!(dataset = %root.display(), garments = index.len(), ms = index.build_ms, "studio: dataset indexed");
        Ok(Self { id, root: root.to_owned(), index: RwLock::new(Arc::new(index)) })
    }

    pub fn index(&self) -> Arc<GarmentIndex> {
        self.index.read().expect("index lock").clone()
    }

    /// Rebuild the index in the background whenever the folder or its properties change.
    pub fn spawn_refresher(&self, st: Arc<Studio>) {
        let id = self.id;
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(REFRESH_EVERY);
            tick.tick().await;
            loop {
                tick.tick().await;
                let view = &st.datasets[id];
                let root = view.root.clone();
                let old = view.index().stamp;
                let fresh =
                    tokio::task::spawn_blocking(move || (stamp(&root) != old).then(|| GarmentIndex::build(&root)))
                        .await;
                if let Ok(Some(ix)) = fresh {
                    *view.index.write().expect("index lock") = Arc::new(ix);
                }
            }
        });
    }
}

fn dataset(st: &Studio, d: usize) -> ApiResult<&DatasetView> {
    st.datasets.get(d).ok_or_else(|| ApiError::not_found(format!("no dataset {d}")))
}

pub async fn list(State(st): State<Arc<Studio>>) -> Json<Value> {
    let out: Vec<Value> = st
        .datasets
        .iter()
        .map(|d| {
            let ix = d.index();
            let name = d.root.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            json!({"id": d.id, "name": name, "path": d.root.display().to_string(), "garments": ix.len(),
                "index_ms": ix.build_ms, "error": ix.error, "farm": FarmPaths::new(&d.root, None).status_file().is_file()})
        })
        .collect();
    Json(json!({"datasets": out}))
}

#[derive(Debug, Deserialize)]
pub struct GridQuery {
    page: Option<usize>,
    per_page: Option<usize>,
    template: Option<String>,
    flag: Option<String>,
    clean: Option<bool>,
    q: Option<String>,
}

fn nonempty(s: &Option<String>) -> Option<&str> {
    s.as_deref().filter(|s| !s.is_empty())
}

/// The page of garments a query asks for (the work of one grid request: no file is read).
///
/// A garment whose front render is not there yet (a running dataset) gets `"front": null`: one file check
/// per garment shown, so the page never asks for a missing image.
pub fn grid_page(ix: &GarmentIndex, root: &Path, d: usize, q: &GridQuery) -> ApiResult<Value> {
    let per_page = q.per_page.unwrap_or(48).clamp(1, MAX_PER_PAGE);
    let page = q.page.unwrap_or(1).max(1);
    let template = match nonempty(&q.template) {
        None => None,
        Some(t) => Some(
            ix.templates
                .iter()
                .position(|x| x == t)
                .ok_or_else(|| ApiError::bad(format!("template: no template `{t}` here")))? as u16,
        ),
    };
    // A flag no garment has is a valid, empty filter (a running dataset may not have failed yet).
    let flag = nonempty(&q.flag).map(|f| ix.flags.iter().position(|x| x == f).map(|i| i as u16));
    let clean = q.clean.unwrap_or(false);
    let needle = nonempty(&q.q).map(str::to_ascii_lowercase);
    let keep = |r: &Row| {
        template.is_none_or(|t| r.template == t)
            && flag.is_none_or(|f| f.is_some_and(|f| r.flags.contains(&f)))
            && (!clean || r.flags.is_empty())
            && needle.as_deref().is_none_or(|n| r.lower.contains(n))
    };
    let mut total = 0usize;
    let mut items = Vec::with_capacity(per_page);
    let first = (page - 1) * per_page;
    for r in ix.rows.iter().filter(|r| keep(r)) {
        if total >= first && items.len() < per_page {
            items.push(json!({
                "name": r.name,
                "template": ix.templates[r.template as usize],
                "flags": r.flags.iter().map(|&f| &ix.flags[f as usize]).collect::<Vec<_>>(),
                "front": root
                    .join(&r.name)
                    .join(format!("{}_camera_front.png", r.name))
                    .is_file()
                    .then(|| format!("/files/{d}/{}/{}_camera_front.png", r.name, r.name)),
            }));
        }
        total += 1;
    }
    Ok(json!({"total": total, "page": page, "per_page": per_page, "pages": total.div_ceil(per_page).max(1),
        "items": items, "templates": ix.templates, "flags": ix.flags, "error": ix.error}))
}

pub async fn garments(
    State(st): State<Arc<Studio>>,
    UrlPath(d): UrlPath<usize>,
    Query(q): Query<GridQuery>,
) -> ApiResult<Json<Value>> {
    let view = dataset(&st, d)?;
    Ok(Json(grid_page(&view.index(), &view.root, d, &q)?))
}

/// The folder of a garment the index knows (a name from a URL never reaches the file system otherwise).
fn garment_dir(view: &DatasetView, name: &str) -> ApiResult<PathBuf> {
    if !view.index().by_name.contains_key(name) {
        return Err(ApiError::not_found(format!("no garment `{name}` in {}", view.root.display())));
    }
    resolve_inside(&view.root, name)
}

fn read_json(path: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

pub async fn garment(
    State(st): State<Arc<Studio>>,
    UrlPath((d, name)): UrlPath<(usize, String)>,
) -> ApiResult<Json<Value>> {
    let view = dataset(&st, d)?;
    let dir = garment_dir(view, &name)?;
    let ix = view.index();
    let row = &ix.rows[ix.by_name[&name]];
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .map_err(|e| ApiError::from(CommandError::io(&dir, e)))?
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let has = |f: &str| files.iter().any(|x| x == f);
    let sim_stats = read_json(&dir.join(format!("{name}_sim_stats.json")));
    let body = read_json(&dir.join(layout::body_json(&name)));
    let link = |f: &str| has(f).then(|| format!("/files/{d}/{name}/{f}"));
    Ok(Json(json!({
        "name": name,
        "template": ix.templates[row.template as usize],
        "flags": row.flags.iter().map(|&f| &ix.flags[f as usize]).collect::<Vec<_>>(),
        "files": files.iter().map(|f| json!({"name": f, "url": format!("/files/{d}/{name}/{f}")})).collect::<Vec<_>>(),
        "pattern": link(&layout::pattern_svg(&name)),
        "front": link(&format!("{name}_camera_front.png")),
        "back": link(&format!("{name}_camera_back.png")),
        "sim": has(&format!("{name}_sim.obj")),
        "scan": has(&format!("{name}_scan_imitation.obj")),
        "sim_stats": sim_stats,
        "body": body,
    })))
}

/// `sim` or `scan` mesh of a garment, or its `body` (its own OBJ, its record, else the default body).
pub async fn mesh(
    State(st): State<Arc<Studio>>,
    UrlPath((d, name, kind)): UrlPath<(usize, String, String)>,
) -> ApiResult<Json<Value>> {
    let view = dataset(&st, d)?;
    let dir = garment_dir(view, &name)?;
    let v = tokio::task::spawn_blocking(move || -> Result<Value, CommandError> {
        match kind.as_str() {
            "sim" | "scan" => {
                let stem = if kind == "sim" { format!("{name}_sim") } else { format!("{name}_scan_imitation") };
                let obj = dir.join(format!("{stem}.obj"));
                if !obj.is_file() {
                    return Err(CommandError::input(format!("{}: no such file", obj.display())));
                }
                mesh::garment_file(&obj, Some(&dir.join(format!("{stem}_segmentation.txt"))))
            }
            "body" => {
                let obj = dir.join(layout::body_obj(&name));
                let rec = dir.join(layout::body_json(&name));
                let b = if obj.is_file() {
                    gf_worker::stages::body::load(Some(&obj))?
                } else if rec.is_file() {
                    gf_worker::stages::body::load_record(&rec)?
                } else {
                    super::drape_api::default_body().clone()
                };
                Ok(mesh::body(&b))
            }
            other => Err(CommandError::input(format!("mesh `{other}`: expected sim, scan or body"))),
        }
    })
    .await
    .map_err(|e| ApiError::bad(e.to_string()))??;
    Ok(Json(v))
}

/// The farm's progress, from the status file its coordinator rewrites (the store itself is never opened:
/// it is the running coordinator's, and the studio only reads).
pub async fn progress(State(st): State<Arc<Studio>>, UrlPath(d): UrlPath<usize>) -> ApiResult<Json<Value>> {
    let view = dataset(&st, d)?;
    let f = FarmPaths::new(&view.root, None).status_file();
    match std::fs::read_to_string(&f) {
        Err(_) => Ok(Json(json!({"farm": false}))),
        Ok(text) => {
            let s: crate::farm::status::Snapshot = serde_json::from_str(&text)
                .map_err(|e| ApiError::from(CommandError::input(format!("{}: {e}", f.display()))))?;
            let dead: u64 = s.stages.iter().map(|c| c.dead).sum();
            let (done, total) = s.progress();
            Ok(Json(json!({"farm": true, "done": done, "total": total, "dead": dead, "status": s})))
        }
    }
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("png") => "image/png",
        Some("svg") => "image/svg+xml",
        Some("json") => "application/json",
        Some("txt") | Some("obj") => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

/// A file of a dataset, only from inside its folder.
pub async fn file(State(st): State<Arc<Studio>>, UrlPath((d, rel)): UrlPath<(usize, String)>) -> ApiResult<Response> {
    let view = dataset(&st, d)?;
    let path = resolve_inside(&view.root, &rel)?;
    if !path.is_file() {
        return Err(ApiError::not_found(format!("`{rel}`: not a file")));
    }
    let bytes = tokio::fs::read(&path).await.map_err(|e| ApiError::from(CommandError::io(&path, e)))?;
    // SVG could carry script: served as an image it cannot run, and the sandbox CSP keeps it so when opened.
    Ok((
        [
            (header::CONTENT_TYPE, content_type(&path)),
            (header::CONTENT_SECURITY_POLICY, "sandbox; default-src 'none'; style-src 'unsafe-inline'; img-src data:"),
        ],
        bytes,
    )
        .into_response())
}
