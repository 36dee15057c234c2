//! The farm end to end, in processes on loopback: a coordinator and pull workers (`garmentfarm-testbin`, the
//! real main with deterministic test executors) make a small dataset; a worker killed mid-task has its task
//! re-leased and completed once; a worker stopped past its lease is rejected when it comes back; 1 and 3
//! workers and a killed-and-resumed `run` give the same bytes as an uninterrupted `run`; a scrape of the
//! coordinator's Prometheus metrics agrees with what the run did.

use garmentfarm::farm::core::Farm;
use garmentfarm::farm::record::TaskState;
use garmentfarm::farm::FarmPaths;
use gf_tests::farm_support::{
    assert_same_dataset, coordinator_args, http_get, metric_sum, parse_metrics, read_addr, task_events, wait_for,
    worker_args, write_run_files, Proc,
};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_garmentfarm-testbin");
/// Every wait of these tests is bounded by this (a loaded 2-core machine is slow, never stuck).
const LIMIT: Duration = Duration::from_secs(240);

/// A dataset of 6 garments has more files than one per garment and stage.
const DATASET_FILES: usize = 6 * 6 + 1;

fn bin() -> PathBuf {
    PathBuf::from(BIN)
}

fn config() -> Value {
    config_with_lease(2.0)
}

fn config_with_lease(lease_seconds: f64) -> Value {
    json!({
        "seed": 11,
        "templates": [{"builtin": "tee_basic", "count": 3}, {"builtin": "skirt_flared", "count": 3}],
        "stages": ["sample", "drape", "scan", "render"],
        "lease_seconds": lease_seconds,
        "max_attempts": 50,
        "backoff_seconds": {"base": 0.05, "max": 0.3},
    })
}

/// An uninterrupted `run --jobs 1` of `config` into `<dir>/ds`.
fn reference(dir: &Path, config: &Path) -> PathBuf {
    let out = dir.join("ds");
    let args: Vec<String> =
        ["run", "--quiet", "--jobs", "1", &config.display().to_string(), "-o", &out.display().to_string()]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let mut p = Proc::start(&bin(), &args, &dir.join("run.log"), &[]);
    let st = p.wait(LIMIT);
    assert!(st.success(), "reference run failed:\n{}", p.log_text());
    out
}

/// Open a finished run's store and return (state, error classes and workers) of a task.
fn task_record(data: &Path, task: &str) -> (TaskState, Vec<(String, String)>) {
    let store = garmentfarm::farm::run::open_store(&FarmPaths::new(data, None)).unwrap();
    let farm = Farm::inspect(store, FarmPaths::new(data, None)).unwrap();
    let r = farm.with_state(|st| {
        let t = st.tasks.iter().find(|t| t.id.to_string() == task).expect("task of the run");
        (t.rec.state.clone(), t.rec.errors.iter().map(|e| (e.class.clone(), e.worker.clone())).collect())
    });
    farm.close();
    r
}

fn all_done(data: &Path) {
    let store = garmentfarm::farm::run::open_store(&FarmPaths::new(data, None)).unwrap();
    let farm = Farm::inspect(store, FarmPaths::new(data, None)).unwrap();
    assert!(farm.is_complete());
    farm.close();
}

