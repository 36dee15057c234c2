//! `garmentfarm worker --coordinator URL --token-file F [--jobs N]`: a pull worker until the run is complete
//! (or SIGTERM / SIGINT: running leases are given back, or finished with `--on-term finish`).

use crate::cli_farm::{OnTermArg, TokenArgs, WorkerArgs};
use crate::CommandError;
use gf_task::Stage;
use gf_worker::{ClientOptions, Shutdown, TermMode, WorkerOptions};
use std::time::Duration;

/// The bearer token: the file's first line, or `GARMENTFARM_TOKEN`.
pub fn read_token(t: &TokenArgs) -> Result<Option<String>, CommandError> {
    if let Some(f) = &t.token_file {
        let text = std::fs::read_to_string(f).map_err(|e| CommandError::input(format!("{}: {e}", f.display())))?;
        let tok = text.lines().next().unwrap_or("").trim().to_owned();
        gf_proto::auth::check_token_text(&tok).map_err(|e| CommandError::input(format!("{}: {e}", f.display())))?;
        return Ok(Some(tok));
    }
    match std::env::var("GARMENTFARM_TOKEN") {
        Ok(t) if !t.trim().is_empty() => {
            let t = t.trim().to_owned();
            gf_proto::auth::check_token_text(&t).map_err(|e| CommandError::input(format!("GARMENTFARM_TOKEN: {e}")))?;
            Ok(Some(t))
        }
        _ => Ok(None),
    }
}

/// Stop `shutdown` on the first SIGTERM or SIGINT; exit at once on the second.
pub fn on_signals(shutdown: Shutdown) {
    tokio::spawn(async move {
        #[cfg(unix)]
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        for n in 0..2 {
            #[cfg(unix)]
            {
                let t = async {
                    match term.as_mut() {
                        Some(s) => {
                            s.recv().await;
                        }
                        None => std::future::pending().await,
                    }
                };
                tokio::select! { _ = t => {}, _ = tokio::signal::ctrl_c() => {} }
            }
            #[cfg(not(unix))]
            let _ = tokio::signal::ctrl_c().await;
            if n == 0 {
                tracing::info!("stop requested; stopping cleanly (signal again to exit at once)");
                shutdown.stop();
            } else {
                std::process::exit(130);
            }
        }
    });
}

pub fn run(args: &WorkerArgs) -> Result<gf_worker::WorkerReport, CommandError> {
    let token = read_token(&args.token)?
        .ok_or_else(|| CommandError::input("no token: give --token-file F or set GARMENTFARM_TOKEN"))?;
    let mut o = WorkerOptions::new(ClientOptions {
        url: args.coordinator.clone(),
        token: Some(token),
        tls_ca: args.tls_ca.clone(),
        tls_domain: args.tls_domain.clone(),
    });
    o.jobs =
        if args.jobs == 0 { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) } else { args.jobs };
    // `--threads` (the pool this command runs on) holds for the executors too.
    o.threads = Some(rayon::current_num_threads());
    if let Some(w) = &args.worker_id {
        o.worker_id = w.clone();
    }
    if let Some(s) = &args.scratch {
        o.scratch = s.clone();
    }
    if !args.stages.is_empty() {
        let stages = args
            .stages
            .iter()
            .map(|s| s.parse::<Stage>().map_err(|e| CommandError::input(format!("--stages: {e}"))))
            .collect::<Result<Vec<_>, _>>()?;
        o.stages = Some(stages);
    }
    o.exit_when_done = !args.keep_running;
    o.on_term = match args.on_term {
        OnTermArg::Abandon => TermMode::Abandon,
        OnTermArg::Finish => TermMode::Finish,
    };
    o.give_up_after = Duration::from_secs(args.give_up_after);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| CommandError::Other(anyhow::anyhow!("tokio runtime: {e}")))?;
    let r = rt.block_on(async {
        let shutdown = Shutdown::default();
        on_signals(shutdown.clone());
        gf_worker::run_worker(o, gf_worker::executors(), shutdown).await
    });
    // An abandoned executor may still be running on a blocking thread: do not wait for it.
    rt.shutdown_background();
    r.map_err(|e| match e {
        gf_worker::WorkerError::Config(m) => CommandError::input(m),
        other => CommandError::Other(anyhow::anyhow!("{other}")),
    })
}
