//! `garmentfarm dataset requeue (--coordinator URL | --data DIR) --stage drape [--flag F | --dead] [--sim NEW.json]`:
//! failed or dead tasks of a run back in the queue, optionally with new stage settings, and the later stages
//! of their garments with them.
//!
//! The settings file is checked as the run config's section is when a run starts (errors name the file and
//! the JSON path) before anything is opened. With `--data` the stopped or finished (frozen) run is reopened
//! from its database beside the dataset, as `garmentfarm run` resumes it; the change goes through
//! `Farm::requeue` (one durable commit) and the tasks then run on a local worker. The new results land
//! through the farm's staging folder and a rename per file (`farm::artifacts::land`), as every result does,
//! so a reader sees the old file or the new one; nothing of the other garments is touched. With
//! `--coordinator` the same `Farm::requeue` runs in the coordinator through the `Requeue` RPC.

use crate::cli_farm::RequeueArgs;
use crate::commands::worker::read_token;
use crate::farm::config::check_stage_settings;
use crate::farm::core::{Farm, RequeueOutcome};
use crate::farm::record::TaskState;
use crate::farm::run::{open_farm, open_store, run_opened, RunOptions, RunReport};
use crate::farm::FarmPaths;
use crate::CommandError;
use gf_proto::pb;
use gf_task::{RequeueRequest, RequeueSelect, Stage};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn other(e: impl std::fmt::Display) -> CommandError {
    CommandError::Other(anyhow::anyhow!("{e}"))
}

/// What a requeue did.
#[derive(Debug)]
pub struct RequeueReport {
    /// Garments whose task was put back in the queue (empty: nothing matched, nothing was changed).
    pub outcome: RequeueOutcome,
    /// Why nothing matched, for the message.
    pub nothing_because: Option<String>,
    /// The run that ran them (with `--data`, unless `--queue-only`).
    pub run: Option<RunReport>,
}

impl RequeueReport {
    pub fn text(&self, stage: Stage, target: &str) -> String {
        if let Some(why) = &self.nothing_because {
            return format!("{target}: {why}; nothing was changed\n");
        }
        let mut s = format!(
            "{target}: {} {stage} tasks back in the queue ({}), {} tasks of later stages to run again after them\n",
            self.outcome.garments.len(),
            self.outcome.garments.join(", "),
            self.outcome.downstream
        );
        if let Some(r) = &self.run {
            s.push_str(&r.text(Path::new(target)));
            s.push('\n');
        }
        s
    }
}

/// Read and check a settings file: the whole section of `stage` (`sim`, `scan` or `render`), a JSON object.
pub fn read_settings(stage: Stage, file: &Path) -> Result<Value, CommandError> {
    let name = file.display().to_string();
    let text = std::fs::read_to_string(file).map_err(|e| CommandError::input(format!("{name}: {e}")))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| CommandError::input(format!("{name}: {e}")))?;
    check_stage_settings(stage, &v, &name, "$")?;
    Ok(v)
}

/// The request the arguments make (settings read and checked).
pub fn request(args: &RequeueArgs) -> Result<RequeueRequest, CommandError> {
    let stage: Stage = args.stage.parse().map_err(|e| CommandError::input(format!("--stage: {e}")))?;
    if !stage.is_leased() {
        return Err(CommandError::input(format!(
            "--stage: `{stage}` runs in the coordinator; give drape, scan or render"
        )));
    }
    let files = [
        (Stage::Drape, "--sim", &args.sim),
        (Stage::Scan, "--scan", &args.scan),
        (Stage::Render, "--render", &args.render),
    ];
    let mut settings = None;
    for (s, flag, file) in files {
        let Some(file) = file else { continue };
        if s != stage {
            return Err(CommandError::input(format!("{flag} gives {} settings, but --stage is {stage}", s.section())));
        }
        settings = Some(read_settings(stage, file)?);
    }
    let select = match (&args.flag, args.dead) {
        (Some(f), _) => RequeueSelect::Flag(f.clone()),
        (None, true) => RequeueSelect::Dead,
        (None, false) => RequeueSelect::Failed,
    };
    Ok(RequeueRequest { stage, select, settings })
}

/// Why `select` matches no task of `stage`: the flags that are there instead.
fn nothing_matched(farm: &Farm, stage: Stage, select: &RequeueSelect) -> String {
    let (flags, dead) = farm.with_state(|st| {
        let mut flags: BTreeMap<String, usize> = BTreeMap::new();
        let mut dead = 0;
        for t in st.tasks.iter().filter(|t| t.id.stage == stage) {
            match &t.rec.state {
                TaskState::Done { stats, .. } => {
                    stats.fails.iter().for_each(|f| *flags.entry(f.clone()).or_default() += 1)
                }
                TaskState::Dead => dead += 1,
                _ => {}
            }
        }
        (flags, dead)
    });
    let what = match select {
        RequeueSelect::Flag(f) => format!("no {stage} task is flagged `{f}`"),
        RequeueSelect::Dead => format!("no {stage} task is a dead letter"),
        RequeueSelect::Failed => format!("no {stage} task is flagged or dead"),
    };
    let there: Vec<String> = flags.iter().map(|(f, n)| format!("`{f}` {n}")).collect();
    let there = if there.is_empty() { "none".to_owned() } else { there.join(", ") };
    format!("{what} (flags of this run's {stage} tasks: {there}; dead letters: {dead})")
}

