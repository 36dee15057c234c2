//! `garmentfarm bench crash`: the crash stress. It makes a dataset twice with the same config: once
//! uninterrupted (`garmentfarm run`), once by a coordinator process killed with SIGKILL at random moments
//! (`--kills` times) while worker processes keep pulling. Then it checks that the two datasets are the same
//! bytes (timing fields aside), that every completion a worker saw acknowledged is the accepted attempt in
//! the final store (no acknowledged result lost, no task with two accepted attempts), and that every task
//! finished. The processes are this executable, so a build with more executors stresses more stages.

use crate::cli_farm::BenchCrashArgs;
use crate::dataset::layout::PROPERTIES_FILE;
use crate::farm::config::RunConfig;
use crate::farm::core::Farm;
use crate::farm::dataset_props::without_timings;
use crate::farm::record::TaskState;
use crate::farm::FarmPaths;
use crate::CommandError;
use rand::Rng;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct CrashReport {
    pub kills: u32,
    pub tasks: usize,
    pub acknowledged: usize,
    pub seconds: f64,
    pub dir: PathBuf,
}

impl CrashReport {
    pub fn text(&self) -> String {
        format!(
            "crash stress: {} coordinator kills, {} tasks, {} acknowledged completions checked, datasets equal, \
             in {:.1} s",
            self.kills, self.tasks, self.acknowledged, self.seconds
        )
    }
}

fn fail(msg: impl Into<String>) -> CommandError {
    CommandError::Other(anyhow::anyhow!(msg.into()))
}

fn exe() -> Result<PathBuf, CommandError> {
    std::env::current_exe().map_err(|e| fail(format!("own executable: {e}")))
}

fn log_file(dir: &Path, name: &str) -> Result<Stdio, CommandError> {
    let p = dir.join(name);
    let f = std::fs::OpenOptions::new().create(true).append(true).open(&p).map_err(|e| CommandError::io(&p, e))?;
    Ok(Stdio::from(f))
}

/// Every file below `dir`: relative path -> bytes (the properties file without its timing fields).
pub fn dataset_tree(dir: &Path) -> Result<BTreeMap<String, Vec<u8>>, CommandError> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) -> std::io::Result<()> {
        for e in std::fs::read_dir(dir)? {
            let p = e?.path();
            if p.is_dir() {
                walk(base, &p, out)?;
            } else {
                let rel = p.strip_prefix(base).unwrap_or(&p).to_string_lossy().into_owned();
                let mut bytes = std::fs::read(&p)?;
                if rel == PROPERTIES_FILE {
                    let v: Value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
                    bytes = serde_json::to_vec(&without_timings(&v)).unwrap_or_default();
                }
                out.insert(rel, bytes);
            }
        }
        Ok(())
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out).map_err(|e| CommandError::io(dir, e))?;
    Ok(out)
}

/// The first difference between two dataset trees, if any.
pub fn tree_difference(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>) -> Option<String> {
    for (k, v) in a {
        match b.get(k) {
            None => return Some(format!("{k} only in the first")),
            Some(w) if w != v => return Some(format!("{k} differs")),
            _ => {}
        }
    }
    b.keys().find(|k| !a.contains_key(*k)).map(|k| format!("{k} only in the second"))
}

/// Completions the workers saw acknowledged: (task, attempt), from their JSON logs.
pub fn acknowledged(logs: &[PathBuf]) -> Vec<(String, u32)> {
    let mut out = Vec::new();
    for l in logs {
        let Ok(text) = std::fs::read_to_string(l) else { continue };
        for line in text.lines() {
            let Ok(v) = serde_json::from_str::<Value>(line) else { continue };
            if v["fields"]["message"] != "completion acknowledged" {
                continue;
            }
            let span = &v["span"];
            if let (Some(t), Some(a)) = (span["task"].as_str(), span["attempt"].as_u64()) {
                out.push((t.to_owned(), a as u32));
            }
        }
    }
    out
}

