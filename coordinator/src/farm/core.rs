//! `Farm`: the state machine (state.rs) behind one lock, the group committer, and the dataset folder. Every
//! call that changes state returns only after the change is durable; every answer waits for the changes it
//! could have observed.

use super::artifacts;
use super::commit::Committer;
use super::config::RunConfig;
use super::metrics::FarmMetrics;
use super::plan::Plan;
use super::record::{RunMeta, TaskRecord, TaskState, META_KEY, TASK_PREFIX};
use super::state::{Begin, Policy, State, Task, COORDINATOR_WORKER};
use super::store::{SharedStore, Write};
use super::FarmError;
use super::FarmPaths;
use gf_proto::Error;
use gf_task::{
    stage_seed, ArtifactEntry, ArtifactName, Attempt, AttemptRef, Completion, FailReport, LeaseRequest, LeasedTask,
    RequeueRequest, RequeueSelect, Stage, TaskId,
};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Task records per batch when a run is created.
pub const CREATE_BATCH: usize = 1_000;

/// What a requeue put back in the queue.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RequeueOutcome {
    /// Garments whose task runs again, in garment order.
    pub garments: Vec<String>,
    /// Tasks of later stages that run again after them.
    pub downstream: usize,
}

/// A run of the farm: its plan, its state, its store.
#[derive(Debug)]
pub struct Farm {
    state: Mutex<State>,
    commit: Committer,
    /// Woken when tasks become ready (long-polling leases wait on it) or the run completes.
    pub wakeup: tokio::sync::Notify,
    pub plan: Plan,
    pub paths: FarmPaths,
    /// The final (frozen) `dataset_properties.json` has been written.
    frozen_written: AtomicBool,
    /// Counters and latencies for `--metrics-listen` (atomics only).
    pub metrics: FarmMetrics,
}

fn storage(e: super::store::StoreError) -> Error {
    Error::Storage(e.0)
}

impl Farm {
    /// Open the run stored in `store`, or create it from `config`. On resume the config, when given, must be
    /// the one the run was created with.
    pub fn open(store: SharedStore, paths: FarmPaths, config: Option<RunConfig>) -> Result<Arc<Farm>, FarmError> {
        let other = |e: super::store::StoreError| FarmError::other(format!("{}: {e}", paths.db.display()));
        let stored = store.get(META_KEY).map_err(other)?;
        // The outputs live in the dataset folder: a folder removed under its database must not be reported
        // complete with nothing in it (checked once the tasks are read, below).
        let folder_gone = stored.is_some() && !paths.dataset.is_dir();
        let meta = match stored {
            Some(bytes) => {
                let meta: RunMeta = serde_json::from_slice(&bytes)
                    .map_err(|e| FarmError::other(format!("{}: bad meta record: {e}", paths.db.display())))?;
                if let Some(c) = &config {
                    if c.fingerprint() != meta.config.fingerprint() {
                        return Err(FarmError::input(format!(
                            "{}: this run was started with another dataset config; give the same config to resume \
                             it, or another output folder",
                            paths.dataset.display()
                        )));
                    }
                }
                // A database belongs to the dataset folder it was made for: another run's database next to
                // this folder would hand out another run's garments.
                let here = paths.dataset.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                if meta.folder != here {
                    return Err(FarmError::input(format!(
                        "{}: this database belongs to the run of dataset `{}`, not to `{}` ({}); give that \
                         run's own database (--db), or move the folder back to its name",
                        paths.db.display(),
                        meta.folder,
                        here,
                        paths.dataset.display()
                    )));
                }
                meta
            }
            None => {
                let config = config.ok_or_else(|| {
                    FarmError::input(format!("{}: no run here (start one with a config)", paths.db.display()))
                })?;
                Self::create(&store, &paths, config)?
            }
        };
        let farm = Self::open_plan(store, paths, Plan::new(meta)?)?;
        let done = {
            let state = farm.lock();
            state.tasks.len() - state.remaining
        };
        if folder_gone && done > 0 {
            return Err(FarmError::input(format!(
                "{}: the dataset folder is gone, but its database {} records {done} tasks done there; restore \
                 the folder to resume, or remove the database to start the run over",
                farm.paths.dataset.display(),
                farm.paths.db.display()
            )));
        }
        farm.plan.write_fixed_files(&farm.paths)?;
        let swept = artifacts::sweep_temp_files(&farm.paths.dataset);
        if swept > 0 {
            info!(files = swept, "removed temporary files of an interrupted coordinator");
        }
        Ok(farm)
    }

