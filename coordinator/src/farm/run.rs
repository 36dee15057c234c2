//! `garmentfarm run`: the whole pipeline on this machine. An embedded coordinator on loopback (with a fresh
//! random token) and a local worker with `jobs` slots, the same code as a farm of many machines; re-running
//! on the same folder resumes from the database beside it.

use super::config::RunConfig;
use super::core::Farm;
use super::server::{self, ServeOptions};
use super::status::{snapshot, TaskList};
use super::store::SharedStore;
use super::store_sled::SledStore;
use super::FarmError;
use super::FarmPaths;
use gf_proto::auth::TokenSet;
use gf_task::Stage;
use gf_worker::{ClientOptions, Registry, Shutdown, WorkerOptions};
use rand::Rng;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Open (or create) the sled store of a run. A run whose coordinator is alive is refused (sled's lock).
pub fn open_store(paths: &FarmPaths) -> Result<SharedStore, FarmError> {
    std::fs::create_dir_all(&paths.db).map_err(|e| FarmError::io(&paths.db, e))?;
    let s = SledStore::open(&paths.store())
        .map_err(|e| FarmError::other(format!("{e} (is a coordinator of this run still running?)")))?;
    Ok(Arc::new(s))
}

/// Whether the store already holds a run.
pub fn has_run(store: &SharedStore) -> Result<bool, FarmError> {
    store.get(super::record::META_KEY).map(|m| m.is_some()).map_err(FarmError::other)
}

/// Refuse to start a new run in a folder that holds something: a farm never overwrites data.
pub fn check_fresh_output(dataset: &Path) -> Result<(), FarmError> {
    match std::fs::read_dir(dataset).map(|mut rd| rd.next().is_some()) {
        Ok(true) => Err(FarmError::input(format!(
            "{}: output folder exists, is not empty and holds no run of ours to resume",
            dataset.display()
        ))),
        Ok(false) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(FarmError::io(dataset, e)),
    }
}

/// Open the run at `paths`: resume the stored one, or create one from `config` (the demo config of the
/// stages in `leased` when none is given).
pub fn open_farm(paths: &FarmPaths, config: Option<RunConfig>, leased: &[Stage]) -> Result<Arc<Farm>, FarmError> {
    if paths.dataset.file_name().is_none() {
        return Err(FarmError::input(format!("{}: give the dataset folder by name", paths.dataset.display())));
    }
    let store = open_store(paths)?;
    let config = if has_run(&store)? {
        config
    } else {
        check_fresh_output(&paths.dataset)?;
        Some(match config {
            Some(c) => c,
            None => RunConfig::demo(leased)?,
        })
    };
    Farm::open(store, paths.clone(), config)
}

/// A random token for an embedded coordinator (never written anywhere).
pub fn random_token() -> String {
    let mut r = rand::thread_rng();
    (0..32).map(|_| format!("{:x}", r.gen_range(0..16u8))).collect()
}

#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Concurrent tasks of the local worker (0 = the number of cores).
    pub jobs: usize,
    pub db: Option<std::path::PathBuf>,
    pub progress: bool,
    /// Serve the embedded coordinator's Prometheus metrics here.
    pub metrics_listen: Option<std::net::SocketAddr>,
}

#[derive(Debug, Clone)]
pub struct RunReport {
    pub garments: u64,
    pub tasks_done: u64,
    pub dead: u64,
    pub skipped: u64,
    pub seconds: f64,
    /// Garments with a datapoint folder and no failure flag in any stage.
    pub clean: u64,
    /// Garments per failure flag (`sim.slid_off`, `generator.sampling`, `farm.dead_letters.drape`, ...).
    pub fails: BTreeMap<String, u64>,
}

impl RunReport {
    /// The closing summary of `garmentfarm run`.
    pub fn text(&self, dataset: &Path) -> String {
        let mut s = format!(
            "dataset {} complete in {:.1} s: {} garments, {} clean ({:.0} %)",
            dataset.display(),
            self.seconds,
            self.garments,
            self.clean,
            100.0 * self.clean as f64 / self.garments.max(1) as f64
        );
        if !self.fails.is_empty() {
            let by_flag: Vec<String> = self.fails.iter().map(|(f, n)| format!("{f} {n}")).collect();
            s.push_str(&format!("; failed by flag: {}", by_flag.join(", ")));
        }
        s.push_str(&format!("; {} tasks done, {} dead letters, {} skipped", self.tasks_done, self.dead, self.skipped));
        s
    }
}

