//! The task store conformance suite: the same tests on both engines (sled and in memory), first of the
//! key-value contract, then of the farm's state machine on top of it (DAG order, fencing, duplicates,
//! retries, dead letters, restarts).

use garmentfarm::farm::config::RunConfig;
use garmentfarm::farm::core::Farm;
use garmentfarm::farm::record::TaskState;
use garmentfarm::farm::store::{SharedStore, StoreError};
use garmentfarm::farm::store_mem::MemStore;
use garmentfarm::farm::store_sled::SledStore;
use garmentfarm::farm::FarmPaths;
use gf_proto::Error;
use gf_task::{Attempt, AttemptRef, Completion, FailReport, FailureClass, LeaseRequest, Stage, StageStats, TaskId};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// How a test opens (and re-opens, as after a restart) its store.
enum Engine {
    Memory(MemStore),
    Sled(PathBuf),
}

impl Engine {
    fn open(&self) -> SharedStore {
        match self {
            Engine::Memory(m) => Arc::new(m.clone()),
            Engine::Sled(p) => Arc::new(open_sled(p)),
        }
    }
}

/// Open the sled store at `p`. sled 0.34 lets its file lock go when the last handle to the database drops;
/// a store just closed (or handed to a refused `Farm::open`) can still be held by a thread that is finishing,
/// so a reopen within the same process waits for the lock, up to 10 s, instead of failing at once.
fn open_sled(p: &Path) -> SledStore {
    let start = std::time::Instant::now();
    loop {
        match SledStore::open(p) {
            Ok(s) => return s,
            Err(e) if e.to_string().contains("could not acquire lock") && start.elapsed().as_secs() < 10 => {
                std::thread::sleep(std::time::Duration::from_millis(20))
            }
            Err(e) => panic!("{}: {e}", p.display()),
        }
    }
}

fn memory(_dir: &Path) -> Engine {
    Engine::Memory(MemStore::new())
}

fn sled(dir: &Path) -> Engine {
    Engine::Sled(dir.join("store"))
}

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap()
}

fn kv_basics(engine: Engine) {
    let s = engine.open();
    assert_eq!(s.get(b"a").unwrap(), None);
    s.commit(&[
        (b"t/b".to_vec(), Some(b"2".to_vec())),
        (b"t/a".to_vec(), Some(b"1".to_vec())),
        (b"u".to_vec(), Some(b"x".to_vec())),
    ])
    .unwrap();
    assert_eq!(s.get(b"t/a").unwrap().as_deref(), Some(&b"1"[..]));
    let scan = s.scan_prefix(b"t/").unwrap();
    assert_eq!(scan, vec![(b"t/a".to_vec(), b"1".to_vec()), (b"t/b".to_vec(), b"2".to_vec())]);
    // Writes of one batch apply in order: the last one of a key wins.
    s.commit(&[
        (b"t/a".to_vec(), Some(b"9".to_vec())),
        (b"t/a".to_vec(), None),
        (b"t/b".to_vec(), Some(b"3".to_vec())),
    ])
    .unwrap();
    assert_eq!(s.get(b"t/a").unwrap(), None);
    assert_eq!(s.get(b"t/b").unwrap().as_deref(), Some(&b"3"[..]));
    assert!(s.scan_prefix(b"zz").unwrap().is_empty());
}

fn kv_survives_reopen(engine: Engine) {
    {
        let s = engine.open();
        s.commit(&[(b"k".to_vec(), Some(b"v".to_vec()))]).unwrap();
    }
    let s = engine.open();
    assert_eq!(s.get(b"k").unwrap().as_deref(), Some(&b"v"[..]));
}

/// A small run of every stage: 2 built-in templates x 2 designs.
fn config(lease_seconds: f64, max_attempts: u32, backoff: f64) -> RunConfig {
    RunConfig::from_value(
        &json!({
            "seed": 3,
            "templates": [{"builtin": "tee_basic", "count": 2}, {"builtin": "skirt_flared", "count": 2}],
            "stages": ["sample", "drape", "scan", "render"],
            "lease_seconds": lease_seconds,
            "max_attempts": max_attempts,
            "backoff_seconds": {"base": backoff, "max": backoff},
        }),
        "test config",
        Path::new("."),
    )
    .unwrap()
}

fn open(engine: &Engine, dir: &Path, c: Option<RunConfig>) -> Arc<Farm> {
    Farm::open(engine.open(), FarmPaths::new(&dir.join("ds"), Some(&dir.join("db"))), c).unwrap()
}