/// Check a finished run's store against the acknowledged completions: every acknowledged attempt is the
/// accepted one, and every task is finished. Returns the number of tasks.
pub fn check_store(paths: &FarmPaths, acked: &[(String, u32)]) -> Result<usize, CommandError> {
    let store = crate::farm::run::open_store(paths)?;
    let farm = Farm::inspect(store, paths.clone())?;
    let result = farm.with_state(|st| {
        let mut accepted = BTreeMap::new();
        for t in &st.tasks {
            match &t.rec.state {
                TaskState::Done { attempt, .. } => {
                    accepted.insert(t.id.to_string(), *attempt);
                }
                TaskState::Skipped => {}
                other => return Err(format!("task {} is {} after the run", t.id, other.name())),
            }
        }
        for (task, attempt) in acked {
            match accepted.get(task) {
                Some(a) if a == attempt => {}
                Some(a) => {
                    return Err(format!("task {task}: attempt {attempt} was acknowledged but attempt {a} is accepted"))
                }
                None => {
                    return Err(format!("task {task}: attempt {attempt} was acknowledged but the task is not done"))
                }
            }
        }
        Ok(st.tasks.len())
    });
    farm.close();
    result.map_err(fail)
}

fn wait_timeout(child: &mut Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Ok(Some(s)) = child.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

/// The config the stress uses when none is given: the demo dataset with short leases.
fn default_config(dir: &Path) -> Result<PathBuf, CommandError> {
    let leased = gf_worker::executors().stages();
    let demo = RunConfig::demo(&leased)?;
    let v = json!({
        "seed": 7,
        "templates": demo.templates.iter().map(|t| json!({"builtin": t.name, "count": 6})).collect::<Vec<_>>(),
        "stages": demo.stages.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        "lease_seconds": 2,
        "max_attempts": 1000,
        "backoff_seconds": {"base": 0.05, "max": 0.5},
    });
    let p = dir.join("config.json");
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap_or_default()).map_err(|e| CommandError::io(&p, e))?;
    Ok(p)
}

/// Run the stress; the scratch folder is removed on success and kept (and named) on failure.
pub fn stress(args: &BenchCrashArgs) -> Result<CrashReport, CommandError> {
    let dir = match &args.dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!(
            "garmentfarm-crash-{}-{}",
            std::process::id(),
            crate::farm::run::random_token()
        )),
    };
    std::fs::create_dir_all(&dir).map_err(|e| CommandError::io(&dir, e))?;
    let mut children: Vec<Child> = Vec::new();
    let r = stress_in(args, &dir, &mut children);
    for c in &mut children {
        let _ = c.kill();
        let _ = c.wait();
    }
    match r {
        Ok(rep) => {
            if args.dir.is_none() {
                let _ = std::fs::remove_dir_all(&dir);
            }
            Ok(rep)
        }
        Err(e) => Err(fail(format!("{e} (logs and data kept in {})", dir.display()))),
    }
}

