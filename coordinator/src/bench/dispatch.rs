//! `garmentfarm bench dispatch`: lease + complete round trips per second through the real service (gRPC on
//! loopback, bearer token, durable group commit to sled), with N concurrent clients. It reports; it never
//! asserts a speed.

use crate::cli_farm::{BenchDispatchArgs, EngineArg};
use crate::farm::commit::CommitStats;
use crate::farm::config::RunConfig;
use crate::farm::core::Farm;
use crate::farm::plan::Plan;
use crate::farm::server::{self, ServeOptions};
use crate::farm::status::{snapshot, TaskList};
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
    /// Each client completes and leases in one call (`CompleteAndLease`, what a worker does); false: a
    /// `Complete` then a `Lease` call.
    pub fused: bool,
}

#[derive(Debug, Clone)]
pub struct DispatchReport {
    pub clients: usize,
    pub fused: bool,
    pub pairs: u64,
    pub seconds: f64,
    pub per_second: f64,
    /// Latency of one lease + complete (one `CompleteAndLease` call, or a `Complete` and a `Lease`), in
    /// milliseconds.
    pub p50_ms: f64,
    pub p99_ms: f64,
    /// Separate calls only: each call's own median.
    pub lease_p50_ms: f64,
    pub complete_p50_ms: f64,
    /// CPU time of the whole process (coordinator, clients, sled) per pair, in microseconds: what the
    /// rate would be on idle cores (2 cores / this), whatever else the machine runs.
    pub cpu_us_per_pair: f64,
    /// Group commit: batches, writes per batch, time per batch (the flush).
    pub commit: CommitStats,
    /// Creating the run: storing one record per task (one batch), in seconds.
    pub create_s: f64,
    /// `Status` calls made every second during the dispatch, latency in milliseconds.
    pub status_calls: usize,
    pub status_p50_ms: f64,
    pub status_max_ms: f64,
    /// The process (coordinator and clients): resident set at the end of the dispatch and its peak, in MiB.
    pub rss_mib: f64,
    pub rss_peak_mib: f64,
    /// Reopening the finished run's database (store, records, state), in seconds, and a status snapshot of
    /// the reopened run, in milliseconds.
    pub reopen_s: f64,
    pub reopen_status_ms: f64,
}