fn sample_all(farm: &Farm) {
    while farm.sample_one().unwrap() {}
}

fn req(stages: &[Stage]) -> LeaseRequest {
    LeaseRequest { worker: "w1".into(), stages: stages.to_vec(), wait_ms: 0 }
}

fn completion(at: &AttemptRef) -> Completion {
    Completion { at: at.clone(), worker: "w1".into(), artifacts: Vec::new(), stats: StageStats::default() }
}

fn state_of(farm: &Farm, id: &TaskId) -> TaskState {
    farm.with_state(|st| st.tasks[st.find(id).unwrap()].rec.state.clone())
}

fn dag_runs_in_order(engine: Engine) {
    let dir = tempfile::tempdir().unwrap();
    let farm = open(&engine, dir.path(), Some(config(60.0, 3, 0.01)));
    let rt = rt();
    // Nothing downstream is ready before sampling.
    assert!(rt.block_on(farm.try_lease(&req(&[Stage::Drape, Stage::Scan, Stage::Render]))).unwrap().is_none());
    sample_all(&farm);
    assert!(rt.block_on(farm.try_lease(&req(&[Stage::Scan, Stage::Render]))).unwrap().is_none());
    let d = rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().expect("a drape task");
    assert_eq!(d.at.attempt, Attempt(1));
    assert_eq!(d.inputs.iter().map(|a| a.name.as_str()).collect::<Vec<_>>(), vec!["specification.json"]);
    // A drape that delivers no mesh has nothing for scan and render: they are skipped.
    assert!(!rt.block_on(farm.complete(completion(&d.at))).unwrap());
    for s in [Stage::Scan, Stage::Render] {
        assert_eq!(state_of(&farm, &TaskId::new(d.at.task.garment.clone(), s)), TaskState::Skipped);
    }
    let mut n = 1;
    while let Some(t) = rt.block_on(farm.try_lease(&req(&[Stage::Drape, Stage::Scan, Stage::Render]))).unwrap() {
        rt.block_on(farm.complete(completion(&t.at))).unwrap();
        n += 1;
    }
    assert_eq!(n, 4, "four drapes, nothing else");
    assert!(farm.is_complete());
    farm.close();
}

fn stale_attempts_are_rejected_and_duplicates_acknowledged(engine: Engine) {
    let dir = tempfile::tempdir().unwrap();
    let farm = open(&engine, dir.path(), Some(config(0.2, 10, 0.01)));
    let rt = rt();
    sample_all(&farm);
    let first = rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().unwrap();
    // Let the lease lapse; the reaper requeues it and a second attempt is leased.
    let second = garmentfarm_wait(|| {
        farm.reap().unwrap();
        rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().filter(|t| t.at.task == first.at.task)
    });
    assert_eq!(second.at.attempt, Attempt(2));
    for r in [
        rt.block_on(farm.heartbeat(&first.at, "w1")).map(|_| ()),
        rt.block_on(farm.complete(completion(&first.at))).map(|_| ()),
    ] {
        assert!(matches!(r, Err(Error::StaleAttempt { .. })), "{r:?}");
    }
    assert!(!rt.block_on(farm.complete(completion(&second.at))).unwrap(), "first completion is not a duplicate");
    assert!(rt.block_on(farm.complete(completion(&second.at))).unwrap(), "second completion is a duplicate");
    assert!(matches!(rt.block_on(farm.complete(completion(&first.at))), Err(Error::StaleAttempt { .. })));
    match state_of(&farm, &first.at.task) {
        TaskState::Done { attempt, .. } => assert_eq!(attempt, 2),
        s => panic!("{s:?}"),
    }
    farm.close();
}

fn garmentfarm_wait<T>(mut f: impl FnMut() -> Option<T>) -> T {
    gf_tests::farm_support::wait_for("a lease to lapse", Duration::from_secs(60), &mut f)
}

fn fail(at: &AttemptRef, class: FailureClass) -> FailReport {
    FailReport { at: at.clone(), worker: "w1".into(), class, message: format!("{class:?} failure") }
}

