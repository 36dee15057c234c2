//! `garmentfarm bench mesh`: meshing time per template.

use super::{median, templates_or_default};
use crate::cli::BenchTemplatesArgs;
use crate::CommandError;
use std::time::Instant;

/// Meshing time per template (median of 5 runs, all threads).
pub fn mesh(args: &BenchTemplatesArgs) -> Result<(), CommandError> {
    println!("{:<30} {:>9} {:>10} {:>10}", "template", "vertices", "triangles", "ms");
    for t in templates_or_default(&args.templates)? {
        let mut times = Vec::new();
        let mut counts = (0, 0);
        for _ in 0..5 {
            let start = Instant::now();
            let g = gf_mesh::assemble(&t.spec, &gf_mesh::AssemblyOptions::default())
                .map_err(|e| CommandError::input(format!("{}: {e}", t.origin)))?;
            times.push(start.elapsed().as_secs_f64() * 1e3);
            counts = (g.uv.len(), g.triangles.len());
        }
        println!("{:<30} {:>9} {:>10} {:>10.2}", t.name, counts.0, counts.1, median(times));
    }
    Ok(())
}
