//! A coordinator: the gRPC server of one run (with the health service, tokens, TLS and size limits), plus
//! its background work: the reaper, the sampler threads, and the writer of `dataset_properties.json` and of
//! the status file.

use super::core::Farm;
use super::service::FarmService;
use super::status::{snapshot, TaskList};
use crate::dataset::atomic::write_atomic;
use crate::dataset::layout;
use gf_proto::auth::TokenSet;
use gf_proto::pb::farm_server::FarmServer;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Identity, Server, ServerTlsConfig};
use tracing::{error, info, warn};

/// Largest artifact a worker may upload, by default (a dense simulated mesh is tens of MB).
pub const DEFAULT_MAX_ARTIFACT_BYTES: u64 = 1 << 30;

#[derive(Debug, Clone)]
pub struct ServeOptions {
    pub listen: SocketAddr,
    pub tokens: TokenSet,
    /// PEM certificate chain and private key: serve TLS (rustls).
    pub tls: Option<(PathBuf, PathBuf)>,
    pub max_artifact_bytes: u64,
    /// Write the bound address here (useful with port 0).
    pub addr_file: Option<PathBuf>,
    /// Sampling threads (0 = the number of cores).
    pub sample_threads: usize,
    /// Keep `dataset_properties.json` and the status file up to date.
    pub write_files: bool,
    /// Serve Prometheus metrics (`/metrics`) on this address (port 0 = any free port).
    pub metrics_listen: Option<SocketAddr>,
}

impl ServeOptions {
    pub fn new(listen: SocketAddr, tokens: TokenSet) -> Self {
        Self {
            listen,
            tokens,
            tls: None,
            max_artifact_bytes: DEFAULT_MAX_ARTIFACT_BYTES,
            addr_file: None,
            sample_threads: 0,
            write_files: true,
            metrics_listen: None,
        }
    }
}

