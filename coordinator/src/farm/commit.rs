//! Group commit: state changes queue their writes here and wait; one thread commits everything queued so far
//! as one durable batch (`Store::commit`, i.e. sled's blocking flush) and then releases all the waiters.
//! Under load one flush covers many changes (a small batch lingers 0.2 ms for more); alone, a change waits
//! for one flush.
//!
//! Writes are queued under the farm's state lock, so the batch order is the order of the changes in memory,
//! and every acknowledgement waits for the sequence number of the last change it could have observed.

use super::store::{SharedStore, StoreError, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;
use tokio::sync::watch;

/// What the committer did so far: batches, writes, and the time spent in `Store::commit` (the flush).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CommitStats {
    pub batches: u64,
    pub writes: u64,
    pub commit_ns: u64,
    /// The slowest batch.
    pub max_commit_ns: u64,
}

#[derive(Debug, Default)]
struct Counters {
    batches: AtomicU64,
    writes: AtomicU64,
    commit_ns: AtomicU64,
    max_commit_ns: AtomicU64,
}

#[derive(Debug, Default)]
struct Pending {
    writes: Vec<Write>,
    /// Sequence number of the last queued change.
    seq: u64,
    stop: bool,
    /// The commit thread sleeps on `wake` (else it is committing and looks again when done): only then is
    /// a notification needed, which is a system call per change otherwise.
    idle: bool,
}

#[derive(Debug)]
struct Durable {
    seq: u64,
    failed: Option<StoreError>,
}

#[derive(Debug)]
struct Shared {
    pending: Mutex<Pending>,
    wake: Condvar,
    durable: Mutex<Durable>,
    durable_cv: Condvar,
    durable_tx: watch::Sender<u64>,
    counters: Counters,
}

/// The committer: a queue, a thread, and a durable sequence number to wait on.
#[derive(Debug)]
pub struct Committer {
    shared: Arc<Shared>,
    thread: Mutex<Option<std::thread::JoinHandle<()>>>,
}

impl Committer {
    pub fn start(store: SharedStore) -> Self {
        let shared = Arc::new(Shared {
            pending: Mutex::new(Pending::default()),
            wake: Condvar::new(),
            durable: Mutex::new(Durable { seq: 0, failed: None }),
            durable_cv: Condvar::new(),
            durable_tx: watch::channel(0).0,
            counters: Counters::default(),
        });
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("farm-commit".into())
            .spawn(move || commit_loop(&s, &store))
            .expect("spawn the commit thread");
        Self { shared, thread: Mutex::new(Some(thread)) }
    }

    /// Queue writes; returns the ticket to wait for. Call with the farm's state lock held.
    pub fn submit(&self, writes: Vec<Write>) -> u64 {
        let mut p = self.shared.pending.lock().unwrap_or_else(|e| e.into_inner());
        if writes.is_empty() {
            return p.seq;
        }
        p.writes.extend(writes);
        p.seq += 1;
        if p.idle {
            self.shared.wake.notify_one();
        }
        p.seq
    }

    /// The ticket of the last queued change (what a read-only answer must wait for).
    pub fn last(&self) -> u64 {
        self.shared.pending.lock().unwrap_or_else(|e| e.into_inner()).seq
    }

    fn check(&self, ticket: u64) -> Option<Result<(), StoreError>> {
        let d = self.shared.durable.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = &d.failed {
            return Some(Err(e.clone()));
        }
        (d.seq >= ticket).then_some(Ok(()))
    }

    /// Wait (blocking) until change `ticket` is durable.
    pub fn wait_blocking(&self, ticket: u64) -> Result<(), StoreError> {
        let mut d = self.shared.durable.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(e) = &d.failed {
                return Err(e.clone());
            }
            if d.seq >= ticket {
                return Ok(());
            }
            d = self.shared.durable_cv.wait(d).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Wait (async) until change `ticket` is durable.
    pub async fn wait(&self, ticket: u64) -> Result<(), StoreError> {
        if let Some(r) = self.check(ticket) {
            return r;
        }
        let mut rx = self.shared.durable_tx.subscribe();
        loop {
            if let Some(r) = self.check(ticket) {
                return r;
            }
            if rx.changed().await.is_err() {
                return Err(StoreError("commit thread stopped".into()));
            }
        }
    }

    pub fn stats(&self) -> CommitStats {
        let c = &self.shared.counters;
        CommitStats {
            batches: c.batches.load(Ordering::Relaxed),
            writes: c.writes.load(Ordering::Relaxed),
            commit_ns: c.commit_ns.load(Ordering::Relaxed),
            max_commit_ns: c.max_commit_ns.load(Ordering::Relaxed),
        }
    }

    /// Commit what is queued and stop the thread.
    pub fn stop(&self) {
        {
            let mut p = self.shared.pending.lock().unwrap_or_else(|e| e.into_inner());
            p.stop = true;
            self.shared.wake.notify_one();
        }
        if let Some(t) = self.thread.lock().unwrap_or_else(|e| e.into_inner()).take() {
            let _ = t.join();
        }
    }
}

impl Drop for Committer {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A batch of fewer writes than this waits [`LINGER`] for more before it is flushed. Under load that doubles
/// the writes per flush (each flush costs sled a hand-off to its IO threads, which all wake for it): at 64
/// clients, 10 to 13 writes per batch became 21 to 28, with 10 % less CPU per dispatch and a lower p99
/// (`bench dispatch`). Alone, a change waits 0.2 ms more.
const LINGER_BELOW: usize = 32;
const LINGER: std::time::Duration = std::time::Duration::from_micros(200);

fn commit_loop(s: &Shared, store: &SharedStore) {
    loop {
        let (writes, seq, stop) = {
            let mut p = s.pending.lock().unwrap_or_else(|e| e.into_inner());
            while p.writes.is_empty() && !p.stop {
                p.idle = true;
                p = s.wake.wait(p).unwrap_or_else(|e| e.into_inner());
            }
            p.idle = false;
            if p.writes.len() < LINGER_BELOW && !p.stop {
                drop(p);
                std::thread::sleep(LINGER);
                p = s.pending.lock().unwrap_or_else(|e| e.into_inner());
            }
            (std::mem::take(&mut p.writes), p.seq, p.stop)
        };
        if !writes.is_empty() {
            let t0 = Instant::now();
            let r = store.commit(&writes);
            let ns = t0.elapsed().as_nanos() as u64;
            let c = &s.counters;
            c.batches.fetch_add(1, Ordering::Relaxed);
            c.writes.fetch_add(writes.len() as u64, Ordering::Relaxed);
            c.commit_ns.fetch_add(ns, Ordering::Relaxed);
            c.max_commit_ns.fetch_max(ns, Ordering::Relaxed);
            let mut d = s.durable.lock().unwrap_or_else(|e| e.into_inner());
            match r {
                Ok(()) => d.seq = seq,
                Err(e) => {
                    // Nothing after a failed commit may be acknowledged: every waiter gets the error, and the
                    // coordinator stops (see `Farm::healthy`).
                    tracing::error!(error = %e, "commit failed; the farm stops acknowledging changes");
                    d.failed = Some(e);
                }
            }
            drop(d);
            s.durable_cv.notify_all();
            s.durable_tx.send_replace(seq);
        }
        if stop {
            return;
        }
    }
}