#[test]
fn two_workers_make_the_dataset_and_a_killed_workers_task_is_redone_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(d, &config());
    let want = reference(&d.join("ref"), &cfg);
    let data = d.join("farm").join("ds");
    let addr_file = d.join("addr");
    let mut args = coordinator_args(&cfg, &data, &token, &addr_file, "127.0.0.1:0");
    args.push("--exit-when-done".into());
    let mut coord = Proc::start(&bin(), &args, &d.join("coordinator.log"), &[]);
    let addr = read_addr(&addr_file, &mut coord);
    // A is slow, so it is surely mid-task when killed; B does the rest.
    let mut a = Proc::start(
        &bin(),
        &worker_args(&addr, &token, "A", &d.join("sa")),
        &d.join("a.log"),
        &[("GF_TEST_SLEEP_MS", "5000".into())],
    );
    let (task, attempt) = wait_for("worker A to lease a task", LIMIT, || task_events(&a, "leased").into_iter().next());
    let mut b = Proc::start(
        &bin(),
        &worker_args(&addr, &token, "B", &d.join("sb")),
        &d.join("b.log"),
        &[("GF_TEST_SLEEP_MS", "50".into())],
    );
    a.signal("KILL");
    a.wait(LIMIT);
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    assert!(b.wait(LIMIT).success(), "worker B:\n{}", b.log_text());
    all_done(&data);
    // The killed attempt expired and the task was completed once, by B, with a later attempt.
    let (state, errors) = task_record(&data, &task);
    let TaskState::Done { attempt: accepted, .. } = state else { panic!("{task} is {state:?}") };
    assert!(accepted > attempt, "{task}: accepted attempt {accepted} after killed attempt {attempt}");
    assert!(errors.contains(&("expired".to_owned(), "A".to_owned())), "{errors:?}");
    let acks: Vec<u32> =
        task_events(&b, "completion acknowledged").into_iter().filter(|(t, _)| *t == task).map(|(_, a)| a).collect();
    assert_eq!(acks, vec![accepted], "B acknowledged {task} once, as the accepted attempt");
    assert!(task_events(&a, "completion acknowledged").iter().all(|(t, _)| *t != task));
    assert_same_dataset(&want, &data, DATASET_FILES);
}

#[test]
fn a_worker_stopped_past_its_lease_is_rejected_when_it_comes_back() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(d, &config());
    let want = reference(&d.join("ref"), &cfg);
    let data = d.join("farm").join("ds");
    let addr_file = d.join("addr");
    let mut coord = Proc::start(
        &bin(),
        &coordinator_args(&cfg, &data, &token, &addr_file, "127.0.0.1:0"),
        &d.join("coordinator.log"),
        &[],
    );
    let addr = read_addr(&addr_file, &mut coord);
    let mut a = Proc::start(
        &bin(),
        &worker_args(&addr, &token, "A", &d.join("sa")),
        &d.join("a.log"),
        &[("GF_TEST_SLEEP_MS", "3000".into())],
    );
    let (task, attempt) = wait_for("worker A to lease a task", LIMIT, || task_events(&a, "leased").into_iter().next());
    a.signal("STOP");
    let mut b = Proc::start(
        &bin(),
        &worker_args(&addr, &token, "B", &d.join("sb")),
        &d.join("b.log"),
        &[("GF_TEST_SLEEP_MS", "50".into())],
    );
    // B takes the task over once A's lease lapses, and completes it.
    let accepted = wait_for("B to complete A's task", LIMIT, || {
        task_events(&b, "completion acknowledged").into_iter().find(|(t, _)| *t == task).map(|(_, at)| at)
    });
    assert!(accepted > attempt);
    a.signal("CONT");
    // A comes back with its stale attempt: rejected (its heartbeat or its delivery), never accepted.
    wait_for("A to learn it lost the lease", LIMIT, || {
        let log = a.log_text();
        (log.contains("heartbeat rejected: the lease is lost") || log.contains("lease lost: attempt rejected as stale"))
            .then_some(())
    });
    assert!(a.wait(LIMIT).success(), "worker A:\n{}", a.log_text());
    assert!(b.wait(LIMIT).success(), "worker B:\n{}", b.log_text());
    coord.signal("TERM");
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    assert!(task_events(&a, "completion acknowledged").iter().all(|(t, _)| *t != task));
    let (state, _) = task_record(&data, &task);
    assert!(matches!(state, TaskState::Done { attempt, .. } if attempt == accepted), "{state:?}");
    assert_same_dataset(&want, &data, DATASET_FILES);
}

