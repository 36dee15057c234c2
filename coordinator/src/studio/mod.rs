//! `garmentfarm studio`: a local web app served from the binary, with every asset embedded (no network).
//!
//! Pages (one HTML file, hash routes): templates (sliders per parameter, the pattern SVG redrawn by the server
//! on every change, constraints and self-intersection shown, drape with live progress and a WebGL view),
//! datasets (a paged, filtered grid over an in-memory index, a page per garment, the farm's live progress).
//! The server only calls library code: `commands::apply` and `templates` for patterns,
//! `gf_pattern::draw` for SVG, `gf_worker::stages::drape` for drapes, `dataset::index` for datasets.
//!
//! Security (`security.rs`): loopback by default, a token for anything else, files only from inside the given
//! folders, size-limited request bodies; the server writes only into its own scratch folder.

pub mod client;
mod dataset_api;
mod drape_api;
mod mesh;
mod security;
mod template_api;

use crate::cli::StudioArgs;
use crate::CommandError;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

pub use security::{check_listen, resolve_inside};

/// Largest template upload (bytes): the largest reference template is about 60 kB.
pub const MAX_UPLOAD_BYTES: usize = 1 << 20;
/// Largest body of any other request (parameter values, drape requests).
pub const MAX_REQUEST_BYTES: usize = 256 << 10;

/// What the studio serves.
#[derive(Debug, Clone)]
pub struct StudioOptions {
    pub templates: Option<PathBuf>,
    pub datasets: Vec<PathBuf>,
    pub listen: SocketAddr,
    pub token: Option<String>,
}

impl From<&StudioArgs> for StudioOptions {
    fn from(a: &StudioArgs) -> Self {
        Self { templates: a.templates.clone(), datasets: a.dataset.clone(), listen: a.listen, token: a.token.clone() }
    }
}

/// Shared state of a running studio.
#[derive(Debug)]
pub struct Studio {
    templates: template_api::Catalog,
    datasets: Vec<dataset_api::DatasetView>,
    drapes: drape_api::DrapeSlot,
    token: Option<String>,
    /// The port actually bound (for the Host check).
    port: u16,
}

/// An error answer: a status and a message, sent as `{"error": message}`.
#[derive(Debug)]
pub struct ApiError(pub StatusCode, pub String);

impl ApiError {
    pub fn bad(msg: impl Into<String>) -> Self {
        Self(StatusCode::BAD_REQUEST, msg.into())
    }

    pub fn not_found(msg: impl Into<String>) -> Self {
        Self(StatusCode::NOT_FOUND, msg.into())
    }
}

impl From<crate::templates::TemplateError> for ApiError {
    fn from(e: crate::templates::TemplateError) -> Self {
        Self(StatusCode::UNPROCESSABLE_ENTITY, e.0)
    }
}

impl From<gf_worker::stages::StageError> for ApiError {
    fn from(e: gf_worker::stages::StageError) -> Self {
        CommandError::from(e).into()
    }
}

impl From<CommandError> for ApiError {
    fn from(e: CommandError) -> Self {
        match e {
            CommandError::Input(m) => Self(StatusCode::UNPROCESSABLE_ENTITY, m),
            other => {
                tracing::warn!("studio: {other}");
                Self(StatusCode::INTERNAL_SERVER_ERROR, other.to_string())
            }
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, axum::Json(serde_json::json!({"error": self.1}))).into_response()
    }
}

type ApiResult<T> = Result<T, ApiError>;

