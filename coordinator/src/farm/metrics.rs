//! Prometheus metrics of a coordinator (`--metrics-listen ADDR`, off by default). The hot path (lease,
//! complete, fail, reap) only bumps atomics in [`FarmMetrics`]: no lock, no allocation, no label lookup per
//! call. A scrape reads them, takes one status snapshot for the task counts, and sizes the database folder;
//! `prometheus-client` writes the text exposition, served by axum at `/metrics`.

use super::core::Farm;
use super::status::{snapshot, TaskList};
use gf_task::Stage;
use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, EncodeMetric, NoLabelSet};
use prometheus_client::metrics::counter::ConstCounter;
use prometheus_client::metrics::gauge::ConstGauge;
use prometheus_client::metrics::MetricType;
use prometheus_client::registry::Registry;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tracing::{info, warn};

/// Upper bounds of the latency buckets, in seconds: a durable dispatch takes milliseconds; a completion
/// that lands tens of MB of meshes can take seconds.
pub const LATENCY_BUCKETS_S: [f64; 14] =
    [0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0];

/// A latency histogram of atomics: one count per bucket (not cumulative; summed at scrape), a count and a
/// sum in nanoseconds.
#[derive(Debug, Default)]
pub struct AtomicHistogram {
    buckets: [AtomicU64; LATENCY_BUCKETS_S.len()],
    count: AtomicU64,
    sum_ns: AtomicU64,
}

impl AtomicHistogram {
    pub fn observe(&self, d: Duration) {
        let s = d.as_secs_f64();
        if let Some(b) = LATENCY_BUCKETS_S.iter().position(|&le| s <= le) {
            self.buckets[b].fetch_add(1, Ordering::Relaxed);
        }
        self.count.fetch_add(1, Ordering::Relaxed);
        self.sum_ns.fetch_add(d.as_nanos().min(u64::MAX as u128) as u64, Ordering::Relaxed);
    }

    /// (sum in seconds, count, per-bucket counts): prometheus-client adds the buckets up as it writes them,
    /// and takes `f64::MAX` for `+Inf` (the observations above the last bound).
    fn read(&self) -> (f64, u64, Vec<(f64, u64)>) {
        let mut buckets: Vec<(f64, u64)> =
            LATENCY_BUCKETS_S.iter().zip(&self.buckets).map(|(&le, n)| (le, n.load(Ordering::Relaxed))).collect();
        let below: u64 = buckets.iter().map(|b| b.1).sum();
        // Read a moment after the buckets: an observation in between makes the count larger, never smaller.
        let count = self.count.load(Ordering::Relaxed).max(below);
        buckets.push((f64::MAX, count - below));
        (self.sum_ns.load(Ordering::Relaxed) as f64 * 1e-9, count, buckets)
    }
}

/// One counter per stage.
#[derive(Debug, Default)]
pub struct PerStage([AtomicU64; 4]);

impl PerStage {
    pub fn inc(&self, stage: Stage) {
        self.0[stage_index(stage)].fetch_add(1, Ordering::Relaxed);
    }

    pub fn get(&self, stage: Stage) -> u64 {
        self.0[stage_index(stage)].load(Ordering::Relaxed)
    }
}

fn stage_index(stage: Stage) -> usize {
    match stage {
        Stage::Sample => 0,
        Stage::Drape => 1,
        Stage::Scan => 2,
        Stage::Render => 3,
    }
}

/// The counters and histograms a coordinator keeps from its start (they restart at 0 with the process, as
/// Prometheus counters may).
#[derive(Debug, Default)]
pub struct FarmMetrics {
    /// Attempts handed out (the coordinator's own sampling leases included).
    pub leases: PerStage,
    /// Attempts accepted (duplicates of an accepted attempt not counted).
    pub completions: PerStage,
    /// Failed or expired attempts put back in the queue to run again.
    pub retries: PerStage,
    /// Leases that lapsed without a heartbeat.
    pub expired: PerStage,
    /// Tasks that became dead letters.
    pub dead_letters: PerStage,
    /// Calls refused because the attempt no longer holds its lease (stale or foreign).
    pub refused: PerStage,
    /// From the lease call's start to the lease being durable, for calls that got a task.
    pub lease_latency: AtomicHistogram,
    /// From the complete call's start to the acceptance being durable (files landed).
    pub complete_latency: AtomicHistogram,
}