fn retries_then_dead_letters(engine: Engine) {
    let dir = tempfile::tempdir().unwrap();
    let farm = open(&engine, dir.path(), Some(config(60.0, 2, 0.01)));
    let rt = rt();
    sample_all(&farm);
    let a1 = rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().unwrap();
    let id = a1.at.task.clone();
    // Abandoned attempts are not held against the task.
    assert!(!rt.block_on(farm.fail(fail(&a1.at, FailureClass::Abandoned))).unwrap());
    let lease_same = |farm: &Farm| {
        garmentfarm_wait(|| rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().filter(|t| t.at.task == id))
    };
    let a2 = lease_same(&farm);
    assert!(!rt.block_on(farm.fail(fail(&a2.at, FailureClass::Retryable))).unwrap());
    let a3 = lease_same(&farm);
    assert!(rt.block_on(farm.fail(fail(&a3.at, FailureClass::Retryable))).unwrap(), "out of attempts");
    assert_eq!(state_of(&farm, &id), TaskState::Dead);
    for s in [Stage::Scan, Stage::Render] {
        assert_eq!(state_of(&farm, &TaskId::new(id.garment.clone(), s)), TaskState::Skipped);
    }
    let errors = farm.with_state(|st| st.tasks[st.find(&id).unwrap()].rec.errors.clone());
    assert_eq!(errors.iter().map(|e| e.class.as_str()).collect::<Vec<_>>(), ["abandoned", "retryable", "retryable"]);
    // A permanent failure is a dead letter at once.
    let b = rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().unwrap();
    assert!(rt.block_on(farm.fail(fail(&b.at, FailureClass::Permanent))).unwrap());
    // Dead letters are in the failure lists of the properties.
    let props = farm.with_state(|st| garmentfarm::farm::dataset_props::build(&farm.plan, st));
    let crashes = props["sim"]["stats"]["fails"]["crashes"].as_array().unwrap();
    assert!(crashes.iter().any(|c| c == id.garment.as_str()), "{crashes:?}");
    farm.close();
}

fn backoff_delays_a_retry(engine: Engine) {
    let dir = tempfile::tempdir().unwrap();
    let farm = open(&engine, dir.path(), Some(config(60.0, 5, 30.0)));
    let rt = rt();
    sample_all(&farm);
    let a = rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().unwrap();
    rt.block_on(farm.fail(fail(&a.at, FailureClass::Retryable))).unwrap();
    // The backoff (15 to 30 s) keeps it out of the queue; the other three drapes come first.
    let mut seen = Vec::new();
    while let Some(t) = rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap() {
        seen.push(t.at.task);
    }
    assert_eq!(seen.len(), 3);
    assert!(!seen.contains(&a.at.task));
    farm.close();
}

fn restart_keeps_results_and_refreshes_leases(engine: Engine) {
    let dir = tempfile::tempdir().unwrap();
    let c = config(60.0, 3, 0.01);
    let rt = rt();
    let (done, leased) = {
        let farm = open(&engine, dir.path(), Some(c.clone()));
        sample_all(&farm);
        let d = rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().unwrap();
        rt.block_on(farm.complete(completion(&d.at))).unwrap();
        let l = rt.block_on(farm.try_lease(&req(&[Stage::Drape]))).unwrap().unwrap();
        farm.close();
        (d, l)
    };
    // Restart (a resume with the same config is accepted; another config is refused).
    let mut other = c.clone();
    other.seed += 1;
    let refused =
        Farm::open(engine.open(), FarmPaths::new(&dir.path().join("ds"), Some(&dir.path().join("db"))), Some(other));
    assert!(refused.unwrap_err().to_string().contains("another dataset config"));
    let farm = open(&engine, dir.path(), Some(c));
    assert!(matches!(state_of(&farm, &done.at.task), TaskState::Done { attempt: 1, .. }));
    // The lease in flight survived with its attempt: its holder may go on.
    assert!(matches!(state_of(&farm, &leased.at.task), TaskState::Leased { attempt: 1, .. }));
    rt.block_on(farm.heartbeat(&leased.at, "w1")).unwrap();
    assert!(rt.block_on(farm.complete(completion(&done.at))).unwrap(), "duplicate after restart");
    assert!(!rt.block_on(farm.complete(completion(&leased.at))).unwrap());
    farm.close();
}

fn a_dataset_folder_removed_under_its_database_is_refused(engine: Engine) {
    let dir = tempfile::tempdir().unwrap();
    let c = config(60.0, 3, 0.01);
    let ds = dir.path().join("ds");
    // Nothing done yet: the folder is made again.
    open(&engine, dir.path(), Some(c.clone())).close();
    std::fs::remove_dir_all(&ds).unwrap();
    let farm = open(&engine, dir.path(), Some(c.clone()));
    assert!(ds.is_dir());
    sample_all(&farm);
    farm.close();
    // Tasks done: the run is not reported complete with its outputs gone, and no folder is made.
    std::fs::remove_dir_all(&ds).unwrap();
    let refused = Farm::open(engine.open(), FarmPaths::new(&ds, Some(&dir.path().join("db"))), Some(c.clone()));
    let message = refused.unwrap_err().to_string();
    assert!(message.contains("the dataset folder is gone") && message.contains("tasks done"), "{message}");
    assert!(!ds.exists());
    std::fs::create_dir(&ds).unwrap();
    open(&engine, dir.path(), Some(c)).close();
}

