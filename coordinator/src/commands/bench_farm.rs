//! `garmentfarm bench dispatch` and `garmentfarm bench crash`: the farm's benchmarks (they report, they do
//! not assert speeds).

use crate::cli_farm::{BenchCrashArgs, BenchDispatchArgs, EngineArg};
use crate::farm::bench::{dispatch as run_dispatch, DispatchOptions};
use crate::farm::store::Engine;
use crate::CommandError;

pub fn dispatch(args: &BenchDispatchArgs) -> Result<(), CommandError> {
    let engine = match args.engine {
        EngineArg::Sled => Engine::Sled,
        EngineArg::Memory => Engine::Memory,
    };
    let opts = DispatchOptions { clients: args.clients, tasks: args.tasks, engine, fused: !args.separate_calls };
    println!("{}", run_dispatch(&opts)?.text(engine));
    Ok(())
}

pub fn crash(args: &BenchCrashArgs) -> Result<(), CommandError> {
    let r = crate::farm::crash::stress(args)?;
    println!("{}", r.text());
    Ok(())
}
