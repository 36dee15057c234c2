//! `garmentfarm run [CONFIG.json] -o DIR [--jobs N]`: the whole pipeline on this machine (see `farm::run`).

use crate::cli_farm::RunArgs;
use crate::farm::config::RunConfig;
use crate::farm::run::{run_local, RunOptions, RunReport};
use crate::CommandError;

pub fn run(args: &RunArgs) -> Result<RunReport, CommandError> {
    let config = args.config.as_deref().map(RunConfig::from_file).transpose()?;
    let opts =
        RunOptions { jobs: args.jobs, db: args.db.clone(), progress: !args.quiet, metrics_listen: args.metrics_listen };
    Ok(run_local(config, &args.output, &opts, gf_worker::executors())?)
}
