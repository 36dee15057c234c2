//! `garmentfarm status (--coordinator URL | --data DIR)`: per stage done / leased / failed / dead,
//! throughput and ETA; `--watch` keeps a live progress bar.

use super::worker::read_token;
use crate::cli_farm::StatusArgs;
use crate::farm::status::{snapshot, Snapshot, TaskList};
use crate::farm::FarmPaths;
use crate::CommandError;
use gf_proto::pb;
use std::time::Duration;

fn other(e: impl std::fmt::Display) -> CommandError {
    CommandError::Other(anyhow::anyhow!("{e}"))
}

/// One snapshot of the run.
pub fn fetch(args: &StatusArgs) -> Result<Snapshot, CommandError> {
    if let Some(url) = &args.run.coordinator {
        let token = read_token(&args.run.token)?;
        let opts =
            gf_worker::ClientOptions { url: url.clone(), token, tls_ca: args.run.tls_ca.clone(), tls_domain: None };
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(other)?;
        return rt.block_on(async {
            let mut c = gf_worker::connect(&opts).map_err(CommandError::input)?;
            let r = c
                .status(pb::StatusRequest { tasks: args.tasks })
                .await
                .map_err(|s| other(format!("{:?}: {}", s.code(), s.message())))?;
            Ok(Snapshot::from(r.into_inner()))
        });
    }
    let data = args.run.data.as_ref().ok_or_else(|| CommandError::input("give --coordinator URL or --data DIR"))?;
    let paths = FarmPaths::new(data, args.run.db.as_deref());
    if !paths.store().exists() {
        return Err(CommandError::input(format!("{}: no farm run here (no {})", data.display(), paths.db.display())));
    }
    // A stopped run: open its store. A running one holds the store's lock: read its status file instead.
    match crate::farm::run::open_store(&paths) {
        Ok(store) => {
            let farm = crate::farm::core::Farm::inspect(store, paths)?;
            let s = snapshot(&farm, if args.tasks { TaskList::All } else { TaskList::Problems });
            farm.close();
            Ok(s)
        }
        Err(_) => {
            let f = paths.status_file();
            let text = std::fs::read_to_string(&f).map_err(|e| CommandError::io(&f, e))?;
            serde_json::from_str(&text).map_err(|e| other(format!("{}: {e}", f.display())))
        }
    }
}

pub fn run(args: &StatusArgs) -> Result<(), CommandError> {
    if !args.watch {
        let s = fetch(args)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&s).map_err(other)?);
        } else {
            print!("{}", s.text());
        }
        return Ok(());
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} tasks {msg}")
            .expect("static template")
            .progress_chars("=> "),
    );
    loop {
        let s = fetch(args)?;
        let (done, total) = s.progress();
        bar.set_length(total);
        bar.set_position(done);
        let dead: u64 = s.stages.iter().map(|c| c.dead).sum();
        bar.set_message(format!("{:.2}/s, {} dead, {} workers", s.throughput, dead, s.workers));
        if s.complete {
            bar.finish();
            print!("{}", s.text());
            return Ok(());
        }
        std::thread::sleep(Duration::from_secs(1));
    }
}