    /// Open a stored run to look at it (status, checks): nothing is written to the dataset or the store.
    pub fn inspect(store: SharedStore, paths: FarmPaths) -> Result<Arc<Farm>, FarmError> {
        let bytes = store
            .get(META_KEY)
            .map_err(|e| FarmError::other(format!("{}: {e}", paths.db.display())))?
            .ok_or_else(|| FarmError::input(format!("{}: no run here", paths.db.display())))?;
        let meta: RunMeta = serde_json::from_slice(&bytes)
            .map_err(|e| FarmError::other(format!("{}: bad meta record: {e}", paths.db.display())))?;
        Self::open_plan(store, paths, Plan::new(meta)?)
    }

    /// Open a run whose plan is already made (its records must be in the store).
    pub fn open_plan(store: SharedStore, paths: FarmPaths, plan: Plan) -> Result<Arc<Farm>, FarmError> {
        let other = |e: super::store::StoreError| FarmError::other(format!("{}: {e}", paths.db.display()));
        // The records are decoded as the store hands them out, each into its task's place: a run of a
        // million tasks is never held twice (as stored bytes and as records).
        let garment_of: HashMap<&str, usize> =
            plan.garments.iter().enumerate().map(|(g, x)| (x.name.as_str(), g)).collect();
        let mut first = vec![usize::MAX; plan.garments.len()];
        for (i, (g, _)) in plan.tasks.iter().enumerate().rev() {
            first[*g] = i;
        }
        // Each task in its final place first, its stored record decoded into it by the scan.
        let mut tasks: Vec<Task> =
            plan.tasks.iter().map(|(g, id)| Task::new(id.clone(), *g, TaskRecord::new(TaskState::Waiting))).collect();
        let mut found = vec![false; tasks.len()];
        store
            .for_each_prefix(TASK_PREFIX, &mut |key, bytes| {
                let bad =
                    |m: String| super::store::StoreError(format!("record `{}`: {m}", String::from_utf8_lossy(key)));
                // `t/<garment>/<stage>`; a garment name has no `/`. Records of tasks the plan does not have are
                // left alone (none are written).
                let rest = key.strip_prefix(TASK_PREFIX).and_then(|r| std::str::from_utf8(r).ok());
                let Some((name, stage)) = rest.and_then(|r| r.rsplit_once('/')) else { return Ok(()) };
                let (Some(&g), Ok(stage)) = (garment_of.get(name), stage.parse::<Stage>()) else { return Ok(()) };
                let mut of_garment = (first[g]..plan.tasks.len()).take_while(|&i| plan.tasks[i].0 == g);
                let Some(i) = of_garment.find(|&i| plan.tasks[i].1.stage == stage) else { return Ok(()) };
                tasks[i].rec = TaskRecord::decode(bytes).map_err(bad)?;
                found[i] = true;
                Ok(())
            })
            .map_err(other)?;
        drop(garment_of);
        if let Some(i) = found.iter().position(|f| !f) {
            return Err(FarmError::other(format!(
                "{}: the store has no record of task {}",
                paths.db.display(),
                plan.tasks[i].1
            )));
        }
        let c = &plan.meta.config;
        let policy = Policy {
            lease: Duration::from_millis(c.lease_ms as u64),
            max_attempts: c.max_attempts,
            backoff_base_ms: c.backoff_base_ms,
            backoff_max_ms: c.backoff_max_ms,
        };
        let state = State::new(tasks, policy, Instant::now());
        info!(
            dataset = %paths.dataset.display(), garments = plan.garments.len(), tasks = state.tasks.len(),
            remaining = state.remaining, "farm opened"
        );
        let farm = Farm {
            state: Mutex::new(state),
            commit: Committer::start(store),
            wakeup: tokio::sync::Notify::new(),
            plan,
            paths,
            frozen_written: AtomicBool::new(false),
            metrics: FarmMetrics::default(),
        };
        Ok(Arc::new(farm))
    }

