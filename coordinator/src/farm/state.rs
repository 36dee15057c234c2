//! The farm's state machine in memory: the task DAG, the ready queues, leases with their deadlines, retries
//! with backoff, dead letters. Every transition updates the task's record and hands back the store writes
//! that make it durable; `Farm` (core.rs) queues them for group commit under the same lock, so the durable
//! order is the in-memory order.

use super::record::{task_key, ErrorEntry, Requeued, TaskRecord, TaskState};
use super::store::Write;
use gf_proto::Error;
use gf_task::{ArtifactEntry, AttemptRef, FailReport, FailureClass, RequeueSelect, Stage, StageStats, TaskId};
use rand::Rng;
use std::cmp::Reverse;
use std::collections::hash_map::RandomState;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap, HashMap, VecDeque};
use std::hash::BuildHasher;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The worker id the coordinator uses for its own (sampling) leases.
pub const COORDINATOR_WORKER: &str = "coordinator";

pub fn unix_ms() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_millis() as u64).unwrap_or(0)
}

#[derive(Debug)]
pub struct Task {
    pub id: TaskId,
    pub garment: usize,
    pub rec: TaskRecord,
    /// When the current lease lapses (Leased only).
    pub deadline: Option<Instant>,
    /// An attempt is being landed: the reaper leaves it alone.
    pub completing: bool,
    /// Tasks that read this one's output.
    pub children: Vec<usize>,
}

impl Task {
    /// A task as stored, before the state is built around it.
    pub fn new(id: TaskId, garment: usize, rec: TaskRecord) -> Self {
        Self { id, garment, rec, deadline: None, completing: false, children: Vec::new() }
    }
}

/// Retry and lease policy of a run.
#[derive(Debug, Clone, Copy)]
pub struct Policy {
    pub lease: Duration,
    pub max_attempts: u32,
    pub backoff_base_ms: u64,
    pub backoff_max_ms: u64,
}

impl Policy {
    /// Delay before attempt `held + 1`: base * 2^(held-1), capped, times a jitter in [0.5, 1) so that tasks
    /// failing together do not come back together.
    fn backoff(&self, held: u32) -> Duration {
        let exp = self.backoff_base_ms.saturating_mul(1u64 << held.saturating_sub(1).min(30));
        let ms = exp.min(self.backoff_max_ms) as f64 * rand::thread_rng().gen_range(0.5..1.0);
        Duration::from_millis(ms as u64)
    }
}

/// What `begin_complete` found.
#[derive(Debug, PartialEq, Eq)]
pub enum Begin {
    /// The attempt is current: land its files, then `finish_complete`.
    Proceed,
    /// The attempt was already accepted: acknowledge without effect.
    Duplicate,
}

#[derive(Debug)]
pub struct State {
    pub tasks: Vec<Task>,
    /// Task numbers hashed by their task's id (the ids themselves live in `tasks` only: a run of a million
    /// tasks would hold a second copy of every garment name in a map keyed by id).
    index: hashbrown::HashTable<u32>,
    hasher: RandomState,
    ready: BTreeMap<Stage, BTreeSet<usize>>,
    delayed: BinaryHeap<Reverse<(Instant, usize)>>,
    leased: BTreeSet<usize>,
    /// Tasks not yet terminal.
    pub remaining: usize,
    /// When tasks finished, over the last minute (throughput).
    recent: VecDeque<Instant>,
    /// Last call per worker.
    pub workers: HashMap<String, Instant>,
    /// Per worker, its last completion that leased a task along with it: [(completed task, attempt),
    /// (leased task, attempt)]. A retry of that call (its answer lost) gets the same task again rather than
    /// a second lease, which nobody would hold until it expired. In memory only: after a restart such a
    /// retry leases afresh, and the first lease expires as any lost lease does.
    fused: HashMap<String, [(usize, u32); 2]>,
    pub policy: Policy,
    /// Bumped on every change (the properties writer compares it).
    pub generation: u64,
}