fn kv_scan_visits_in_key_order_and_stops_at_the_first_error(engine: Engine) {
    let s = engine.open();
    s.commit(&[
        (b"t/c".to_vec(), Some(b"3".to_vec())),
        (b"t/a".to_vec(), Some(b"1".to_vec())),
        (b"t/b".to_vec(), Some(b"2".to_vec())),
        (b"u/a".to_vec(), Some(b"x".to_vec())),
    ])
    .unwrap();
    let mut seen = Vec::new();
    s.for_each_prefix(b"t/", &mut |k, v| {
        seen.push((k.to_vec(), v.to_vec()));
        Ok(())
    })
    .unwrap();
    assert_eq!(seen, s.scan_prefix(b"t/").unwrap());
    assert_eq!(seen.iter().map(|(k, _)| k.as_slice()).collect::<Vec<_>>(), [&b"t/a"[..], b"t/b", b"t/c"]);
    let mut visited = 0;
    let r = s.for_each_prefix(b"t/", &mut |k, _| {
        visited += 1;
        if k == b"t/b" {
            return Err(StoreError("stop here".into()));
        }
        Ok(())
    });
    assert_eq!(r, Err(StoreError("stop here".into())));
    assert_eq!(visited, 2, "the scan stops at the first error");
}

fn ready_count(farm: &Farm) -> usize {
    farm.with_state(|st| st.tasks.iter().filter(|t| matches!(t.rec.state, TaskState::Ready { .. })).count())
}

fn a_fused_completion_and_its_lease_are_durable_together_and_a_refused_one_changes_nothing(engine: Engine) {
    let dir = tempfile::tempdir().unwrap();
    let c = config(60.0, 3, 0.01);
    let rt = rt();
    let drape = req(&[Stage::Drape]);
    let (d, n, after, m) = {
        let farm = open(&engine, dir.path(), Some(c.clone()));
        sample_all(&farm);
        let d = rt.block_on(farm.try_lease(&drape)).unwrap().unwrap();
        let (dup, n) = rt.block_on(farm.complete_then_lease(completion(&d.at), Some(&drape))).unwrap();
        let n = n.expect("the next task");
        assert!(!dup);
        assert_ne!(n.at.task, d.at.task);
        assert_eq!(n.at.attempt, Attempt(1));
        // Refused: a stale attempt, another worker's lease, a task of no run. Each leases nothing and changes
        // nothing.
        let (generation, ready) = (farm.with_state(|st| st.generation), ready_count(&farm));
        let stale = AttemptRef { task: n.at.task.clone(), attempt: Attempt(2) };
        let mut other = completion(&n.at);
        other.worker = "w2".into();
        let nowhere = AttemptRef { task: TaskId::new("no_such_garment", Stage::Drape), attempt: Attempt(1) };
        for (bad, what) in
            [(completion(&stale), "stale"), (other, "another worker's"), (completion(&nowhere), "unknown")]
        {
            let lease = LeaseRequest { worker: bad.worker.clone(), ..drape.clone() };
            let r = rt.block_on(farm.complete_then_lease(bad, Some(&lease)));
            assert!(
                matches!(r, Err(Error::StaleAttempt { .. } | Error::PermissionDenied(_) | Error::NotFound(_))),
                "{what}: {r:?}"
            );
        }
        assert_eq!((farm.with_state(|st| st.generation), ready_count(&farm)), (generation, ready));
        assert!(matches!(state_of(&farm, &n.at.task), TaskState::Leased { attempt: 1, ref worker } if worker == "w1"));
        // The accepted attempt delivered again (its answer lost): a duplicate, and the task the first call
        // leased along with it is handed out again, not a second one; the task stays done with its one
        // accepted attempt.
        let (generation, ready) = (farm.with_state(|st| st.generation), ready_count(&farm));
        let (dup, again) = rt.block_on(farm.complete_then_lease(completion(&d.at), Some(&drape))).unwrap();
        assert!(dup);
        assert_eq!(again.expect("the same task").at, n.at);
        assert_eq!((farm.with_state(|st| st.generation), ready_count(&farm)), (generation, ready));
        // Once that task is delivered, a late retry of the first call leases a new one.
        let (dup, after) = rt.block_on(farm.complete_then_lease(completion(&n.at), Some(&drape))).unwrap();
        assert!(!dup);
        let after = after.expect("a third task");
        let (dup, m) = rt.block_on(farm.complete_then_lease(completion(&d.at), Some(&drape))).unwrap();
        assert!(dup);
        let m = m.expect("another task");
        assert!(m.at.task != d.at.task && m.at.task != n.at.task && m.at.task != after.at.task);
        farm.close();
        (d, n, after, m)
    };
    // After a restart the completions and the leases are there, as acknowledged.
    let farm = open(&engine, dir.path(), Some(c));
    for t in [&d, &n] {
        assert!(matches!(state_of(&farm, &t.at.task), TaskState::Done { attempt: 1, .. }));
    }
    for t in [&after, &m] {
        assert!(matches!(state_of(&farm, &t.at.task), TaskState::Leased { attempt: 1, ref worker } if worker == "w1"));
    }
    assert!(!rt.block_on(farm.complete(completion(&m.at))).unwrap());
    farm.close();
}

