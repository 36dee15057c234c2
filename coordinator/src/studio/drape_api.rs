//! Drapes from the template page: one at a time per server (a second is refused with a message), run on a
//! thread of their own through `gf_worker::stages::drape::drape_file_observed`, progress streamed as server-sent
//! events, cancelled through the solver's observer. Outputs go to the studio's own scratch folder only.

use super::template_api::{applied, id_and_values, parse_body};
use super::{mesh, resolve_inside, ApiError, ApiResult, Studio};
use crate::cli::BodyMeasurementArgs;
use crate::dataset::atomic::write_atomic;
use crate::CommandError;
use axum::extract::{Path as UrlPath, State};
use axum::http::StatusCode;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::Json;
use gf_sim::config::SimConfig;
use gf_sim::fabric::{FabricSpec, PRESETS};
use gf_worker::stages::body::{self, Body};
use serde_json::{json, Map, Value};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Resolutions the page may ask for (cm): finer than 0.8 cm takes minutes, coarser than 5 cm is no garment.
const RESOLUTION_CM: [f64; 2] = [0.8, 5.0];
/// Progress events per second at most (the solver steps faster than a page needs to hear).
const EVENTS_PER_SECOND: f64 = 10.0;

/// Our default body, built once.
pub fn default_body() -> &'static Body {
    static B: OnceLock<Body> = OnceLock::new();
    B.get_or_init(|| body::load(None).expect("the default body builds"))
}

/// A drape and what it said so far.
#[derive(Debug)]
pub struct Job {
    pub id: u64,
    template: String,
    cancel: AtomicBool,
    finished: AtomicBool,
    events: Mutex<Vec<Value>>,
    notify: tokio::sync::Notify,
    /// The garment and body meshes once done.
    result: Mutex<Option<Arc<Value>>>,
}

impl Job {
    fn push(&self, v: Value) {
        self.events.lock().expect("events lock").push(v);
        self.notify.notify_waiters();
    }

    fn finish(&self, v: Value) {
        self.finished.store(true, Ordering::SeqCst);
        self.push(v);
    }
}

/// The one drape a server runs, and the scratch folder its outputs go to.
#[derive(Debug)]
pub struct DrapeSlot {
    scratch: PathBuf,
    current: Mutex<Option<Arc<Job>>>,
    next: AtomicU64,
}

impl DrapeSlot {
    pub fn new() -> Result<Self, CommandError> {
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let scratch = std::env::temp_dir().join(format!("garmentfarm-studio-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&scratch).map_err(|e| CommandError::io(&scratch, e))?;
        Ok(Self { scratch, current: Mutex::new(None), next: AtomicU64::new(1) })
    }

    pub fn cancel_all(&self) {
        if let Some(j) = self.current.lock().expect("slot lock").as_ref() {
            j.cancel.store(true, Ordering::SeqCst);
        }
    }

    fn job(&self, id: u64) -> ApiResult<Arc<Job>> {
        self.current
            .lock()
            .expect("slot lock")
            .as_ref()
            .filter(|j| j.id == id)
            .cloned()
            .ok_or_else(|| ApiError::not_found(format!("no drape {id} (only the latest one is kept)")))
    }
}

impl Drop for DrapeSlot {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.scratch);
    }
}

pub async fn fabrics() -> Json<Value> {
    let list: Vec<Value> = PRESETS.iter().map(|p| json!({"name": p.name, "description": p.description})).collect();
    Json(json!({"fabrics": list}))
}

/// The body choices: ours at its default measurements (with each measurement's default, for the form), or
/// an OBJ under `--templates`.
pub async fn bodies(State(st): State<Arc<Studio>>) -> Json<Value> {
    let female = gf_body::BodyMeasurements::defaults(gf_body::Sex::Female);
    let field =
        |name: &str, v: f64| json!({"name": name, "default": v, "range": [(v * 0.75).round(), (v * 1.25).round()]});
    let fields = vec![
        field("height", female.height_cm),
        field("bust", female.bust_cm),
        field("waist", female.waist_cm),
        field("hips", female.hips_cm),
        field("shoulder_width", female.shoulder_width_cm),
        field("arm_length", female.arm_length_cm),
        field("inseam", female.inseam_cm),
    ];
    let objs = st.templates.dir().map(|d| super::template_api::files_under(d, "obj")).unwrap_or_default();
    Json(json!({"measurements": fields, "objs": objs}))
}

fn number(m: &Map<String, Value>, key: &str) -> ApiResult<Option<f64>> {
    match m.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => v.as_f64().filter(|x| x.is_finite()).map(Some).ok_or_else(|| {
            ApiError::bad(format!("drape request: body.measurements.{key}: expected a number, found {v}"))
        }),
    }
}

