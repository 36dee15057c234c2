//! Support of the farm tests: a deterministic test executor for the leased stages (a test double: it writes
//! files derived from its inputs, settings and seed, sleeps `GF_TEST_SLEEP_MS` so that kills land mid-task, and pads its
//! mesh to `GF_TEST_PAD_KB`), and helpers to run coordinator and worker processes on loopback, bounded in time.

use gf_task::{Stage, StageExecutor, StageFailure, StageOutput, StageStats, TaskInput};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn fnv(h: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(h, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// A stand-in for the real drape / scan / render: output bytes are a pure function of the input bytes, the
/// stage settings and the seed, so datasets can be compared byte for byte across runs.
#[derive(Debug)]
pub struct TestStage(pub Stage);

impl StageExecutor for TestStage {
    fn execute(&self, task: &TaskInput, scratch: &Path, progress: &dyn Fn()) -> Result<StageOutput, StageFailure> {
        let started = Instant::now();
        let sleep_ms: u64 = std::env::var("GF_TEST_SLEEP_MS").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
        while started.elapsed() < Duration::from_millis(sleep_ms) {
            std::thread::sleep(Duration::from_millis(20));
            progress();
        }
        let mut h = fnv(0xcbf2_9ce4_8422_2325, &task.seed.to_le_bytes());
        // The stage settings too: a task requeued with new settings delivers other bytes.
        h = fnv(h, task.config.to_string().as_bytes());
        for (name, path) in &task.inputs {
            let bytes = std::fs::read(path).map_err(|e| StageFailure::retryable(format!("{}: {e}", path.display())))?;
            h = fnv(fnv(h, name.as_bytes()), &bytes);
        }
        let g = &task.garment;
        let write = |name: String, text: String| -> Result<String, StageFailure> {
            std::fs::write(scratch.join(&name), text).map_err(|e| StageFailure::retryable(e.to_string()))?;
            Ok(name)
        };
        let mut stats = StageStats::default();
        let files = match self.0 {
            Stage::Drape => {
                if h.is_multiple_of(4) {
                    stats.fails.push("static_equilibrium".into());
                }
                stats.values.insert("fin_frame".into(), (h % 500).into());
                // `GF_TEST_PAD_KB` pads the mesh with comment lines (bytes of the same inputs, so runs still
                // compare), for uploads of several chunks.
                let pad_kb: usize = std::env::var("GF_TEST_PAD_KB").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
                let mut mesh = format!("# test drape of {g}\n# {h:016x}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
                let mut k = 0u64;
                while mesh.len() < pad_kb * 1024 {
                    mesh.push_str(&format!("# pad {k:08} {:016x}\n", fnv(h, &k.to_le_bytes())));
                    k += 1;
                }
                vec![
                    write(format!("{g}_sim.obj"), mesh)?,
                    write(format!("{g}_sim_segmentation.txt"), "front\nfront\nstitch\n".into())?,
                ]
            }
            Stage::Scan => {
                stats.values.insert("faces_removed".into(), (h % 7).into());
                vec![write(format!("{g}_scan_imitation.obj"), format!("# test scan of {g}\n# {h:016x}\n"))?]
            }
            Stage::Render => vec![
                write(format!("{g}_camera_front.png"), format!("front {h:016x}"))?,
                write(format!("{g}_camera_back.png"), format!("back {h:016x}"))?,
            ],
            Stage::Sample => return Err(StageFailure::permanent("sampling runs in the coordinator")),
        };
        Ok(StageOutput { files, stats })
    }
}

/// Make the test executors part of `gf_worker::executors()` in this process.
pub fn register_test_executors() {
    for s in [Stage::Drape, Stage::Scan, Stage::Render] {
        gf_worker::register_global(s, Arc::new(TestStage(s)));
    }
}

/// A child process that is killed when dropped (a test never leaves processes behind).
#[derive(Debug)]
pub struct Proc {
    pub child: Child,
    pub log: PathBuf,
}

impl Proc {
    /// Start `exe args` with JSON logs to `log` and extra environment. The per-task lines the tests look
    /// for (`leased`, `completion acknowledged`) are at debug level: asked for here.
    pub fn start(exe: &Path, args: &[String], log: &Path, env: &[(&str, String)]) -> Proc {
        if let Some(d) = log.parent() {
            std::fs::create_dir_all(d).unwrap();
        }
        let f = std::fs::File::create(log).unwrap();
        let mut c = Command::new(exe);
        c.args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::from(f));
        c.env("RUST_LOG", "info,gf_worker=debug");
        for (k, v) in env {
            c.env(k, v);
        }
        Proc { child: c.spawn().unwrap_or_else(|e| panic!("{}: {e}", exe.display())), log: log.to_owned() }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Send a signal by name (`KILL`, `STOP`, `CONT`, `TERM`) with kill(1).
    pub fn signal(&self, sig: &str) {
        let st = Command::new("kill").arg(format!("-{sig}")).arg(self.pid().to_string()).status().unwrap();
        assert!(st.success(), "kill -{sig} {}", self.pid());
    }

    /// Wait for the exit, at most `limit`; panics (after killing) when it does not come.
    pub fn wait(&mut self, limit: Duration) -> std::process::ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            if start.elapsed() > limit {
                let _ = self.child.kill();
                panic!("process {} did not exit within {limit:?}; log:\n{}", self.pid(), self.log_text());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// The JSON log lines whose message is `message`.
    pub fn events(&self, message: &str) -> Vec<Value> {
        self.log_text()
            .lines()
            .filter_map(|l| serde_json::from_str::<Value>(l).ok())
            .filter(|v| v["fields"]["message"] == message)
            .collect()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = Command::new("kill").arg("-CONT").arg(self.child.id().to_string()).status();
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Poll `f` every 50 ms until it returns `Some`, at most `limit` (then panic with `what`).
pub fn wait_for<T>(what: &str, limit: Duration, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(start.elapsed() < limit, "timed out after {limit:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Write a dataset config and a token file into `dir`; returns their paths.
pub fn write_run_files(dir: &Path, config: &Value) -> (PathBuf, PathBuf) {
    std::fs::create_dir_all(dir).unwrap();
    let c = dir.join("config.json");
    std::fs::write(&c, serde_json::to_string_pretty(config).unwrap()).unwrap();
    let t = dir.join("token");
    std::fs::write(&t, "test-token-0123456789abcdef\n").unwrap();
    (c, t)
}

/// The arguments of a coordinator on an ephemeral loopback port that writes its address to `addr_file`.
pub fn coordinator_args(config: &Path, data: &Path, token: &Path, addr_file: &Path, listen: &str) -> Vec<String> {
    [
        "--log-format",
        "json",
        "coordinator",
        "--config",
        &config.display().to_string(),
        "--data",
        &data.display().to_string(),
        "--listen",
        listen,
        "--token-file",
        &token.display().to_string(),
        "--addr-file",
        &addr_file.display().to_string(),
        "--sample-threads",
        "2",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// The arguments of a worker of `addr` with id `id`.
pub fn worker_args(addr: &str, token: &Path, id: &str, scratch: &Path) -> Vec<String> {
    [
        "--log-format",
        "json",
        "worker",
        "--coordinator",
        &format!("http://{addr}"),
        "--token-file",
        &token.display().to_string(),
        "--jobs",
        "1",
        "--worker-id",
        id,
        "--scratch",
        &scratch.display().to_string(),
        "--give-up-after",
        "30",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// Wait until a coordinator wrote its address file.
pub fn read_addr(addr_file: &Path, coord: &mut Proc) -> String {
    wait_for("the coordinator's address", Duration::from_secs(60), || {
        if let Ok(Some(s)) = coord.child.try_wait() {
            panic!("coordinator exited ({s}):\n{}", coord.log_text());
        }
        std::fs::read_to_string(addr_file).ok().map(|s| s.trim().to_owned()).filter(|s| !s.is_empty())
    })
}

/// `GET path` over HTTP/1.1 from `addr` (a loopback metrics endpoint); returns (status line, body).
pub fn http_get(addr: &str, path: &str) -> (String, String) {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).unwrap_or_else(|e| panic!("connect {addr}: {e}"));
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap_or_else(|e| panic!("read from {addr}: {e}"));
    let (head, body) = text.split_once("\r\n\r\n").unwrap_or_else(|| panic!("no HTTP header end in {text:?}"));
    let status = head.lines().next().unwrap_or_default().to_owned();
    assert!(!head.to_ascii_lowercase().contains("transfer-encoding: chunked"), "a chunked answer: {head}");
    (status, body.to_owned())
}

/// The samples of a Prometheus text exposition: `name{labels}` (as written) -> value.
pub fn parse_metrics(text: &str) -> std::collections::BTreeMap<String, f64> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (k, v) = l.rsplit_once(' ').unwrap_or_else(|| panic!("metric line without a value: {l:?}"));
            let v: f64 = match v {
                "+Inf" => f64::INFINITY,
                v => v.parse().unwrap_or_else(|e| panic!("{l:?}: {e}")),
            };
            (k.to_owned(), v)
        })
        .collect()
}

/// Sum of the samples of `name` (any labels) whose labels contain every `filter` (`stage="drape"`).
pub fn metric_sum(m: &std::collections::BTreeMap<String, f64>, name: &str, filter: &[&str]) -> f64 {
    m.iter()
        .filter(|(k, _)| {
            let (n, labels) = k.split_once('{').unwrap_or((k.as_str(), ""));
            n == name && filter.iter().all(|f| labels.contains(f))
        })
        .map(|(_, v)| v)
        .sum()
}

/// Asserts that two dataset folders hold the same files with the same bytes (timing fields aside, as
/// `farm::crash::tree_difference` compares them), and that `a` has at least `min_files` files.
pub fn assert_same_dataset(a: &Path, b: &Path, min_files: usize) {
    use garmentfarm::bench::crash::{dataset_tree, tree_difference};
    let (ta, tb) = (dataset_tree(a).unwrap(), dataset_tree(b).unwrap());
    assert!(ta.len() >= min_files, "{}: {} files, at least {min_files} expected", a.display(), ta.len());
    if let Some(d) = tree_difference(&ta, &tb) {
        panic!("{} and {} differ: {d}", a.display(), b.display());
    }
}

/// (task, attempt) of a process's events with this message.
pub fn task_events(p: &Proc, message: &str) -> Vec<(String, u32)> {
    p.events(message)
        .iter()
        .filter_map(|v| Some((v["span"]["task"].as_str()?.to_owned(), v["span"]["attempt"].as_u64()? as u32)))
        .collect()
}