/// Every metric name, as README lists them (the test checks that a scrape has each).
pub const METRIC_NAMES: [&str; 15] = [
    "garmentfarm_tasks",
    "garmentfarm_tasks_retrying",
    "garmentfarm_garments",
    "garmentfarm_run_complete",
    "garmentfarm_leases_total",
    "garmentfarm_completions_total",
    "garmentfarm_retries_total",
    "garmentfarm_lease_expirations_total",
    "garmentfarm_dead_letters_total",
    "garmentfarm_refused_total",
    "garmentfarm_lease_duration_seconds",
    "garmentfarm_complete_duration_seconds",
    "garmentfarm_workers_connected",
    "garmentfarm_db_size_bytes",
    "garmentfarm_tasks_per_second",
];

/// The collector of one farm: everything is read at scrape time.
#[derive(Debug)]
struct FarmCollector(Arc<Farm>);

fn counter_family(
    enc: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    stages: &[Stage],
    c: &PerStage,
) -> Result<(), std::fmt::Error> {
    let mut m = enc.encode_descriptor(name, help, None, MetricType::Counter)?;
    for s in stages {
        let labels = [("stage", s.as_str())];
        ConstCounter::new(c.get(*s)).encode(m.encode_family(&labels)?)?;
    }
    Ok(())
}

fn gauge(enc: &mut DescriptorEncoder, name: &str, help: &str, v: f64) -> Result<(), std::fmt::Error> {
    let m = enc.encode_descriptor(name, help, None, MetricType::Gauge)?;
    ConstGauge::new(v).encode(m)
}

fn histogram(enc: &mut DescriptorEncoder, name: &str, help: &str, h: &AtomicHistogram) -> Result<(), std::fmt::Error> {
    let mut m = enc.encode_descriptor(name, help, None, MetricType::Histogram)?;
    let (sum, count, buckets) = h.read();
    m.encode_histogram::<NoLabelSet>(sum, count, &buckets, None)
}

impl Collector for FarmCollector {
    fn encode(&self, mut enc: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        let farm = &self.0;
        let s = snapshot(farm, TaskList::None);
        {
            let mut m =
                enc.encode_descriptor("tasks", "Tasks of the run by stage and state", None, MetricType::Gauge)?;
            for c in &s.stages {
                let states = [
                    ("waiting", c.waiting),
                    ("ready", c.ready),
                    ("leased", c.leased),
                    ("done", c.done),
                    ("dead", c.dead),
                    ("skipped", c.skipped),
                ];
                for (state, n) in states {
                    let labels = [("stage", c.stage.as_str()), ("state", state)];
                    ConstGauge::new(n as i64).encode(m.encode_family(&labels)?)?;
                }
            }
        }
        {
            let help = "Ready tasks that failed before (waiting for their retry), by stage";
            let mut m = enc.encode_descriptor("tasks_retrying", help, None, MetricType::Gauge)?;
            for c in &s.stages {
                ConstGauge::new(c.retrying as i64).encode(m.encode_family(&[("stage", c.stage.as_str())])?)?;
            }
        }
        gauge(&mut enc, "garments", "Garments of the run", s.garments as f64)?;
        gauge(&mut enc, "run_complete", "1 once every task is terminal", if s.complete { 1.0 } else { 0.0 })?;
        let stages = &farm.config().stages;
        let m = &farm.metrics;
        counter_family(&mut enc, "leases", "Attempts leased, by stage", stages, &m.leases)?;
        counter_family(&mut enc, "completions", "Attempts accepted, by stage", stages, &m.completions)?;
        counter_family(&mut enc, "retries", "Failed or expired attempts queued again, by stage", stages, &m.retries)?;
        counter_family(&mut enc, "lease_expirations", "Leases lapsed without a heartbeat", stages, &m.expired)?;
        counter_family(&mut enc, "dead_letters", "Tasks that became dead letters", stages, &m.dead_letters)?;
        counter_family(&mut enc, "refused", "Calls of an attempt that no longer holds its lease", stages, &m.refused)?;
        histogram(
            &mut enc,
            "lease_duration_seconds",
            "Lease calls that got a task, until the lease was durable",
            &m.lease_latency,
        )?;
        histogram(
            &mut enc,
            "complete_duration_seconds",
            "Accepted completions, until landed and durable",
            &m.complete_latency,
        )?;
        gauge(&mut enc, "workers_connected", "Workers heard from in the last 60 s", s.workers as f64)?;
        gauge(&mut enc, "db_size_bytes", "Bytes of the task store on disk", dir_size(&farm.paths.store()) as f64)?;
        gauge(&mut enc, "tasks_per_second", "Tasks finished per second over the last minute", s.throughput)?;
        Ok(())
    }
}