/// The body a drape request names: `{"kind": "default"}`, `{"kind": "measurements", "values": {...}}` or
/// `{"kind": "obj", "path": "<file under --templates>"}`.
fn request_body(st: &Studio, v: Option<&Value>) -> ApiResult<Body> {
    let Some(v) = v.filter(|v| !v.is_null()) else { return Ok(default_body().clone()) };
    let m = v.as_object().ok_or_else(|| ApiError::bad("drape request: body: expected an object"))?;
    match m.get("kind").and_then(Value::as_str).unwrap_or("default") {
        "default" => Ok(default_body().clone()),
        "measurements" => {
            let empty = Map::new();
            let vals = m.get("values").and_then(Value::as_object).unwrap_or(&empty);
            let args = BodyMeasurementArgs {
                sex: vals.get("sex").and_then(Value::as_str).map(str::to_owned),
                height: number(vals, "height")?,
                bust: number(vals, "bust")?,
                waist: number(vals, "waist")?,
                hips: number(vals, "hips")?,
                shoulder_width: number(vals, "shoulder_width")?,
                arm_length: number(vals, "arm_length")?,
                inseam: number(vals, "inseam")?,
            };
            let meas = crate::commands::body::measurements(&args);
            let mesh = gf_body::generate(&meas)
                .map_err(|e| ApiError::from(CommandError::input(format!("drape request: body measurements: {e}"))))?;
            Ok(Body::generated("measured body", &mesh, meas))
        }
        "obj" => {
            let rel = m
                .get("path")
                .and_then(Value::as_str)
                .ok_or_else(|| ApiError::bad("drape request: body.path is missing"))?;
            let dir = st
                .templates
                .dir()
                .ok_or_else(|| ApiError::bad("drape request: no --templates folder to take a body from"))?;
            if !rel.to_ascii_lowercase().ends_with(".obj") {
                return Err(ApiError::bad(format!("drape request: body.path `{rel}`: not an OBJ file")));
            }
            Ok(body::load(Some(&resolve_inside(dir, rel)?))?)
        }
        other => {
            Err(ApiError::bad(format!("drape request: body.kind `{other}`: expected default, measurements or obj")))
        }
    }
}

fn sim_config(m: &Map<String, Value>) -> ApiResult<SimConfig> {
    let mut cfg = SimConfig::default();
    if let Some(r) = m.get("resolution_cm").filter(|v| !v.is_null()) {
        let r = r.as_f64().filter(|r| (RESOLUTION_CM[0]..=RESOLUTION_CM[1]).contains(r)).ok_or_else(|| {
            ApiError::bad(format!(
                "drape request: resolution_cm: expected a number from {} to {} (cm), found {r}",
                RESOLUTION_CM[0], RESOLUTION_CM[1]
            ))
        })?;
        cfg.resolution_cm = r;
    }
    if let Some(f) = m.get("fabric").and_then(Value::as_str).filter(|f| !f.is_empty()) {
        let p = gf_sim::fabric::preset(f).ok_or_else(|| {
            let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
            ApiError::bad(format!("drape request: fabric `{f}`: expected one of {}", names.join(", ")))
        })?;
        cfg.fabric = Some(FabricSpec::Preset(p));
    }
    Ok(cfg)
}

