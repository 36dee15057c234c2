//! The farm against its faults, with processes: a worker running the real stages killed mid-drape; a worker
//! cut off the network mid-lease (network namespaces, nftables) and healed later; a slow and lossy link
//! during uploads; the disk filling up during an upload (a small tmpfs). Each ends with a dataset equal to an
//! uninterrupted run's (timing fields aside, `farm.timing_fields`), nothing lost or doubled.
//!
//! These tests need root, `ip` (iproute2), `nft` (nftables), `tc` and `mount`: `.ci/run` installs what is
//! missing, and a machine without them fails the tests.

use garmentfarm::bench::crash::dataset_tree;
use garmentfarm::farm::core::Farm;
use garmentfarm::farm::record::TaskState;
use garmentfarm::farm::FarmPaths;
use gf_tests::farm_support::{
    assert_same_dataset, coordinator_args, read_addr, task_events, wait_for, worker_args, write_run_files, Proc,
};
use gf_tests::netlab::{must, NetLab};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_garmentfarm-testbin");
/// Every wait is bounded by this (a loaded 2-core machine is slow, never stuck).
const LIMIT: Duration = Duration::from_secs(300);

fn bin() -> PathBuf {
    PathBuf::from(BIN)
}

/// [`wait_for`], with the logs of `procs` in the panic message when it times out.
fn wait_logged<T>(what: &str, procs: &[&Proc], mut f: impl FnMut() -> Option<T>) -> T {
    let start = std::time::Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        if start.elapsed() > LIMIT {
            let logs: Vec<String> =
                procs.iter().map(|p| format!("--- {}:\n{}", p.log.display(), p.log_text())).collect();
            panic!("timed out after {LIMIT:?} waiting for {what}\n{}", logs.join("\n"));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// The test executors' config: six garments, a short lease.
fn test_config() -> Value {
    json!({
        "seed": 23,
        "templates": [{"builtin": "tee_basic", "count": 3}, {"builtin": "skirt_flared", "count": 3}],
        "stages": ["sample", "drape", "scan", "render"],
        "lease_seconds": 2.0,
        "max_attempts": 50,
        "backoff_seconds": {"base": 0.05, "max": 0.3},
    })
}

/// An uninterrupted `run --jobs 1` of `config` into `<dir>/ds`, with extra environment.
fn reference(dir: &Path, config: &Path, env: &[(&str, String)]) -> PathBuf {
    let out = dir.join("ds");
    let args =
        strings(&["run", "--quiet", "--jobs", "1", &config.display().to_string(), "-o", &out.display().to_string()]);
    let mut p = Proc::start(&bin(), &args, &dir.join("run.log"), env);
    assert!(p.wait(LIMIT).success(), "reference run failed:\n{}", p.log_text());
    out
}

/// (state, error classes and workers) of every task of a finished run.
fn task_records(data: &Path) -> BTreeMap<String, (TaskState, Vec<(String, String)>)> {
    let store = garmentfarm::farm::run::open_store(&FarmPaths::new(data, None)).unwrap();
    let farm = Farm::inspect(store, FarmPaths::new(data, None)).unwrap();
    let r = farm.with_state(|st| {
        st.tasks
            .iter()
            .map(|t| {
                let errors = t.rec.errors.iter().map(|e| (e.class.clone(), e.worker.clone())).collect();
                (t.id.to_string(), (t.rec.state.clone(), errors))
            })
            .collect()
    });
    farm.close();
    r
}

/// Every leased task was acknowledged exactly once over all workers, as the attempt the store accepted.
fn assert_each_task_acknowledged_once(workers: &[&Proc], data: &Path) {
    let mut acks: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for w in workers {
        for (t, a) in task_events(w, "completion acknowledged") {
            acks.entry(t).or_default().push(a);
        }
    }
    for (task, (state, _)) in task_records(data) {
        if task.ends_with("/sample") {
            continue;
        }
        let TaskState::Done { attempt, .. } = state else { panic!("{task} is {state:?}") };
        assert_eq!(acks.get(&task), Some(&vec![attempt]), "{task}: acknowledged once, as attempt {attempt}");
    }
}

#[test]
fn a_worker_process_killed_mid_drape_with_the_real_stages_leaves_a_complete_valid_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The real drape, scan and render at a coarse mesh and a short step budget, so the run stays short.
    let cfg = json!({
        "seed": 7,
        "templates": [{"builtin": "skirt_flared", "count": 2}, {"builtin": "tee_basic", "count": 1}],
        "stages": ["sample", "drape", "scan", "render"],
        "sim": {"resolution_cm": 5.0, "max_steps": 60, "max_sewing_steps": 80},
        "render": {"size": 48},
        "lease_seconds": 2.0,
        "max_attempts": 10,
        "backoff_seconds": {"base": 0.05, "max": 0.3},
    });
    let (cfg, token) = write_run_files(d, &cfg);
    // `GF_TESTBIN_STAGES=real`: the test binary registers no test executors, so it is `garmentfarm` itself.
    let real = [("GF_TESTBIN_STAGES", "real".to_owned())];
    let want = reference(&d.join("ref"), &cfg, &real);
    let data = d.join("farm").join("ds");
    let addr_file = d.join("addr");
    let mut args = coordinator_args(&cfg, &data, &token, &addr_file, "127.0.0.1:0");
    args.push("--exit-when-done".into());
    let mut coord = Proc::start(&bin(), &args, &d.join("coordinator.log"), &real);
    let addr = read_addr(&addr_file, &mut coord);
    let mut a = Proc::start(&bin(), &worker_args(&addr, &token, "A", &d.join("sa")), &d.join("a.log"), &real);
    let (task, attempt) = wait_for("worker A to lease a drape", LIMIT, || task_events(&a, "leased").into_iter().next());
    assert!(task.ends_with("/drape"), "the first leased task is a drape: {task}");
    // The drape runs for seconds; its output folder exists once the inputs are fetched.
    let garment = task.trim_end_matches("/drape");
    let out = d.join("sa").join(format!("{garment}-drape-{attempt}")).join("out");
    wait_for("A to start draping", LIMIT, || out.exists().then_some(()));
    std::thread::sleep(Duration::from_millis(500));
    a.signal("KILL");
    a.wait(LIMIT);
    assert!(task_events(&a, "completion acknowledged").is_empty(), "A was killed before delivering anything");
    let mut b = Proc::start(&bin(), &worker_args(&addr, &token, "B", &d.join("sb")), &d.join("b.log"), &real);
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    assert!(b.wait(LIMIT).success(), "worker B:\n{}", b.log_text());
    let records = task_records(&data);
    let (state, errors) = &records[&task];
    let TaskState::Done { attempt: accepted, .. } = state else { panic!("{task} is {state:?}") };
    assert!(*accepted > attempt, "{task}: accepted attempt {accepted} after the killed attempt {attempt}");
    assert!(errors.contains(&("expired".to_owned(), "A".to_owned())), "{errors:?}");
    assert_each_task_acknowledged_once(&[&a, &b], &data);
    // Every datapoint complete and valid, its meshes measured again.
    let d_s = data.display().to_string();
    assert_eq!(gf_tests::garmentfarm(&["dataset", "validate", "--deep", &d_s]), 0, "validate --deep {d_s}");
    // The same bytes as the uninterrupted run: 3 datapoints of 10 files, and the properties.
    assert_same_dataset(&want, &data, 3 * 10 + 1);
}

/// A coordinator in the lab's coordinator namespace on an ephemeral port, and its port.
fn lab_coordinator(
    lab: &NetLab,
    d: &Path,
    cfg: &Path,
    token: &Path,
    data: &Path,
    exit_when_done: bool,
) -> (Proc, String) {
    let addr_file = d.join("addr");
    let mut args = coordinator_args(cfg, data, token, &addr_file, "0.0.0.0:0");
    if exit_when_done {
        args.push("--exit-when-done".into());
    }
    let mut coord = Proc::start(
        Path::new("ip"),
        &NetLab::exec_args(lab.coordinator_ns(), &bin(), &args),
        &d.join("coordinator.log"),
        &[],
    );
    let addr = read_addr(&addr_file, &mut coord);
    let port = addr.rsplit_once(':').map(|(_, p)| p.to_owned()).unwrap();
    (coord, port)
}

/// Worker `i` of the lab, reaching the coordinator over its own veth pair.
fn lab_worker(lab: &NetLab, i: usize, port: &str, d: &Path, token: &Path, id: &str, env: &[(&str, String)]) -> Proc {
    let addr = format!("{}:{port}", lab.workers[i].coordinator_ip);
    let args = worker_args(&addr, token, id, &d.join(format!("s{id}")));
    Proc::start(
        Path::new("ip"),
        &NetLab::exec_args(&lab.workers[i].ns, &bin(), &args),
        &d.join(format!("{id}.log")),
        env,
    )
}

#[test]
fn a_worker_cut_off_mid_lease_loses_it_and_its_late_delivery_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(d, &test_config());
    let want = reference(&d.join("ref"), &cfg, &[]);
    let lab = NetLab::new(2);
    let data = d.join("farm").join("ds");
    // The coordinator runs until stopped: it must be there when A comes back, after the run is complete.
    let (mut coord, port) = lab_coordinator(&lab, d, &cfg, &token, &data, false);
    // A's task takes 3 s, longer than the lease: it ends while A is cut off.
    let mut a = lab_worker(&lab, 0, &port, d, &token, "A", &[("GF_TEST_SLEEP_MS", "3000".into())]);
    let (task, attempt) =
        wait_logged("worker A to lease a task", &[&a, &coord], || task_events(&a, "leased").into_iter().next());
    lab.cut(0);
    let mut b = lab_worker(&lab, 1, &port, d, &token, "B", &[("GF_TEST_SLEEP_MS", "50".into())]);
    // A's lease lapses; B takes the task over and delivers it.
    let accepted = wait_logged("B to complete A's task", &[&a, &b, &coord], || {
        task_events(&b, "completion acknowledged").into_iter().find(|(t, _)| *t == task).map(|(_, at)| at)
    });
    assert!(accepted > attempt);
    // A has finished its run meanwhile and is still trying to deliver it; heal the link.
    std::thread::sleep(Duration::from_millis(1500));
    assert!(task_events(&a, "completion acknowledged").is_empty(), "A could not deliver while cut off");
    lab.heal(0);
    wait_logged("A's late delivery to be refused", &[&a, &b, &coord], || {
        let log = a.log_text();
        (log.contains("lease lost: attempt rejected as stale") || log.contains("heartbeat rejected: the lease is lost"))
            .then_some(())
    });
    assert!(a.wait(LIMIT).success(), "worker A:\n{}", a.log_text());
    assert!(b.wait(LIMIT).success(), "worker B:\n{}", b.log_text());
    coord.signal("TERM");
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    let records = task_records(&data);
    let (state, errors) = &records[&task];
    assert!(matches!(state, TaskState::Done { attempt, .. } if *attempt == accepted), "{state:?}");
    assert!(errors.contains(&("expired".to_owned(), "A".to_owned())), "{errors:?}");
    assert!(task_events(&a, "completion acknowledged").iter().all(|(t, _)| *t != task), "A's attempt never accepted");
    assert_each_task_acknowledged_once(&[&a, &b], &data);
    assert_same_dataset(&want, &data, 6 * 6);
}

