//! The worker loop: `jobs` slots, each leasing, running, heartbeating, uploading and completing tasks.

use crate::client::{connect, ClientOptions, FarmClient};
use crate::registry::Registry;
use crate::transfer;
use gf_proto::pb;
use gf_task::{ArtifactName, AttemptRef, FailureClass, LeasedTask, Stage, StageFailure, StageOutput, TaskInput};
use rand::Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::watch;
use tonic::Code;
use tracing::{debug, info, info_span, warn, Instrument};

/// What to do with running tasks when asked to stop (SIGTERM, Slurm's `--signal`, Kubernetes' pod stop).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TermMode {
    /// Give running leases back at once (`Fail` with class abandoned) and exit.
    #[default]
    Abandon,
    /// Finish and deliver running tasks, lease no new ones, then exit.
    Finish,
}

#[derive(Debug, Clone)]
pub struct WorkerOptions {
    pub client: ClientOptions,
    /// Worker id sent with every call (`[A-Za-z0-9._-]`).
    pub worker_id: String,
    /// Concurrent tasks.
    pub jobs: usize,
    /// Scratch space for inputs and outputs of running tasks (emptied per task).
    pub scratch: PathBuf,
    /// Stages to lease (default: every stage with an executor).
    pub stages: Option<Vec<Stage>>,
    /// Exit once the coordinator says every task of the run is finished.
    pub exit_when_done: bool,
    pub on_term: TermMode,
    /// Give up when the coordinator has been unreachable this long without a break.
    pub give_up_after: Duration,
    /// Long-poll wait per Lease call.
    pub poll_wait: Duration,
    /// Threads of the worker's own pool, shared by its slots, that the executors' parallel parts run on
    /// (none: one per core).
    pub threads: Option<usize>,
}

impl WorkerOptions {
    pub fn new(client: ClientOptions) -> Self {
        Self {
            client,
            worker_id: default_worker_id(),
            jobs: 1,
            scratch: std::env::temp_dir().join(format!("garmentfarm-worker-{}", std::process::id())),
            stages: None,
            exit_when_done: true,
            on_term: TermMode::Abandon,
            give_up_after: Duration::from_secs(600),
            poll_wait: Duration::from_secs(10),
            threads: None,
        }
    }
}

/// `<host>-<pid>`, reduced to the allowed characters.
pub fn default_worker_id() -> String {
    let host = std::env::var("HOSTNAME")
        .ok()
        .or_else(|| std::fs::read_to_string("/etc/hostname").ok())
        .unwrap_or_else(|| "worker".into());
    let host: String =
        host.trim().chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '-' }).collect();
    let host = host.trim_start_matches(['-', '.']).chars().take(100).collect::<String>();
    format!("{}-{}", if host.is_empty() { "worker" } else { &host }, std::process::id())
}

#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    #[error("{0}")]
    Config(String),
    #[error("coordinator refused the worker: {0}")]
    Refused(String),
    #[error("coordinator unreachable for {0:?}: {1}")]
    Unreachable(Duration, String),
    #[error("{0}")]
    Io(String),
}

/// Counts of what the worker did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct WorkerReport {
    pub completed: u64,
    pub failed: u64,
    /// Leases lost (stale attempt) or given back.
    pub dropped: u64,
}

/// A stop request shared by the slots: `stop()` once (e.g. on SIGTERM).
#[derive(Debug, Clone)]
pub struct Shutdown {
    tx: Arc<watch::Sender<bool>>,
}

impl Default for Shutdown {
    fn default() -> Self {
        Self { tx: Arc::new(watch::channel(false).0) }
    }
}

impl Shutdown {
    pub fn stop(&self) {
        self.tx.send_replace(true);
    }

    pub fn is_stopped(&self) -> bool {
        *self.tx.borrow()
    }

    async fn stopped(&self) {
        let mut rx = self.tx.subscribe();
        let _ = rx.wait_for(|s| *s).await;
    }
}

/// Whether a status means "try again later" (the coordinator is restarting, the network hiccuped).
fn is_transient(s: &tonic::Status) -> bool {
    matches!(
        s.code(),
        Code::Unavailable | Code::Unknown | Code::DeadlineExceeded | Code::Cancelled | Code::Aborted | Code::Internal
    )
}

