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
    let r = run_dispatch(&DispatchOptions { clients: args.clients, tasks: args.tasks, engine })?;
    println!(
        "dispatch ({:?} store, durable group commit): {} clients, {} lease+complete in {:.2} s = {:.0}/s; \
         pair latency p50 {:.2} ms, p99 {:.2} ms (lease p50 {:.2} ms, complete p50 {:.2} ms)",
        engine, r.clients, r.pairs, r.seconds, r.per_second, r.p50_ms, r.p99_ms, r.lease_p50_ms, r.complete_p50_ms
    );
    Ok(())
}

pub fn crash(args: &BenchCrashArgs) -> Result<(), CommandError> {
    let r = crate::farm::crash::stress(args)?;
    println!("{}", r.text());
    Ok(())
}
