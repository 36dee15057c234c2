//! Command-line arguments of the farm's subcommands (`run`, `coordinator`, `worker`, `status`,
//! `bench dispatch`, `bench crash`); `cli.rs` names them. Every value the deploy files need has a flag here,
//! and token files have an environment-variable alternative (`GARMENTFARM_TOKEN`).

use clap::{Args, ValueEnum};
use std::net::SocketAddr;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Dataset config (JSON, see README); none = the demo dataset of the built-in templates, or, when DIR
    /// already holds a run, that run.
    pub config: Option<PathBuf>,
    /// Dataset folder; re-running on the same folder resumes.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Concurrent tasks of the local worker (default: the number of cores).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Database folder (default: `<DIR>.garmentfarm-db` beside DIR).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Do not show a progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Serve Prometheus metrics of the embedded coordinator at http://ADDR/metrics (off by default).
    #[arg(long, value_name = "ADDR")]
    pub metrics_listen: Option<SocketAddr>,
}

#[derive(Debug, Args)]
pub struct CoordinatorArgs {
    /// Dataset config (JSON); needed to start a run, optional to resume one (must be the same when given).
    #[arg(long, env = "GARMENTFARM_CONFIG")]
    pub config: Option<PathBuf>,
    /// Dataset folder.
    #[arg(long, env = "GARMENTFARM_DATA")]
    pub data: PathBuf,
    /// Database folder (default: `<DATA>.garmentfarm-db` beside the dataset folder).
    #[arg(long, env = "GARMENTFARM_DB")]
    pub db: Option<PathBuf>,
    /// Address to listen on (port 0 = any free port; see --addr-file).
    #[arg(long, env = "GARMENTFARM_LISTEN", default_value = "127.0.0.1:50051")]
    pub listen: SocketAddr,
    #[command(flatten)]
    pub token: TokenArgs,
    /// Per-worker tokens: lines `<worker id> <token>`; such a token is only valid with its worker id.
    #[arg(long, env = "GARMENTFARM_WORKER_TOKENS")]
    pub worker_tokens: Option<PathBuf>,
    /// TLS certificate chain (PEM); with --tls-key, serve TLS.
    #[arg(long, env = "GARMENTFARM_TLS_CERT", requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// TLS private key (PEM).
    #[arg(long, env = "GARMENTFARM_TLS_KEY", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// Largest artifact a worker may upload, in MiB.
    #[arg(long, env = "GARMENTFARM_MAX_ARTIFACT_MIB", default_value_t = 1024)]
    pub max_artifact_mib: u64,
    /// Write the bound address to this file once listening.
    #[arg(long)]
    pub addr_file: Option<PathBuf>,
    /// Sampling threads (default: the number of cores).
    #[arg(long, default_value_t = 0)]
    pub sample_threads: usize,
    /// Serve Prometheus metrics at http://ADDR/metrics (off by default; port 0 = any free port, logged).
    #[arg(long, env = "GARMENTFARM_METRICS_LISTEN", value_name = "ADDR")]
    pub metrics_listen: Option<SocketAddr>,
    /// Exit (code 0) once the run is complete, after giving workers a few seconds to see it.
    #[arg(long, env = "GARMENTFARM_EXIT_WHEN_DONE")]
    pub exit_when_done: bool,
}

#[derive(Debug, Args)]
pub struct TokenArgs {
    /// File holding the bearer token (default: the GARMENTFARM_TOKEN environment variable).
    #[arg(long, env = "GARMENTFARM_TOKEN_FILE")]
    pub token_file: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, Default, ValueEnum)]
pub enum OnTermArg {
    /// Give running tasks back at once (they are requeued without counting as failed).
    #[default]
    Abandon,
    /// Finish and deliver running tasks, then exit.
    Finish,
}