impl State {
    /// Build the state from records (fresh or recovered). `tasks` come in garment order, stages in pipeline
    /// order; a lease in flight gets a fresh deadline; the coordinator's own sampling leases go back to ready.
    pub fn new(tasks: Vec<Task>, policy: Policy, now: Instant) -> Self {
        let mut s = State {
            index: hashbrown::HashTable::with_capacity(tasks.len()),
            hasher: RandomState::new(),
            tasks,
            ready: BTreeMap::new(),
            delayed: BinaryHeap::new(),
            leased: BTreeSet::new(),
            remaining: 0,
            recent: VecDeque::new(),
            workers: HashMap::new(),
            fused: HashMap::new(),
            policy,
            generation: 0,
        };
        for i in 0..s.tasks.len() {
            let h = s.hasher.hash_one(&s.tasks[i].id);
            s.index.insert_unique(h, i as u32, |&j| s.hasher.hash_one(&s.tasks[j as usize].id));
        }
        for i in 0..s.tasks.len() {
            let id = &s.tasks[i].id;
            let children: Vec<usize> = Stage::ALL
                .into_iter()
                .filter(|st| st.upstream() == Some(id.stage))
                .filter_map(|st| s.find(&TaskId::new(id.garment.clone(), st)).ok())
                .collect();
            s.tasks[i].children = children;
        }
        let now_ms = unix_ms();
        for i in 0..s.tasks.len() {
            let st = s.tasks[i].rec.state.clone();
            match st {
                TaskState::Ready { not_before_ms } => {
                    let wait = Duration::from_millis(not_before_ms.saturating_sub(now_ms));
                    s.queue(i, now + wait, now);
                }
                TaskState::Leased { .. } if s.tasks[i].id.stage == Stage::Sample => {
                    s.tasks[i].rec.state = TaskState::Ready { not_before_ms: 0 };
                    s.queue(i, now, now);
                }
                TaskState::Leased { .. } => {
                    s.tasks[i].deadline = Some(now + policy.lease);
                    s.leased.insert(i);
                }
                _ => {}
            }
            if !s.tasks[i].rec.state.is_terminal() {
                s.remaining += 1;
            }
        }
        s
    }

    pub fn find(&self, id: &TaskId) -> Result<usize, Error> {
        let h = self.hasher.hash_one(id);
        self.index
            .find(h, |&i| self.tasks[i as usize].id == *id)
            .map(|&i| i as usize)
            .ok_or_else(|| Error::NotFound(format!("no task {id} in this run")))
    }

    fn put(&self, i: usize, writes: &mut Vec<Write>) {
        writes.push((task_key(&self.tasks[i].id), Some(self.tasks[i].rec.encode())));
    }

    fn queue(&mut self, i: usize, at: Instant, now: Instant) {
        if at <= now {
            self.ready.entry(self.tasks[i].id.stage).or_default().insert(i);
        } else {
            self.delayed.push(Reverse((at, i)));
        }
    }

    /// Move tasks whose backoff is over into the ready queues.
    pub fn promote_due(&mut self, now: Instant) {
        while let Some(Reverse((at, i))) = self.delayed.peek().copied() {
            if at > now {
                break;
            }
            self.delayed.pop();
            if matches!(self.tasks[i].rec.state, TaskState::Ready { .. }) {
                self.ready.entry(self.tasks[i].id.stage).or_default().insert(i);
            }
        }
    }

    /// When the next delayed task becomes ready.
    pub fn next_due(&self) -> Option<Instant> {
        self.delayed.peek().map(|Reverse((at, _))| *at)
    }

    fn finish(&mut self, i: usize, now: Instant) {
        self.remaining -= 1;
        if matches!(self.tasks[i].rec.state, TaskState::Done { .. }) {
            self.recent.push_back(now);
        }
    }

    /// Mark `i` and everything downstream of it as skipped (upstream failed or delivered nothing).
    fn skip_downstream(&mut self, i: usize, writes: &mut Vec<Write>, now: Instant) {
        for c in self.tasks[i].children.clone() {
            if self.tasks[c].rec.state.is_terminal() {
                continue;
            }
            self.ready.entry(self.tasks[c].id.stage).or_default().remove(&c);
            self.tasks[c].rec.state = TaskState::Skipped;
            self.finish(c, now);
            self.put(c, writes);
            self.skip_downstream(c, writes, now);
        }
    }

    /// Lease the first ready task of the given stages, later stages first (finish garments before starting
    /// new ones). Returns the attempt handed out.
    pub fn lease(
        &mut self,
        worker: &str,
        stages: &[Stage],
        now: Instant,
        writes: &mut Vec<Write>,
    ) -> Option<(usize, u32)> {
        self.promote_due(now);
        let mut order: Vec<Stage> = stages.to_vec();
        order.sort_by(|a, b| b.cmp(a));
        for st in order {
            let Some(i) = self.ready.get_mut(&st).and_then(|q| q.pop_first()) else { continue };
            let attempt = self.tasks[i].rec.attempts + 1;
            let t = &mut self.tasks[i];
            t.rec.attempts = attempt;
            t.rec.state = TaskState::Leased { attempt, worker: worker.to_owned() };
            t.deadline = Some(now + self.policy.lease);
            t.completing = false;
            self.leased.insert(i);
            self.generation += 1;
            // The coordinator's own sampling leases are not stored: after a crash they are simply ready again.
            if st != Stage::Sample {
                self.put(i, writes);
            }
            return Some((i, attempt));
        }
        None
    }