#[test]
fn three_workers_give_the_same_bytes_as_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(d, &config());
    let want = reference(&d.join("ref"), &cfg);
    let data = d.join("farm").join("ds");
    let addr_file = d.join("addr");
    let mut args = coordinator_args(&cfg, &data, &token, &addr_file, "127.0.0.1:0");
    args.push("--exit-when-done".into());
    let mut coord = Proc::start(&bin(), &args, &d.join("coordinator.log"), &[]);
    let addr = read_addr(&addr_file, &mut coord);
    let mut workers: Vec<Proc> = (0..3)
        .map(|i| {
            Proc::start(
                &bin(),
                &worker_args(&addr, &token, &format!("w{i}"), &d.join(format!("s{i}"))),
                &d.join(format!("w{i}.log")),
                &[],
            )
        })
        .collect();
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    for w in &mut workers {
        assert!(w.wait(LIMIT).success(), "worker:\n{}", w.log_text());
    }
    let done: usize = workers.iter().map(|w| w.events("completion acknowledged").len()).sum();
    assert_eq!(done, 6 * 3, "every leased task acknowledged once");
    assert_same_dataset(&want, &data, DATASET_FILES);
    let props: Value = serde_json::from_slice(&std::fs::read(data.join("dataset_properties.json")).unwrap()).unwrap();
    assert_eq!(props["frozen"], true);
    assert_eq!(props["size"], 6);
    for l in
        ["crashes", "fast_finish", "intersect_colliders", "intersect_self", "pattern_loading", "static_equilibrium"]
    {
        assert!(props["sim"]["stats"]["fails"][l].is_array(), "sim.stats.fails.{l}");
    }
}

#[test]
fn a_killed_run_resumes_to_the_same_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, _) = write_run_files(d, &config());
    let want = reference(&d.join("ref"), &cfg);
    let data = d.join("resumed").join("ds");
    let args: Vec<String> = [
        "--log-format",
        "json",
        "run",
        "--quiet",
        "--jobs",
        "2",
        &cfg.display().to_string(),
        "-o",
        &data.display().to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let slow = [("GF_TEST_SLEEP_MS", "300".to_owned())];
    let mut p = Proc::start(&bin(), &args, &d.join("run1.log"), &slow);
    wait_for("some tasks to complete", LIMIT, || (p.events("completion acknowledged").len() >= 3).then_some(()));
    p.signal("KILL");
    p.wait(LIMIT);
    let mut p = Proc::start(&bin(), &args, &d.join("run2.log"), &[]);
    assert!(p.wait(LIMIT).success(), "resumed run:\n{}", p.log_text());
    assert_same_dataset(&want, &data, DATASET_FILES);
    // The dataset folder holds only datapoint folders and files (the database is beside it).
    for e in std::fs::read_dir(&data).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            assert!(p.join("specification.json").exists(), "{} is not a datapoint", p.display());
        }
    }
}

#[test]
fn a_terminated_worker_gives_its_lease_back_and_exits_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A long lease: the lease is given back, never lapses, even on a slow machine.
    let (cfg, token) = write_run_files(d, &config_with_lease(30.0));
    let data = d.join("farm").join("ds");
    let addr_file = d.join("addr");
    let mut args = coordinator_args(&cfg, &data, &token, &addr_file, "127.0.0.1:0");
    args.push("--exit-when-done".into());
    let mut coord = Proc::start(&bin(), &args, &d.join("coordinator.log"), &[]);
    let addr = read_addr(&addr_file, &mut coord);
    let mut a = Proc::start(
        &bin(),
        &worker_args(&addr, &token, "A", &d.join("sa")),
        &d.join("a.log"),
        &[("GF_TEST_SLEEP_MS", "60000".into())],
    );
    let (task, attempt) = wait_for("worker A to lease a task", LIMIT, || task_events(&a, "leased").into_iter().next());
    a.signal("TERM");
    // Long before its one-minute task would end: the lease is given back and the worker exits 0.
    assert!(a.wait(LIMIT).success(), "worker A:\n{}", a.log_text());
    assert!(a.log_text().contains("giving the lease back"));
    let mut b = Proc::start(&bin(), &worker_args(&addr, &token, "B", &d.join("sb")), &d.join("b.log"), &[]);
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    assert!(b.wait(LIMIT).success(), "worker B:\n{}", b.log_text());
    let (state, errors) = task_record(&data, &task);
    assert!(matches!(state, TaskState::Done { attempt: a2, .. } if a2 > attempt), "{state:?}");
    assert_eq!(errors.first(), Some(&("abandoned".to_owned(), "A".to_owned())), "{errors:?}");
}