/// Start a drape (409 while another runs).
pub async fn start(State(st): State<Arc<Studio>>, body: String) -> ApiResult<Json<Value>> {
    let what = "drape request";
    let m = parse_body(what, &body)?;
    let (t, values) = id_and_values(&st, what, &m)?;
    let cfg = sim_config(&m)?;
    let (spec, report) = applied(&t, &values)?;
    if let Some(p) = report.self_intersecting_panel {
        return Err(ApiError::from(CommandError::input(format!(
            "{}: panel `{p}` intersects itself: such a pattern is not draped",
            t.origin
        ))));
    }
    let st2 = st.clone();
    let body_req = m.get("body").cloned();
    let b = tokio::task::spawn_blocking(move || request_body(&st2, body_req.as_ref()))
        .await
        .map_err(|e| ApiError::bad(e.to_string()))??;
    let job = {
        let mut cur = st.drapes.current.lock().expect("slot lock");
        if let Some(j) = cur.as_ref().filter(|j| !j.finished.load(Ordering::SeqCst)) {
            return Err(ApiError(
                StatusCode::CONFLICT,
                format!("a drape of `{}` is running: wait for it or cancel it (one drape at a time)", j.template),
            ));
        }
        let job = Arc::new(Job {
            id: st.drapes.next.fetch_add(1, Ordering::SeqCst),
            template: t.name.clone(),
            cancel: AtomicBool::new(false),
            finished: AtomicBool::new(false),
            events: Mutex::new(Vec::new()),
            notify: tokio::sync::Notify::new(),
            result: Mutex::new(None),
        });
        *cur = Some(job.clone());
        job
    };
    let dir = st.drapes.scratch.join(format!("drape-{}", job.id));
    // Only the latest drape's files are kept.
    if let Ok(rd) = std::fs::read_dir(&st.drapes.scratch) {
        for e in rd.flatten() {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
    let j = job.clone();
    let name = t.name.clone();
    std::thread::Builder::new()
        .name("studio-drape".into())
        .spawn(move || run_job(&j, &name, &spec, &b, &cfg, &dir))
        .map_err(|e| ApiError::from(CommandError::Other(e.into())))?;
    Ok(Json(json!({"job": job.id})))
}

fn run_job(job: &Job, name: &str, spec: &gf_pattern::Spec, b: &Body, cfg: &SimConfig, dir: &std::path::Path) {
    let start = Instant::now();
    job.push(json!({"stage": "assemble", "seconds": 0.0}));
    let outcome = (|| -> Result<Value, CommandError> {
        std::fs::create_dir_all(dir).map_err(|e| CommandError::io(dir, e))?;
        let spec_path = dir.join(format!("{name}.json"));
        write_atomic(&spec_path, spec.to_json_string().as_bytes(), false)?;
        let last = Mutex::new(Instant::now() - Duration::from_secs(1));
        let progress = |p: &gf_sim::drape::Progress| {
            let mut l = last.lock().expect("progress lock");
            if l.elapsed().as_secs_f64() >= 1.0 / EVENTS_PER_SECOND {
                *l = Instant::now();
                let (stage, key) = if p.sewing { ("sewing", "gap_cm") } else { ("drape", "moving_fraction") };
                job.push(
                    json!({"stage": stage, "step": p.step, key: p.measure, "seconds": start.elapsed().as_secs_f64()}),
                );
            }
            if job.cancel.load(Ordering::SeqCst) {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        };
        let s = gf_worker::stages::drape::drape_file_observed(&spec_path, b, cfg, &[], None, dir, &progress)?;
        let obj = dir.join(format!("{name}_sim.obj"));
        let garment = if obj.is_file() {
            mesh::garment_file(&obj, Some(&dir.join(format!("{name}_sim_segmentation.txt"))))?
        } else {
            Value::Null
        };
        // Where each contact flag was measured, as vertices of the garment mesh (nodes of `_sim.obj`).
        let l = &s.locations;
        let mut colliders: Vec<u32> = l.deep_nodes.iter().chain(&l.crossing_nodes).copied().collect();
        colliders.sort_unstable();
        colliders.dedup();
        let regions = json!({"intersect_colliders": colliders, "intersect_self": l.self_hit_nodes});
        *job.result.lock().expect("result lock") = Some(Arc::new(json!({"garment": garment, "body": mesh::body(b)})));
        Ok(json!({"stage": "done", "failures": s.failures, "regions": regions, "nodes": s.nodes, "steps": s.steps,
            "sewing_steps": s.sewing_steps, "fabric": s.fabric, "seconds": s.wall_seconds, "has_mesh": !garment.is_null()}))
    })();
    match outcome {
        Ok(v) => job.finish(v),
        Err(_) if job.cancel.load(Ordering::SeqCst) => job.finish(json!({"stage": "cancelled"})),
        Err(e) => job.finish(json!({"stage": "error", "message": e.to_string()})),
    }
}

/// The job's events so far, then live ones, as server-sent events; the stream ends after the last one.
pub async fn events(
    State(st): State<Arc<Studio>>,
    UrlPath(id): UrlPath<u64>,
) -> ApiResult<Sse<tokio_stream::wrappers::ReceiverStream<Result<Event, std::convert::Infallible>>>> {
    let job = st.drapes.job(id)?;
    let (tx, rx) = tokio::sync::mpsc::channel(64);
    tokio::spawn(async move {
        let mut sent = 0;
        loop {
            let notified = job.notify.notified();
            let batch: Vec<Value> = job.events.lock().expect("events lock")[sent..].to_vec();
            sent += batch.len();
            for v in batch {
                if tx.send(Ok(Event::default().data(v.to_string()))).await.is_err() {
                    return;
                }
            }
            if job.finished.load(Ordering::SeqCst) && sent == job.events.lock().expect("events lock").len() {
                return;
            }
            // Wake on the next event, or look again after a while (a missed wake-up costs at most that).
            let _ = tokio::time::timeout(Duration::from_millis(500), notified).await;
        }
    });
    Ok(Sse::new(tokio_stream::wrappers::ReceiverStream::new(rx)).keep_alive(KeepAlive::default()))
}

pub async fn cancel(State(st): State<Arc<Studio>>, UrlPath(id): UrlPath<u64>) -> ApiResult<Json<Value>> {
    let job = st.drapes.job(id)?;
    job.cancel.store(true, Ordering::SeqCst);
    Ok(Json(json!({"job": id, "cancelling": !job.finished.load(Ordering::SeqCst)})))
}

pub async fn mesh(State(st): State<Arc<Studio>>, UrlPath(id): UrlPath<u64>) -> ApiResult<Json<Value>> {
    let job = st.drapes.job(id)?;
    let r = job.result.lock().expect("result lock").clone();
    match r {
        Some(v) => Ok(Json((*v).clone())),
        None => Err(ApiError(StatusCode::CONFLICT, format!("drape {id} has no result (yet)"))),
    }
}
