//! `garmentfarm coordinator --config CONFIG.json --data DIR --listen ADDR --token-file F`: the source of
//! truth of a farm run, serving workers until stopped (SIGTERM / SIGINT) or, with `--exit-when-done`, until
//! the run is complete.

use super::worker::{on_signals, read_token};
use crate::cli_farm::CoordinatorArgs;
use crate::farm::config::RunConfig;
use crate::farm::run::open_farm;
use crate::farm::server::{self, ServeOptions};
use crate::farm::FarmPaths;
use crate::CommandError;
use gf_proto::auth::TokenSet;
use std::time::Duration;

pub fn run(args: &CoordinatorArgs) -> Result<(), CommandError> {
    let config = args.config.as_deref().map(RunConfig::from_file).transpose()?;
    let mut tokens = TokenSet::new(read_token(&args.token)?).map_err(CommandError::input)?;
    if let Some(f) = &args.worker_tokens {
        let text = std::fs::read_to_string(f).map_err(|e| CommandError::input(format!("{}: {e}", f.display())))?;
        tokens.add_worker_tokens(&text).map_err(|e| CommandError::input(format!("{}: {e}", f.display())))?;
    }
    if tokens.is_empty() {
        return Err(CommandError::input("no token: give --token-file F or set GARMENTFARM_TOKEN (or --worker-tokens)"));
    }
    let paths = FarmPaths::new(&args.data, args.db.as_deref());
    if config.is_none() && !paths.store().exists() {
        return Err(CommandError::input(format!(
            "{}: no run here yet; give --config to start one",
            args.data.display()
        )));
    }
    let farm = open_farm(&paths, config, &[])?;
    let mut opts = ServeOptions::new(args.listen, tokens);
    opts.tls = args.tls_cert.clone().zip(args.tls_key.clone());
    opts.max_artifact_bytes = args.max_artifact_mib.saturating_mul(1 << 20);
    opts.addr_file = args.addr_file.clone();
    opts.sample_threads = args.sample_threads;
    opts.metrics_listen = args.metrics_listen;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| CommandError::Other(anyhow::anyhow!("tokio runtime: {e}")))?;
    let exit_when_done = args.exit_when_done;
    let r = rt.block_on(async move {
        let coord = server::start(farm.clone(), opts).await.map_err(|e| CommandError::Other(anyhow::anyhow!(e)))?;
        println!("coordinator of {} listening on {}", farm.paths.dataset.display(), coord.addr);
        if let Some(m) = coord.metrics_addr {
            println!("metrics on http://{m}/metrics");
        }
        let stop = gf_worker::Shutdown::default();
        on_signals(stop.clone());
        loop {
            if stop.is_stopped() {
                break;
            }
            if exit_when_done && farm.is_finished() {
                // Long-polling workers learn that the run is complete within their poll.
                tokio::time::sleep(Duration::from_secs(3)).await;
                break;
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
        coord.stop().await;
        Ok::<(), CommandError>(())
    });
    rt.shutdown_timeout(Duration::from_secs(5));
    r
}
