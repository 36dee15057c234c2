//! `garmentfarm drape`: the drape stage (`gf_worker::stages::drape`) on one spec, from the command line. A
//! failed drape is a result (exit 0), not an error.

use crate::cli::DrapeArgs;
use crate::CommandError;
use gf_worker::stages::body;
use gf_worker::stages::drape::{drape_file, load_config};

pub fn run(args: &DrapeArgs) -> Result<(), CommandError> {
    let cfg = load_config(args.sim.as_deref())?;
    let body = body::load(args.body.as_deref())?;
    let s = drape_file(&args.spec, &body, &cfg, &args.flip_seams, None, &args.output)?;
    let verdict = if s.failures.is_empty() {
        "ok".to_owned()
    } else {
        s.failures
            .iter()
            .map(|f| format!("{} ({} = {:.4} > {})", f.reason, f.measure, f.value, f.threshold))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "{}: {} nodes, {} sewing + {} drape steps, {:.2} s: {verdict}",
        s.name, s.nodes, s.sewing_steps, s.steps, s.wall_seconds
    );
    Ok(())
}