#[derive(Debug, Args)]
pub struct WorkerArgs {
    /// Coordinator URL, `http://host:port` (or `https://` with --tls-ca).
    #[arg(long, env = "GARMENTFARM_COORDINATOR")]
    pub coordinator: String,
    #[command(flatten)]
    pub token: TokenArgs,
    /// Concurrent tasks (default: the number of cores).
    #[arg(long, env = "GARMENTFARM_JOBS", default_value_t = 0)]
    pub jobs: usize,
    /// Worker id (default: `<hostname>-<pid>`).
    #[arg(long, env = "GARMENTFARM_WORKER_ID")]
    pub worker_id: Option<String>,
    /// Scratch folder for running tasks (default: a folder in the system's temp folder).
    #[arg(long, env = "GARMENTFARM_SCRATCH")]
    pub scratch: Option<PathBuf>,
    /// Stages to take (comma-separated; default: every stage this build has an executor for).
    #[arg(long, value_delimiter = ',')]
    pub stages: Vec<String>,
    /// Keep polling after the run is complete (e.g. under a Kubernetes Deployment), instead of exiting.
    #[arg(long, env = "GARMENTFARM_KEEP_RUNNING")]
    pub keep_running: bool,
    /// On SIGTERM / SIGINT: give running tasks back, or finish them.
    #[arg(long, value_enum, env = "GARMENTFARM_ON_TERM", default_value_t)]
    pub on_term: OnTermArg,
    /// Exit with an error after the coordinator has been unreachable this many seconds in a row.
    #[arg(long, env = "GARMENTFARM_GIVE_UP_AFTER", default_value_t = 600)]
    pub give_up_after: u64,
    /// CA certificate (PEM) to check an https coordinator with.
    #[arg(long, env = "GARMENTFARM_TLS_CA")]
    pub tls_ca: Option<PathBuf>,
    /// Server name in the coordinator's certificate (default: the URL's host).
    #[arg(long, env = "GARMENTFARM_TLS_DOMAIN")]
    pub tls_domain: Option<String>,
}

/// The run that `status` and `requeue` read or change: a running coordinator, or the dataset folder of a
/// run (with `requeue`, a stopped or finished run is reopened and its tasks run here).
#[derive(Debug, Args)]
pub struct RunTarget {
    /// A running coordinator (`requeue`: its workers run the tasks; the shared token is needed).
    #[arg(long)]
    pub coordinator: Option<String>,
    /// The dataset folder of a run (`status`: its database, or the status file its running coordinator
    /// keeps; `requeue`: a stopped or finished run, reopened to run the tasks here).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Database folder (with --data; default: beside the dataset folder).
    #[arg(long)]
    pub db: Option<PathBuf>,
    #[command(flatten)]
    pub token: TokenArgs,
    /// CA certificate for an https coordinator.
    #[arg(long)]
    pub tls_ca: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["coordinator", "data"])))]
pub struct StatusArgs {
    #[command(flatten)]
    pub run: RunTarget,
    /// List every task (default: only tasks with errors and dead letters).
    #[arg(long)]
    pub tasks: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Keep showing progress (a live bar) until the run is complete.
    #[arg(long)]
    pub watch: bool,
}

#[derive(Debug, Clone, Copy, Default, ValueEnum)]
pub enum EngineArg {
    #[default]
    Sled,
    Memory,
}

#[derive(Debug, Args)]
pub struct BenchDispatchArgs {
    /// Simulated clients (one connection each).
    #[arg(long, default_value_t = 64)]
    pub clients: usize,
    /// Tasks to dispatch.
    #[arg(long, default_value_t = 30_000)]
    pub tasks: u64,
    /// Task store engine.
    #[arg(long, value_enum, default_value_t)]
    pub engine: EngineArg,
    /// Complete and lease in two calls (`Complete`, then `Lease`) instead of one `CompleteAndLease`.
    #[arg(long)]
    pub separate_calls: bool,
}

#[derive(Debug, Args)]
pub struct BenchCrashArgs {
    /// Dataset config (default: the demo dataset).
    pub config: Option<PathBuf>,
    /// Times the coordinator is killed (SIGKILL) at a random moment.
    #[arg(long, default_value_t = 100)]
    pub kills: u32,
    /// Worker processes.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Scratch folder for the two runs (default: a new folder in the system's temp folder; kept on failure).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Longest time the coordinator lives between kills, in milliseconds (each life is random below it).
    #[arg(long, default_value_t = 1500)]
    pub max_life_ms: u64,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 1800)]
    pub timeout: u64,
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("target").required(true).args(["coordinator", "data"])))]
pub struct RequeueArgs {
    #[command(flatten)]
    pub run: RunTarget,
    /// The stage whose tasks run again: drape, scan or render (later stages of the garment follow).
    #[arg(long)]
    pub stage: String,
    /// Only tasks whose result has this failure flag (`slid_off`, `static_equilibrium`, ...).
    #[arg(long, conflicts_with = "dead")]
    pub flag: Option<String>,
    /// Only dead letters (default, without --flag: every flagged or dead task of the stage).
    #[arg(long)]
    pub dead: bool,
    /// New drape settings: a JSON file holding the `sim` section (replaces the run's for these tasks).
    #[arg(long)]
    pub sim: Option<PathBuf>,
    /// New scan settings: a JSON file holding the `scan` section.
    #[arg(long)]
    pub scan: Option<PathBuf>,
    /// New render settings: a JSON file holding the `render` section.
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// With --data: concurrent tasks of the local worker (default: the number of cores).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// With --data: only queue the tasks; `garmentfarm run -o DIR` or a coordinator runs them later.
    #[arg(long)]
    pub queue_only: bool,
    /// Do not show a progress bar.
    #[arg(long)]
    pub quiet: bool,
}