    /// Remember that `worker`'s completion of `completed` leased `leased` (task, attempt) along with it.
    pub fn note_fused_lease(&mut self, worker: &str, completed: &AttemptRef, leased: (usize, u32)) {
        if let Ok(i) = self.find(&completed.task) {
            self.fused.insert(worker.to_owned(), [(i, completed.attempt.0), leased]);
        }
    }

    /// The task (and attempt) that `worker`'s completion of `completed` leased along with it, while that
    /// lease is still the worker's and untouched, with a fresh deadline: a retry of the fused call gets it
    /// again.
    pub fn fused_lease(&mut self, worker: &str, completed: &AttemptRef, now: Instant) -> Option<(usize, u32)> {
        let [(ci, ca), (li, la)] = *self.fused.get(worker)?;
        if self.find(&completed.task).ok() != Some(ci) || ca != completed.attempt.0 {
            return None;
        }
        let t = &mut self.tasks[li];
        match &t.rec.state {
            TaskState::Leased { attempt, worker: holder } if *attempt == la && holder == worker && !t.completing => {
                t.deadline = Some(now + self.policy.lease);
                Some((li, la))
            }
            _ => None,
        }
    }

    fn stale(&self, i: usize, attempt: u32) -> Error {
        let t = &self.tasks[i];
        let current = match &t.rec.state {
            TaskState::Leased { attempt: a, .. } => format!("attempt {a} holds the lease"),
            TaskState::Done { attempt: a, .. } => format!("attempt {a} was accepted"),
            other => format!("the task is {}", other.name()),
        };
        Error::StaleAttempt { task: t.id.to_string(), attempt, current }
    }

    /// Index of the task if `at` holds its lease now.
    pub fn current(&self, at: &AttemptRef) -> Result<usize, Error> {
        let i = self.find(&at.task)?;
        match &self.tasks[i].rec.state {
            TaskState::Leased { attempt, .. } if *attempt == at.attempt.0 => Ok(i),
            _ => Err(self.stale(i, at.attempt.0)),
        }
    }

    /// [`Self::current`] for a caller acting as `worker` (none: the shared token, which may act as any
    /// worker): a lease belongs to the worker that took it, and any other gets PermissionDenied.
    pub fn owned(&self, at: &AttemptRef, worker: Option<&str>) -> Result<usize, Error> {
        let i = self.current(at)?;
        match (&self.tasks[i].rec.state, worker) {
            (TaskState::Leased { worker: holder, .. }, Some(w)) if holder != w => Err(Error::PermissionDenied(
                format!("task {}: attempt {} is leased to another worker, not to `{w}`", at.task, at.attempt.0),
            )),
            _ => Ok(i),
        }
    }

    pub fn heartbeat(&mut self, at: &AttemptRef, worker: &str, now: Instant) -> Result<(), Error> {
        let i = self.owned(at, Some(worker))?;
        self.tasks[i].deadline = Some(now + self.policy.lease);
        Ok(())
    }

    pub fn begin_complete(&mut self, at: &AttemptRef, worker: &str) -> Result<Begin, Error> {
        let i = self.find(&at.task)?;
        match &self.tasks[i].rec.state {
            TaskState::Done { attempt, .. } if *attempt == at.attempt.0 => Ok(Begin::Duplicate),
            TaskState::Leased { attempt, .. } if *attempt == at.attempt.0 => {
                self.owned(at, Some(worker))?;
                if self.tasks[i].completing {
                    return Err(Error::Busy(format!("task {}: attempt {attempt} is being completed", at.task)));
                }
                self.tasks[i].completing = true;
                Ok(Begin::Proceed)
            }
            _ => Err(self.stale(i, at.attempt.0)),
        }
    }

    /// Landing failed: the attempt keeps its lease and may try again.
    pub fn abort_complete(&mut self, at: &AttemptRef) {
        if let Ok(i) = self.current(at) {
            self.tasks[i].completing = false;
        }
    }