fn stress_in(args: &BenchCrashArgs, dir: &Path, children: &mut Vec<Child>) -> Result<CrashReport, CommandError> {
    let start = Instant::now();
    let deadline = start + Duration::from_secs(args.timeout);
    let exe = exe()?;
    let config = match &args.config {
        Some(c) => std::fs::canonicalize(c).map_err(|e| CommandError::io(c, e))?,
        None => default_config(dir)?,
    };
    // 1. The reference: one uninterrupted run.
    let reference = dir.join("reference").join("ds");
    let st = Command::new(&exe)
        .args(["run", "--quiet", "--jobs", "2"])
        .arg(&config)
        .arg("-o")
        .arg(&reference)
        .stdout(Stdio::null())
        .stderr(log_file(dir, "reference.log")?)
        .status()
        .map_err(|e| fail(format!("reference run: {e}")))?;
    if !st.success() {
        return Err(fail(format!("the reference run failed ({st})")));
    }
    // 2. The crashed run.
    let data = dir.join("crashed").join("ds");
    let token = dir.join("token");
    std::fs::write(&token, crate::farm::run::random_token()).map_err(|e| CommandError::io(&token, e))?;
    let addr_file = dir.join("addr");
    let coordinator = |listen: &str, exit_when_done: bool| -> Result<Child, CommandError> {
        let mut c = Command::new(&exe);
        c.args(["--log-format", "json", "coordinator", "--listen", listen, "--sample-threads", "2"])
            .arg("--config")
            .arg(&config)
            .arg("--data")
            .arg(&data)
            .arg("--token-file")
            .arg(&token)
            .arg("--addr-file")
            .arg(&addr_file)
            .stdout(Stdio::null())
            .stderr(log_file(dir, "coordinator.log")?);
        if exit_when_done {
            c.arg("--exit-when-done");
        }
        c.spawn().map_err(|e| fail(format!("start the coordinator: {e}")))
    };
    let mut coord = coordinator("127.0.0.1:0", false)?;
    let addr = loop {
        if let Ok(a) = std::fs::read_to_string(&addr_file) {
            break a.trim().to_owned();
        }
        if let Ok(Some(s)) = coord.try_wait() {
            return Err(fail(format!("the coordinator exited at start ({s})")));
        }
        if Instant::now() > deadline {
            return Err(fail("the coordinator did not start"));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let leased = !gf_worker::executors().is_empty();
    let mut logs = Vec::new();
    if leased {
        for w in 0..args.workers {
            let name = format!("worker-{w}.log");
            logs.push(dir.join(&name));
            let child = Command::new(&exe)
                .args(["--log-format", "json", "worker", "--jobs", "1", "--give-up-after", "120"])
                .arg("--coordinator")
                .arg(format!("http://{addr}"))
                .arg("--token-file")
                .arg(&token)
                .arg("--worker-id")
                .arg(format!("stress-{w}"))
                .arg("--scratch")
                .arg(dir.join(format!("scratch-{w}")))
                // The acknowledged completions checked below are debug lines of the worker.
                .env("RUST_LOG", "info,gf_worker=debug")
                .stdout(Stdio::null())
                .stderr(log_file(dir, &name)?)
                .spawn()
                .map_err(|e| fail(format!("start a worker: {e}")))?;
            children.push(child);
        }
    }
    let mut rng = rand::thread_rng();
    let mut kills = 0;
    while kills < args.kills {
        if Instant::now() > deadline {
            return Err(fail(format!("timed out after {kills} kills")));
        }
        std::thread::sleep(Duration::from_millis(rng.gen_range(20..args.max_life_ms.max(21))));
        let _ = coord.kill();
        let _ = coord.wait();
        kills += 1;
        coord = coordinator(&addr, false)?;
    }
    let _ = coord.kill();
    let _ = coord.wait();
    // 3. Let it finish.
    let mut last = coordinator(&addr, true)?;
    let left = deadline.saturating_duration_since(Instant::now());
    match wait_timeout(&mut last, left) {
        Some(s) if s.success() => {}
        Some(s) => return Err(fail(format!("the last coordinator failed ({s})"))),
        None => {
            children.push(last);
            return Err(fail("the run did not finish in time"));
        }
    }
    for c in children.iter_mut() {
        if wait_timeout(c, Duration::from_secs(30)).is_none() {
            return Err(fail("a worker did not exit after the run was complete"));
        }
    }
    // 4. Check.
    let acked = acknowledged(&logs);
    let tasks = check_store(&FarmPaths::new(&data, None), &acked)?;
    let (a, b) = (dataset_tree(&reference)?, dataset_tree(&data)?);
    if let Some(d) = tree_difference(&a, &b) {
        return Err(fail(format!("the crashed run's dataset differs from the uninterrupted one: {d}")));
    }
    Ok(CrashReport {
        kills,
        tasks,
        acknowledged: acked.len(),
        seconds: start.elapsed().as_secs_f64(),
        dir: dir.to_owned(),
    })
}

/// `garmentfarm bench crash`: run the [`stress`] and print its report.
pub fn run(args: &BenchCrashArgs) -> Result<(), CommandError> {
    let r = stress(args)?;
    println!("{}", r.text());
    Ok(())
}