/// A running studio: its address, and a handle that stops it.
#[derive(Debug)]
pub struct RunningStudio {
    pub addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl RunningStudio {
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Stop serving and wait for the server thread.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for RunningStudio {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn build_state(opts: &StudioOptions, port: u16) -> Result<Studio, CommandError> {
    let templates = template_api::Catalog::new(opts.templates.as_deref())?;
    let datasets = opts
        .datasets
        .iter()
        .enumerate()
        .map(|(i, d)| dataset_api::DatasetView::open(i, d))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Studio { templates, datasets, drapes: drape_api::DrapeSlot::new()?, token: opts.token.clone(), port })
}

/// The routes, behind the token and Host checks.
fn router(state: Arc<Studio>) -> Router {
    let api = Router::new()
        .route("/", get(|| asset("index.html")))
        .route("/app.js", get(|| asset("app.js")))
        .route("/viewer.js", get(|| asset("viewer.js")))
        .route("/style.css", get(|| asset("style.css")))
        .route("/api/templates", get(template_api::list))
        .route("/api/template", get(template_api::describe))
        .route("/api/draw", post(template_api::draw))
        .route("/api/random", post(template_api::random))
        .route("/api/spec", post(template_api::spec))
        .route("/api/fabrics", get(drape_api::fabrics))
        .route("/api/bodies", get(drape_api::bodies))
        .route("/api/drape", post(drape_api::start))
        .route("/api/drape/:job/events", get(drape_api::events))
        .route("/api/drape/:job/cancel", post(drape_api::cancel))
        .route("/api/drape/:job/mesh", get(drape_api::mesh))
        .route("/api/datasets", get(dataset_api::list))
        .route("/api/datasets/:d/garments", get(dataset_api::garments))
        .route("/api/datasets/:d/garment/:name", get(dataset_api::garment))
        .route("/api/datasets/:d/mesh/:name/:kind", get(dataset_api::mesh))
        .route("/api/datasets/:d/progress", get(dataset_api::progress))
        .route("/files/:d/*path", get(dataset_api::file))
        .layer(axum::extract::DefaultBodyLimit::max(MAX_REQUEST_BYTES));
    let upload = Router::new()
        .route("/api/templates/upload", post(template_api::upload))
        .layer(axum::extract::DefaultBodyLimit::max(MAX_UPLOAD_BYTES));
    api.merge(upload).layer(axum::middleware::from_fn_with_state(state.clone(), security::guard)).with_state(state)
}

/// Bind `opts.listen` and serve on a thread of its own; returns once the socket is bound.
pub fn start(opts: &StudioOptions) -> Result<RunningStudio, CommandError> {
    check_listen(opts.listen, opts.token.as_deref())?;
    let std_listener = std::net::TcpListener::bind(opts.listen)
        .map_err(|e| CommandError::input(format!("--listen {}: {e}", opts.listen)))?;
    std_listener.set_nonblocking(true).map_err(|e| CommandError::Other(e.into()))?;
    let addr = std_listener.local_addr().map_err(|e| CommandError::Other(e.into()))?;
    let state = Arc::new(build_state(opts, addr.port())?);
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| CommandError::Other(e.into()))?;
    let thread = std::thread::Builder::new()
        .name("studio".into())
        .spawn(move || {
            rt.block_on(async move {
                let listener = match tokio::net::TcpListener::from_std(std_listener) {
                    Ok(l) => l,
                    Err(e) => {
                        tracing::error!("studio: {e}");
                        return;
                    }
                };
                for d in &state.datasets {
                    d.spawn_refresher(state.clone());
                }
                let app = router(state.clone());
                let (sig_tx, sig_rx) = tokio::sync::watch::channel(false);
                tokio::spawn(async move {
                    let _ = stop_rx.await;
                    let _ = sig_tx.send(true);
                });
                let mut graceful = sig_rx.clone();
                let served = axum::serve(listener, app).with_graceful_shutdown(async move {
                    let _ = graceful.wait_for(|stop| *stop).await;
                });
                // Open connections (a page's event stream, a kept-alive client) get a grace period, then
                // are dropped with the runtime.
                let mut hard = sig_rx;
                tokio::select! {
                    r = served => if let Err(e) = r { tracing::error!("studio: {e}") },
                    _ = async move {
                        let _ = hard.wait_for(|stop| *stop).await;
                        tokio::time::sleep(std::time::Duration::from_secs(2)).await;
                    } => {}
                }
                state.drapes.cancel_all();
            });
        })
        .map_err(|e| CommandError::Other(e.into()))?;
    Ok(RunningStudio { addr, stop: Some(stop_tx), thread: Some(thread) })
}

/// `garmentfarm studio`: serve until interrupted.
pub fn run(args: &StudioArgs) -> Result<(), CommandError> {
    let s = start(&StudioOptions::from(args))?;
    // The URL on stdout (tests and scripts read it) and in the log.
    println!("studio: serving on {}", s.url());
    tracing::info!(url = %s.url(), "studio is serving");
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| CommandError::Other(e.into()))?;
    rt.block_on(async {
        #[cfg(unix)]
        {
            let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
                .map_err(|e| CommandError::Other(e.into()))?;
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
        }
        #[cfg(not(unix))]
        let _ = tokio::signal::ctrl_c().await;
        Ok::<(), CommandError>(())
    })?;
    s.stop();
    Ok(())
}

/// The page may load only from the studio (and show the SVG it inlines, blobs it downloads).
const PAGE_POLICY: &str =
    "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; frame-ancestors 'none'";

/// The embedded assets.
const ASSETS: &[(&str, &str, &str)] = &[
    ("index.html", "text/html; charset=utf-8", include_str!("assets/index.html")),
    ("app.js", "text/javascript; charset=utf-8", include_str!("assets/app.js")),
    ("viewer.js", "text/javascript; charset=utf-8", include_str!("assets/viewer.js")),
    ("style.css", "text/css; charset=utf-8", include_str!("assets/style.css")),
];

async fn asset(name: &str) -> Response {
    match ASSETS.iter().find(|(n, _, _)| *n == name) {
        Some((_, mime, body)) => (
            [
                (header::CONTENT_TYPE, *mime),
                (header::CACHE_CONTROL, "no-cache"),
                // Nothing but the studio itself: no network, no framing by other sites.
                (header::CONTENT_SECURITY_POLICY, PAGE_POLICY),
                (header::X_FRAME_OPTIONS, "DENY"),
                (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            ],
            *body,
        )
            .into_response(),
        None => ApiError::not_found(format!("no asset `{name}`")).into_response(),
    }
}