/// A running coordinator; `stop()` (or dropping the shutdown future's trigger) ends it.
#[derive(Debug)]
pub struct Coordinator {
    pub addr: SocketAddr,
    /// Where `/metrics` is served, if asked for.
    pub metrics_addr: Option<SocketAddr>,
    pub farm: Arc<Farm>,
    stop: Arc<AtomicBool>,
    stop_tx: tokio::sync::watch::Sender<bool>,
    server: tokio::task::JoinHandle<Result<(), tonic::transport::Error>>,
    metrics_server: Option<tokio::task::JoinHandle<()>>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

/// Bind and start serving `farm` (inside a tokio runtime).
pub async fn start(farm: Arc<Farm>, opts: ServeOptions) -> Result<Coordinator, String> {
    let listener = TcpListener::bind(opts.listen).await.map_err(|e| format!("listen on {}: {e}", opts.listen))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    if let Some(f) = &opts.addr_file {
        write_atomic(f, format!("{addr}\n").as_bytes(), true).map_err(|e| e.to_string())?;
    }
    let (mut health, health_service) = tonic_health::server::health_reporter();
    health.set_serving::<FarmServer<FarmService>>().await;
    let svc = FarmService { farm: farm.clone(), max_artifact_bytes: opts.max_artifact_bytes };
    let farm_server = FarmServer::new(svc)
        .max_decoding_message_size(gf_proto::MAX_MESSAGE_BYTES)
        .max_encoding_message_size(gf_proto::MAX_MESSAGE_BYTES);
    let mut builder = Server::builder()
        .tcp_nodelay(true)
        .http2_keepalive_interval(Some(Duration::from_secs(30)))
        .http2_keepalive_timeout(Some(Duration::from_secs(20)));
    if let Some((cert, key)) = &opts.tls {
        let c = std::fs::read(cert).map_err(|e| format!("{}: {e}", cert.display()))?;
        let k = std::fs::read(key).map_err(|e| format!("{}: {e}", key.display()))?;
        builder = builder
            .tls_config(ServerTlsConfig::new().identity(Identity::from_pem(c, k)))
            .map_err(|e| format!("TLS: {e}"))?;
    }
    if opts.tokens.is_empty() {
        return Err("no token configured: every call would be refused".into());
    }
    let router = builder
        .add_service(health_service)
        .add_service(InterceptedService::new(farm_server, opts.tokens.clone().interceptor()));
    let (stop_tx, mut stop_rx) = tokio::sync::watch::channel(false);
    let (metrics_addr, metrics_server) = match opts.metrics_listen {
        Some(listen) => {
            let (a, h) = super::metrics::serve(farm.clone(), listen, stop_rx.clone()).await?;
            (Some(a), Some(h))
        }
        None => (None, None),
    };
    let incoming = tokio_stream::wrappers::TcpListenerStream::new(listener);
    let server = tokio::spawn(router.serve_with_incoming_shutdown(incoming, async move {
        let _ = stop_rx.wait_for(|s| *s).await;
    }));
    info!(%addr, tls = opts.tls.is_some(), "coordinator listening");
    let stop = Arc::new(AtomicBool::new(false));
    let mut threads = Vec::new();
    // The reaper: expired leases back to the queue, finished backoffs to ready.
    {
        let (farm, stop) = (farm.clone(), stop.clone());
        let every = Duration::from_millis((farm.config().lease_ms as u64 / 4).clamp(50, 1000));
        threads.push(spawn("farm-reaper", move || {
            while !stop.load(Ordering::Relaxed) {
                std::thread::sleep(every);
                if let Err(e) = farm.reap() {
                    error!(error = %e, "reaper stopped");
                    return;
                }
            }
        }));
    }
    let n = if opts.sample_threads == 0 {
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
    } else {
        opts.sample_threads
    };
    for k in 0..n {
        let (farm, stop) = (farm.clone(), stop.clone());
        threads.push(spawn(&format!("farm-sample-{k}"), move || {
            while !stop.load(Ordering::Relaxed) {
                match farm.sample_one() {
                    Ok(true) => {}
                    Ok(false) if !farm.sampling_open() => return,
                    Ok(false) => std::thread::sleep(Duration::from_millis(100)),
                    Err(e) => {
                        error!(error = %e, "sampling stopped");
                        return;
                    }
                }
            }
        }));
    }
    if opts.write_files {
        let (farm, stop) = (farm.clone(), stop.clone());
        threads.push(spawn("farm-files", move || files_loop(&farm, &stop)));
    }
    Ok(Coordinator { addr, metrics_addr, farm, stop, stop_tx, server, metrics_server, threads })
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> std::thread::JoinHandle<()> {
    std::thread::Builder::new().name(name.into()).spawn(f).expect("spawn a farm thread")
}

/// Write the properties when something changed (at most every 500 ms), the final frozen one once complete,
/// and the status file every second.
fn files_loop(farm: &Farm, stop: &AtomicBool) {
    let mut written = u64::MAX;
    let mut ticks = 0u32;
    loop {
        let stopping = stop.load(Ordering::Relaxed);
        let (generation, complete) = farm.with_state(|st| (st.generation, st.remaining == 0));
        if generation != written || (complete && !farm.is_finished()) {
            let props = farm.with_state(|st| super::dataset_props::build(&farm.plan, st));
            let path = farm.paths.dataset.join(layout::PROPERTIES_FILE);
            match write_atomic(&path, crate::dataset::properties::to_text(&props).as_bytes(), true) {
                Ok(()) => {
                    written = generation;
                    if complete && !farm.is_finished() {
                        info!(dataset = %farm.paths.dataset.display(), "run complete; dataset frozen");
                        farm.set_frozen_written();
                    }
                }
                Err(e) => warn!(error = %e, "could not write the properties file"),
            }
        }
        if ticks.is_multiple_of(2) || stopping {
            let s = snapshot(farm, TaskList::Problems);
            if let Ok(text) = serde_json::to_string_pretty(&s) {
                let _ = write_atomic(&farm.paths.status_file(), text.as_bytes(), false);
            }
        }
        if stopping {
            return;
        }
        ticks = ticks.wrapping_add(1);
        std::thread::sleep(Duration::from_millis(500));
    }
}

impl Coordinator {
    /// Stop serving, let the background threads finish, and commit what is queued.
    pub async fn stop(self) {
        let _ = self.stop_tx.send(true);
        match tokio::time::timeout(Duration::from_secs(10), self.server).await {
            Ok(Ok(Err(e))) => warn!(error = %e, "server ended with an error"),
            Ok(_) => {}
            Err(_) => warn!("server did not stop within 10 s"),
        }
        if let Some(m) = self.metrics_server {
            if tokio::time::timeout(Duration::from_secs(5), m).await.is_err() {
                warn!("metrics server did not stop within 5 s");
            }
        }
        self.stop.store(true, Ordering::Relaxed);
        let threads = self.threads;
        let _ = tokio::task::spawn_blocking(move || {
            for t in threads {
                let _ = t.join();
            }
        })
        .await;
        self.farm.close();
        info!("coordinator stopped");
    }
}