/// Clean garments and garments per failure flag, from the run's `dataset_properties.json`: every list
/// under `<section>.stats.fails` and `farm.dead_letters`.
fn failure_summary(props: &serde_json::Value) -> (u64, BTreeMap<String, u64>) {
    let mut flagged: BTreeSet<String> = BTreeSet::new();
    let mut fails = BTreeMap::new();
    let mut add = |key: String, names: &serde_json::Value| {
        let names: Vec<String> = names
            .as_array()
            .map(|a| a.iter().filter_map(|n| n.as_str().map(str::to_owned)).collect())
            .unwrap_or_default();
        if !names.is_empty() {
            fails.insert(key, names.len() as u64);
            flagged.extend(names);
        }
    };
    if let Some(o) = props.as_object() {
        for (section, v) in o {
            if let Some(lists) = v.pointer("/stats/fails").and_then(|f| f.as_object()) {
                for (flag, names) in lists {
                    add(format!("{section}.{flag}"), names);
                }
            }
        }
    }
    if let Some(dead) = props.pointer("/farm/dead_letters").and_then(|d| d.as_object()) {
        for (stage, names) in dead {
            add(format!("dead.{stage}"), names);
        }
    }
    let size = props.get("size").and_then(|s| s.as_u64()).unwrap_or(0);
    (size.saturating_sub(flagged.len() as u64), fails)
}

/// Run (or resume) a dataset on this machine until it is complete.
pub fn run_local(
    config: Option<RunConfig>,
    dataset: &Path,
    opts: &RunOptions,
    registry: Registry,
) -> Result<RunReport, FarmError> {
    let start = Instant::now();
    let leased = registry.stages();
    if let Some(c) = &config {
        check_executors(c, &leased)?;
    }
    let paths = FarmPaths::new(dataset, opts.db.as_deref());
    let farm = open_farm(&paths, config, &leased)?;
    run_opened(farm, start, opts, registry)
}

/// Run an opened farm (a fresh, resumed or requeued run) on this machine until it is complete.
pub fn run_opened(
    farm: Arc<Farm>,
    start: Instant,
    opts: &RunOptions,
    registry: Registry,
) -> Result<RunReport, FarmError> {
    check_executors(farm.config(), &registry.stages())?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| FarmError::other(format!("tokio runtime: {e}")))?;
    let jobs =
        if opts.jobs == 0 { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) } else { opts.jobs };
    // `--threads` (the rayon pool this command runs on) holds for the executors too.
    let threads = rayon::current_num_threads();
    let r = rt.block_on(drive(farm.clone(), jobs, threads, opts, registry));
    rt.shutdown_timeout(Duration::from_secs(5));
    r?;
    let s = snapshot(&farm, TaskList::None);
    let props_file = farm.paths.dataset.join(crate::dataset::layout::PROPERTIES_FILE);
    let props = std::fs::read_to_string(&props_file).map_err(|e| FarmError::io(&props_file, e))?;
    let props: serde_json::Value =
        serde_json::from_str(&props).map_err(|e| FarmError::other(format!("{}: {e}", props_file.display())))?;
    let (clean, fails) = failure_summary(&props);
    Ok(RunReport {
        garments: s.garments,
        tasks_done: s.stages.iter().map(|c| c.done).sum(),
        dead: s.stages.iter().map(|c| c.dead).sum(),
        skipped: s.stages.iter().map(|c| c.skipped).sum(),
        seconds: start.elapsed().as_secs_f64(),
        clean,
        fails,
    })
}

fn check_executors(c: &RunConfig, leased: &[Stage]) -> Result<(), FarmError> {
    match c.stages.iter().find(|s| s.is_leased() && !leased.contains(s)) {
        Some(s) => Err(FarmError::input(format!(
            "stage `{s}` has no executor in this build; run it on a farm whose workers have it (garmentfarm \
             coordinator + garmentfarm worker), or leave it out of `stages`"
        ))),
        None => Ok(()),
    }
}