/// Requeue in the stopped or finished run of `dir` and, unless `queue_only`, run it here to the end.
pub fn requeue_data(
    dir: &Path,
    db: Option<&Path>,
    req: &RequeueRequest,
    opts: &RunOptions,
    queue_only: bool,
) -> Result<RequeueReport, CommandError> {
    let start = Instant::now();
    let paths = FarmPaths::new(dir, db);
    if !paths.store().exists() {
        return Err(CommandError::input(format!(
            "{}: no farm run here (no database {}); requeue works on datasets made by `garmentfarm run` or a coordinator",
            dir.display(),
            paths.db.display()
        )));
    }
    let store = open_store(&paths).map_err(|e| {
        CommandError::input(format!("{}: {e}; ask the running coordinator instead (--coordinator URL)", dir.display()))
    })?;
    // Look first without writing anything: a request that matches nothing changes nothing.
    let look = Farm::inspect(store, paths.clone())?;
    let matched = look.with_state(|st| !st.requeue_candidates(req.stage, &req.select).is_empty());
    if !look.config().has(req.stage) {
        look.close();
        return Err(CommandError::input(format!("{}: this run has no {} stage", dir.display(), req.stage)));
    }
    if !matched {
        let why = nothing_matched(&look, req.stage, &req.select);
        look.close();
        let outcome = RequeueOutcome { garments: Vec::new(), downstream: 0 };
        return Ok(RequeueReport { outcome, nothing_because: Some(why), run: None });
    }
    look.close();
    drop(look);
    let farm = open_farm(&paths, None, &[])?;
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(other)?;
    let outcome = rt.block_on(farm.requeue(req)).map_err(|e| match e {
        gf_proto::Error::InvalidArgument(m) => CommandError::input(format!("{}: {m}", dir.display())),
        e => other(format!("{}: {e}", dir.display())),
    })?;
    drop(rt);
    if queue_only {
        farm.close();
        return Ok(RequeueReport { outcome, nothing_because: None, run: None });
    }
    let run = run_opened(farm, start, opts, gf_worker::executors())?;
    Ok(RequeueReport { outcome, nothing_because: None, run: Some(run) })
}

/// Requeue in a running coordinator.
pub fn requeue_remote(
    url: &str,
    token: Option<String>,
    tls_ca: Option<PathBuf>,
    req: &RequeueRequest,
) -> Result<RequeueReport, CommandError> {
    let opts = gf_worker::ClientOptions { url: url.to_owned(), token, tls_ca, tls_domain: None };
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(other)?;
    let r = rt.block_on(async {
        let mut c = gf_worker::connect(&opts).map_err(CommandError::input)?;
        c.requeue(pb::RequeueRequest::from(req)).await.map_err(|s| match s.code() {
            tonic::Code::InvalidArgument => CommandError::input(format!("{url}: {}", s.message())),
            code => other(format!("{url}: {code:?}: {}", s.message())),
        })
    })?;
    let r = r.into_inner();
    let outcome = RequeueOutcome { garments: r.garments, downstream: r.downstream as usize };
    let nothing_because = outcome.garments.is_empty().then(|| match &req.select {
        RequeueSelect::Flag(f) => format!("no {} task is flagged `{f}`", req.stage),
        RequeueSelect::Dead => format!("no {} task is a dead letter", req.stage),
        RequeueSelect::Failed => format!("no {} task is flagged or dead", req.stage),
    });
    Ok(RequeueReport { outcome, nothing_because, run: None })
}

/// `garmentfarm dataset requeue ...`.
pub fn run(args: &RequeueArgs) -> Result<(), CommandError> {
    let req = request(args)?;
    let (report, target) = match (&args.run.coordinator, &args.run.data) {
        (Some(url), _) => {
            (requeue_remote(url, read_token(&args.run.token)?, args.run.tls_ca.clone(), &req)?, url.clone())
        }
        (None, Some(dir)) => {
            let opts =
                RunOptions { jobs: args.jobs, db: args.run.db.clone(), progress: !args.quiet, metrics_listen: None };
            (requeue_data(dir, args.run.db.as_deref(), &req, &opts, args.queue_only)?, dir.display().to_string())
        }
        (None, None) => return Err(CommandError::input("give --coordinator URL or --data DIR")),
    };
    print!("{}", report.text(req.stage, &target));
    Ok(())
}
