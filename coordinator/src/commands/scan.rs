//! `garmentfarm scan`: the scan stage (`gf_worker::stages::scan`) on one draped garment, from the command line.

use crate::cli::ScanArgs;
use crate::CommandError;
use gf_worker::stages::body;
use gf_worker::stages::scan::{scan_files, ScanSettings};

pub fn run(args: &ScanArgs) -> Result<(), CommandError> {
    let body = body::load(args.body.as_deref())?;
    let settings = ScanSettings { rays: args.rays, visible: args.visible, seed: args.seed, ..ScanSettings::default() };
    let s = scan_files(&args.mesh, &args.segmentation, &body, &settings, &args.output)?;
    if s.timed_out {
        return Err(CommandError::input(format!(
            "{}: the scan passed its wall-time budget of {} s after {:.1} s; nothing written",
            args.mesh.display(),
            settings.max_wall_seconds,
            s.seconds
        )));
    }
    println!(
        "{}: {} of {} faces removed ({} of {} vertices), {} rays, {:.2} s; wrote {}",
        s.name,
        s.faces_removed,
        s.faces,
        s.vertices_removed,
        s.vertices,
        s.rays_cast,
        s.seconds,
        s.outputs[0].display()
    );
    Ok(())
}