impl DispatchReport {
    pub fn text(&self, engine: Engine) -> String {
        let calls = if self.fused {
            "one CompleteAndLease call per pair".to_owned()
        } else {
            format!(
                "Complete + Lease calls (lease p50 {:.2} ms, complete p50 {:.2} ms)",
                self.lease_p50_ms, self.complete_p50_ms
            )
        };
        let c = &self.commit;
        let per_batch = |v: u64| if c.batches == 0 { 0.0 } else { v as f64 / c.batches as f64 };
        format!(
            "dispatch ({engine:?} store, durable group commit): {} clients, {} lease+complete in {:.2} s = {:.0}/s; \
             pair latency p50 {:.2} ms, p99 {:.2} ms; {calls}; {:.0} us of CPU per pair (all threads, \
             clients included)\n\
             group commit: {} batches, {:.1} writes per batch, {:.2} ms per batch (slowest {:.2} ms)\n\
             {} tasks: created in {:.2} s; RSS {:.0} MiB (peak {:.0} MiB); status p50 {:.2} ms, max {:.2} ms \
             ({} calls while dispatching); reopened in {:.2} s, status of the reopened run {:.2} ms",
            self.clients,
            self.pairs,
            self.seconds,
            self.per_second,
            self.p50_ms,
            self.p99_ms,
            self.cpu_us_per_pair,
            c.batches,
            per_batch(c.writes),
            per_batch(c.commit_ns) / 1e6,
            c.max_commit_ns as f64 / 1e6,
            self.pairs,
            self.create_s,
            self.rss_mib,
            self.rss_peak_mib,
            self.status_p50_ms,
            self.status_max_ms,
            self.status_calls,
            self.reopen_s,
            self.reopen_status_ms,
        )
    }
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

fn open_store(engine: Engine, paths: &FarmPaths, mem: &MemStore) -> Result<SharedStore, CommandError> {
    Ok(match engine {
        Engine::Sled => Arc::new(SledStore::open(&paths.store()).map_err(other)?),
        Engine::Memory => Arc::new(mem.clone()),
    })
}

/// CPU time of this process so far (user + system, all threads), in seconds: fields 14 and 15 of
/// /proc/self/stat, in clock ticks of 1/100 s (Linux's USER_HZ on every architecture we run on).
fn cpu_seconds() -> f64 {
    let text = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // The command name (field 2) may hold spaces: count from the closing parenthesis.
    let rest = text.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest.split_whitespace().skip(11).take(2).filter_map(|v| v.parse().ok()).collect();
    f.iter().sum::<f64>() / 100.0
}

/// `VmRSS` and `VmHWM` of this process, in MiB (0 where /proc is not there).
fn rss_mib() -> (f64, f64) {
    let text = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
            .map_or(0.0, |kb| kb / 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

fn dispatch_in(opts: &DispatchOptions, paths: &FarmPaths) -> Result<DispatchReport, CommandError> {
    let mem = MemStore::new();
    let store = open_store(opts.engine, paths, &mem)?;
    let mut cfg = RunConfig::from_value(
        &json!({"templates": [{"builtin": first_builtin()}]}),
        "bench",
        std::path::Path::new("."),
    )?;
    cfg.stages = vec![gf_task::Stage::Drape];
    cfg.lease_ms = 60_000;
    let plan = Plan::synthetic(opts.tasks, cfg.clone(), "bench");
    let created = Instant::now();
    Farm::store_new_plan(&store, paths, &plan)?;
    let create_s = created.elapsed().as_secs_f64();
    let farm = Farm::open_plan(store, paths.clone(), plan)?;
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().map_err(other)?;
    let clients = opts.clients.max(1);
    let fused = opts.fused;
    let r = rt.block_on(async {
        let token = crate::farm::run::random_token();
        let mut o =
            ServeOptions::new("127.0.0.1:0".parse().expect("addr"), TokenSet::new(Some(token.clone())).map_err(other)?);
        o.write_files = false;
        o.sample_threads = 1;
        let coord = server::start(farm.clone(), o).await.map_err(other)?;
        let url = format!("http://{}", coord.addr);
        let copts = ClientOptions { url: url.clone(), token: Some(token.clone()), tls_ca: None, tls_domain: None };
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let status = tokio::spawn(status_loop(copts.clone(), stop_rx));
        let start = Instant::now();
        let cpu0 = cpu_seconds();
        let mut handles = Vec::new();
        for c in 0..clients {
            let copts = copts.clone();
            handles.push(tokio::spawn(async move { client_loop(c, copts, fused).await }));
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
        let cpu_us_per_pair = (cpu_seconds() - cpu0) * 1e6 / (pair.len().max(1) as f64);
        let _ = stop_tx.send(true);
        let mut status = status.await.map_err(other)??;
        let (rss, peak) = rss_mib();
        let commit = farm.commit_stats();
        coord.stop().await;
        for v in [&mut pair, &mut lease, &mut complete, &mut status] {
            v.sort_by(f64::total_cmp);
        }
        Ok::<_, CommandError>(DispatchReport {
            clients,
            fused,
            pairs: pair.len() as u64,
            seconds,
            per_second: pair.len() as f64 / seconds.max(1e-9),
            p50_ms: percentile(&pair, 0.5),
            p99_ms: percentile(&pair, 0.99),
            lease_p50_ms: percentile(&lease, 0.5),
            complete_p50_ms: percentile(&complete, 0.5),
            cpu_us_per_pair,
            commit,
            create_s,
            status_calls: status.len(),
            status_p50_ms: percentile(&status, 0.5),
            status_max_ms: status.last().copied().unwrap_or(0.0),
            rss_mib: rss,
            rss_peak_mib: peak,
            reopen_s: 0.0,
            reopen_status_ms: 0.0,
        })
    });
    rt.shutdown_timeout(Duration::from_secs(5));
    farm.close();
    let mut r = r?;
    // Reopen the finished run as a restarted coordinator would: every task must be done, exactly once.
    drop(farm);
    let t0 = Instant::now();
    let store = open_store(opts.engine, paths, &mem)?;
    let farm = Farm::open_plan(store, paths.clone(), Plan::synthetic(opts.tasks, cfg, "bench"))?;
    let reopen_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let s = snapshot(&farm, TaskList::Problems);
    let reopen_status_ms = t1.elapsed().as_secs_f64() * 1e3;
    farm.close();
    let done: u64 = s.stages.iter().map(|c| c.done).sum();
    let attempts = farm.with_state(|st| st.tasks.iter().filter(|t| t.rec.attempts != 1).count());
    if done != opts.tasks || attempts != 0 {
        return Err(other(format!(
            "the reopened run has {done} of {} tasks done and {attempts} leased more than once",
            opts.tasks
        )));
    }
    r.reopen_s = reopen_s;
    r.reopen_status_ms = reopen_status_ms;
    Ok(r)
}

fn first_builtin() -> String {
    crate::templates::BUILTIN_TEMPLATES.first().map(|(f, _)| f.trim_end_matches(".json").to_owned()).unwrap_or_default()
}

type Latencies = (Vec<f64>, Vec<f64>, Vec<f64>);

/// One Status call (counts only, as `garmentfarm status` asks) every second until stopped; the latencies.
async fn status_loop(
    opts: ClientOptions,
    mut stop: tokio::sync::watch::Receiver<bool>,
) -> Result<Vec<f64>, CommandError> {
    let mut client = gf_worker::connect(&opts).map_err(other)?;
    let mut out = Vec::new();
    loop {
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_secs(1)) => {}
            _ = stop.wait_for(|s| *s) => return Ok(out),
        }
        let t0 = Instant::now();
        client.status(pb::StatusRequest { tasks: false }).await.map_err(other)?;
        out.push(t0.elapsed().as_secs_f64() * 1e3);
    }
}

async fn client_loop(c: usize, opts: ClientOptions, fused: bool) -> Result<Latencies, CommandError> {
    let mut client = gf_worker::connect(&opts).map_err(other)?;
    let worker = format!("bench-{c}");
    let lease_req = || pb::LeaseRequest { worker_id: worker.clone(), stages: vec!["drape".into()], wait_ms: 200 };
    let complete_req = |task| pb::CompleteRequest {
        task,
        worker_id: worker.clone(),
        artifacts: Vec::new(),
        stats_json: String::new(),
    };
    let (mut pair, mut lease, mut complete) = (Vec::new(), Vec::new(), Vec::new());
    let mut held: Option<pb::Task> = None;
    loop {
        let t0 = Instant::now();
        let Some(task) = held.take() else {
            let r = client.lease(lease_req()).await.map_err(other)?.into_inner();
            if r.task.is_none() && r.run_complete {
                return Ok((pair, lease, complete));
            }
            held = r.task;
            if !fused {
                lease.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            continue;
        };
        if fused {
            // The worker's own cycle: deliver this task and take the next in one call.
            let r = client
                .complete_and_lease(pb::CompleteAndLeaseRequest {
                    complete: Some(complete_req(task.task)),
                    lease: Some(pb::LeaseRequest { wait_ms: 0, ..lease_req() }),
                })
                .await
                .map_err(other)?
                .into_inner();
            pair.push(t0.elapsed().as_secs_f64() * 1e3);
            held = r.lease.and_then(|l| l.task);
        } else {
            client.complete(complete_req(task.task)).await.map_err(other)?;
            let t1 = Instant::now();
            complete.push((t1 - t0).as_secs_f64() * 1e3);
            let r = client.lease(lease_req()).await.map_err(other)?.into_inner();
            lease.push(t1.elapsed().as_secs_f64() * 1e3);
            pair.push(t0.elapsed().as_secs_f64() * 1e3);
            if r.task.is_none() && r.run_complete {
                return Ok((pair, lease, complete));
            }
            held = r.task;
        }
    }
}

/// `garmentfarm bench dispatch`: run [`dispatch`] and print its figures.
pub fn run(args: &BenchDispatchArgs) -> Result<(), CommandError> {
    let engine = match args.engine {
        EngineArg::Sled => Engine::Sled,
        EngineArg::Memory => Engine::Memory,
    };
    let opts = DispatchOptions { clients: args.clients, tasks: args.tasks, engine, fused: !args.separate_calls };
    println!("{}", dispatch(&opts)?.text(engine));
    Ok(())
}