    fn create(store: &SharedStore, paths: &FarmPaths, config: RunConfig) -> Result<RunMeta, FarmError> {
        let folder = paths
            .dataset
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| FarmError::input(format!("{}: not a folder path", paths.dataset.display())))?;
        let meta = RunMeta { version: 1, config, folder };
        let plan = Plan::new(meta.clone())?;
        Self::store_new_plan(store, paths, &plan)?;
        info!(dataset = %paths.dataset.display(), garments = plan.garments.len(), "new run created");
        Ok(meta)
    }

    /// Store the first record of every task of a new run, then its meta record, each durable before the
    /// next: a task whose upstream stage is not part of the run is ready at once, the others wait. The tasks
    /// go in batches of [`CREATE_BATCH`] (one batch of a million writes took 5 GiB in sled); a run exists
    /// once its meta record does, so a crash before that leaves no run, and creating it again writes the
    /// same records over the ones already there.
    pub fn store_new_plan(store: &SharedStore, paths: &FarmPaths, plan: &Plan) -> Result<(), FarmError> {
        let fail = |e: super::store::StoreError| FarmError::other(format!("{}: {e}", paths.db.display()));
        let c = &plan.meta.config;
        for chunk in plan.tasks.chunks(CREATE_BATCH) {
            let writes: Vec<Write> = chunk
                .iter()
                .map(|(_, id)| {
                    let ready = id.stage.upstream().is_none_or(|u| !c.has(u));
                    let st = if ready { TaskState::Ready { not_before_ms: 0 } } else { TaskState::Waiting };
                    (super::record::task_key(id), Some(TaskRecord::new(st).encode()))
                })
                .collect();
            store.commit(&writes).map_err(fail)?;
        }
        let meta = serde_json::to_vec(&plan.meta).expect("meta serialises");
        store.commit(&[(META_KEY.to_vec(), Some(meta))]).map_err(fail)
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn config(&self) -> &RunConfig {
        &self.plan.meta.config
    }

    fn seen(st: &mut State, worker: &str) {
        if worker == COORDINATOR_WORKER {
            return;
        }
        // No new String per call for a worker already known (every call of a busy worker comes here).
        match st.workers.get_mut(worker) {
            Some(t) => *t = Instant::now(),
            None => {
                st.workers.insert(worker.to_owned(), Instant::now());
            }
        }
    }

    /// Try to lease a task now (no waiting). The lease is durable when this returns.
    pub async fn try_lease(&self, req: &LeaseRequest) -> Result<Option<LeasedTask>, Error> {
        let started = Instant::now();
        let (task, ticket) = {
            let mut st = self.lock();
            Self::seen(&mut st, &req.worker);
            let mut writes = Vec::new();
            let got = st.lease(&req.worker, &req.stages, Instant::now(), &mut writes);
            let ticket = if writes.is_empty() { self.commit.last() } else { self.commit.submit(writes) };
            (got.map(|(i, attempt)| self.leased_task(&st, i, attempt)), ticket)
        };
        self.commit.wait(ticket).await.map_err(storage)?;
        if let Some(t) = &task {
            self.metrics.leases.inc(t.at.task.stage);
            self.metrics.lease_latency.observe(started.elapsed());
        }
        Ok(task)
    }

    /// Count a call refused because its attempt does not hold the lease (stale, or another worker's).
    fn count_refused(&self, at: &AttemptRef, e: &Error) {
        if matches!(e, Error::StaleAttempt { .. } | Error::PermissionDenied(_)) {
            self.metrics.refused.inc(at.task.stage);
        }
    }

    fn leased_task(&self, st: &State, i: usize, attempt: u32) -> LeasedTask {
        let t = &st.tasks[i];
        let g = &self.plan.garments[t.garment];
        let mut inputs: Vec<ArtifactEntry> = match t.id.stage.upstream() {
            Some(up) => match st.find(&TaskId::new(t.id.garment.clone(), up)).map(|u| &st.tasks[u].rec.state) {
                Ok(TaskState::Done { artifacts, .. }) => artifacts.clone(),
                _ => Vec::new(),
            },
            None => Vec::new(),
        };
        if t.id.stage == Stage::Drape {
            // The drape reads the design, not its pictures (its body comes below).
            inputs.retain(|a| a.name.as_str() == crate::dataset::layout::SPEC_FILE);
        }
        if t.id.stage.is_leased() && matches!(self.config().body, super::config::BodySpec::Sample { .. }) {
            // Every leased stage rebuilds the garment's own body from its record.
            let record = crate::dataset::layout::body_json(&t.id.garment);
            if let Ok(TaskState::Done { artifacts, .. }) =
                st.find(&TaskId::new(t.id.garment.clone(), Stage::Sample)).map(|u| &st.tasks[u].rec.state)
            {
                inputs.extend(artifacts.iter().filter(|a| a.name.as_str() == record).cloned());
            }
        }
        if let (true, Some(body)) = (t.id.stage.is_leased(), &self.plan.body_input) {
            inputs.push(body.clone());
        }
        LeasedTask {
            at: AttemptRef { task: t.id.clone(), attempt: Attempt(attempt) },
            seed: stage_seed(g.seed, t.id.stage),
            // A requeued task may carry settings of its own.
            config: t.rec.settings.clone().unwrap_or_else(|| self.config().stage_config(t.id.stage).clone()),
            inputs,
            lease_ms: st.policy.lease.as_millis() as u32,
        }
    }

    pub fn is_complete(&self) -> bool {
        self.lock().remaining == 0
    }

    /// Complete and the final properties file written.
    pub fn is_finished(&self) -> bool {
        self.frozen_written.load(Ordering::Acquire)
    }

    pub(super) fn set_frozen_written(&self) {
        self.frozen_written.store(true, Ordering::Release);
        self.wakeup.notify_waiters();
    }

    pub async fn heartbeat(&self, at: &AttemptRef, worker: &str) -> Result<u32, Error> {
        let (r, ticket) = {
            let mut st = self.lock();
            Self::seen(&mut st, worker);
            let r = st.heartbeat(at, worker, Instant::now()).map(|_| st.policy.lease.as_millis() as u32);
            (r, self.commit.last())
        };
        self.commit.wait(ticket).await.map_err(storage)?;
        if let Err(e) = &r {
            self.count_refused(at, e);
        }
        r
    }

    /// Whether `at` holds its lease now, leased to `worker` when one is named (for uploads and downloads:
    /// the worker of a per-worker token).
    pub fn check_current(&self, at: &AttemptRef, worker: Option<&str>) -> Result<(), Error> {
        let r = self.lock().owned(at, worker).map(|_| ());
        if let Err(e) = &r {
            self.count_refused(at, e);
        }
        r
    }

    /// The local path of input `name` of the attempt `at` (leased to `worker` when one is named), if it is one
    /// of its inputs.
    pub fn input_path(
        &self,
        at: &AttemptRef,
        name: &ArtifactName,
        worker: Option<&str>,
    ) -> Result<std::path::PathBuf, Error> {
        let st = self.lock();
        let i = st.owned(at, worker).inspect_err(|e| self.count_refused(at, e))?;
        let task = self.leased_task(&st, i, at.attempt.0);
        if !task.inputs.iter().any(|a| a.name == *name) {
            return Err(Error::NotFound(format!("task {}: no input `{name}`", at.task)));
        }
        Ok(artifacts::input_path(&self.paths, &at.task.garment, name))
    }

    /// Accept an attempt: land its files in the dataset folder, then make the state change durable.
    pub async fn complete(&self, c: Completion) -> Result<bool, Error> {
        Ok(self.complete_then_lease(c, None).await?.0)
    }

    /// Accept an attempt as [`Self::complete`] does and then, with `next`, lease the next task for the same
    /// worker in the same step: the completion and the lease are queued together under the lock and become
    /// durable in one commit (one flush covers both). A refused completion leases nothing and changes
    /// nothing. Returns whether the completion was a duplicate, and the task leased.
    pub async fn complete_then_lease(
        &self,
        c: Completion,
        next: Option<&LeaseRequest>,
    ) -> Result<(bool, Option<LeasedTask>), Error> {
        let started = Instant::now();
        let begin = {
            let mut st = self.lock();
            Self::seen(&mut st, &c.worker);
            st.begin_complete(&c.at, &c.worker)
        };
        match begin {
            Err(e) => {
                self.count_refused(&c.at, &e);
                let ticket = self.commit.last();
                self.commit.wait(ticket).await.map_err(storage)?;
                return Err(e);
            }
            Ok(Begin::Duplicate) => {
                // The accepted attempt delivered again (a retry whose answer was lost): nothing to land. The
                // task the first call leased along with it, if still untouched, is handed out again (the
                // worker never learnt of it); otherwise the lease asked for is a plain lease.
                let again = next.and_then(|req| {
                    let mut st = self.lock();
                    st.fused_lease(&req.worker, &c.at, Instant::now())
                        .map(|(i, attempt)| self.leased_task(&st, i, attempt))
                });
                let task = match (again, next) {
                    (None, Some(req)) => self.try_lease(req).await?,
                    (again, _) => {
                        // Answer once what the first call wrote is durable.
                        let ticket = self.commit.last();
                        self.commit.wait(ticket).await.map_err(storage)?;
                        again
                    }
                };
                return Ok((true, task));
            }
            Ok(Begin::Proceed) => {}
        }
        let landed = if c.artifacts.is_empty() {
            Ok(())
        } else {
            let (paths, at, list) = (self.paths.clone(), c.at.clone(), c.artifacts.clone());
            tokio::task::spawn_blocking(move || artifacts::land(&paths, &at, &list))
                .await
                .unwrap_or_else(|e| Err(Error::Io(format!("landing task: {e}"))))
        };
        let stage = c.at.task.stage;
        let (task, ticket) = {
            let mut st = self.lock();
            if let Err(e) = landed {
                st.abort_complete(&c.at);
                return Err(e);
            }
            let mut writes = Vec::new();
            st.finish_complete(&c.at, c.artifacts, c.stats, Instant::now(), &mut writes)?;
            if st.remaining == 0 {
                self.wakeup.notify_waiters();
            }
            // The next lease goes into the same batch, after the completion: the durable order is the
            // in-memory order, so a crash keeps either both, the completion alone, or neither.
            let got = next.and_then(|req| {
                let got = st.lease(&req.worker, &req.stages, Instant::now(), &mut writes)?;
                st.note_fused_lease(&req.worker, &c.at, got);
                Some(got)
            });
            let task = got.map(|(i, attempt)| self.leased_task(&st, i, attempt));
            (task, self.commit.submit(writes))
        };
        // The completion may have made tasks of the next stage ready: wake the long-polling leases.
        self.wakeup.notify_waiters();
        self.commit.wait(ticket).await.map_err(storage)?;
        self.metrics.completions.inc(stage);
        self.metrics.complete_latency.observe(started.elapsed());
        if let Some(t) = &task {
            self.metrics.leases.inc(t.at.task.stage);
            self.metrics.lease_latency.observe(started.elapsed());
        }
        artifacts::clear_staging(&self.paths, &c.at.task);
        Ok((false, task))
    }

    pub async fn fail(&self, r: FailReport) -> Result<bool, Error> {
        let (dead, ticket) = {
            let mut st = self.lock();
            Self::seen(&mut st, &r.worker);
            let mut writes = Vec::new();
            let dead = st.fail(&r, Instant::now(), &mut writes);
            (dead, self.commit.submit(writes))
        };
        self.wakeup.notify_waiters();
        self.commit.wait(ticket).await.map_err(storage)?;
        let dead = dead.inspect_err(|e| self.count_refused(&r.at, e))?;
        let stage = r.at.task.stage;
        match (dead, r.class) {
            (true, _) => self.metrics.dead_letters.inc(stage),
            (false, gf_task::FailureClass::Abandoned) => {}
            (false, _) => self.metrics.retries.inc(stage),
        }
        if dead {
            warn!(task = %r.at.task, attempt = r.at.attempt.0, error = %r.message, "task is a dead letter");
        }
        Ok(dead)
    }

    /// Requeue expired leases and promote tasks whose backoff is over; wakes lease waiters if any is ready.
    pub fn reap(&self) -> Result<(), Error> {
        let ticket = {
            let mut st = self.lock();
            let now = Instant::now();
            let mut writes = Vec::new();
            for (id, attempt, dead) in st.reap(now, &mut writes) {
                warn!(task = %id, attempt, dead, "lease expired; task requeued");
                self.metrics.expired.inc(id.stage);
                if dead {
                    self.metrics.dead_letters.inc(id.stage);
                } else {
                    self.metrics.retries.inc(id.stage);
                }
            }
            st.promote_due(now);
            self.commit.submit(writes)
        };
        self.wakeup.notify_waiters();
        self.commit.wait_blocking(ticket).map_err(storage)
    }

    /// Sampling, run by the coordinator itself: lease one sample task, draw and write it, complete it.
    /// Returns false when no sample task is ready.
    pub fn sample_one(&self) -> Result<bool, Error> {
        let leased = {
            let mut st = self.lock();
            let mut writes = Vec::new();
            let r = st.lease(COORDINATOR_WORKER, &[Stage::Sample], Instant::now(), &mut writes);
            r.map(|(i, attempt)| (st.tasks[i].id.clone(), st.tasks[i].garment, attempt))
        };
        let Some((id, g, attempt)) = leased else { return Ok(false) };
        self.metrics.leases.inc(Stage::Sample);
        let at = AttemptRef { task: id, attempt: Attempt(attempt) };
        let started = Instant::now();
        let result = self.plan.sample(g, &self.paths);
        let ticket = {
            let mut st = self.lock();
            let mut writes = Vec::new();
            match result {
                Ok((artifacts, mut stats)) => {
                    stats.timings.insert(Stage::Sample.time_key().into(), started.elapsed().as_secs_f64());
                    st.finish_complete(&at, artifacts, stats, Instant::now(), &mut writes)?;
                    self.metrics.completions.inc(Stage::Sample);
                }
                Err(msg) => {
                    warn!(task = %at.task, error = %msg, "sampling failed");
                    let r = FailReport {
                        at: at.clone(),
                        worker: COORDINATOR_WORKER.into(),
                        class: gf_task::FailureClass::Permanent,
                        message: msg,
                    };
                    st.fail(&r, Instant::now(), &mut writes)?;
                    self.metrics.dead_letters.inc(Stage::Sample);
                }
            }
            self.commit.submit(writes)
        };
        self.wakeup.notify_waiters();
        self.commit.wait_blocking(ticket).map_err(storage)?;
        Ok(true)
    }

    /// Put the failed tasks that `req` selects back in the queue (with its settings, checked here as the run
    /// config's section is), and the later stages of their garments back to waiting; durable when this
    /// returns. The run is no longer finished until they are done again.
    pub async fn requeue(&self, req: &RequeueRequest) -> Result<RequeueOutcome, Error> {
        if !self.config().has(req.stage) || !req.stage.is_leased() {
            return Err(Error::InvalidArgument(format!("stage: this run has no leased stage `{}`", req.stage)));
        }
        if let Some(v) = &req.settings {
            super::config::check_stage_settings(req.stage, v, "settings", "$")
                .map_err(|e| Error::InvalidArgument(e.to_string()))?;
        }
        let reason = match &req.select {
            RequeueSelect::Flag(f) => format!("flag {f}"),
            RequeueSelect::Dead => "dead".into(),
            RequeueSelect::Failed => "failed".into(),
        };
        let (outcome, ticket) = {
            let mut st = self.lock();
            let picked = st.requeue_candidates(req.stage, &req.select);
            let mut garments: Vec<String> = picked.iter().map(|&i| st.tasks[i].id.garment.clone()).collect();
            garments.sort();
            if picked.is_empty() {
                return Ok(RequeueOutcome { garments, downstream: 0 });
            }
            let config = self.config();
            let run = |s: Stage| config.stage_config(s).clone();
            let mut writes = Vec::new();
            let downstream = st.requeue(&picked, &reason, req.settings.as_ref(), &run, Instant::now(), &mut writes)?;
            self.frozen_written.store(false, Ordering::Release);
            (RequeueOutcome { garments, downstream }, self.commit.submit(writes))
        };
        self.wakeup.notify_waiters();
        self.commit.wait(ticket).await.map_err(storage)?;
        info!(stage = %req.stage, reason, garments = outcome.garments.len(), downstream = outcome.downstream, "requeued");
        Ok(outcome)
    }

    /// Whether sampling still has work (ready or backing off).
    pub fn sampling_open(&self) -> bool {
        self.lock().stage_open(Stage::Sample)
    }

    /// Run `f` on the state (status, properties), under the lock.
    pub fn with_state<R>(&self, f: impl FnOnce(&mut State) -> R) -> R {
        f(&mut self.lock())
    }

    /// What group commit did so far (batches, writes, flush time).
    pub fn commit_stats(&self) -> super::commit::CommitStats {
        self.commit.stats()
    }

    /// Commit what is queued and stop the commit thread.
    pub fn close(&self) {
        self.commit.stop();
    }
}