/// Jittered exponential backoff: 100 ms doubling to 5 s, times a factor in [0.5, 1).
fn backoff(n: u32) -> Duration {
    let base = (100u64 << n.min(6)).min(5_000) as f64;
    Duration::from_millis((base * rand::thread_rng().gen_range(0.5..1.0)) as u64)
}

struct Ctx {
    opts: WorkerOptions,
    registry: Registry,
    stages: Vec<Stage>,
    shutdown: Shutdown,
    done: AtomicBool,
    completed: AtomicU64,
    failed: AtomicU64,
    dropped: AtomicU64,
    /// The executors run inside it (`WorkerOptions::threads`).
    pool: Arc<rayon::ThreadPool>,
}

/// Run the worker until the run is complete (with `exit_when_done`), `shutdown` is stopped, or the
/// coordinator refuses it or stays unreachable.
pub async fn run_worker(
    opts: WorkerOptions,
    registry: Registry,
    shutdown: Shutdown,
) -> Result<WorkerReport, WorkerError> {
    gf_task::check_component(&opts.worker_id).map_err(|e| WorkerError::Config(format!("worker id: {e}")))?;
    let stages = match &opts.stages {
        Some(s) => {
            if let Some(missing) = s.iter().find(|st| registry.get(**st).is_none()) {
                return Err(WorkerError::Config(format!("stage {missing} has no executor in this build")));
            }
            s.clone()
        }
        None => registry.stages(),
    };
    if stages.is_empty() {
        return Err(WorkerError::Config(
            "this build has no executor for any leased stage (drape, scan, render)".into(),
        ));
    }
    let client = connect(&opts.client).map_err(WorkerError::Config)?;
    std::fs::create_dir_all(&opts.scratch).map_err(|e| WorkerError::Io(format!("{}: {e}", opts.scratch.display())))?;
    let jobs = opts.jobs.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .thread_name(|i| format!("gf-worker-{i}"))
        .build()
        .map_err(|e| WorkerError::Config(format!("thread pool: {e}")))?;
    let ctx = Arc::new(Ctx {
        pool: Arc::new(pool),
        opts,
        registry,
        stages,
        shutdown,
        done: AtomicBool::new(false),
        completed: AtomicU64::new(0),
        failed: AtomicU64::new(0),
        dropped: AtomicU64::new(0),
    });
    info!(worker = %ctx.opts.worker_id, jobs, stages = ?ctx.stages, coordinator = %ctx.opts.client.url, "worker started");
    let mut slots = tokio::task::JoinSet::new();
    for slot in 0..jobs {
        let ctx = ctx.clone();
        let client = client.clone();
        slots.spawn(async move { slot_loop(ctx, client, slot).await });
    }
    let mut first_err = None;
    while let Some(r) = slots.join_next().await {
        match r {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                // One slot's fatal error stops the others too.
                ctx.shutdown.stop();
                first_err.get_or_insert(e);
            }
            Err(e) => {
                ctx.shutdown.stop();
                first_err.get_or_insert(WorkerError::Io(format!("worker slot: {e}")));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&ctx.opts.scratch);
    let report = WorkerReport {
        completed: ctx.completed.load(Ordering::Relaxed),
        failed: ctx.failed.load(Ordering::Relaxed),
        dropped: ctx.dropped.load(Ordering::Relaxed),
    };
    info!(worker = %ctx.opts.worker_id, completed = report.completed, failed = report.failed, dropped = report.dropped, "worker stopped");
    match first_err {
        Some(e) => Err(e),
        None => Ok(report),
    }
}

fn lease_request(ctx: &Ctx, wait: Duration) -> pb::LeaseRequest {
    pb::LeaseRequest {
        worker_id: ctx.opts.worker_id.clone(),
        stages: ctx.stages.iter().map(|s| s.as_str().to_owned()).collect(),
        wait_ms: wait.as_millis().min(u32::MAX as u128) as u32,
    }
}

async fn slot_loop(ctx: Arc<Ctx>, mut client: FarmClient, slot: usize) -> Result<(), WorkerError> {
    let mut failures = 0u32;
    let mut unreachable_since: Option<Instant> = None;
    // The task the last completion leased along with it (`CompleteAndLease`).
    let mut next: Option<LeasedTask> = None;
    loop {
        if let Some(task) = next.take() {
            if ctx.shutdown.is_stopped() {
                // Leased as the stop came: give it back at once, whatever the stop mode (no new work).
                ctx.dropped.fetch_add(1, Ordering::Relaxed);
                let gone = StageFailure { class: FailureClass::Abandoned, message: "worker shutting down".into() };
                if let Err(s) = send_fail(&ctx, &client, &task.at, gone).await {
                    warn!(task = %task.at.task, code = ?s.code(), error = %s.message(), "could not give a lease back");
                }
                return Ok(());
            }
            next = run_task(&ctx, &mut client, task, slot).await;
            continue;
        }
        if ctx.shutdown.is_stopped() || ctx.done.load(Ordering::Relaxed) {
            return Ok(());
        }
        let req = lease_request(&ctx, ctx.opts.poll_wait);
        let mut call = tonic::Request::new(req);
        call.set_timeout(ctx.opts.poll_wait + Duration::from_secs(15));
        let resp = tokio::select! {
            r = client.lease(call) => r,
            _ = ctx.shutdown.stopped() => return Ok(()),
        };
        match resp {
            Ok(r) => {
                failures = 0;
                unreachable_since = None;
                let r = r.into_inner();
                match r.task {
                    Some(t) => match LeasedTask::try_from(t) {
                        Ok(task) => next = run_task(&ctx, &mut client, task, slot).await,
                        Err(e) => warn!(error = %e, "coordinator sent an invalid task; ignored"),
                    },
                    None if r.run_complete && ctx.opts.exit_when_done => {
                        info!("the run is complete");
                        ctx.done.store(true, Ordering::Relaxed);
                        return Ok(());
                    }
                    None => {}
                }
            }
            Err(s) if is_transient(&s) => {
                let since = *unreachable_since.get_or_insert_with(Instant::now);
                if since.elapsed() > ctx.opts.give_up_after {
                    return Err(WorkerError::Unreachable(ctx.opts.give_up_after, s.message().to_owned()));
                }
                let d = backoff(failures);
                failures += 1;
                warn!(code = ?s.code(), error = %s.message(), retry_in_ms = d.as_millis() as u64, "lease failed; retrying");
                tokio::select! {
                    _ = tokio::time::sleep(d) => {},
                    _ = ctx.shutdown.stopped() => return Ok(()),
                }
            }
            Err(s) => return Err(WorkerError::Refused(format!("{:?}: {}", s.code(), s.message()))),
        }
    }
}

/// Retry a call on transient errors (bounded by `give_up_after`); other errors are returned.
async fn with_retry<T, F, Fut>(ctx: &Ctx, what: &str, mut f: F) -> Result<T, tonic::Status>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Result<T, tonic::Status>>,
{
    let start = Instant::now();
    let mut n = 0;
    loop {
        match f().await {
            Ok(v) => return Ok(v),
            Err(s) if is_transient(&s) && start.elapsed() < ctx.opts.give_up_after => {
                let d = backoff(n);
                n += 1;
                warn!(call = what, code = ?s.code(), error = %s.message(), retry_in_ms = d.as_millis() as u64, "call failed; retrying");
                tokio::time::sleep(d).await;
            }
            Err(s) => return Err(s),
        }
    }
}

enum Outcome {
    Ran(Result<StageOutput, StageFailure>),
    Lost,
    Abandon,
}

/// Run one leased task to its end; returns the task leased with its completion, if any.
async fn run_task(ctx: &Arc<Ctx>, client: &mut FarmClient, task: LeasedTask, slot: usize) -> Option<LeasedTask> {
    let at = task.at.clone();
    let span = info_span!("task", task = %at.task, stage = %at.task.stage, attempt = at.attempt.0, worker = %ctx.opts.worker_id, slot);
    async {
        debug!("leased");
        let dir = ctx.opts.scratch.join(format!("{}-{}-{}", at.task.garment, at.task.stage, at.attempt));
        let _ = std::fs::remove_dir_all(&dir);
        let result = run_task_in(ctx, client, &task, &dir).await;
        let _ = std::fs::remove_dir_all(&dir);
        match result {
            Ok(next) => next,
            Err(s) if s.code() == Code::FailedPrecondition => {
                ctx.dropped.fetch_add(1, Ordering::Relaxed);
                warn!(error = %s.message(), "lease lost: attempt rejected as stale");
                None
            }
            Err(s) => {
                ctx.failed.fetch_add(1, Ordering::Relaxed);
                warn!(code = ?s.code(), error = %s.message(), "task could not be delivered");
                None
            }
        }
    }
    .instrument(span)
    .await
}

async fn run_task_in(
    ctx: &Arc<Ctx>,
    client: &mut FarmClient,
    task: &LeasedTask,
    dir: &Path,
) -> Result<Option<LeasedTask>, tonic::Status> {
    let at = &task.at;
    let io = |e: std::io::Error| tonic::Status::internal(format!("{}: {e}", dir.display()));
    let (in_dir, out_dir) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&in_dir).map_err(io)?;
    std::fs::create_dir_all(&out_dir).map_err(io)?;
    let mut inputs = BTreeMap::new();
    for input in &task.inputs {
        let dest = in_dir.join(input.name.as_str());
        with_retry(ctx, "fetch", || {
            let mut c = client.clone();
            let dest = dest.clone();
            async move { transfer::fetch(&mut c, at, input, &dest).await }
        })
        .await?;
        inputs.insert(input.name.to_string(), dest);
    }
    let executor = ctx
        .registry
        .get(at.task.stage)
        .cloned()
        .ok_or_else(|| tonic::Status::internal(format!("no executor for stage {}", at.task.stage)))?;
    let input = TaskInput {
        stage: at.task.stage,
        garment: at.task.garment.clone(),
        seed: task.seed,
        config: task.config.clone(),
        inputs,
    };
    let lost = Arc::new(AtomicBool::new(false));
    let heartbeat = tokio::spawn(heartbeat_loop(ctx.clone(), client.clone(), at.clone(), task.lease_ms, lost.clone()));
    let started = Instant::now();
    let exec_dir = out_dir.clone();
    let pool = ctx.pool.clone();
    let mut job = tokio::task::spawn_blocking(move || {
        let progress = || {};
        pool.install(|| executor.execute(&input, &exec_dir, &progress))
    });
    let outcome = loop {
        tokio::select! {
            r = &mut job => break match r {
                Ok(r) => Outcome::Ran(r),
                Err(e) => Outcome::Ran(Err(StageFailure::retryable(format!("executor panicked: {e}")))),
            },
            _ = tokio::time::sleep(Duration::from_millis(200)) => {
                if lost.load(Ordering::Relaxed) {
                    break Outcome::Lost;
                }
            }
            _ = ctx.shutdown.stopped(), if ctx.opts.on_term == TermMode::Abandon => break Outcome::Abandon,
        }
    };
    let seconds = started.elapsed().as_secs_f64();
    let result = match outcome {
        Outcome::Lost => Err(tonic::Status::failed_precondition("lease lost while running (heartbeat rejected)")),
        Outcome::Abandon => {
            info!("giving the lease back (shutting down)");
            ctx.dropped.fetch_add(1, Ordering::Relaxed);
            send_fail(
                ctx,
                client,
                at,
                StageFailure { class: FailureClass::Abandoned, message: "worker shutting down".into() },
            )
            .await
            .map(|_| None)
        }
        Outcome::Ran(Err(f)) => {
            warn!(class = f.class.as_str(), error = %f.message, "stage failed");
            ctx.failed.fetch_add(1, Ordering::Relaxed);
            send_fail(ctx, client, at, f).await.map(|_| None)
        }
        Outcome::Ran(Ok(out)) => deliver(ctx, client, at, &out_dir, out, seconds).await,
    };
    heartbeat.abort();
    result
}