/// Bytes of the files below `dir` (0 for a store that is not on disk).
fn dir_size(dir: &Path) -> u64 {
    let Ok(rd) = std::fs::read_dir(dir) else { return 0 };
    rd.filter_map(Result::ok)
        .map(|e| match e.metadata() {
            Ok(m) if m.is_dir() => dir_size(&e.path()),
            Ok(m) => m.len(),
            Err(_) => 0,
        })
        .sum()
}

/// The registry of a farm's metrics (names prefixed `garmentfarm_`).
pub fn registry(farm: Arc<Farm>) -> Registry {
    let mut r = Registry::with_prefix("garmentfarm");
    r.register_collector(Box::new(FarmCollector(farm)));
    r
}

/// The text exposition of `registry` (OpenMetrics text, which Prometheus reads).
pub fn render(registry: &Registry) -> String {
    let mut out = String::new();
    if let Err(e) = prometheus_client::encoding::text::encode(&mut out, registry) {
        warn!(error = %e, "could not encode the metrics");
    }
    out
}

/// Serve `/metrics` on `listen` until `stop` turns true; returns the bound address.
pub async fn serve(
    farm: Arc<Farm>,
    listen: SocketAddr,
    mut stop: tokio::sync::watch::Receiver<bool>,
) -> Result<(SocketAddr, tokio::task::JoinHandle<()>), String> {
    let listener =
        tokio::net::TcpListener::bind(listen).await.map_err(|e| format!("metrics: listen on {listen}: {e}"))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    let registry = Arc::new(registry(farm));
    let app = axum::Router::new().route(
        "/metrics",
        axum::routing::get(move || {
            let registry = registry.clone();
            async move {
                // The scrape walks every task once and sizes the store: off the async threads.
                let body = tokio::task::spawn_blocking(move || render(&registry)).await.unwrap_or_default();
                (
                    [(axum::http::header::CONTENT_TYPE, "application/openmetrics-text; version=1.0.0; charset=utf-8")],
                    body,
                )
            }
        }),
    );
    let server = tokio::spawn(async move {
        let shutdown = async move {
            let _ = stop.wait_for(|s| *s).await;
        };
        if let Err(e) = axum::serve(listener, app).with_graceful_shutdown(shutdown).await {
            warn!(error = %e, "metrics server ended with an error");
        }
    });
    info!(%addr, "metrics listening");
    Ok((addr, server))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_histogram_puts_each_observation_in_its_bucket_and_the_rest_above_the_last() {
        let h = AtomicHistogram::default();
        for ms in [0.2, 3.0, 3.0, 20_000.0] {
            h.observe(Duration::from_secs_f64(ms / 1000.0));
        }
        let (sum, count, buckets) = h.read();
        assert_eq!(count, 4);
        assert!((sum - 20.0062).abs() < 1e-6, "{sum}");
        let per: Vec<u64> = buckets.iter().map(|b| b.1).collect();
        assert_eq!(per, [1, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]);
        assert_eq!(buckets.last().map(|b| b.0), Some(f64::MAX), "+Inf as prometheus-client spells it");
    }

    #[test]
    fn counters_are_per_stage() {
        let c = PerStage::default();
        c.inc(Stage::Scan);
        c.inc(Stage::Scan);
        c.inc(Stage::Render);
        assert_eq!([Stage::Sample, Stage::Drape, Stage::Scan, Stage::Render].map(|s| c.get(s)), [0, 0, 2, 1]);
    }
}