    /// Accept attempt `at` with its files and stats; release (or skip) the downstream tasks.
    pub fn finish_complete(
        &mut self,
        at: &AttemptRef,
        artifacts: Vec<ArtifactEntry>,
        stats: StageStats,
        now: Instant,
        writes: &mut Vec<Write>,
    ) -> Result<(), Error> {
        let i = self.current(at)?;
        let garment = self.tasks[i].id.garment.clone();
        // What the children need: a design (sample) or a draped mesh (drape); a failure to load the
        // pattern means nothing downstream runs (SPEC B.7.4).
        let feeds_children = match at.task.stage {
            Stage::Sample => !stats.fails.iter().any(|f| f == "sampling"),
            Stage::Drape => {
                let mesh = format!("{garment}_sim.obj");
                artifacts.iter().any(|a| a.name.as_str() == mesh) && !stats.fails.iter().any(|f| f == "pattern_loading")
            }
            Stage::Scan | Stage::Render => true,
        };
        let t = &mut self.tasks[i];
        t.rec.state = TaskState::Done { attempt: at.attempt.0, artifacts, stats: Box::new(stats) };
        t.deadline = None;
        t.completing = false;
        self.leased.remove(&i);
        self.finish(i, now);
        self.put(i, writes);
        if feeds_children {
            for c in self.tasks[i].children.clone() {
                if matches!(self.tasks[c].rec.state, TaskState::Waiting) {
                    self.tasks[c].rec.state = TaskState::Ready { not_before_ms: 0 };
                    self.queue(c, now, now);
                    self.put(c, writes);
                }
            }
        } else {
            self.skip_downstream(i, writes, now);
        }
        self.generation += 1;
        Ok(())
    }

    /// Record a failed attempt and requeue (with backoff) or dead-letter the task. Returns whether it is dead.
    fn fail_at(
        &mut self,
        i: usize,
        entry: ErrorEntry,
        class: FailureClass,
        now: Instant,
        writes: &mut Vec<Write>,
    ) -> bool {
        let policy = self.policy;
        let t = &mut self.tasks[i];
        t.deadline = None;
        t.completing = false;
        t.rec.errors.push(entry);
        self.leased.remove(&i);
        let dead = match class {
            FailureClass::Abandoned => false,
            FailureClass::Permanent => true,
            FailureClass::Retryable => {
                t.rec.held += 1;
                t.rec.held >= policy.max_attempts
            }
        };
        if dead {
            t.rec.state = TaskState::Dead;
            self.finish(i, now);
            self.put(i, writes);
            self.skip_downstream(i, writes, now);
        } else {
            let wait = if class == FailureClass::Abandoned { Duration::ZERO } else { policy.backoff(t.rec.held) };
            t.rec.state = TaskState::Ready {
                not_before_ms: if wait.is_zero() { 0 } else { unix_ms() + wait.as_millis() as u64 },
            };
            self.queue(i, now + wait, now);
            self.put(i, writes);
        }
        self.generation += 1;
        dead
    }

    pub fn fail(&mut self, r: &FailReport, now: Instant, writes: &mut Vec<Write>) -> Result<bool, Error> {
        let i = self.owned(&r.at, Some(&r.worker))?;
        if self.tasks[i].completing {
            return Err(Error::Busy(format!("task {}: attempt {} is being completed", r.at.task, r.at.attempt)));
        }
        let entry = ErrorEntry {
            attempt: r.at.attempt.0,
            class: r.class.as_str().to_owned(),
            message: r.message.clone(),
            worker: r.worker.clone(),
        };
        Ok(self.fail_at(i, entry, r.class, now, writes))
    }

    /// Requeue every lease past its deadline (an expired lease counts as a failed attempt).
    pub fn reap(&mut self, now: Instant, writes: &mut Vec<Write>) -> Vec<(TaskId, u32, bool)> {
        let expired: Vec<usize> = self
            .leased
            .iter()
            .copied()
            .filter(|&i| !self.tasks[i].completing && self.tasks[i].deadline.is_some_and(|d| d <= now))
            .collect();
        let mut out = Vec::new();
        for i in expired {
            let TaskState::Leased { attempt, worker } = self.tasks[i].rec.state.clone() else { continue };
            let entry = ErrorEntry {
                attempt,
                class: "expired".into(),
                message: "lease expired without heartbeat".into(),
                worker,
            };
            let dead = self.fail_at(i, entry, FailureClass::Retryable, now, writes);
            out.push((self.tasks[i].id.clone(), attempt, dead));
        }
        out
    }

