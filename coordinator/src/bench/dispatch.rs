//! `garmentfarm bench dispatch`: lease + complete round trips per second through the real service (gRPC on
//! loopback, bearer token, durable group commit to sled), with N concurrent clients. It reports; it never
//! asserts a speed.

use crate::cli_farm::{BenchDispatchArgs, EngineArg};
use crate::farm::config::RunConfig;
use crate::farm::core::Farm;
use crate::farm::plan::Plan;
use crate::farm::server::{self, ServeOptions};
use crate::farm::store::{Engine, SharedStore};
use crate::farm::store_mem::MemStore;
use crate::farm::store_sled::SledStore;
use crate::farm::FarmPaths;
use crate::CommandError;
use gf_proto::auth::TokenSet;
use gf_proto::pb;
use gf_worker::ClientOptions;
use serde_json::json;
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct DispatchOptions {
    pub clients: usize,
    pub tasks: u64,
    pub engine: Engine,
}

#[derive(Debug, Clone)]
pub struct DispatchReport {
    pub clients: usize,
    pub pairs: u64,
    pub seconds: f64,
    pub per_second: f64,
    /// Latency of one lease + complete, in milliseconds.
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub lease_p50_ms: f64,
    pub complete_p50_ms: f64,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn other(e: impl std::fmt::Display) -> CommandError {
    CommandError::Other(anyhow::anyhow!("{e}"))
}

/// Run the dispatch benchmark in a scratch folder (removed afterwards).
pub fn dispatch(opts: &DispatchOptions) -> Result<DispatchReport, CommandError> {
    let dir =
        std::env::temp_dir().join(format!("gf-bench-{}-{}", std::process::id(), crate::farm::run::random_token()));
    let paths = FarmPaths::new(&dir.join("dataset"), Some(&dir.join("db")));
    std::fs::create_dir_all(&paths.db).map_err(|e| CommandError::io(&paths.db, e))?;
    let r = dispatch_in(opts, &paths);
    let _ = std::fs::remove_dir_all(&dir);
    r
}

fn dispatch_in(opts: &DispatchOptions, paths: &FarmPaths) -> Result<DispatchReport, CommandError> {
    let store: SharedStore = match opts.engine {
        Engine::Sled => Arc::new(SledStore::open(&paths.store()).map_err(other)?),
        Engine::Memory => Arc::new(MemStore::new()),
    };
    let mut cfg = RunConfig::from_value(
        &json!({"templates": [{"builtin": first_builtin()}]}),
        "bench",
        std::path::Path::new("."),
    )?;
    cfg.stages = vec![gf_task::Stage::Drape];
    cfg.lease_ms = 60_000;
    let plan = Plan::synthetic(opts.tasks, cfg, "bench");
    Farm::store_new_plan(&store, paths, &plan)?;
    let farm = Farm::open_plan(store, paths.clone(), plan)?;
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().map_err(other)?;
    let r = rt.block_on(async {
        let token = crate::farm::run::random_token();
        let mut o =
            ServeOptions::new("127.0.0.1:0".parse().expect("addr"), TokenSet::new(Some(token.clone())).map_err(other)?);
        o.write_files = false;
        o.sample_threads = 1;
        let coord = server::start(farm.clone(), o).await.map_err(other)?;
        let url = format!("http://{}", coord.addr);
        let start = Instant::now();
        let mut handles = Vec::new();
        for c in 0..opts.clients.max(1) {
            let copts = ClientOptions { url: url.clone(), token: Some(token.clone()), tls_ca: None, tls_domain: None };
            handles.push(tokio::spawn(async move { client_loop(c, copts).await }));
        }
        let mut pair = Vec::new();
        let mut lease = Vec::new();
        let mut complete = Vec::new();
        for h in handles {
            let (p, l, c) = h.await.map_err(other)??;
            pair.extend(p);
            lease.extend(l);
            complete.extend(c);
        }
        let seconds = start.elapsed().as_secs_f64();
        coord.stop().await;
        for v in [&mut pair, &mut lease, &mut complete] {
            v.sort_by(f64::total_cmp);
        }
        Ok::<_, CommandError>(DispatchReport {
            clients: opts.clients.max(1),
            pairs: pair.len() as u64,
            seconds,
            per_second: pair.len() as f64 / seconds.max(1e-9),
            p50_ms: percentile(&pair, 0.5),
            p99_ms: percentile(&pair, 0.99),
            lease_p50_ms: percentile(&lease, 0.5),
            complete_p50_ms: percentile(&complete, 0.5),
        })
    });
    rt.shutdown_timeout(Duration::from_secs(5));
    r
}

fn first_builtin() -> String {
    crate::templates::BUILTIN_TEMPLATES.first().map(|(f, _)| f.trim_end_matches(".json").to_owned()).unwrap_or_default()
}

type Latencies = (Vec<f64>, Vec<f64>, Vec<f64>);

async fn client_loop(c: usize, opts: ClientOptions) -> Result<Latencies, CommandError> {
    let mut client = gf_worker::connect(&opts).map_err(other)?;
    let worker = format!("bench-{c}");
    let (mut pair, mut lease, mut complete) = (Vec::new(), Vec::new(), Vec::new());
    loop {
        let t0 = Instant::now();
        let r = client
            .lease(pb::LeaseRequest { worker_id: worker.clone(), stages: vec!["drape".into()], wait_ms: 200 })
            .await
            .map_err(other)?
            .into_inner();
        let t1 = Instant::now();
        let Some(task) = r.task else {
            if r.run_complete {
                return Ok((pair, lease, complete));
            }
            continue;
        };
        client
            .complete(pb::CompleteRequest {
                task: task.task,
                worker_id: worker.clone(),
                artifacts: Vec::new(),
                stats_json: String::new(),
            })
            .await
            .map_err(other)?;
        let t2 = Instant::now();
        lease.push((t1 - t0).as_secs_f64() * 1e3);
        complete.push((t2 - t1).as_secs_f64() * 1e3);
        pair.push((t2 - t0).as_secs_f64() * 1e3);
    }
}

/// `garmentfarm bench dispatch`: run [`dispatch`] and print its figures.
pub fn run(args: &BenchDispatchArgs) -> Result<(), CommandError> {
    let engine = match args.engine {
        EngineArg::Sled => Engine::Sled,
        EngineArg::Memory => Engine::Memory,
    };
    let r = dispatch(&DispatchOptions { clients: args.clients, tasks: args.tasks, engine })?;
    println!(
        "dispatch ({:?} store, durable group commit): {} clients, {} lease+complete in {:.2} s = {:.0}/s; \
         pair latency p50 {:.2} ms, p99 {:.2} ms (lease p50 {:.2} ms, complete p50 {:.2} ms)",
        engine, r.clients, r.pairs, r.seconds, r.per_second, r.p50_ms, r.p99_ms, r.lease_p50_ms, r.complete_p50_ms
    );
    Ok(())
}