/// Every file of a dataset folder as (relative path, bytes).
fn files(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    gf_tests::tree(dir).into_iter().collect()
}

#[test]
fn requeue_over_grpc_runs_the_flagged_drapes_again_with_new_settings() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(d, &config());
    let data = d.join("farm").join("ds");
    let addr_file = d.join("addr");
    let mut coord =
        Proc::start(&bin(), &coordinator_args(&cfg, &data, &token, &addr_file, "127.0.0.1:0"), &d.join("c.log"), &[]);
    let addr = read_addr(&addr_file, &mut coord);
    let mut a = Proc::start(&bin(), &worker_args(&addr, &token, "A", &d.join("sa")), &d.join("a.log"), &[]);
    assert!(a.wait(LIMIT).success(), "worker A:\n{}", a.log_text());
    let props_file = data.join("dataset_properties.json");
    let frozen = || {
        let p: Value = serde_json::from_slice(&std::fs::read(&props_file).ok()?).ok()?;
        (p["frozen"] == true).then_some(p)
    };
    let props = wait_for("the frozen properties", LIMIT, frozen);
    let flagged: Vec<String> = props["sim"]["stats"]["fails"]["static_equilibrium"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_owned())
        .collect();
    assert!(!flagged.is_empty() && flagged.len() < 6, "the test drape flags some of the 6 garments: {flagged:?}");
    let before = files(&data);

    let sim = d.join("sim.json");
    std::fs::write(&sim, r#"{"max_steps": 900}"#).unwrap();
    let url = format!("http://{addr}");
    let requeue = |extra: &[&str]| -> std::process::ExitStatus {
        let mut args: Vec<String> = ["dataset", "requeue", "--coordinator", &url, "--stage", "drape"]
            .iter()
            .chain(extra)
            .map(|s| s.to_string())
            .collect();
        args.extend(["--token-file".into(), token.display().to_string()]);
        let mut p = Proc::start(&bin(), &args, &d.join("requeue.log"), &[]);
        p.wait(LIMIT)
    };
    // A bad settings file never reaches the coordinator; nothing matched changes nothing.
    std::fs::write(d.join("bad.json"), r#"{"max_steps": -1}"#).unwrap();
    assert_eq!(
        requeue(&["--flag", "static_equilibrium", "--sim", &d.join("bad.json").display().to_string()]).code(),
        Some(2)
    );
    assert!(requeue(&["--flag", "slid_off"]).success());
    assert_eq!(files(&data), before, "nothing changed yet");
    assert!(requeue(&["--flag", "static_equilibrium", "--sim", &sim.display().to_string()]).success());
    // The run is open again until a worker has run them.
    let mut b = Proc::start(&bin(), &worker_args(&addr, &token, "B", &d.join("sb")), &d.join("b.log"), &[]);
    assert!(b.wait(LIMIT).success(), "worker B:\n{}", b.log_text());
    let done = task_events(&b, "completion acknowledged");
    let mut want: Vec<(String, u32)> =
        flagged.iter().flat_map(|g| ["drape", "scan", "render"].map(|s| (format!("{g}/{s}"), 2))).collect();
    want.sort();
    let mut got = done.clone();
    got.sort();
    assert_eq!(got, want, "B ran exactly the flagged garments' drape, scan and render, as attempt 2");
    // The coordinator rewrites the properties within half a second of a change.
    let props = wait_for("the properties frozen again with the history", LIMIT, || {
        frozen().filter(|p| p["sim"]["stats"]["requeued"].is_object())
    });
    coord.signal("TERM");
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    for g in &flagged {
        assert_eq!(props["sim"]["stats"]["settings"][g], json!({"max_steps": 900}), "{g}");
        assert_eq!(props["sim"]["stats"]["requeued"][g][0]["fails"], json!(["static_equilibrium"]), "{g}");
        let (state, _) = task_record(&data, &format!("{g}/drape"));
        assert!(matches!(state, TaskState::Done { attempt: 2, .. }), "{g}: {state:?}");
    }
    let after = files(&data);
    assert_eq!(before.keys().collect::<Vec<_>>(), after.keys().collect::<Vec<_>>());
    for (path, bytes) in &before {
        let garment = path.split('/').next().unwrap();
        if path != "dataset_properties.json" && !flagged.iter().any(|g| g == garment) {
            assert_eq!(&after[path], bytes, "{path} is untouched");
        }
    }
    for g in &flagged {
        assert_ne!(after[&format!("{g}/{g}_sim.obj")], before[&format!("{g}/{g}_sim.obj")], "{g} draped again");
    }
}

/// The address a coordinator's log says its metrics are served on.
fn metrics_addr(p: &mut Proc) -> String {
    wait_for("the metrics address in the log", LIMIT, || {
        if let Ok(Some(s)) = p.child.try_wait() {
            panic!("exited ({s}) before serving metrics:\n{}", p.log_text());
        }
        p.events("metrics listening").first().and_then(|v| v["fields"]["addr"].as_str().map(str::to_owned))
    })
}

#[test]
fn a_metrics_scrape_agrees_with_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(d, &config());
    let data = d.join("farm").join("ds");
    let addr_file = d.join("addr");
    let mut args = coordinator_args(&cfg, &data, &token, &addr_file, "127.0.0.1:0");
    args.extend(["--metrics-listen".into(), "127.0.0.1:0".into()]);
    let mut coord = Proc::start(&bin(), &args, &d.join("coordinator.log"), &[]);
    let addr = read_addr(&addr_file, &mut coord);
    let maddr = metrics_addr(&mut coord);
    let (status, _) = http_get(&maddr, "/nothing");
    assert!(status.contains(" 404"), "{status}");
    // A is killed mid-task: its lease lapses once, and the task is retried by B.
    let mut a = Proc::start(
        &bin(),
        &worker_args(&addr, &token, "A", &d.join("sa")),
        &d.join("a.log"),
        &[("GF_TEST_SLEEP_MS", "5000".into())],
    );
    wait_for("worker A to lease a task", LIMIT, || task_events(&a, "leased").into_iter().next());
    a.signal("KILL");
    a.wait(LIMIT);
    let mut b = Proc::start(&bin(), &worker_args(&addr, &token, "B", &d.join("sb")), &d.join("b.log"), &[]);
    assert!(b.wait(LIMIT).success(), "worker B:\n{}", b.log_text());
    let m = wait_for("a scrape of the complete run", LIMIT, || {
        let (status, body) = http_get(&maddr, "/metrics");
        assert!(status.contains(" 200"), "{status}");
        let m = parse_metrics(&body);
        (m.get("garmentfarm_run_complete") == Some(&1.0)).then_some((m, body))
    });
    let (m, body) = m;
    let readme = std::fs::read_to_string(gf_tests::root().join("README.md")).unwrap();
    for name in garmentfarm::farm::metrics::METRIC_NAMES {
        assert!(m.keys().any(|k| k.starts_with(name)), "{name} missing from the scrape:\n{body}");
        let named = readme.contains(&format!("`{name}`")) || readme.contains(&format!("`{name}{{"));
        assert!(named, "README names {name}");
    }
    let b_acks = b.events("completion acknowledged").len() as f64;
    assert_eq!(b_acks, 18.0, "B completed every leased task");
    for stage in ["sample", "drape", "scan", "render"] {
        let st = format!("stage=\"{stage}\"");
        let done = metric_sum(&m, "garmentfarm_tasks", &[&st, "state=\"done\""]);
        assert_eq!(done, 6.0, "{stage}: every task done");
        assert_eq!(metric_sum(&m, "garmentfarm_completions_total", &[&st]), done, "{stage}: completions = done");
        assert_eq!(metric_sum(&m, "garmentfarm_tasks", &[&st]), 6.0, "{stage}: one task per garment");
        assert_eq!(metric_sum(&m, "garmentfarm_tasks_retrying", &[&st]), 0.0);
    }
    let sum = |name: &str| metric_sum(&m, name, &[]);
    // The one killed attempt is the only lease that did not complete, and it was retried once.
    assert_eq!(sum("garmentfarm_leases_total"), sum("garmentfarm_completions_total") + 1.0);
    assert_eq!(sum("garmentfarm_lease_expirations_total"), 1.0);
    assert_eq!(sum("garmentfarm_retries_total"), 1.0);
    assert_eq!(sum("garmentfarm_dead_letters_total"), 0.0);
    assert_eq!(sum("garmentfarm_refused_total"), 0.0);
    // Latencies: one observation per leased attempt handed to a worker and per accepted completion.
    let worker_leases =
        sum("garmentfarm_leases_total") - metric_sum(&m, "garmentfarm_leases_total", &["stage=\"sample\""]);
    assert_eq!(m["garmentfarm_lease_duration_seconds_count"], worker_leases);
    assert_eq!(m["garmentfarm_complete_duration_seconds_count"], 18.0);
    assert_eq!(m["garmentfarm_complete_duration_seconds_bucket{le=\"+Inf\"}"], 18.0);
    assert!(m["garmentfarm_complete_duration_seconds_sum"] > 0.0);
    assert!(m["garmentfarm_lease_duration_seconds_bucket{le=\"10.0\"}"] <= worker_leases);
    assert_eq!(m["garmentfarm_garments"], 6.0);
    assert_eq!(m["garmentfarm_workers_connected"], 2.0, "A and B were heard from within the minute");
    assert!(m["garmentfarm_db_size_bytes"] > 0.0);
    coord.signal("TERM");
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
}

