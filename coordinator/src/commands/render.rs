//! `garmentfarm render`: the render stage (`gf_worker::stages::render`) on one draped garment, from the
//! command line.

use crate::cli::RenderArgs;
use crate::CommandError;
use gf_render::{RenderOptions, RenderSettings};
use gf_worker::stages::body;
use gf_worker::stages::render::render_files;

pub fn run(args: &RenderArgs) -> Result<(), CommandError> {
    let body = body::load(args.body.as_deref())?;
    let settings = RenderSettings {
        options: RenderOptions { size: args.size, supersample: args.supersample, ..RenderOptions::default() },
        garment_colour: args.garment_color.unwrap_or(gf_render::GARMENT_COLOUR),
        ..RenderSettings::default()
    };
    let s = render_files(&args.mesh, args.segmentation.as_deref(), &body, &settings, &args.output)?;
    if s.timed_out {
        return Err(CommandError::input(format!(
            "{}: the render passed its wall-time budget of {} s after {:.1} s; nothing written",
            args.mesh.display(),
            settings.max_wall_seconds,
            s.seconds
        )));
    }
    let files: Vec<String> = s.outputs.iter().map(|p| p.display().to_string()).collect();
    println!("{}: {} faces, {:.2} s; wrote {}", s.name, s.faces, s.seconds, files.join(", "));
    Ok(())
}