async fn drive(
    farm: Arc<Farm>,
    jobs: usize,
    threads: usize,
    opts: &RunOptions,
    registry: Registry,
) -> Result<(), FarmError> {
    let token = random_token();
    let tokens = TokenSet::new(Some(token.clone())).map_err(FarmError::other)?;
    let listen = "127.0.0.1:0".parse().expect("loopback address");
    let mut serve = ServeOptions::new(listen, tokens);
    serve.metrics_listen = opts.metrics_listen;
    let coord = server::start(farm.clone(), serve).await.map_err(FarmError::other)?;
    let leased: Vec<Stage> = farm.config().stages.iter().copied().filter(|s| s.is_leased()).collect();
    let shutdown = Shutdown::default();
    let worker = if leased.is_empty() {
        None
    } else {
        let mut w = WorkerOptions::new(ClientOptions {
            url: format!("http://{}", coord.addr),
            token: Some(token),
            tls_ca: None,
            tls_domain: None,
        });
        w.jobs = jobs;
        w.threads = Some(threads);
        w.stages = Some(leased);
        w.worker_id = format!("local-{}", std::process::id());
        w.poll_wait = Duration::from_secs(2);
        let db_scratch = farm.paths.db.join("scratch");
        w.scratch = db_scratch;
        Some(tokio::spawn(gf_worker::run_worker(w, registry, shutdown.clone())))
    };
    let bar = progress_bar(opts.progress);
    crate::terminal::show(&bar);
    let mut interrupted = false;
    let ctrl_c = tokio::signal::ctrl_c();
    tokio::pin!(ctrl_c);
    while !farm.is_finished() {
        let s = snapshot(&farm, TaskList::None);
        let (done, total) = s.progress();
        bar.set_length(total);
        bar.set_position(done);
        bar.set_message(stage_text(&s));
        if let Some(w) = &worker {
            if w.is_finished() && !farm.is_complete() {
                break;
            }
        }
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_millis(200)) => {}
            _ = &mut ctrl_c => {
                interrupted = true;
                break;
            }
        }
    }
    bar.finish_and_clear();
    crate::terminal::release();
    shutdown.stop();
    let worker_result = match worker {
        Some(w) => Some(w.await),
        None => None,
    };
    coord.stop().await;
    if interrupted {
        return Err(FarmError::other("interrupted; run the same command again to resume where it stopped"));
    }
    match worker_result {
        Some(Ok(Err(e))) if !farm.is_complete() => Err(FarmError::other(format!("local worker: {e}"))),
        Some(Err(e)) if !farm.is_complete() => Err(FarmError::other(format!("local worker: {e}"))),
        _ if !farm.is_finished() => Err(FarmError::other("the run stopped before it was complete")),
        _ => {
            tracing::debug!(dataset = %farm.paths.dataset.display(), "dataset complete");
            Ok(())
        }
    }
}

/// Garments finished per stage: `sample 24/24 · drape 10/24 · scan 8/24 · render 8/24`.
fn stage_text(s: &super::status::Snapshot) -> String {
    let parts: Vec<String> =
        s.stages.iter().map(|c| format!("{} {}/{}", c.stage, c.done + c.dead + c.skipped, c.total())).collect();
    parts.join(" · ")
}

fn progress_bar(show: bool) -> indicatif::ProgressBar {
    let bar = if show && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(0)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} tasks, eta {eta} | {msg}")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_summary_counts_clean_garments_and_failures_per_flag() {
        let props = json!({
            "size": 5,
            "generator": {"stats": {"fails": {"sampling": ["e"]}}},
            "sim": {"stats": {"fails": {"slid_off": ["a"], "intersect_self": ["a", "b"], "crashes": []}}},
            "farm": {"dead_letters": {"render": ["c"]}},
        });
        let (clean, fails) = failure_summary(&props);
        assert_eq!(clean, 1);
        let want: BTreeMap<String, u64> =
            [("generator.sampling", 1), ("sim.intersect_self", 2), ("sim.slid_off", 1), ("dead.render", 1)]
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v))
                .collect();
        assert_eq!(fails, want);
        let r = RunReport { garments: 5, tasks_done: 12, dead: 1, skipped: 0, seconds: 3.25, clean, fails };
        let text = r.text(Path::new("out"));
        assert!(
            text.starts_with("dataset out complete in 3.2 s: 5 garments, 1 clean (20 %); failed by flag:"),
            "{text}"
        );
        assert!(text.contains("sim.slid_off 1"), "{text}");
    }
}