#[test]
fn a_run_completes_over_a_slow_lossy_link() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(d, &test_config());
    // Meshes of 512 KiB: each drape upload is hundreds of packets on the slow link.
    let pad = [("GF_TEST_PAD_KB", "512".to_owned())];
    let want = reference(&d.join("ref"), &cfg, &pad);
    let lab = NetLab::new(2);
    let data = d.join("farm").join("ds");
    let (mut coord, port) = lab_coordinator(&lab, d, &cfg, &token, &data, true);
    for i in 0..2 {
        lab.slow(i, "8mbit", 3);
    }
    let mut workers: Vec<Proc> =
        (0..2).map(|i| lab_worker(&lab, i, &port, d, &token, &format!("w{i}"), &pad)).collect();
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    for w in &mut workers {
        assert!(w.wait(LIMIT).success(), "worker:\n{}", w.log_text());
    }
    // The links did lose packets (the loss rules count what they dropped).
    let dropped: u64 = (0..2)
        .flat_map(|i| {
            let rules = lab.ruleset(i);
            rules
                .split("packets ")
                .skip(1)
                .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
                .collect::<Vec<_>>()
        })
        .sum();
    assert!(dropped > 0, "no packet was dropped:\n{}", lab.ruleset(0));
    assert_each_task_acknowledged_once(&[&workers[0], &workers[1]], &data);
    assert_same_dataset(&want, &data, 6 * 6);
}