fn a_run_whose_creation_was_cut_short_is_created_again(engine: Engine) {
    let dir = tempfile::tempdir().unwrap();
    let c = config(60.0, 3, 0.01);
    let tasks = {
        let farm = open(&engine, dir.path(), Some(c.clone()));
        let n = farm.with_state(|st| st.tasks.len());
        farm.close();
        n
    };
    // The task records are stored before the meta record: a crash in between leaves records and no run.
    let s = engine.open();
    s.commit(&[(garmentfarm::farm::record::META_KEY.to_vec(), None)]).unwrap();
    drop(s);
    assert!(Farm::open(engine.open(), FarmPaths::new(&dir.path().join("ds"), Some(&dir.path().join("db"))), None)
        .unwrap_err()
        .to_string()
        .contains("no run here"));
    let farm = open(&engine, dir.path(), Some(c));
    assert_eq!(farm.with_state(|st| st.tasks.len()), tasks);
    sample_all(&farm);
    assert!(ready_count(&farm) > 0);
    farm.close();
}

macro_rules! conformance {
    ($engine:ident) => {
        mod $engine {
            use super::*;

            fn engine() -> (tempfile::TempDir, Engine) {
                let d = tempfile::tempdir().unwrap();
                let e = super::$engine(d.path());
                (d, e)
            }

            #[test]
            fn kv_basics() {
                let (_d, e) = engine();
                super::kv_basics(e);
            }

            #[test]
            fn kv_scan_visits_in_key_order_and_stops_at_the_first_error() {
                let (_d, e) = engine();
                super::kv_scan_visits_in_key_order_and_stops_at_the_first_error(e);
            }

            #[test]
            fn a_fused_completion_and_its_lease_are_durable_together_and_a_refused_one_changes_nothing() {
                let (_d, e) = engine();
                super::a_fused_completion_and_its_lease_are_durable_together_and_a_refused_one_changes_nothing(e);
            }

            #[test]
            fn a_run_whose_creation_was_cut_short_is_created_again() {
                let (_d, e) = engine();
                super::a_run_whose_creation_was_cut_short_is_created_again(e);
            }

            #[test]
            fn kv_survives_reopen() {
                let (_d, e) = engine();
                super::kv_survives_reopen(e);
            }

            #[test]
            fn dag_runs_in_order() {
                let (_d, e) = engine();
                super::dag_runs_in_order(e);
            }

            #[test]
            fn stale_attempts_are_rejected_and_duplicates_acknowledged() {
                let (_d, e) = engine();
                super::stale_attempts_are_rejected_and_duplicates_acknowledged(e);
            }

            #[test]
            fn retries_then_dead_letters() {
                let (_d, e) = engine();
                super::retries_then_dead_letters(e);
            }

            #[test]
            fn backoff_delays_a_retry() {
                let (_d, e) = engine();
                super::backoff_delays_a_retry(e);
            }

            #[test]
            fn a_dataset_folder_removed_under_its_database_is_refused() {
                let (_d, e) = engine();
                super::a_dataset_folder_removed_under_its_database_is_refused(e);
            }

            #[test]
            fn restart_keeps_results_and_refreshes_leases() {
                let (_d, e) = engine();
                super::restart_keeps_results_and_refreshes_leases(e);
            }
        }
    };
}

conformance!(memory);
conformance!(sled);
