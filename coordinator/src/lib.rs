//! The `garmentfarm` command and the library behind it, so that tests call the same code as the binary.
//!
//! `cli` defines the command line; each `commands::*` module runs one subcommand on top of the domain crates
//! (`gf-pattern`, `gf-body`); `dataset` knows the 2021 dataset layout (folders, file names, the properties
//! file) and writes files atomically.

pub mod bench;
pub mod cli;
pub mod cli_farm;
pub mod commands;
pub mod error;
pub mod farm;
pub mod grade;
pub mod studio;
pub mod templates;
pub mod terminal;

pub use error::CommandError;
/// The dataset folder (2021 layout): the `gf-dataset` crate, under the name the commands use.
pub use gf_dataset as dataset;

use clap::Parser;
use cli::{BenchCommand, Cli, Command, LogFormat};
use std::ffi::OsString;

/// Parse `args` (program name first) and run; returns the process exit code (0 ok, 2 bad input or usage,
/// 1 other failures). Messages go to stdout/stderr as the binary prints them.
pub fn main_from<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    init_logging(cli.log_format);
    gf_worker::register_stage_executors();
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

fn init_logging(format: LogFormat) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into());
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let builder =
        tracing_subscriber::fmt().with_env_filter(filter).with_ansi(ansi).with_writer(crate::terminal::MakeLogWriter);
    match format {
        LogFormat::Text => drop(builder.try_init()),
        LogFormat::Json => drop(builder.json().try_init()),
    }
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<(), CommandError> {
    // A pool per invocation (not the global one), so that in-process callers can choose threads per call.
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = cli.threads {
        pool = pool.num_threads(n.max(1));
    }
    let pool = pool.build().map_err(|e| CommandError::Other(anyhow::anyhow!("thread pool: {e}")))?;
    pool.install(|| run_command(cli.command))
}

/// Run one subcommand on the current rayon pool.
pub fn run_command(command: Command) -> Result<(), CommandError> {
    match command {
        Command::Apply(args) => {
            let report = crate::commands::apply::run(&args)?;
            if let Some(p) = report.self_intersecting_panel {
                tracing::warn!(panel = %p, "the applied design has a self-intersecting panel outline");
            }
            println!("wrote {}", args.output.display());
        }
        Command::Sample(args) => {
            let templates = crate::templates::load_all(&args.templates)?;
            let opts = crate::commands::sample::SampleOptions {
                count: args.count,
                seed: args.seed,
                test: args.intersection_test.into(),
                max_attempts: args.max_attempts,
                name: args.name.clone(),
                progress: !args.quiet,
            };
            let r = crate::commands::sample::sample_dataset(&templates, &opts, &args.output)?;
            println!(
                "wrote {} designs to {} in {:.2} s ({} sampling failures)",
                r.written,
                r.output.display(),
                r.seconds,
                r.failures.len()
            );
        }
        Command::Body(args) => crate::commands::body::run(&args)?,
        Command::Assemble(args) => crate::commands::assemble::run(&args)?,
        Command::Drape(args) => crate::commands::drape::run(&args)?,
        Command::Scan(args) => crate::commands::scan::run(&args)?,
        Command::Render(args) => crate::commands::render::run(&args)?,
        Command::Bench(BenchCommand::Sample(args)) => crate::bench::sample::sample(&args)?,
        Command::Bench(BenchCommand::Mesh(args)) => crate::bench::mesh::mesh(&args)?,
        Command::Bench(BenchCommand::Drape(args)) => crate::bench::drape::drape(&args)?,
        Command::Bench(BenchCommand::Scenarios(args)) => crate::bench::scenarios::scenarios(&args)?,
        Command::Bench(BenchCommand::Dispatch(args)) => crate::bench::dispatch::run(&args)?,
        Command::Bench(BenchCommand::Crash(args)) => crate::bench::crash::run(&args)?,
        Command::Bench(BenchCommand::Scan(args)) => crate::bench::stages::scan(&args)?,
        Command::Bench(BenchCommand::Render(args)) => crate::bench::stages::render(&args)?,
        Command::Bench(BenchCommand::Studio(args)) => crate::bench::studio::run(&args)?,
        Command::Bench(BenchCommand::Validate(args)) => {
            crate::bench::validate::run(&args.dir, args.count, args.repeat)?
        }
        Command::Run(args) => {
            let r = crate::commands::run::run(&args)?;
            println!("{}", r.text(&args.output));
        }
        Command::Coordinator(args) => crate::commands::coordinator::run(&args)?,
        Command::Worker(args) => {
            let r = crate::commands::worker::run(&args)?;
            println!(
                "worker done: {} tasks completed, {} failed, {} given back or lost",
                r.completed, r.failed, r.dropped
            );
        }
        Command::Status(args) => crate::commands::status::run(&args)?,
        Command::Dataset(cmd) => crate::commands::dataset::run(cmd)?,
        Command::Studio(args) => crate::studio::run(&args)?,
    }
    Ok(())
}