/// A tmpfs mounted for one test, unmounted on drop (panics included).
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, size: &str) -> Tmpfs {
        std::fs::create_dir_all(dir).unwrap();
        must("mount", &["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs", &dir.display().to_string()]);
        Tmpfs(dir.to_owned())
    }

    fn available(&self) -> u64 {
        let out = std::process::Command::new("df").args(["-B1", "--output=avail"]).arg(&self.0).output().unwrap();
        String::from_utf8_lossy(&out.stdout).lines().nth(1).and_then(|l| l.trim().parse().ok()).unwrap()
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

/// Files below `dir` whose name says they are partial or temporary (`.<name>.part`, `.<name>.tmp-<pid>`).
fn temp_files(dir: &Path) -> Vec<String> {
    dataset_tree(dir)
        .unwrap()
        .into_keys()
        .filter(|k| k.rsplit('/').next().is_some_and(|n| n.starts_with('.')))
        .collect()
}

#[test]
fn a_full_disk_during_an_upload_is_retried_and_nothing_partial_lands() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(d, &test_config());
    // Drape meshes of 1 MiB: more than the room left on the full disk.
    let pad = [("GF_TEST_PAD_KB", "1024".to_owned())];
    let want = reference(&d.join("ref"), &cfg, &pad);
    // The dataset and its database folder (staged uploads) on a small tmpfs; the task store stays on the
    // ordinary disk (a symlink), so a full disk hits the uploads, not the store.
    let fs = Tmpfs::mount(&d.join("fs"), "16m");
    let data = fs.0.join("ds");
    let db = fs.0.join("ds.garmentfarm-db");
    std::fs::create_dir_all(&db).unwrap();
    std::fs::create_dir_all(d.join("store")).unwrap();
    std::os::unix::fs::symlink(d.join("store"), db.join("store")).unwrap();
    let addr_file = d.join("addr");
    let mut args = coordinator_args(&cfg, &data, &token, &addr_file, "127.0.0.1:0");
    args.push("--exit-when-done".into());
    let mut coord = Proc::start(&bin(), &args, &d.join("coordinator.log"), &[]);
    let addr = read_addr(&addr_file, &mut coord);
    // Sampling (in the coordinator) first, then fill the disk but for 256 KiB.
    wait_for("the six designs", LIMIT, || {
        let n = std::fs::read_dir(&data)
            .ok()?
            .filter(|e| e.as_ref().is_ok_and(|e| e.path().join("specification.json").exists()))
            .count();
        (n == 6).then_some(())
    });
    std::thread::sleep(Duration::from_millis(1000));
    let filler = fs.0.join("filler");
    let room = fs.available().saturating_sub(256 << 10);
    must("fallocate", &["-l", &room.to_string(), &filler.display().to_string()]);
    assert!(fs.available() < 300 << 10, "the disk is full: {} bytes left", fs.available());
    let mut w = Proc::start(&bin(), &worker_args(&addr, &token, "w", &d.join("sw")), &d.join("w.log"), &pad);
    let failure = wait_for("an upload to hit the full disk", LIMIT, || {
        coord.events("file failure").into_iter().find_map(|v| v["fields"]["error"].as_str().map(str::to_owned))
    });
    assert!(failure.contains("No space left on device"), "{failure}");
    // The coordinator keeps serving (a status call), and nothing partial is in the dataset.
    let url = format!("http://{addr}");
    let t = token.display().to_string();
    assert_eq!(gf_tests::garmentfarm(&["status", "--coordinator", &url, "--token-file", &t, "--json"]), 0);
    let tree = dataset_tree(&data).unwrap();
    assert!(!tree.keys().any(|k| k.ends_with("_sim.obj")), "no mesh landed while the disk was full");
    assert!(temp_files(&data).is_empty(), "{:?}", temp_files(&data));
    assert!(task_events(&w, "completion acknowledged").is_empty());
    // Room again: the upload is retried and the run completes.
    std::fs::remove_file(&filler).unwrap();
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    assert!(w.wait(LIMIT).success(), "worker:\n{}", w.log_text());
    assert!(w.log_text().contains("\"call\":\"upload\""), "the worker retried its upload");
    assert_each_task_acknowledged_once(&[&w], &data);
    assert!(temp_files(&data).is_empty(), "{:?}", temp_files(&data));
    let staging = db.join("staging");
    assert!(!staging.exists() || temp_files(&staging).is_empty(), "{:?}", temp_files(&staging));
    assert_same_dataset(&want, &data, 6 * 6);
}