async fn send_fail(ctx: &Ctx, client: &FarmClient, at: &AttemptRef, f: StageFailure) -> Result<bool, tonic::Status> {
    let req = pb::FailRequest {
        task: Some(at.into()),
        worker_id: ctx.opts.worker_id.clone(),
        class: pb::FailureClass::from(f.class) as i32,
        message: f.message,
    };
    let r = with_retry(ctx, "fail", || {
        let mut c = client.clone();
        let req = req.clone();
        async move { c.fail(req).await }
    })
    .await?;
    Ok(r.into_inner().dead)
}

async fn deliver(
    ctx: &Ctx,
    client: &FarmClient,
    at: &AttemptRef,
    out_dir: &Path,
    mut out: StageOutput,
    seconds: f64,
) -> Result<Option<LeasedTask>, tonic::Status> {
    let mut manifest = Vec::new();
    for f in &out.files {
        let name = match ArtifactName::for_stage(f.as_str(), at.task.stage, &at.task.garment) {
            Ok(n) => n,
            Err(e) => {
                // A bug of the stage code, not of this attempt's luck: report it as permanent.
                let msg = format!("executor wrote a file the farm does not accept: {e}");
                send_fail(ctx, client, at, StageFailure::permanent(msg.clone())).await?;
                return Err(tonic::Status::internal(msg));
            }
        };
        let path = out_dir.join(name.as_str());
        let entry = with_retry(ctx, "upload", || {
            let mut c = client.clone();
            let (name, path) = (name.clone(), path.clone());
            async move { transfer::upload(&mut c, at, &name, &path).await }
        })
        .await?;
        manifest.push(entry);
    }
    out.stats.timings.entry(at.task.stage.time_key().to_owned()).or_insert(seconds);
    let req = pb::CompleteRequest {
        task: Some(at.into()),
        worker_id: ctx.opts.worker_id.clone(),
        artifacts: manifest.iter().map(Into::into).collect(),
        stats_json: out.stats.to_json(),
    };
    let complete_only = |req: pb::CompleteRequest| async move {
        let r = with_retry(ctx, "complete", || {
            let mut c = client.clone();
            let req = req.clone();
            async move { c.complete(req).await }
        })
        .await?;
        ctx.completed.fetch_add(1, Ordering::Relaxed);
        debug!(duplicate = r.into_inner().duplicate, seconds, "completion acknowledged");
        Ok(None)
    };
    if ctx.shutdown.is_stopped() {
        // Stopping: deliver, lease nothing more.
        return complete_only(req).await;
    }
    // Deliver and take the next task in one call. No long poll: the answer also acknowledges the
    // completion, so when nothing is ready the slot's own Lease call does the waiting.
    let fused =
        pb::CompleteAndLeaseRequest { complete: Some(req.clone()), lease: Some(lease_request(ctx, Duration::ZERO)) };
    let r = match with_retry(ctx, "complete", || {
        let mut c = client.clone();
        let req = fused.clone();
        async move { c.complete_and_lease(req).await }
    })
    .await
    {
        Ok(r) => r.into_inner(),
        // A coordinator older than the call: deliver the plain way.
        Err(s) if s.code() == Code::Unimplemented => return complete_only(req).await,
        Err(s) => return Err(s),
    };
    let duplicate = r.complete.is_some_and(|c| c.duplicate);
    ctx.completed.fetch_add(1, Ordering::Relaxed);
    debug!(duplicate, seconds, "completion acknowledged");
    let lease = r.lease.unwrap_or_default();
    if lease.task.is_none() && lease.run_complete && ctx.opts.exit_when_done {
        info!("the run is complete");
        ctx.done.store(true, Ordering::Relaxed);
    }
    Ok(match lease.task.map(LeasedTask::try_from) {
        Some(Ok(task)) => Some(task),
        Some(Err(e)) => {
            warn!(error = %e, "coordinator sent an invalid task; ignored");
            None
        }
        None => None,
    })
}