#[test]
fn the_embedded_coordinator_of_run_serves_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, _) = write_run_files(d, &config());
    let data = d.join("ds");
    let args: Vec<String> = [
        "--log-format",
        "json",
        "run",
        "--quiet",
        "--jobs",
        "1",
        "--metrics-listen",
        "127.0.0.1:0",
        &cfg.display().to_string(),
        "-o",
        &data.display().to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut p = Proc::start(&bin(), &args, &d.join("run.log"), &[("GF_TEST_SLEEP_MS", "400".into())]);
    let maddr = metrics_addr(&mut p);
    // Scrape while the run goes on: some tasks done, and the counters agree with the task counts.
    let m = wait_for("a scrape with completed worker tasks", LIMIT, || {
        let m = parse_metrics(&http_get(&maddr, "/metrics").1);
        (metric_sum(&m, "garmentfarm_completions_total", &["stage=\"drape\""]) >= 2.0).then_some(m)
    });
    assert!(p.wait(LIMIT).success(), "run:\n{}", p.log_text());
    assert_eq!(m["garmentfarm_garments"], 6.0);
    assert_eq!(m["garmentfarm_run_complete"], 0.0, "scraped mid-run");
    for stage in ["drape", "scan", "render"] {
        let st = format!("stage=\"{stage}\"");
        // Task counts and counters are read a moment apart: one worker slot has at most one completion
        // in flight between the two.
        let done = metric_sum(&m, "garmentfarm_tasks", &[&st, "state=\"done\""]);
        let completions = metric_sum(&m, "garmentfarm_completions_total", &[&st]);
        assert!((completions - done).abs() <= 1.0, "{stage}: {completions} completions, {done} done");
        assert!(metric_sum(&m, "garmentfarm_leases_total", &[&st]) >= completions, "{stage}");
    }
    assert_eq!(m["garmentfarm_workers_connected"], 1.0);
}