    /// The tasks of `stage` that `select` picks, in garment order.
    pub fn requeue_candidates(&self, stage: Stage, select: &RequeueSelect) -> Vec<usize> {
        let flagged = |stats: &StageStats| match select {
            RequeueSelect::Flag(f) => stats.fails.iter().any(|x| x == f),
            RequeueSelect::Failed => !stats.fails.is_empty(),
            RequeueSelect::Dead => false,
        };
        (0..self.tasks.len())
            .filter(|&i| self.tasks[i].id.stage == stage)
            .filter(|&i| match &self.tasks[i].rec.state {
                TaskState::Done { stats, .. } => flagged(stats),
                TaskState::Dead => matches!(select, RequeueSelect::Dead | RequeueSelect::Failed),
                _ => false,
            })
            .collect()
    }

    /// Put the finished tasks `picked` back in the queue, with `settings` (or the settings they had; `run`
    /// is the run config's section of each stage, recorded in the history when a task had none of its own),
    /// and every later stage of their garments back to waiting. The result each had is kept in its
    /// `requeued` history. Refused while an attempt of one of these tasks is being landed.
    pub fn requeue(
        &mut self,
        picked: &[usize],
        reason: &str,
        settings: Option<&serde_json::Value>,
        run: &dyn Fn(Stage) -> serde_json::Value,
        now: Instant,
        writes: &mut Vec<Write>,
    ) -> Result<usize, Error> {
        let mut downstream = Vec::new();
        for &i in picked {
            let mut stack = self.tasks[i].children.clone();
            while let Some(c) = stack.pop() {
                stack.extend(self.tasks[c].children.iter().copied());
                downstream.push(c);
            }
        }
        if let Some(&i) = picked.iter().chain(&downstream).find(|&&i| self.tasks[i].completing) {
            return Err(Error::Busy(format!("task {}: an attempt is being completed; try again", self.tasks[i].id)));
        }
        let at_ms = unix_ms();
        for &i in picked {
            self.reset(i, at_ms, reason.to_owned(), run);
            if let Some(s) = settings {
                self.tasks[i].rec.settings = Some(s.clone());
            }
            self.tasks[i].rec.state = TaskState::Ready { not_before_ms: 0 };
            self.queue(i, now, now);
            self.put(i, writes);
        }
        let mut again = 0;
        for c in downstream {
            if matches!(self.tasks[c].rec.state, TaskState::Waiting) {
                continue;
            }
            let up = self.tasks[c].id.stage.upstream().map_or("", Stage::as_str);
            self.reset(c, at_ms, format!("upstream {up} requeued"), run);
            self.tasks[c].rec.state = TaskState::Waiting;
            self.put(c, writes);
            again += 1;
        }
        self.generation += 1;
        Ok(again)
    }

    /// Record what task `i` was in its history and take it out of every queue, as not yet finished.
    fn reset(&mut self, i: usize, at_ms: u64, reason: String, run: &dyn Fn(Stage) -> serde_json::Value) {
        let t = &mut self.tasks[i];
        let (attempt, fails) = match &t.rec.state {
            TaskState::Done { attempt, stats, .. } => (*attempt, stats.fails.clone()),
            _ => (0, Vec::new()),
        };
        if t.rec.state.is_terminal() {
            self.remaining += 1;
        }
        let settings = t.rec.settings.clone().unwrap_or_else(|| run(t.id.stage));
        t.rec.requeued.push(Requeued { at_ms, reason, state: t.rec.state.name().into(), attempt, fails, settings });
        // A fresh budget of attempts; attempt numbers go on, so an old lease can never deliver again.
        t.rec.held = 0;
        t.deadline = None;
        self.leased.remove(&i);
        if let Some(q) = self.ready.get_mut(&t.id.stage) {
            q.remove(&i);
        }
    }

    /// Tasks finished per second over the last minute.
    pub fn throughput(&mut self, now: Instant) -> f64 {
        while self.recent.front().is_some_and(|t| now.duration_since(*t) > Duration::from_secs(60)) {
            self.recent.pop_front();
        }
        match self.recent.front() {
            Some(first) if self.recent.len() >= 2 => {
                let span = now.duration_since(*first).as_secs_f64().max(1.0);
                self.recent.len() as f64 / span
            }
            _ => 0.0,
        }
    }

    /// Whether any task of `stage` is still to do.
    pub fn stage_open(&self, stage: Stage) -> bool {
        self.tasks.iter().any(|t| t.id.stage == stage && !t.rec.state.is_terminal())
    }
}