async fn heartbeat_loop(ctx: Arc<Ctx>, mut client: FarmClient, at: AttemptRef, lease_ms: u32, lost: Arc<AtomicBool>) {
    // Three beats per lease period: one lost beat (a coordinator restart, a slow network) costs nothing.
    let every = Duration::from_millis((lease_ms / 3).max(50) as u64);
    loop {
        tokio::time::sleep(every).await;
        let mut req = tonic::Request::new(pb::HeartbeatRequest {
            task: Some((&at).into()),
            worker_id: ctx.opts.worker_id.clone(),
        });
        let limit = every.max(Duration::from_secs(1));
        req.set_timeout(limit);
        // `set_timeout` only tells the server; on a link that drops every packet the call would hang until
        // TCP gives up, and no beat would go out meanwhile. The client's own deadline keeps the beats going.
        let r = match tokio::time::timeout(limit, client.heartbeat(req)).await {
            Ok(r) => r,
            Err(_) => Err(tonic::Status::deadline_exceeded("no heartbeat answer in time")),
        };
        match r {
            Ok(_) => {}
            Err(s) if s.code() == Code::FailedPrecondition || s.code() == Code::NotFound => {
                warn!(error = %s.message(), "heartbeat rejected: the lease is lost");
                lost.store(true, Ordering::Relaxed);
                return;
            }
            Err(s) => warn!(code = ?s.code(), error = %s.message(), "heartbeat failed; will retry"),
        }
    }
}
